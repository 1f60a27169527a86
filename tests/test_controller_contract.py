"""The controller's contract: every command is finite, inside the joints' position limits, with
|q̇_d| within the velocity limits and a step |q_d − q_m| within what they allow in dt, and it either
puts P on the path within the error limit or says it does not (its status). Checked on random
chains, paths, orders and speeds over many cycles, with an ideal servo and with noise, and on each
case that once broke it."""

import math
import warnings

import numpy as np
import pytest
from problems import curve_through, paper_chain, random_frame, write_random_chain

import tracker as tk
from tracker.control.controller import MAX_REJECTED, CommandStatus, Controller, RampedSpeed, SpeedLaw

Q0 = np.radians([40.0, 10.0, 70.0])
DT = 1e-3
SLACK = 1e-12  # [rad, rad/s] rounding of the bounds


def _circle(chain):
    return tk.Circle(chain.position(Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))


def check_contract(chain, path, controller, cmd, q_m, dt):
    """The promises of one command (module docstring); returns P(q_d)'s distance from the path."""
    v = controller.velocity_limits
    assert np.all(np.isfinite(cmd.q)) and np.all(np.isfinite(cmd.qd)) and np.all(np.isfinite(cmd.qdd))
    assert np.all(cmd.q >= chain.lower_limits - SLACK) and np.all(cmd.q <= chain.upper_limits + SLACK)
    assert np.all(np.abs(cmd.qd) <= v + SLACK)
    if cmd.status != CommandStatus.REJECTED:  # a rejected sample is not where the robot is
        assert np.all(np.abs(cmd.q - q_m) <= v * dt * (1 + 1e-9) + SLACK)
    assert isinstance(cmd.status, CommandStatus) and math.isfinite(cmd.lag)
    distance = path.closest(chain.position(cmd.q)).distance  # a global search, not the controller's guess
    if cmd.status.on_path:
        assert distance <= controller.error_limit, (cmd.status, distance)
    return distance


def run_loop(chain, path, controller, q, steps, dt=DT, noise=0.0, rng=None, servo=1.0):
    """A robot that moves a share ``servo`` of the way to each command (1: an ideal servo), measured
    with Gaussian noise; every command checked against the contract."""
    statuses = []
    for k in range(steps):
        q_m = q + (rng.normal(0.0, noise, q.shape) if noise else 0.0)
        q_m = np.clip(q_m, chain.lower_limits, chain.upper_limits)
        cmd = controller.command(q_m, k * dt, dt)
        check_contract(chain, path, controller, cmd, q_m, dt)
        statuses.append(cmd.status)
        q = q + servo * (cmd.q - q)
    return statuses, q


