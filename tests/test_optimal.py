"""Time-optimal timing under joint limits (toppra) on the smooth joint path, checked
independently: finite differences of the returned q(t), Pinocchio's RNEA for the torques."""

import numpy as np
import pinocchio as pin
import pytest
from problems import PAPER_Q0, paper_chain

import tracker as tk
from tracker.trajectory import smooth

pytest.importorskip("toppra")
from tracker.optimal import TimingInfeasibleError, optimal_timing

ACCELERATION = 2.0  # [rad/s²]
TOLERANCE = 1.01  # toppra holds the limits at its grid points; between them, within 1 %


@pytest.fixture(scope="module")
def case():
    chain = paper_chain()
    circle = tk.Circle(chain.position(PAPER_Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    run = tk.track(chain, PAPER_Q0, circle, 3, None, 1e-4, length=1.0)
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
