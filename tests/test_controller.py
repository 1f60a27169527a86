"""The online step: commands re-solved from the measured pose, checked against the path, finite
differences, the time-based inverse kinematics and Pinocchio's Jacobian."""

import numpy as np
import pytest
from problems import paper_chain

import tracker as tk
from tracker.control.controller import CommandStatus, Controller, RampedSpeed, as_speed_law
from tracker.timing import timed as timing

Q0 = np.radians([40.0, 10.0, 70.0])
STRAIGHT = np.radians([40.0, 10.0, 0.0])
DT = 1e-3


def _circle(chain):
    return tk.Circle(chain.position(Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))


def _kinematic_loop(controller, q, steps, t0=0.0, disturb=None):
    """Feed every command back as the next measurement (a perfect robot), optionally disturbed."""
    commands = []
    for k in range(steps):
        cmd = controller.command(q, t0 + k * DT, DT)
        commands.append(cmd)
        q = cmd.q if disturb is None else cmd.q + disturb(k)
    return commands


@pytest.mark.parametrize("order", [2, 3, 4])
def test_commanded_poses_stay_on_the_path_at_the_speed_law(order):
    """A perfect robot fed its own commands: every commanded P lies on the circle (≤ 1e-9 m)
    at the arc length of the speed law at the instant the command is for, s(t)."""
    chain = paper_chain()
    circle = _circle(chain)
    law = RampedSpeed(0.25, 0.2)
    commands = _kinematic_loop(Controller(chain, circle, order, 1e-3, law), Q0.copy(), 400)
    for k, cmd in enumerate(commands[::20]):
        near = circle.closest(chain.position(cmd.q), s_guess=cmd.s)
        assert near.distance < 1e-9
        assert near.s == pytest.approx(law(20 * k * DT), abs=1e-9)
        assert cmd.status == CommandStatus.ON_PATH


def test_velocity_and_acceleration_are_the_derivatives_of_the_commanded_poses():
    """The path's own rates of the commands, q̇ and q̈, equal central finite differences of the
    commanded q (O(dt²)), away from the ramp's kinks in s⃛."""
    chain = paper_chain()
    commands = _kinematic_loop(Controller(chain, _circle(chain), 3, 1e-3, RampedSpeed(0.25, 1.0)), Q0.copy(), 600)
    q = np.array([c.q for c in commands])
    qd = np.array([c.qd_path for c in commands])
    qdd = np.array([c.qdd_path for c in commands])
    fd1 = (q[2:] - q[:-2]) / (2 * DT)
    fd2 = (q[2:] - 2 * q[1:-1] + q[:-2]) / DT**2
    sel = slice(100, None)
    assert np.abs(fd1 - qd[1:-1])[sel].max() < 1e-6 * max(1.0, np.abs(qd).max())
    assert np.abs(fd2 - qdd[1:-1])[sel].max() < 1e-5
    assert np.abs(qd).max() > 0.05 and np.abs(qdd).max() > 0.05  # the check is not vacuous


def test_rates_match_the_time_based_inverse_kinematics():
    """At a commanded pose, q̇ and q̈ equal eq. (11)'s time derivatives for the same (ṡ, s̈)
    (tracker.timing.timed.time_derivatives, a separate solve), and q̇ = J⁻¹ R' ṡ with Pinocchio's J."""
    chain = paper_chain()
    circle = _circle(chain)
    law = RampedSpeed(0.25, 1.0)
    cmd = _kinematic_loop(Controller(chain, circle, 3, 1e-3, law), Q0.copy(), 500)[-1]
    _, sd, sdd = law.rates(499 * DT)
    expected = timing.time_derivatives(chain, cmd.q, circle, [sd, sdd], s=cmd.s)
    assert np.allclose(cmd.qd_path, expected[0], atol=1e-9)
    assert np.allclose(cmd.qdd_path, expected[1], atol=1e-8)
    tangent = circle.derivatives(cmd.s, 1)[1]
    assert np.allclose(cmd.qd_path, np.linalg.solve(chain.jacobian(cmd.q), tangent * sd), atol=1e-9)


def test_measurement_errors_are_corrected_in_one_step_not_integrated():
    """Measured poses with a random error of 1e-4 rad: the command still puts P on the path
    (≤ 1e-8 m, the step's second-order remainder), and the commands do not drift over the run."""
    chain = paper_chain()
    circle = _circle(chain)
    rng = np.random.default_rng(0)
    controller = Controller(chain, circle, 3, 1e-2, RampedSpeed(0.25, 0.2))
    commands = _kinematic_loop(controller, Q0.copy(), 500, disturb=lambda k: rng.normal(0.0, 1e-4, 3))
    offsets = [c.near.distance for c in commands[1:]]
    assert min(offsets) > 1e-6  # the measured P really is off the path
    errors = [circle.closest(chain.position(c.q), s_guess=c.s).distance for c in commands]
    assert max(errors) < 1e-8
    assert max(errors[-100:]) < 1e-8  # no build-up