@pytest.mark.parametrize("seed", range(12))
def test_the_contract_holds_on_random_chains_paths_and_speeds(tmp_path, seed):
    """Random 3-joint chains (revolute, prismatic, continuous), a random curve through P, order 1–4,
    a speed from slow to far beyond the joints' limits: 300 cycles with an ideal servo, then 300 with
    σ = 1e-4 of noise and a servo that moves half way; every command keeps the contract."""
    rng = np.random.default_rng(1000 + seed)
    chain = write_random_chain(tmp_path, rng)
    q0 = rng.uniform(-1.0, 1.0, size=3)
    tangent, normal = random_frame(rng)
    path = curve_through(["helix", "line", "varying", "inflection"][seed % 4], chain.position(q0), tangent, normal, rng)
    order = int(rng.integers(1, 5))
    speed = float(10 ** rng.uniform(-2, 1))  # [m/s] up to 10 m/s: joints limited to 1 rad/s fall behind
    velocity = np.where(np.isfinite(chain.upper_limits), 1.0, 2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # singular poses are warned; the contract is what is tested
        controller = Controller(chain, path, order, 1e-3, RampedSpeed(speed, 0.1), velocity_limits=velocity)
        statuses, q = run_loop(chain, path, controller, q0.copy(), 300)
        controller.reset()
        more, _ = run_loop(chain, path, controller, q, 300, noise=1e-4, rng=rng, servo=0.5)
    assert CommandStatus.ON_PATH in statuses + more or CommandStatus.LAGGING in statuses + more


def test_a_speed_law_faster_than_the_robot_is_followed_at_the_fastest_safe_progress():
    """A law 40× too fast for the 3R's 2 rad/s: the commands stay on the path, lag behind the law
    by a growing, reported amount, and the fastest joint runs near (never over) its limit."""
    chain = paper_chain()
    circle = _circle(chain)
    controller = Controller(chain, circle, 3, 1e-4, RampedSpeed(10.0, 0.05))
    statuses, _ = run_loop(chain, circle, controller, Q0.copy(), 400)
    cmd = controller.command(controller._measured[0], 0.4, DT)
    assert statuses[-1] == CommandStatus.LAGGING and cmd.lag > 1.0
    assert "behind" in cmd.reason
    assert 0.8 * 2.0 < np.abs(cmd.qd_path).max() <= 0.9 * 2.0 + 1e-9


def test_a_step_that_would_not_land_is_shortened_not_commanded():
    """dt = 1 s (a clock that jumps): the old controller returned its last try, P 0.58 m off the path;
    now every command is on the path or says it is not, and no step exceeds v_max dt."""
    chain = paper_chain()
    circle = _circle(chain)
    controller = Controller(chain, circle, 3, 1e-3, RampedSpeed(0.25, 0.2))
    statuses, _ = run_loop(chain, circle, controller, Q0.copy(), 20, dt=1.0)
    assert all(s.on_path for s in statuses)


def test_a_clock_far_ahead_gives_a_bounded_step_and_a_lag():
    """t = 1e4 s on the second cycle: one cycle's safe progress, the lag reported (≈ the law's s)."""
    chain = paper_chain()
    circle = _circle(chain)
    law = RampedSpeed(0.25, 0.2)
    controller = Controller(chain, circle, 3, 1e-3, law)
    first = controller.command(Q0, 0.0, DT)
    cmd = controller.command(first.q, 1e4, DT)
    check_contract(chain, circle, controller, cmd, first.q, DT)
    assert cmd.status == CommandStatus.LAGGING and cmd.lag > 1e3


def test_an_absurd_measured_velocity_does_not_reach_the_command():
    """qd_measured = 1e300 rad/s gave q_d ≈ 1e297 rad: the velocity is not used to predict, the
    command keeps the contract."""
    chain = paper_chain()
    circle = _circle(chain)
    controller = Controller(chain, circle, 3, 1e-3, RampedSpeed(0.25, 0.2))
    cmd = controller.command(Q0, 0.0, DT, qd_measured=np.full(3, 1e300))
    check_contract(chain, circle, controller, cmd, Q0, DT)
    assert np.abs(cmd.q - Q0).max() < 1e-3


@pytest.mark.slow
def test_at_a_singular_start_the_commands_are_bounded():
    """P on joint 1's axis (a pose where the 3R's Jacobian loses rank whatever the elbow does) and
    the straight elbow: the first command was 1e9–1e12 rad; now every command keeps the contract."""
    chain = paper_chain()
    q_axis = np.array([0.3, np.pi / 2, 0.0])  # links straight up joint 1's axis: P on the axis
    for q_s in (q_axis, np.radians([40.0, 10.0, 0.0])):
        line = tk.Line(chain.position(q_s), np.array([1.0, 0.0, 1.0]) / np.sqrt(2), length=0.5)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            controller = Controller(chain, line, 3, 1e-3, RampedSpeed(0.25, 0.2))
            statuses, _ = run_loop(chain, line, controller, q_s.copy(), 300)
        assert any(s.on_path for s in statuses)


@pytest.mark.slow
def test_near_the_edge_of_the_reach_the_rates_stay_bounded():
    """The paper's helix run to the edge of the reach (where q̇ swung to 1e8 rad/s and q̈ to 1e25):
    with acceleration limits, q̇ within 2 rad/s and q̈ within 20 rad/s² at every cycle; the robot
    holds or lags at the edge instead of being thrown."""
    chain = paper_chain()
    helix = tk.Helix.from_frenet(chain.position(Q0), np.array([0, 1, 1]) / np.sqrt(2), [-1, 0, 0], 0.5, 0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        controller = Controller(chain, helix, 3, 1e-3, RampedSpeed(0.5, 0.2), acceleration_limits=20.0)
        statuses, _ = run_loop(chain, helix, controller, Q0.copy(), 3000)
        cmds = [controller.command(controller._measured[0], 3.0 + k * DT, DT) for k in range(3)]
    assert all(np.abs(c.qdd).max() <= 20.0 + 1e-9 for c in cmds)
    assert statuses[-1] in (CommandStatus.LAGGING, CommandStatus.HOLDING, CommandStatus.RECOVERING)


def test_a_joint_limit_ahead_is_held_not_passed(tmp_path):
    """The 3R with joint1 limited to [−1, 0.75] rad, a circle around joint 1's axis that needs joint1
    past 0.75: the commands stop at the limit (holding), never past it, on the path."""
    chain = paper_chain()
    with open(chain.urdf_path) as f:
        urdf = f.read().replace('lower="-3.14159" upper="3.14159"', 'lower="-1" upper="0.75"', 1)
    limited_path = tmp_path / "limited.urdf"
    limited_path.write_text(urdf)
    limited = tk.load_chain(limited_path)
    q0 = np.array([0.6, 0.2, 1.2])
    p0 = limited.position(q0)
    radius = float(np.hypot(p0[0], p0[1]))
    circle = tk.Circle(np.array([0.0, 0.0, p0[2]]), radius, normal=(0, 0, 1), start=[*p0[:2].tolist(), 0.0])
    controller = Controller(limited, circle, 3, 1e-3, RampedSpeed(0.5, 0.1))
    statuses, q = run_loop(limited, circle, controller, q0.copy(), 800)
    assert statuses[-1] == CommandStatus.HOLDING
    assert q[0] == pytest.approx(0.75, abs=2e-3) and q[0] <= 0.75
    assert "joint limit" in controller.command(q, 0.8, DT).reason


def test_a_sensor_glitch_is_rejected_then_taken_as_real():
    """One measurement 0.3 rad off (more than the robot can move in a cycle): the command ignores
    it (status 'measurement rejected', the command next to the last one); after MAX_REJECTED such
    samples in a row the measurement is taken as real and recovered toward, bounded."""
    chain = paper_chain()
    circle = _circle(chain)
    controller = Controller(chain, circle, 3, 1e-3, RampedSpeed(0.25, 0.2), recovery_limit=1.0)
    q = Q0.copy()
    for k in range(50):
        q = controller.command(q, k * DT, DT).q
    glitch = q + np.array([0.0, 0.3, 0.0])
    cmd = controller.command(glitch, 50 * DT, DT)
    assert cmd.status == CommandStatus.REJECTED and np.abs(cmd.q - q).max() < 1e-3
    for k in range(MAX_REJECTED):
        cmd = controller.command(glitch, (51 + k) * DT, DT)
    assert cmd.status == CommandStatus.RECOVERING
    check_contract(chain, circle, controller, cmd, glitch, DT)


def test_a_measurement_outside_the_limits_is_a_named_error():
    chain = paper_chain()
    controller = Controller(chain, _circle(chain), 3, 1e-3, RampedSpeed(0.25, 0.2))
    with pytest.raises(tk.MeasurementError, match="outside its limits"):
        controller.command(Q0 + np.array([0.0, 0.0, 10.0]), 0.0, DT)


class _Broken(SpeedLaw):
    def __init__(self, value):
        self.value = value

    def rates(self, t):
        if isinstance(self.value, Exception):
            raise self.value
        return self.value


@pytest.mark.parametrize(
    "law",
    [
        _Broken(np.array([np.nan, 0.0, 0.0])),
        _Broken(np.array([0.0, np.inf, 0.0])),
        _Broken(np.array([0.0, 0.1])),
        _Broken("fast"),
        _Broken(ZeroDivisionError("division by zero")),
        _Broken(np.array([0.1 + 1e-3j, 0.0, 0.0])),
        lambda t: t / 0.0,
    ],
)
def test_a_non_finite_or_malformed_speed_law_is_a_named_error(law):
    chain = paper_chain()
    controller = Controller(chain, _circle(chain), 3, 1e-3, law)
    with pytest.raises(tk.SpeedLawError, match="speed law"):
        controller.command(Q0, 0.1, DT)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"velocity_limits": 0.0},
        {"velocity_limits": [1.0, np.nan, 1.0]},
        {"velocity_limits": [1.0, 1.0]},
        {"acceleration_limits": -1.0},
        {"bandwidth": -1.0},
        {"damping_ratio": 0.0},
        {"integral": np.inf},
        {"integral": 2.5},
        {"recovery_limit": "far"},
        {"recovery_limit": 1e-4},
    ],
)
def test_bad_limits_and_gains_are_named_errors(kwargs):
    chain = paper_chain()
    name = next(iter(kwargs))
    with pytest.raises(tk.InvalidParameterError, match=name):
        Controller(chain, _circle(chain), 3, 1e-3, RampedSpeed(0.25, 0.2), **kwargs)


