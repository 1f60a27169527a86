"""Time-optimal timing under joint limits (toppra) on the smooth joint path, checked
independently: finite differences of the returned q(t), Pinocchio's RNEA for the torques."""

import numpy as np
import pinocchio as pin
import pytest
from problems import PAPER_Q0, paper_chain

import tracker as tk
from tracker.timing.trajectory import smooth

pytest.importorskip("toppra")
from tracker.timing.optimal import TimingInfeasibleError, optimal_timing

ACCELERATION = 2.0  # [rad/s²]
TOLERANCE = 1.0  # between toppra's grid points too (it alone reached 1.0007 here: re-solved with a margin)


@pytest.fixture(scope="module")
def case():
    chain = paper_chain()
    circle = tk.Circle(chain.position(PAPER_Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    run = tk.track(chain, PAPER_Q0, circle, 3, error_limit=1e-4, length=1.0)
    return chain, circle, smooth(run, chain, circle)


def _dense(timing, samples=4001):
    t = np.linspace(0.0, timing.duration, samples)
    q = timing.sample(t).q
    h = t[1] - t[0]
    return t, q, (q[2:] - q[:-2]) / (2 * h), (q[2:] - 2 * q[1:-1] + q[:-2]) / h**2


@pytest.mark.lowest
def test_limits_hold_and_one_is_active(case):
    """Velocity (the URDF's, 2 rad/s) and acceleration (2 rad/s²) limits hold at 4001 samples of
    the returned motion, by finite differences of q(t) alone; some limit is reached (≥ 99 %)."""
    chain, _circle, trajectory = case
    timing = optimal_timing(chain, trajectory, ACCELERATION)
    _, q, qd, qdd = _dense(timing)
    v_share = np.abs(qd) / timing.velocity_limits
    a_share = np.abs(qdd) / timing.acceleration_limits
    assert v_share.max() <= TOLERANCE and a_share.max() <= TOLERANCE
    assert max(v_share.max(), a_share.max()) >= 0.99
    assert np.allclose(q[0], trajectory.q(trajectory.s0)) and timing.duration > 0


def test_faster_than_any_constant_speed_within_the_same_limits(case):
    """The fastest constant path speed v_c allowed by the same limits (|q'| v ≤ v_max, |q''| v² ≤ a_max
    at dense points of the path) takes L / v_c; the optimal law, from and to v_c, is shorter."""
    chain, _circle, trajectory = case
    s = np.linspace(*trajectory.s_range, 2001)
    d = trajectory.derivatives(s, 2)
    v_max = chain.model.velocityLimit[:3]
    v_c = min(np.min(v_max / np.abs(d[1]).max(axis=0)), np.min(np.sqrt(ACCELERATION / np.abs(d[2]).max(axis=0))))
    timing = optimal_timing(chain, trajectory, ACCELERATION, start_speed=v_c, end_speed=v_c)
    assert timing.duration < trajectory.length / v_c
    rest = optimal_timing(chain, trajectory, ACCELERATION)
    assert rest.duration > timing.duration  # starting and ending at rest costs time


def test_torque_limits_from_inverse_dynamics(case):
    """With torque limits just above what gravity needs (19 N m against 18.2; the motion without
    them peaks at 19.7 N m), the torques of
    the returned motion — Pinocchio's RNEA of the sampled q, q̇, q̈ — stay within them, the limit
    is reached, and the motion is slower than without it; the URDF's 10 N m cannot hold the arm."""
    chain, _circle, trajectory = case
    free = optimal_timing(chain, trajectory, ACCELERATION)
    timing = optimal_timing(chain, trajectory, ACCELERATION, torque_limits=19.0)
    t = np.linspace(0.0, timing.duration, 2001)
    motion = timing.sample(t)
    tau = np.array(
        [pin.rnea(chain.model, chain.data, a, b, c) for a, b, c in zip(motion.q, motion.qd, motion.qdd, strict=False)]
    )
    share = np.abs(tau) / 19.0
    assert share.max() <= TOLERANCE and share.max() >= 0.99
    assert timing.duration > free.duration
    with pytest.raises(TimingInfeasibleError, match="gravity"):
        optimal_timing(chain, trajectory, ACCELERATION, torque_limits="urdf")


def test_the_speed_law_drives_the_controller(case):
    """The optimal s(t) is a speed law: ṡ and s̈ are its derivatives (finite differences), and
    it starts and ends at rest."""
    chain, _circle, trajectory = case
    speed = optimal_timing(chain, trajectory, ACCELERATION).speed
    h = 1e-6
    for t in np.linspace(0.05, speed.duration - 0.05, 7):
        _s, sd, _sdd = speed.rates(t)
        assert sd == pytest.approx((speed(t + h) - speed(t - h)) / (2 * h), rel=1e-5, abs=1e-8)
    assert speed.rates(0.0)[1] == 0.0 and speed.rates(speed.duration)[1] == pytest.approx(0.0, abs=1e-9)
    assert speed(speed.duration) == pytest.approx(trajectory.s_range[1], abs=1e-9)


def test_bad_limits(case):
    chain, _circle, trajectory = case
    with pytest.raises(tk.InvalidParameterError, match="acceleration_limits"):
        optimal_timing(chain, trajectory, -1.0)
    with pytest.raises(tk.InvalidParameterError, match="torque_limits"):
        optimal_timing(chain, trajectory, 1.0, torque_limits="lots")
    with pytest.raises(tk.InvalidParameterError, match="grid"):
        optimal_timing(chain, trajectory, 1.0, grid=1)


# -- limits between grid points, on real robots -------------------------------------------------------

ROBOTS = {
    "ur5": ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"],
    "xarm7": ["joint1", "joint2", "joint4"],
    "baxter": ["right_s0", "right_s1", "right_e1"],
}


def _robot_case(name: str):
    """A 0.1 m circle from a well-conditioned pose (smallest/largest singular value of J > 0.3) of
    three joints of an example-robot-data arm, tracked at order 4 within 1e-5 m, smoothed."""
    chain = tk.load_chain(name, joints=ROBOTS[name])
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(chain.lower_limits, -2.5), np.minimum(chain.upper_limits, 2.5)
    for _ in range(500):
        q0 = rng.uniform(lo, hi)
        sv = np.linalg.svd(chain.jacobian(q0), compute_uv=False)
        if sv[-1] > 0.3 * sv[0]:
            break
    circle = tk.Circle(chain.position(q0) + np.array([0, 0, -0.1]), 0.1, normal=(1, 0, 0), start=(0, 0, 1))
    run = tk.track(chain, q0, circle, 4, error_limit=1e-5, length=0.5)
    return chain, smooth(run)


def _shares_in_time(chain, timing, factor: int = 20) -> dict:
    """Largest |q̇|/v, |q̈|/a and |τ|/τ̄ (Pinocchio's RNEA of the sampled q, q̇, q̈) over `factor` times
    as many evenly spaced times as the grid has points: independent of the solver's own check."""
    t = np.linspace(0.0, timing.duration, factor * (len(timing.speed.grid) - 1) + 1)
    motion = timing.sample(t)
    out = {
        "velocity": float((np.abs(motion.qd) / timing.velocity_limits).max()),
        "acceleration": float((np.abs(motion.qdd) / timing.acceleration_limits).max()),
    }
    if timing.torque_limits is not None:
        data = chain.model.createData()
        tau = np.array(
            [
                pin.rnea(chain.model, data, chain.to_pinocchio(a), b, c)
                for a, b, c in zip(*motion.derivatives, strict=True)
            ]
        )
        out["torque"] = float((np.abs(tau) / timing.torque_limits).max())
    return out


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_limits_hold_between_grid_points_on_real_robots(name):
    """toppra keeps the limits at its grid points only: sampled at 20x the grid, |q̈|/a reached
    1.0068 (ur5), 1.0029 (baxter), 1.0111 (xarm7), and with torque limits just above gravity's
    |τ|/τ̄ reached 1.247 (ur5) and 1.142 (baxter). Now every share stays ≤ 1 at those times, and a
    limit is still reached (≥ 0.998): the margin costs about 0.1 %, not speed."""
    chain, trajectory = _robot_case(name)
    free = optimal_timing(chain, trajectory, ACCELERATION)
    grid = trajectory.derivatives(np.linspace(*trajectory.s_range, 200), 0)[0]
    zero = np.zeros(3)
    gravity = np.array([pin.rnea(chain.model, chain.data, chain.to_pinocchio(q), zero, zero) for q in grid])
    limited = optimal_timing(chain, trajectory, ACCELERATION, torque_limits=1.05 * np.abs(gravity).max(axis=0) + 0.5)
    for timing in (free, limited):
        shares = _shares_in_time(chain, timing)
        assert max(shares.values()) <= 1.0, shares
        assert max(shares.values()) >= 0.998, shares
        assert all(float(v.max()) <= 1.0 - 1e-4 for v in timing.shares.values())  # the solver's own check
    assert limited.duration >= free.duration  # (xarm7: these torque limits never bind)


@pytest.mark.parametrize("value", [None, "0", True, np.nan, -0.1, np.inf, [0.0]])
def test_start_and_end_speeds_must_be_finite_numbers(case, value):
    """start_speed=None raised numpy's TypeError ('ufunc isfinite not supported'): every start or end
    speed that is not a finite number >= 0 [m/s] is an InvalidParameterError naming it."""
    chain, _circle, trajectory = case
    for name in ("start_speed", "end_speed"):
        with pytest.raises(tk.InvalidParameterError, match=f"{name} must be a finite path speed >= 0") as err:
            optimal_timing(chain, trajectory, ACCELERATION, **{name: value})
        assert err.value.name == name


@pytest.mark.parametrize("t", [np.nan, np.inf, "soon", None])
def test_the_optimal_speed_law_refuses_a_time_that_is_not_a_number(case, t):
    """OptimalSpeed.rates(nan) fell through every comparison to the last grid interval and returned
    NaN rates: a time that is not a finite number is an InvalidParameterError, also through s(t)."""
    chain, _circle, trajectory = case
    speed = optimal_timing(chain, trajectory, ACCELERATION).speed
    with pytest.raises(tk.InvalidParameterError, match="t must be a finite number"):
        speed.rates(t)
    with pytest.raises(tk.InvalidParameterError, match="t must be a finite number"):
        speed(t)


def test_optimal_timing_refuses_what_is_not_a_smooth_trajectory(case):
    chain, _circle, _trajectory = case
    with pytest.raises(tk.InvalidParameterError, match="SmoothTrajectory"):
        optimal_timing(chain, "circle", ACCELERATION)