def test_a_lagging_robot_is_brought_back_at_the_fastest_safe_progress():
    """The measured pose lags the speed law by 1 cm along the path: the command is on the path,
    ahead of the measured point by what the joints can move in one cycle (never more), toward
    s(t), and says it lags and by how much."""
    chain = paper_chain()
    circle = _circle(chain)
    law = RampedSpeed(0.25, 0.5)
    controller = Controller(chain, circle, 4, 1e-2, law)
    run = tk.track(chain, Q0, circle, 4, error_limit=1e-9, length=law(1.0) - 0.01)
    cmd = controller.command(run.q[-1], 1.0, DT)
    near = circle.closest(chain.position(cmd.q), s_guess=cmd.s)
    assert cmd.near.s == pytest.approx(law(1.0) - 0.01, abs=1e-8)
    assert near.distance < 1e-9 and near.s == pytest.approx(cmd.s, abs=1e-9)
    assert cmd.near.s < cmd.s < law(1.0) - 0.005
    assert np.abs(cmd.q - run.q[-1]).max() <= 2.0 * DT
    assert cmd.status == CommandStatus.LAGGING and cmd.lag == pytest.approx(law(1.0) - cmd.s)


def test_from_the_singular_pose_the_tangent_is_followed():
    """Starting at the straight elbow (Jacobian rank 2) along a tangent half outside the
    Jacobian's range: the commands stay on the line (≤ 1e-9 m) and leave the singular pose."""
    chain = paper_chain()
    point, jac = chain.position(STRAIGHT), chain.jacobian(STRAIGHT)
    tangent = -point / np.linalg.norm(point) + jac[:, 0] / np.linalg.norm(jac[:, 0])
    line = tk.Line(point, tangent / np.linalg.norm(tangent), length=0.3)
    commands = _kinematic_loop(Controller(chain, line, 3, 1e-3, RampedSpeed(0.25, 0.5)), STRAIGHT.copy(), 800)
    assert next(c for c in commands if c.ratios is not None).ratios.singular
    assert max(line.closest(chain.position(c.q)).distance for c in commands) < 1e-9
    assert abs(commands[-1].q[2]) > np.radians(5) and commands[-1].s > 0.1


def test_speed_laws():
    """RampedSpeed: ṡ and s̈ are the derivatives of s (finite differences), from rest to the
    speed; a jet-evaluable function gives its own derivatives."""
    law = RampedSpeed(0.3, 0.8, s0=0.1)
    h = 1e-6
    for t in (0.05, 0.4, 0.79, 1.5):
        _s, sd, sdd = law.rates(t)
        assert sd == pytest.approx((law(t + h) - law(t - h)) / (2 * h), abs=1e-7)
        assert sdd == pytest.approx((law.rates(t + h)[1] - law.rates(t - h)[1]) / (2 * h), abs=1e-5)
    assert tuple(law.rates(-1.0)) == (0.1, 0.0, 0.0) and law.rates(2.0)[1] == 0.3
    rates = as_speed_law(timing.constant_speed(0.2, 1.0)).rates(2.0)
    assert np.allclose(rates, [1.4, 0.2, 0.0])
    assert np.allclose(as_speed_law(lambda t: 0.5 * t**2).rates(3.0), [4.5, 3.0, 1.0])


def test_bad_input_is_a_tracker_error():
    """Lost path, a bad speed law, bad parameters and bad joint vectors raise TrackerError
    subclasses that say what is valid."""
    chain = paper_chain()
    circle = _circle(chain)
    controller = Controller(chain, circle, 3, 1e-3, RampedSpeed(0.25))
    with pytest.raises(tk.PointNotOnPathError, match="lost the path") as err:
        controller.command(Q0 + 0.1, 0.0, DT)
    assert err.value.distance > 1e-3
    with pytest.raises(tk.InvalidConfigurationError, match="3 entries"):
        controller.command([0.1, 0.2], 0.0, DT)
    with pytest.raises(tk.InvalidParameterError, match="speed_law"):
        Controller(chain, circle, 3, 1e-3, "fast")
    with pytest.raises(tk.InvalidParameterError, match="ramp_time"):
        RampedSpeed(0.25, 0.0)
    with pytest.raises(tk.InvalidParameterError, match="error_limit"):
        Controller(chain, circle, 3, -1.0, RampedSpeed(0.25))
    with pytest.raises(tk.InvalidOrderError):
        Controller(chain, circle, 0, 1e-3, RampedSpeed(0.25))
    with pytest.raises(tk.InvalidParameterError, match="s_start"):
        Controller(chain, circle, 3, 1e-3, RampedSpeed(0.25), s_start="here")