def test_a_urdf_without_velocity_limits_asks_for_them(tmp_path):
    """Continuous joints carry no velocity limit in a URDF: the controller says so and what to pass."""
    rng = np.random.default_rng(3)
    chain = write_random_chain(tmp_path, rng, kinds=["continuous", "revolute", "revolute"])
    path = tk.Line(chain.position(np.zeros(3)), [0.0, 0.0, 1.0])
    with pytest.raises(tk.InvalidParameterError, match="velocity_limits=") as caught:
        Controller(chain, path, 2, 1e-3, RampedSpeed(0.1, 0.2))
    assert "j1" in str(caught.value)


def test_held_at_the_edge_of_the_reach_a_cycle_costs_a_few_solves(monkeypatch):
    """The paper's helix leaves the 3R's reach at s ≈ 0.53 m: held there, each cycle tried the full
    progress, then halved it 8 times, each try a step of up to 9 solves (75 ms a cycle, measured on a
    loaded machine); now a cycle past a missed step tries one solve beyond and the last progress:
    at most 4 solves a cycle, and the command says why it lags."""
    import tracker.control.controller as controller_module

    chain = paper_chain()
    helix = tk.Helix.from_frenet(chain.position(Q0), np.array([0, 1, 1]) / np.sqrt(2), [-1, 0, 0], 0.5, 0.5)
    controller = Controller(chain, helix, 3, 1e-3, RampedSpeed(0.5, 0.2))
    q = Q0.copy()
    for k in range(1500):  # to the edge
        q = controller.command(q, k * DT, DT).q
    calls = []
    solve = controller_module.solve
    monkeypatch.setattr(controller_module, "solve", lambda *a, **k: calls.append(1) or solve(*a, **k))
    for k in range(1500, 1600):
        cmd = controller.command(q, k * DT, DT)
        check_contract(chain, helix, controller, cmd, q, DT)
        q = cmd.q
    assert len(calls) <= 4 * 100
    assert cmd.status == CommandStatus.LAGGING and "does not land" in cmd.reason


