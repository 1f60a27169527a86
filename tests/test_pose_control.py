"""The pose controller's contract on random robots, paths and seeds, measured independently
(Pinocchio's forward kinematics and log3): every command finite and inside the joint, velocity and
step limits; every command that says it is on the path within error_limit and angle_limit of it,
and so is the joint motion between two of them; a speed law too fast lags, an offset start
recovers, a joint limit ahead holds; bad input is a named TrackerError."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from pose_problems import helix_pose_path, pose_chain, regular_pose

import tracker as tk
from tracker.control.controller import CommandStatus, RampedSpeed
from tracker.exceptions import (
    InvalidConfigurationError,
    InvalidParameterError,
    InvalidPathError,
    MeasurementError,
    OrientationNotOnPathError,
    PointNotOnPathError,
    SpeedLawError,
)
from tracker.pose import ConstantOrientation, PoseController, PosePath, load_pose_chain, track_pose

DT = 1e-3


def measured_off(pchain, pose_path, q, guess=None):
    """(distance [m], angle [rad], s) of the frame at q from the pose path at its closest point, by
    Pinocchio's placement and log3 (the path's closest point searched densely around the guess)."""
    placement = pchain.pinocchio_placement(q)
    lo, hi = pose_path.s_range
    near = pose_path.closest(placement.translation, s_guess=guess)
    s = min(max(near.s, lo), hi)
    grid = np.clip(np.linspace(s - 1e-3, s + 1e-3, 41), lo, hi)  # a dense search around it
    distances = [np.linalg.norm(placement.translation - pose_path.position(x)) for x in grid]
    i = int(np.argmin(distances))
    s = s if np.linalg.norm(placement.translation - pose_path.position(s)) <= distances[i] else float(grid[i])
    angle = float(np.linalg.norm(pin.log3(pose_path.rotation(s).T @ placement.rotation)))
    return float(np.linalg.norm(placement.translation - pose_path.position(s))), angle, s


def run_loop(controller, q0, cycles, rng, noise=0.0, follow=1.0, difference=False):
    """A servo that reaches ``follow`` of each command in a cycle, measured with σ = ``noise``; the
    velocity fed back is the command's (an ideal servo on the path) or, with ``difference`` or a
    partial ``follow``, the servo's mean velocity over the cycle (its motion to the command): the
    (measurement, command) of every cycle."""
    q, qd = q0.copy(), np.zeros(6)
    out = []
    for k in range(cycles):
        q_m = q + (rng.normal(0.0, noise, 6) if noise else 0.0)
        cmd = controller.command(q_m, k * DT, DT, qd_measured=qd)
        out.append((q_m, cmd))
        q_next = q + follow * (cmd.q - q)
        qd, q = (cmd.qd if follow == 1.0 and not difference else (q_next - q) / DT), q_next
    return out


def check_contract(controller, records):
    """Every command finite, inside the limits, its step and velocity bounded (the contract)."""
    chain = controller.chain
    v_max = controller.velocity_limits
    for q_m, cmd in records:
        assert np.all(np.isfinite(cmd.q)) and np.all(np.isfinite(cmd.qd)) and np.all(np.isfinite(cmd.qdd))
        assert np.all(cmd.q >= chain.lower_limits) and np.all(cmd.q <= chain.upper_limits)
        assert np.all(np.abs(cmd.qd) <= v_max)
        assert np.all(np.abs(cmd.q - q_m) <= v_max * DT * (1 + 1e-12) + 1e-15)


@pytest.mark.parametrize("seed", range(6))
def test_on_path_commands_are_within_both_limits_between_commands_too(seed):
    """Random robot (ur5, kinova, panda), random regular pose, a random helix with the tool on its
    Frenet frame or turning through key orientations (a C² rotation spline), order 2-4, noise 0 or
    1e-4 rad, forwards or backwards: the contract holds on every command, and every
    command whose status says "on the path" puts the frame (Pinocchio's FK) within error_limit and
    angle_limit of the path, at its own s and at 4 points of the straight joint motion from the
    last such command."""
    rng = np.random.default_rng(100 + seed)
    robot = ("ur5", "kinova", "panda")[seed % 3]
    pchain = pose_chain(robot)
    q0 = regular_pose(pchain, rng, min_ratio=5e-2)
    law_kind = "keys" if seed in (1, 2) else "frenet"  # a C² spline through key orientations, or the seam's
    pose_path = helix_pose_path(pchain, q0, rng, curvature=float(rng.uniform(1.0, 4.0)), torsion=1.0, law=law_kind)
    error_limit, angle_limit = 1e-4, 1e-3
    speed = float(rng.uniform(0.05, 0.3))
    direction = -1 if seed >= 4 else 1  # backwards along s too
    law = RampedSpeed(direction * speed, 0.2)
    order = 2 if law_kind == "keys" else 2 + seed % 3  # the spline is C²
    controller = PoseController(pchain, pose_path, order, error_limit, angle_limit, law, direction=direction)
    records = run_loop(controller, q0, 300, rng, noise=1e-4 if seed % 2 else 0.0)
    check_contract(controller, records)
    on_path = [(q_m, c) for q_m, c in records if c.status.on_path]
    assert len(on_path) >= 100, [str(c.status) for _, c in records[-3:]]
    last = None
    for _, cmd in on_path:
        distance = float(np.linalg.norm(pchain.pinocchio_placement(cmd.q).translation - pose_path.position(cmd.s)))
        rotation = pchain.pinocchio_placement(cmd.q).rotation
        angle = float(np.linalg.norm(pin.log3(pose_path.rotation(cmd.s).T @ rotation)))
        assert distance <= error_limit and angle <= angle_limit
        if last is not None:
            for share in (0.2, 0.4, 0.6, 0.8):
                d, a, _ = measured_off(pchain, pose_path, last + share * (cmd.q - last), cmd.s)
                assert d <= error_limit and a <= angle_limit
        last = cmd.q


def test_an_ideal_servo_stays_on_the_path_to_rounding():
    """UR5, the README's seam (helix, the tool at a fixed attitude to the Frenet frame), an ideal
    servo without noise: every command on the path, the frame within 1e-9 m and 1e-8 rad of the
    path (Pinocchio), and the progress follows the speed law (lag < 1e-9 m)."""
    pchain = pose_chain("ur5")
    rng = np.random.default_rng(0)
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    pose_path = helix_pose_path(pchain, q0, rng, curvature=4.0, torsion=2.0)
    law = RampedSpeed(0.1, 0.3)
    controller = PoseController(pchain, pose_path, 3, 1e-6, 1e-5, law)
    records = run_loop(controller, q0, 400, rng)
    assert all(c.status is CommandStatus.ON_PATH for _, c in records)
    worst = max(measured_off(pchain, pose_path, c.q, c.s)[:2] for _, c in records)
    assert worst[0] <= 1e-9 and worst[1] <= 1e-8
    assert abs(records[-1][1].lag) <= 1e-9
    assert records[-1][1].s == pytest.approx(float(law(399 * DT)), abs=1e-9)


def test_a_speed_law_faster_than_the_robot_lags_on_the_path():
    """A speed law at 5 m/s on UR5 (its joints cannot follow): the commands say "lagging", keep the
    velocity limits, stay on the path within both limits, and the lag grows."""
    pchain = pose_chain("ur5")
    rng = np.random.default_rng(1)
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    pose_path = helix_pose_path(pchain, q0, rng, curvature=2.0, torsion=1.0)
    controller = PoseController(pchain, pose_path, 3, 1e-4, 1e-3, RampedSpeed(5.0, 0.05))
    records = run_loop(controller, q0, 200, rng)
    check_contract(controller, records)
    statuses = [c.status for _, c in records[100:]]
    assert statuses.count(CommandStatus.LAGGING) >= 90
    assert records[-1][1].lag > records[120][1].lag > 0.01
    for _, cmd in records[100:]:
        d, a, _ = measured_off(pchain, pose_path, cmd.q, cmd.s)
        assert d <= 1e-4 and a <= 1e-3


def test_a_start_off_in_orientation_recovers_onto_the_path():
    """From a pose whose wrist is 0.02 rad off (the frame ~0.01 rad and some mm off the path): the
    commands say "recovering" at first, each step lands on the path's pose (the step's corrective
    rotation Exp((1 − τ)θ_0) starts at the measured frame), and after the recovery the measured
    frame is on the path within both limits."""
    pchain = pose_chain("ur5")
    rng = np.random.default_rng(2)
    q_path = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    pose_path = helix_pose_path(pchain, q_path, rng, curvature=2.0, torsion=1.0)
    q0 = q_path + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.02])
    controller = PoseController(pchain, pose_path, 3, 1e-4, 1e-3, RampedSpeed(0.05, 0.3))
    records = run_loop(controller, q0, 120, rng, difference=True)
    check_contract(controller, records)
    assert records[0][1].status is CommandStatus.RECOVERING
    assert records[0][1].angle > 1e-3
    final = measured_off(pchain, pose_path, records[-1][0], records[-1][1].s)
    assert final[0] <= 1e-4 and final[1] <= 1e-3
    assert all(c.status.on_path for _, c in records[-20:])


def _tight_urdf(tmp_path, chain, joint: str, lower: float, upper: float) -> str:
    root = ET.parse(chain.urdf_path).getroot()
    for element in root.findall("joint"):
        if element.get("name") == joint:
            limit = element.find("limit")
            limit.set("lower", repr(float(lower)))
            limit.set("upper", repr(float(upper)))
    out = tmp_path / "tight.urdf"
    out.write_text(ET.tostring(root, encoding="unicode"))
    return str(out)


def test_a_joint_limit_ahead_holds_the_robot_at_it(tmp_path):
    """UR5 with the joint that moves most along the path limited 0.02 rad ahead: no command passes
    the limit, the progress stops with "holding" (a joint limit is ahead) and the frame held is on
    the path within both limits."""
    pchain = pose_chain("ur5")
    rng = np.random.default_rng(3)
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    pose_path = helix_pose_path(pchain, q0, rng, curvature=2.0, torsion=1.0)
    run = track_pose(pchain, q0, pose_path, 3, error_limit=1e-6, angle_limit=1e-5, length=0.05)
    motion = run.q[-1] - q0
    j = int(np.argmax(np.abs(motion)))
    name = pchain.joint_names[j]
    lower, upper = (q0[j] - 3.0, q0[j] + 0.02) if motion[j] > 0 else (q0[j] - 0.02, q0[j] + 3.0)
    tight = load_pose_chain(_tight_urdf(tmp_path, pchain.chain, name, lower, upper), frame=pchain.frame_name)
    controller = PoseController(tight, pose_path, 3, 1e-4, 1e-3, RampedSpeed(0.1, 0.2))
    records = run_loop(controller, q0, 600, rng)
    check_contract(controller, records)
    assert all(lower <= c.q[j] <= upper for _, c in records)
    last = records[-1][1]
    assert last.status is CommandStatus.HOLDING and "joint limit" in last.reason
    d, a, _ = measured_off(pchain, pose_path, last.q, last.s)
    assert d <= 1e-4 and a <= 1e-3
    assert abs(last.q[j] - (upper if motion[j] > 0 else lower)) <= 5e-3


@pytest.fixture(scope="module")
def seam():
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    return pchain, q0, helix_pose_path(pchain, q0, np.random.default_rng(4))


def test_bad_input_is_a_named_error(seam):
    """Wrong chains, paths, limits, measurements, laws and settings: each a named TrackerError."""
    pchain, q0, pose_path = seam
    law = RampedSpeed(0.1, 0.2)
    three = tk.load_chain("spatial_3r")
    with pytest.raises(InvalidParameterError, match="PoseChain"):
        PoseController(three, pose_path, 3, 1e-4, 1e-3, law)
    with pytest.raises(InvalidPathError, match="PosePath"):
        PoseController(pchain, pose_path.path, 3, 1e-4, 1e-3, law)
    with pytest.raises(InvalidPathError, match="no rotation"):
        PoseController(pchain, PosePath(pose_path.path, ConstantOrientation()), 3, 1e-4, 1e-3, law)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(InvalidParameterError, match="angle_limit"):
            PoseController(pchain, pose_path, 3, 1e-4, bad, law)
    with pytest.raises(InvalidParameterError, match="angle_recovery_limit"):
        PoseController(pchain, pose_path, 3, 1e-4, 1e-3, law, angle_recovery_limit=1e-4)
    controller = PoseController(pchain, pose_path, 3, 1e-4, 1e-3, law)
    with pytest.raises(InvalidParameterError, match="fixed"):
        controller.angle_limit = 1.0
    with pytest.raises(InvalidConfigurationError, match="finite"):
        controller.command(np.full(6, np.nan), 0.0, DT)
    with pytest.raises(InvalidConfigurationError, match="6 entries"):
        controller.command(q0[:5], 0.0, DT)
    with pytest.raises(MeasurementError, match="qd_measured"):
        controller.command(q0, 0.0, DT, qd_measured=[1.0, 2.0])
    with pytest.raises(InvalidParameterError, match="dt"):
        controller.command(q0, 0.0, 0.0)
    far = q0 + np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])  # the frame ~0.1 m off
    with pytest.raises(PointNotOnPathError):
        PoseController(pchain, pose_path, 3, 1e-4, 1e-3, law).command(far, 0.0, DT)
    turned = q0 + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.5])  # the tool turned 0.5 rad about its axis
    with pytest.raises(OrientationNotOnPathError):
        PoseController(pchain, pose_path, 3, 1e-4, 1e-3, law, recovery_limit=1.0).command(turned, 0.0, DT)
    with pytest.raises(SpeedLawError):
        PoseController(pchain, pose_path, 3, 1e-4, 1e-3, lambda t: math.nan).command(q0, 0.0, DT)


def test_copies_run_on_their_own(seam):
    """copy.copy of a controller mid-run gives the same next command and leaves the original's
    state alone."""
    import copy

    pchain, q0, pose_path = seam
    controller = PoseController(pchain, pose_path, 3, 1e-4, 1e-3, RampedSpeed(0.1, 0.2))
    records = run_loop(controller, q0, 20, np.random.default_rng(5))
    q = records[-1][1].q
    twin = copy.copy(controller)
    a = twin.command(q, 20 * DT, DT, qd_measured=records[-1][1].qd)
    b = controller.command(q, 20 * DT, DT, qd_measured=records[-1][1].qd)
    assert np.array_equal(a.q, b.q) and a.s == b.s


def test_a_joint_motion_that_leaves_the_path_between_commands_is_said():
    """Long cycles (20 ms at 0.2 m/s on a tight helix, error_limit 2e-6 m, no fusion): the straight
    joint motion between two commands on the path bows off the helix by more than the limit. Those
    commands say "recovering" (the joint motion leaves the path), and the bow is real: measured
    independently (Pinocchio, 0.5 of the way), it is over the limit for each of them and within it
    for every command left "on path"."""
    pchain = pose_chain("ur5")
    rng = np.random.default_rng(0)
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    pose_path = helix_pose_path(pchain, q0, rng, curvature=4.0, torsion=2.0)
    dt, error_limit = 0.02, 2e-6
    controller = PoseController(pchain, pose_path, 3, error_limit, 1e-3, RampedSpeed(0.2, 0.1), filter_time=None)
    q, qd, last, said = q0.copy(), np.zeros(6), None, 0
    for k in range(40):
        cmd = controller.command(q, k * dt, dt, qd_measured=qd)
        between = "leaves the path by" in cmd.reason
        if last is not None and (cmd.status.on_path or between):
            bow = measured_off(pchain, pose_path, 0.5 * (last + cmd.q), cmd.s)[0]
            assert bow > error_limit if between else bow <= error_limit
            said += between
        last = cmd.q if cmd.status.on_path else None  # the controller checks from its last on-path command
        q, qd = cmd.q, cmd.qd
    assert said >= 5


def test_near_the_aligned_wrist_noise_does_not_throw_the_frame_off_the_path():
    """UR5 with the wrist 1 mrad from aligned (a singular pose), σ = 1e-5 rad of joint noise: the
    step back onto the path is many cycles' motion there. Shortened as a whole (not joint by joint,
    which turned it away and lost the path in 9 cycles) it keeps the contract, and the frame measured
    by Pinocchio stays within both limits of the path over 300 cycles, progressing along it."""
    pchain = pose_chain("ur5")
    rng = np.random.default_rng(0)
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1e-3, 0.4])
    pose_path = helix_pose_path(pchain, q0, rng, curvature=2.0, torsion=1.0)
    controller = PoseController(pchain, pose_path, 3, 1e-4, 1e-3, RampedSpeed(0.1, 0.2))
    records = run_loop(controller, q0, 300, rng, noise=1e-5)
    check_contract(controller, records)
    worst = max(measured_off(pchain, pose_path, q_m, c.s)[:2] for q_m, c in records[1:])
    assert worst[0] <= 1e-4 and worst[1] <= 1e-3
    assert records[-1][1].s > 1e-4