def test_with_the_measured_rates_the_straight_elbow_is_passed_through():
    """A circle inside the workspace sphere touching it at the straight elbow: fed back with its
    own rates as the measured velocity, the controller takes the elbow through (joint3 changes
    sign, smoothly: no step of joint3 larger than at constant speed) and every commanded P
    stays on the circle."""
    chain = paper_chain()
    p_s = chain.position(STRAIGHT)
    normal = np.array([-np.sin(STRAIGHT[0]), np.cos(STRAIGHT[0]), 0.0])
    circle = tk.Circle(0.6 * p_s, 1.0, normal=normal, start=p_s / np.linalg.norm(p_s))
    back = tk.track(chain, STRAIGHT, circle, 3, error_limit=1e-9, length=0.05, direction=-1)
    # reaches the straight elbow at t ≈ 0.3 s, between two commands as a measured robot does (a
    # command landing exactly on the straight pose has two equally valid rates, ±, and may bounce)
    law = RampedSpeed(0.25, 0.2, s0=back.s[-1] + 1e-4)
    controller = Controller(chain, circle, 3, 1e-2, law)
    q, qd, q3, errors = back.q[-1].copy(), np.zeros(3), [], []
    for k in range(500):
        cmd = controller.command(q, k * DT, DT, qd_measured=qd)
        q, qd = cmd.q, (cmd.q - q) / DT  # an ideal robot: at the command, with the velocity that took it there
        q3.append(q[2])
        errors.append(circle.closest(chain.position(q), s_guess=cmd.s).distance)
    assert max(errors) < 1e-6
    assert q3[0] * q3[-1] < 0 and min(abs(q3[0]), abs(q3[-1])) > 0.04  # bent one way, then the other
    steps = np.abs(np.diff(q3))
    assert steps.max() < 1.5 * np.median(steps[-100:])  # no jump where the elbow is straight


@pytest.mark.parametrize(
    "name,value",
    [
        ("t", "x"),
        ("t", None),
        ("t", np.nan),
        ("t", True),
        ("dt", [1, 2]),
        ("dt", 0.0),
        ("dt", -1e-3),
        ("dt", np.inf),
        ("dt", True),
    ],
)
def test_bad_times_of_a_command(name, value):
    """t must be a finite time [s] and dt a finite time step > 0 [s]: anything else is an
    InvalidParameterError naming it."""
    chain = paper_chain()
    controller = Controller(chain, _circle(chain), 3, 1e-3, RampedSpeed(0.25))
    times = {"t": 0.0, "dt": DT, name: value}
    with pytest.raises(tk.InvalidParameterError, match=name) as caught:
        controller.command(Q0, times["t"], times["dt"])
    assert caught.value.name == name


@pytest.mark.parametrize("robot", ["spatial_3r", "ur5"])
def test_the_hold_compensation_commands_the_torque_of_mid_cycle(robot):
    """The acceleration of the hold compensation is the one whose inverse dynamics at the commanded
    pose and velocity is the reference's torque half a cycle later: RNEA(q_r, q̇_d, q̈_d) =
    RNEA(q_h, q̇_h, q̈_h) with q_h = q_r + q̇_r h + q̈_r h²/2, q̇_h = q̇_r + q̈_r h, q̈_h = q̈_r + q⃛_r h
    (Pinocchio's RNEA, an independent route from the forward dynamics the compensation uses)."""
    import pinocchio as pin

    from tracker.control.controller import HoldCompensation

    joints = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"] if robot == "ur5" else None
    chain = tk.load_chain(robot, joints=joints)
    compensation = HoldCompensation(chain)
    assert compensation.available
    rng = np.random.default_rng(4)
    data = chain.model.createData()
    h = 0.5e-3
    for _ in range(5):
        q, qd, qdd, jerk, qd_d = (rng.normal(size=3) for _ in range(5))
        out = compensation.acceleration(q, qd, qdd, jerk, qd_d, h)
        needed = pin.rnea(chain.model, data, q + qd * h + qdd * h * h / 2, qd + qdd * h, qdd + jerk * h)
        assert np.allclose(pin.rnea(chain.model, data, q, qd_d, out), needed, atol=1e-9)
        assert not np.allclose(out, qdd)  # the compensation does something
