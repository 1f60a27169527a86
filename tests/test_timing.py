"""Time invariance, timed trajectories and the paper's eq. (13)."""

import numpy as np
import pytest
from problems import paper_chain, random_frame, well_conditioned_pose, workspace_helix_start, write_random_chain

import tracker as tk
from tracker.timing import timed as timing


@pytest.fixture(scope="module")
def run():
    chain = paper_chain()
    helix, q0 = workspace_helix_start(chain)
    return tk.track(chain, q0, helix, 3, step=0.005, error_limit=1e-3, length=1.0)


def _laws():
    """Two speed laws covering the first metre: constant 0.25 m/s, and s = 0.1 t² (accelerating)."""
    return timing.constant_speed(0.25), (lambda t: 0.1 * t * t)


def test_the_same_joint_path_for_two_speed_laws(run):
    """At equal arc length the two laws put the joints at the same place (1e-12): the joint
    path does not depend on the speed."""
    fast, accelerating = _laws()
    s_values = np.linspace(0.01, 0.99, 40)
    a = timing.timed_trajectory(run, fast, s_values / 0.25, order=1)
    b = timing.timed_trajectory(run, accelerating, np.sqrt(s_values / 0.1), order=1)
    np.testing.assert_allclose(a.s, s_values, atol=1e-12)
    np.testing.assert_allclose(a.q, b.q, atol=1e-12)
    # and the speeds differ as the laws say: q̇ scales with ṡ
    ratio = (0.2 * np.sqrt(s_values / 0.1)) / 0.25
    np.testing.assert_allclose(b.qd, a.qd * ratio[:, None], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("law", [0, 1])
def test_time_derivatives_equal_finite_differences(run, law):
    """q̇, q̈ and q⃛ of the timed trajectory equal central finite differences of q(t) (and of q̈),
    at times in the middle of the run's segments (each segment is one polynomial; across a
    segment boundary q̈ jumps by the O(step^p) kink between two steps' series)."""
    s_of_t = _laws()[law]
    mids = 0.5 * (run.s[1:] + run.s[:-1])[5:-5:8]
    times = mids / 0.25 if law == 0 else np.sqrt(mids / 0.1)
    dt = 3e-5  # [s]: the truncation of the q⃛ difference scales as dt² (checked: 1e-3 → 1e-3, 1e-4 → 1e-5)
    traj = timing.timed_trajectory(run, s_of_t, times, order=3)  # order 3: the steps' own series
    plus = timing.timed_trajectory(run, s_of_t, times + dt, order=2, smooth=False)
    minus = timing.timed_trajectory(run, s_of_t, times - dt, order=2, smooth=False)
    np.testing.assert_allclose(traj.qd, (plus.q - minus.q) / (2 * dt), atol=1e-7)
    np.testing.assert_allclose(traj.qdd, (plus.q - 2 * traj.q + minus.q) / dt**2, atol=1e-4)
    np.testing.assert_allclose(traj.derivatives[3], (plus.qdd - minus.qdd) / (2 * dt), atol=1e-5)


def test_timed_points_move_along_the_path_at_the_commanded_speed(run):
    """|dP/dt| = ṡ (the law's speed) to 1e-3: each segment's arc-length series is rescaled to the
    closest-point arc length on the desired path, which the generated path follows within
    the run's error (here 1e-5 m over 3-mm steps)."""
    chain = paper_chain()
    fast, _ = _laws()
    times = np.linspace(0.1, 3.9, 20)
    traj = timing.timed_trajectory(run, fast, times, order=1)
    for q, qd in zip(traj.q, traj.qd, strict=False):
        assert np.linalg.norm(chain.jacobian(q) @ qd) == pytest.approx(0.25, rel=1e-3)


@pytest.mark.parametrize("seed", range(4))
def test_eq13_gives_the_geometric_ratios(tmp_path, seed):
    """Speed ratios from the time-based solution (eq. 11 inverted order by order, then eq. 13)
    equal the geometric solver's, to 1e-9, orders 1-5, at non-singular poses of random chains,
    for random speed laws."""
    rng = np.random.default_rng(200 + seed)
    chain = write_random_chain(tmp_path, rng)
    t, n = random_frame(rng)
    q0 = well_conditioned_pose(chain, rng, lambda point, jac: t)
    path = tk.Helix.from_frenet(chain.position(q0), t, n, rng.uniform(0.3, 1.5), rng.uniform(-1, 1))
    for p in range(1, 6):
        geometric = tk.speed_ratios(chain, q0, path, p)
        s_rates = rng.uniform(0.3, 1.0, p) * rng.choice([-1, 1], p)
        derivs = timing.time_derivatives(chain, q0, path, s_rates, s=geometric.s)
        from_time = timing.ratios_from_time_derivatives(derivs, geometric.leading_index)
        np.testing.assert_allclose(from_time, geometric.ratios, atol=1e-9 * max(1, np.abs(geometric.ratios).max()))


def test_eq13_rejects_a_still_leading_joint():
    with pytest.raises(tk.InvalidConfigurationError, match="does not move"):
        timing.ratios_from_time_derivatives(np.array([[1.0, 0.0, 2.0]]), leading=1)


def test_one_speed_law_type_times_a_run_as_its_function_does():
    """timed_trajectory takes the controller's laws (RampedSpeed, OptimalSpeed) as it takes a
    function s(t): on the ramp, through its closed-form series; past it, equal to the line it
    becomes; a law with only s̈ refuses order 3 by name."""
    from tracker.timing.optimal import optimal_timing
    from tracker.timing.speed import RampedSpeed
    from tracker.timing.trajectory import smooth as smoothed

    chain, q0 = paper_chain(), np.radians([10.0, 70.0, 40.0])
    path = tk.Helix.from_frenet(chain.position(q0), *random_frame(np.random.default_rng(3))[:2], 2.0, 0.5)
    run = tk.track(chain, q0, path, 4, error_limit=1e-4, length=0.2)
    law = RampedSpeed(0.1, ramp_time=1.0, s0=float(run.s[0]))
    written = lambda t: float(run.s[0]) + 0.05 * (t - np.sin(np.pi * t) / np.pi)  # noqa: E731 - the ramp
    inside = np.linspace(0.05, 0.95, 7)
    for smooth in (True, False):
        a = timing.timed_trajectory(run, law, inside, order=2, smooth=smooth)
        b = timing.timed_trajectory(run, written, inside, order=2, smooth=smooth)
        np.testing.assert_allclose(a.derivatives, b.derivatives, rtol=1e-12, atol=1e-12)
    a = timing.timed_trajectory(run, law, inside, order=5, smooth=False)
    b = timing.timed_trajectory(run, written, inside, order=5, smooth=False)
    np.testing.assert_allclose(a.derivatives, b.derivatives, rtol=1e-9, atol=1e-9)
    past = np.linspace(1.2, 2.0, 5)
    line = timing.timed_trajectory(run, lambda t: float(run.s[0]) + 0.1 * t - 0.05, past, order=3, smooth=False)
    np.testing.assert_allclose(
        timing.timed_trajectory(run, law, past, order=3, smooth=False).derivatives, line.derivatives, atol=1e-12
    )
    fastest = optimal_timing(chain, smoothed(run), 5.0, velocity_limits=1.0)
    times = np.linspace(0.0, fastest.duration, 9)
    timed = timing.timed_trajectory(run, fastest.speed, times, order=2)
    np.testing.assert_allclose(timed.s, [fastest.speed.rates(t)[0] for t in times], atol=1e-12)
    with pytest.raises(tk.SpeedLawError, match="first 2 time derivatives; order 3"):
        timing.timed_trajectory(run, fastest.speed, times, order=3, smooth=False)


def test_a_speed_law_series_is_its_derivatives():
    """RampedSpeed.series against central differences of its own s(t) (orders 1-4)."""
    from tracker.timing.speed import RampedSpeed

    law, t, h = RampedSpeed(0.3, ramp_time=0.7, s0=0.2), 0.31, 1e-3
    coefficients = law.series(t, 4)
    s = np.array([law.rates(t + k * h)[0] for k in range(-3, 4)])
    fd = [
        (s[4] - s[2]) / (2 * h),
        (s[4] - 2 * s[3] + s[2]) / h**2,
        (s[5] - 2 * s[4] + 2 * s[2] - s[1]) / (2 * h**3),
        (s[5] - 4 * s[4] + 6 * s[3] - 4 * s[2] + s[1]) / h**4,
    ]
    factorials = [1, 2, 6, 24]
    for k in range(4):
        np.testing.assert_allclose(coefficients[k + 1] * factorials[k], fd[k], rtol=1e-4 if k < 3 else 1e-3)
    for t_bad in (np.nan, np.inf):  # a time that is not finite is refused, not a series of NaN
        with pytest.raises(tk.SpeedLawError, match="must be finite"):
            law.series(t_bad, 3)
    with pytest.raises(tk.SpeedLawError, match="must return a number"):
        timing.timed_trajectory(
            tk.track(
                paper_chain(),
                np.radians([10.0, 70.0, 40.0]),
                tk.Line(paper_chain().position(np.radians([10.0, 70.0, 40.0])), [0, 0, 1], length=0.01),
                2,
            ),
            lambda t: "x",
            [0.0],
        )