def _limited_3r(tmp_path):
    chain = paper_chain()
    with open(chain.urdf_path) as f:
        urdf = f.read().replace('lower="-3.14159" upper="3.14159"', 'lower="-1" upper="0.75"', 1)
    limited = tmp_path / "limited.urdf"
    limited.write_text(urdf)
    return tk.load_chain(limited)


def test_a_measurement_past_a_limit_by_more_than_a_cycle_is_refused_and_within_it_kept():
    """joint1 measured 3 v_max dt past its limit was accepted and the command clipped into the limit:
    a step of 3 v_max dt, called 'holding' with P 6e-3 m off. Past by more than a cycle's motion it
    is a MeasurementError; past by less, the command keeps both bounds."""
    chain = paper_chain()
    line = tk.Line(chain.position(np.array([3.14159, 0.3, 1.2])), [0.0, 0.0, 1.0], length=0.5)
    controller = Controller(chain, line, 3, 1e-3, RampedSpeed(0.25, 0.2))
    with pytest.raises(tk.MeasurementError, match="joint1"):
        controller.command(np.array([3.14159 + 0.006, 0.3, 1.2]), 0.0, DT)
    q_m = np.array([3.14159 + 0.0015, 0.3, 1.2])
    cmd = Controller(chain, line, 3, 1e-3, RampedSpeed(0.25, 0.2)).command(q_m, 0.0, DT)
    check_contract(chain, line, controller, cmd, q_m, DT)


