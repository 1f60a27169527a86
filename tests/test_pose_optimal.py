"""Optimal timing of pose runs: toppra's motion within the URDF's velocity limits and the given
acceleration limits at every sampled time (between its grid points too), the frame within the
run's error_limit and angle_limit at every time (Pinocchio's FK and log3, sampled every ms), the
pose controller following that speed law on the path; curves over a limit refused by name."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from pose_problems import helix_pose_path, pose_chain

import tracker as tk
from tracker.control.controller import CommandStatus
from tracker.exceptions import InvalidParameterError, TrajectoryOffPathError, UncheckedRunError
from tracker.pose import PoseController, optimal_pose_timing, track_pose

Q0 = {"ur5": [0.3, -1.0, 1.2, -0.5, 1.0, 0.4], "kinova": [0.2, 3.6, 1.4, 0.5, 1.2, 0.3]}


def off_path(pchain, pose_path, q, guess):
    """(distance [m], angle [rad], s) of the frame at q from the pose path, by Pinocchio."""
    placement = pchain.pinocchio_placement(q)
    lo, hi = pose_path.s_range
    near = pose_path.closest(placement.translation, s_guess=guess)
    s = min(max(near.s, lo), hi)
    distance = float(np.linalg.norm(placement.translation - pose_path.position(s)))
    return distance, float(np.linalg.norm(pin.log3(pose_path.rotation(s).T @ placement.rotation))), s


@pytest.fixture(scope="module", params=["ur5", "kinova"])
def timed(request):
    robot = request.param
    pchain = pose_chain(robot)
    q0 = np.array(Q0[robot])
    pose_path = helix_pose_path(pchain, q0, np.random.default_rng(11), curvature=3.0, torsion=1.0)
    run = track_pose(pchain, q0, pose_path, 4, error_limit=1e-5, angle_limit=1e-4, length=0.2)
    assert run.stop_reason == "end of path", run.summary()
    return pchain, pose_path, run, optimal_pose_timing(run, 4.0)


def test_the_optimal_motion_keeps_the_joint_limits_at_every_millisecond(timed):
    """q̇ and q̈ of the optimal motion sampled every 0.5 ms (toppra's grid has 400 points over ~1 s):
    every |q̇_i| ≤ the URDF's velocity limit, every |q̈_i| ≤ 4 rad/s²; the motion starts and ends at
    rest at the run's first and last poses."""
    _, _, run, optimal = timed
    times = np.arange(0.0, optimal.duration, 5e-4)
    motion = optimal.sample(times)
    v_max = optimal.timing.velocity_limits
    assert np.all(np.abs(motion.qd) <= v_max * (1 + 1e-9))
    assert np.all(np.abs(motion.qdd) <= 4.0 * (1 + 1e-9))
    assert np.abs(motion.qd).max() > 0.3 * v_max.min() or np.abs(motion.qdd).max() > 0.9 * 4.0  # a limit is active
    end = optimal.sample([0.0, optimal.duration])
    assert np.allclose(end.q[0], run.q[0], atol=1e-9) and np.allclose(end.q[-1], run.q[-1], atol=1e-6)
    assert np.allclose(end.qd, 0.0, atol=1e-6)


def test_the_optimal_motion_keeps_the_frame_within_both_limits_at_every_millisecond(timed):
    """The frame of the optimal motion every ms (Pinocchio's FK, the path's closest point, log3)
    within the run's error_limit and angle_limit, and within what the curve check reported."""
    pchain, pose_path, run, optimal = timed
    times = np.arange(0.0, optimal.duration, 1e-3)
    motion = optimal.sample(times)
    guess, worst = float(run.s[0]), [0.0, 0.0]
    for q in motion.q:
        d, a, guess = off_path(pchain, pose_path, q, guess)
        worst = [max(worst[0], d), max(worst[1], a)]
    assert worst[0] <= run.error_limit and worst[1] <= run.angle_limit
    assert worst[0] <= optimal.check.distance * (1 + 1e-6) + 1e-15
    assert worst[1] <= optimal.check.angle * (1 + 1e-6) + 1e-15


def test_the_pose_controller_follows_the_optimal_speed_law_on_the_path(timed):
    """An ideal servo driven by the PoseController with the optimal speed law: every command on the
    path within both limits, within the velocity limits, and the progress at the law's s(t) (no lag
    beyond 1e-9 m: toppra's motion is within the controller's safe speed here) or a stated lag."""
    pchain, pose_path, run, optimal = timed
    controller = PoseController(pchain, pose_path, 3, 1e-4, 1e-3, optimal.speed)
    dt, q, qd = 2e-3, run.q[0].copy(), np.zeros(6)
    cycles = int(optimal.duration / dt)
    for k in range(cycles):
        cmd = controller.command(q, k * dt, dt, qd_measured=qd)
        assert cmd.status in (CommandStatus.ON_PATH, CommandStatus.LAGGING), cmd.reason
        assert np.all(np.abs(cmd.qd) <= controller.velocity_limits)
        if cmd.status is CommandStatus.ON_PATH:
            assert abs(cmd.lag) <= 1e-9
        q, qd = cmd.q, cmd.qd
    d, a, _ = off_path(pchain, pose_path, q, cmd.s)
    assert d <= 1e-4 and a <= 1e-3
    assert cmd.s == pytest.approx(float(run.s[-1]), abs=0.02)


def test_a_curve_over_the_angle_limit_is_refused_by_name(timed):
    """The same run claiming an angle limit below what its smoothed curve reaches (or a distance
    limit below the curve's): TrajectoryOffPathError with the measured value; a point run or a run
    without its path: named errors."""
    _, _, run, optimal = timed
    strict = dataclasses.replace(run, angle_limit=optimal.check.angle * 0.5)
    strict.angle_errors = np.minimum(run.angle_errors, strict.angle_limit)
    with pytest.raises(TrajectoryOffPathError, match="rad from the path's orientation") as e:
        optimal_pose_timing(strict, 4.0)
    assert e.value.distance == pytest.approx(optimal.check.angle, rel=1e-6)
    with pytest.raises(UncheckedRunError):
        optimal_pose_timing(dataclasses.replace(run, chain=None), 4.0)
    chain = tk.load_chain("spatial_3r")
    q0 = np.radians([40, 10, 70])
    point_run = tk.track(chain, q0, tk.Line(chain.position(q0), [0, 0, 1]), 3, error_limit=1e-4, length=0.05)
    with pytest.raises((InvalidParameterError, UncheckedRunError)):
        optimal_pose_timing(point_run, 4.0)