@pytest.mark.parametrize("case", ["joint limit", "no convergence"])
def test_a_hold_that_is_off_the_path_says_so(tmp_path, case):
    """The hold fallbacks returned the predicted start q_m + q̇_m dt, unchecked, as 'holding' (P 1e-3
    and 4e-3 m off the path); every on-path status is now measured where P lands."""
    if case == "joint limit":
        chain = _limited_3r(tmp_path)
        q_m, w = np.array([0.7499, 0.2, 1.2]), np.array([1.0, 0.5, -0.3])
        tangent = chain.jacobian(q_m) @ w
        path = tk.Line(chain.position(q_m), tangent / np.linalg.norm(tangent))
        controller = Controller(chain, path, 3, 1e-4, lambda t: 1.0 + 0.1 * t)
        qd = 1.9 * w
    else:
        chain = paper_chain()
        q_m = np.array([0.26287221226458013, np.pi / 2, 0.0])  # the arm straight up, P on joint 1's axis
        path = tk.Line(chain.position(q_m), [0.7011930067388372, -0.27072732263948773, -0.6595718945475192])
        controller = Controller(chain, path, 3, 1e-3, lambda t: 0.5 + 0.1 * t)
        qd = np.array([-1.6, 1.4, 1.2])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cmd = controller.command(q_m, 0.0, DT, qd_measured=qd)
    check_contract(chain, path, controller, cmd, q_m, DT)


def test_a_dwelling_leader_inside_a_step_is_not_an_exception():
    """A measured pose 1.4e-4 m from a helix (well inside the recovery limit) raised
    LeadingJointDwellError out of command, telling the user to pass leading=None (it was None)."""
    chain = paper_chain()
    helix = tk.Helix(
        [-0.08623865711684287, 0.30747074506580324, 2.040840135647339], 0.5592880707515497, 0.8133726522375632,
        axis=[0.3314244945898078, 0.8115473516002039, 0.4811950753037541],
        start=[0.1541936286982828, -0.5497538051413033, 0.8209720327767044],
    )  # fmt: skip
    controller = Controller(chain, helix, 1, 1.2280382910772032e-05, lambda t: -0.00113488 * np.sin(3 * t),
                            direction=-1, acceleration_limits=522.1774089385592)  # fmt: skip
    q_m = np.array([-0.76260206820120924, 1.5716455328602663, -0.0013201642894140329])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cmd = controller.command(q_m, 0.00025284985708265, 5.880229234480226e-06)
    check_contract(chain, helix, controller, cmd, q_m, 5.880229234480226e-06)


class _Unreadable:
    def __float__(self):
        raise RuntimeError("sensor offline")


@pytest.mark.parametrize(
    "kwargs,error,match",
    [
        ({"dt": 1e160}, tk.InvalidParameterError, "dt must be from"),
        ({"q_measured": [_Unreadable(), 0.1, 0.2]}, tk.MeasurementError, "q_measured"),
        ({"qd_measured": [_Unreadable(), 0.1, 0.2]}, tk.MeasurementError, "qd_measured"),
        ({"q_measured": [math.nan, 0.1, 0.2]}, tk.MeasurementError, "q_measured must be finite"),
        ({"q_measured": [math.inf, 0.1, 0.2]}, tk.MeasurementError, "q_measured must be finite"),
        ({"q_measured": [0.1, 0.2]}, tk.MeasurementError, "q_measured must have 3 entries"),
    ],
)
def test_unreadable_measurements_and_absurd_cycles_are_named_errors(kwargs, error, match):
    """dt = 1e160 s was reported as 'q must be finite, got [nan, nan, nan]'; a measurement whose
    float() raises escaped as its own RuntimeError; a NaN in q_measured was the base class
    InvalidConfigurationError, which ``except MeasurementError`` missed."""
    chain = paper_chain()
    controller = Controller(chain, _circle(chain), 3, 1e-3, RampedSpeed(0.25, 0.2))
    call = {"q_measured": Q0, "t": 0.0, "dt": DT, "qd_measured": None, **kwargs}
    with pytest.raises(error, match=match):
        controller.command(call["q_measured"], call["t"], call["dt"], qd_measured=call["qd_measured"])


@pytest.mark.parametrize("laps", [1, -1, 3])
def test_a_start_guess_a_lap_off_on_a_circle_is_the_same_point(laps):
    """s_start one or more turns away on a circle names the same point: the controller follows the
    speed law from there (it ran once around the circle, lagging, to reach the law's s)."""
    chain = paper_chain()
    circle = _circle(chain)
    controller = Controller(chain, circle, 3, 1e-3, RampedSpeed(0.25, 0.2), s_start=laps * circle.period)
    q, qd = Q0.copy(), np.zeros(3)
    for k in range(300):
        cmd = controller.command(q, k * DT, DT, qd_measured=qd)
        qd, q = (cmd.q - q) / DT, cmd.q
    assert cmd.status == CommandStatus.ON_PATH and abs(cmd.lag) < 1e-9
    assert cmd.s == pytest.approx(RampedSpeed(0.25, 0.2).rates(299 * DT)[0], abs=1e-9)
    assert circle.period == pytest.approx(2 * math.pi * 0.5) and tk.Helix([0, 0, 0], 0.5, 0.1).period is None


@pytest.mark.parametrize("robot", ["planar_2r", "spatial_3r"])
def test_an_offset_within_the_recovery_limit_is_recovered_with_tight_velocity_limits(robot):
    """Started off the path by up to 0.75 of the recovery limit, in random directions (in the
    plane, for the 2R), with velocity limits that bound the correction for tens of cycles, the
    controller brings P back within error_limit and keeps the contract on the way, never losing
    the path. With the step clipped joint by joint (not scaled as a whole) the 2R's correction,
    made mostly by its elbow, turned along the path: lost from 5 mm, at cycle 76."""
    rng = np.random.default_rng(11)
    chain = tk.load_chain(robot)
    q0 = np.array([0.3, 1.2]) if robot == "planar_2r" else Q0
    point = chain.position(q0)
    jac = chain.jacobian(q0)
    for trial in range(6):
        direction = jac @ rng.normal(size=chain.n_joints)  # reachable to first order: in the 2R's plane
        tangent = np.cross(direction, jac[:, 0]) if robot == "spatial_3r" else jac[:, 0] - jac[:, 1]
        line = tk.Line(point, tangent / np.linalg.norm(tangent))
        for v_max in (0.5, 2.0):
            controller = Controller(chain, line, 3, 1e-3, RampedSpeed(0.1, 0.05), velocity_limits=v_max)
            offset = rng.uniform(0.2, 0.75) * controller.recovery_limit
            away = direction - (direction @ line.direction) * line.direction
            target = point + offset * away / np.linalg.norm(away)
            q = q0.copy()
            for _ in range(40):  # the pose whose P is the offset point
                q = q + np.linalg.lstsq(chain.jacobian(q), target - chain.position(q), rcond=None)[0]
            qd, distance = np.zeros(chain.n_joints), math.inf
            for k in range(400):
                cmd = controller.command(q, k * DT, DT, qd_measured=qd if trial % 2 else None)
                distance = check_contract(chain, line, controller, cmd, q, DT)
                qd, q = (cmd.q - q) / DT, cmd.q
            assert distance <= controller.error_limit, (trial, v_max, offset, distance)
            assert cmd.status == CommandStatus.ON_PATH, (trial, v_max, cmd.status, cmd.reason)


def test_a_hold_where_no_step_lands_stops_the_robot_and_says_why():
    """At 1 m/s into the edge of a planar 2R's reach (a line along its first column, which leaves the
    reach at s ≈ 0.27 m), with the measured velocity: where no step lands the command holds the
    measured sample, so an ideal servo stops there (the fused pose it held before was carried on by
    the measured velocity: P coasted 2.4 mm off the path, over twice error_limit); every command
    keeps the contract and the hold's reason names the chain's surface."""
    chain = tk.load_chain("planar_2r")
    q = np.array([0.2, 0.3])
    jac = chain.jacobian(q)
    line = tk.Line(chain.position(q), jac[:, 0] / np.linalg.norm(jac[:, 0]))
    controller = Controller(chain, line, 3, 1e-3, RampedSpeed(1.0, 0.05))
    qd, held, worst = np.zeros(2), [], 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(600):
            cmd = controller.command(q, k * DT, DT, qd_measured=qd)
            worst = max(worst, check_contract(chain, line, controller, cmd, q, DT))
            if cmd.status == CommandStatus.HOLDING:
                held.append(cmd.q.copy())
                assert "2-joint chain" in cmd.reason, cmd.reason
            qd, q = (cmd.q - q) / DT, cmd.q
    assert len(held) > 200 and worst <= controller.error_limit, (len(held), worst)
    moved = np.abs(np.diff(held, axis=0)).max(axis=1) > 0  # a retry that lands now and then, not a coast
    assert moved.sum() <= 0.05 * len(held), moved.sum()


def test_making_a_controller_on_a_chain_with_a_continuous_joint_warns_nothing(tmp_path):
    """The warm-up pose is the middle of each joint's limits, 0 for a continuous joint (limits ±inf:
    their sum warned 'invalid value encountered in add')."""
    rng = np.random.default_rng(5)
    chain = write_random_chain(tmp_path, rng, kinds=["continuous", "revolute", "revolute"])
    assert not np.all(np.isfinite(chain.lower_limits))
    q0 = np.array([0.3, 0.4, 0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        line = tk.Line(chain.position(q0), [0.0, 0.0, 1.0])
        Controller(chain, line, 3, 1e-3, RampedSpeed(0.1, 0.05), velocity_limits=1.0)


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("robot", ["tight 2R", "spatial_3r"])
def test_a_robot_started_at_a_limit_the_path_needs_it_to_pass_says_which(tmp_path, robot, compiled):
    """Joint 1 at its upper limit, the path along its column (it needs joint 1 to increase): the
    progress cannot start, and the lag's reason names the joint and its limit, on the compiled
    cycle and the general route alike (both said 'the joints cannot follow the speed law')."""
    if robot == "tight 2R":
        urdf = tmp_path / "tight.urdf"
        joint = "<joint name='j{i}' type='revolute'><parent link='{a}'/><child link='{b}'/><origin xyz='{x} 0 0'/>"
        joint += "<axis xyz='0 0 1'/><limit lower='-0.5' upper='0.5' effort='1' velocity='2'/></joint>"
        urdf.write_text(
            "<robot name='t'><link name='base'/><link name='l0'/><link name='l1'/><link name='tip'/>"
            + joint.format(i=0, a="base", b="l0", x=0)
            + joint.format(i=1, a="l0", b="l1", x=1)
            + "<joint name='f' type='fixed'><parent link='l1'/><child link='tip'/><origin xyz='0.8 0 0'/></joint>"
            + "</robot>"
        )
        chain, q = tk.load_chain(urdf), np.array([0.5, 0.3])
    else:
        chain = paper_chain()
        q = np.array([chain.upper_limits[0], 0.3, 0.8])
    jac = chain.jacobian(q)
    line = tk.Line(chain.position(q), jac[:, 0] / np.linalg.norm(jac[:, 0]))
    controller = Controller(chain, line, 3, 1e-3, RampedSpeed(0.1, 0.05))
    if not compiled:
        controller._compiled = None
    qd = np.zeros(chain.n_joints)
    reasons = []
    for k in range(100):
        cmd = controller.command(q, k * DT, DT, qd_measured=qd)
        check_contract(chain, line, controller, cmd, q, DT)
        if cmd.status == CommandStatus.LAGGING:
            reasons.append(cmd.reason)
        qd, q = (cmd.q - q) / DT, cmd.q
    name = chain.joint_names[0]
    assert len(reasons) >= 90 and all(f"joint {name!r} is at its upper limit" in r for r in reasons), reasons[:3]
