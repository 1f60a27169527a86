"""The smooth joint path: C² across the poses of a run, its own path error measured under the
limit, and a clock on it without the jumps of the segment-by-segment timing."""

import dataclasses
import warnings

import numpy as np
import pytest
from problems import PAPER_N, PAPER_Q0, PAPER_T, paper_chain

import tracker as tk
from tracker.timing import timed as timing
from tracker.timing.trajectory import smooth

SPEED = 0.25  # [m/s]


@pytest.fixture(scope="module", params=[2, 3])
def case(request):
    chain = paper_chain()
    circle = tk.Circle(chain.position(PAPER_Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    run = tk.track(chain, PAPER_Q0, circle, request.param, error_limit=1e-4, length=0.6)
    return chain, circle, run


def test_smooth_curve_passes_the_poses_and_is_c2(case):
    """q(s_k) = q_k at every pose; q, q', q'' agree from both sides of every knot (to the size of
    their own change over ±1e-9 m), where the run's timed segments jump."""
    _chain, _circle, run = case
    trajectory = smooth(run)
    assert np.allclose(trajectory.q(run.s), run.q, atol=1e-12)
    inner = trajectory.knots[1:-1]
    left = trajectory.derivatives(inner - 1e-9, 3)
    right = trajectory.derivatives(inner + 1e-9, 3)
    scale = np.abs(left).max(axis=(1, 2))
    jumps = np.abs(left - right).max(axis=(1, 2))
    assert np.all(jumps[:3] < 1e-6 * np.maximum(scale[:3], 1.0))
    assert jumps[3] > 1e-6 * scale[3]  # quintic pieces: the third derivative may jump (not vacuous)


def test_smooth_timing_has_no_jumps_where_the_segments_had(case):
    """At a constant speed, the run's segment-by-segment timing jumps in q̇ and q̈ at the poses;
    the smooth curve's do not (measured: about 1e-3 rad/s and 1e-2 rad/s² against 2e-8 and 3e-7,
    the change over the ±1e-7 s probe)."""
    _chain, _circle, run = case
    law = timing.constant_speed(SPEED, run.s[0])
    at = (run.s[1:-2] - run.s[0]) / SPEED
    a = timing.timed_trajectory(run, law, at - 1e-7, smooth=False)  # the steps' own series
    b = timing.timed_trajectory(run, law, at + 1e-7, smooth=False)
    trajectory = smooth(run)
    c, d = trajectory.timed(law, at - 1e-7), trajectory.timed(law, at + 1e-7)
    np.testing.assert_array_equal(timing.timed_trajectory(run, law, at - 1e-7).qdd, c.qdd)  # the default
    segment_jump = np.abs(a.qdd - b.qdd).max()
    smooth_jump = np.abs(c.qdd - d.qdd).max()
    assert smooth_jump < 1e-2 * segment_jump and np.abs(c.qd - d.qd).max() < 1e-2 * np.abs(a.qd - b.qd).max()


def test_timed_rates_are_derivatives_of_the_timed_positions(case):
    """q̇ and q̈ of the timed smooth curve equal central differences of its q(t) (O(h²))."""
    _chain, _circle, run = case
    trajectory = smooth(run)
    law = lambda t: run.s[0] + 0.1 * t + 0.05 * t**2  # noqa: E731 - a speed law with an acceleration
    t = np.linspace(0.2, 2.0, 9)
    h = 1e-4
    mid, lo, hi = trajectory.timed(law, t), trajectory.timed(law, t - h), trajectory.timed(law, t + h)
    assert np.allclose(mid.qd, (hi.q - lo.q) / (2 * h), atol=1e-6)
    assert np.allclose(mid.qdd, (hi.q - 2 * mid.q + lo.q) / h**2, atol=1e-4)


def test_smoothed_path_error_is_measured_and_kept_under_the_limit(case):
    """The smoothed curve's own P is measured against the path: under the run's limit; with a
    limit just above the run's own error, knots from the series are added until it holds; below
    the run's error it cannot hold and says so."""
    chain, circle, run = case
    assert smooth(run, chain, circle).sampled_max_error(chain, circle) <= run.error_limit
    tight = 1.01 * run.max_error
    refined = smooth(run, chain, circle, tight)
    assert refined.sampled_max_error(chain, circle) <= tight and len(refined.knots) >= len(run.s)
    with pytest.raises(tk.TrajectoryOffPathError, match="smaller error_limit") as err:
        smooth(run, chain, circle, 0.5 * run.max_error)
    assert err.value.distance > err.value.limit == 0.5 * run.max_error


def test_outside_the_trajectory_is_an_error(case):
    """A time whose s(t) is beyond the run, or an arc length outside it, raises with the range."""
    _chain, _circle, run = case
    trajectory = smooth(run)
    with pytest.raises(tk.InvalidParameterError, match="outside the trajectory"):
        trajectory.timed(timing.constant_speed(SPEED, run.s[0]), [0.0, 100.0])
    with pytest.raises(tk.InvalidParameterError, match="outside the trajectory"):
        trajectory.q(run.s[0] - 0.1)


@pytest.mark.parametrize("s", ["x", None, np.nan, [0.1, np.inf]])
def test_bad_arc_lengths_are_refused(case, s):
    """q(s) of a non-number or a non-finite arc length is an InvalidParameterError, never NaN."""
    _chain, _circle, run = case
    with pytest.raises(tk.InvalidParameterError, match="arc lengths"):
        smooth(run).q(s)


# -- every timed curve on the path ------------------------------------------------------------------


def _readme_run():
    """The README's timing example: the 3R on the paper's helix, order 3, 1e-3 m, 1 m asked; the helix
    leaves the reach about 0.53 m on, and the run stops `unreachable` there."""
    chain = tk.load_chain("spatial_3r")
    path = tk.Helix.from_frenet(chain.position(PAPER_Q0), PAPER_T, PAPER_N, curvature=0.5, torsion=0.5)
    return chain, path, tk.track(chain, PAPER_Q0, path, order=3, error_limit=1e-3, length=1.0)


def _dense_distances(chain, path, q) -> np.ndarray:
    """Distance of P(q) from the path by its own closest point with no guess (a global search)."""
    return np.array([path.closest(p).distance for p in chain.kinematics.positions(q)])


def test_the_readme_run_is_timed_on_the_path():
    """The README's run stops `unreachable` at the edge of the reach: its timed trajectory put P 2.3 m
    from the path with q̇ up to 4e4 rad/s (the smoothed curve ran through the fold, where q(s) has an
    infinite slope, unchecked). Now the default timing is the checked curve over the regular stretch
    (to 0.507 of the run's 0.531 m, said by a TrajectoryTrimmedWarning and `trimmed`): within the
    limit at 2001 times, q̇ ≤ 1.1 rad/s at 0.2 m/s, and a time past the stretch is refused."""
    chain, path, run = _readme_run()
    assert run.stop_reason == "unreachable"
    with pytest.warns(tk.TrajectoryTrimmedWarning, match="regular only up to"):
        trajectory = smooth(run)
    assert 0.5 < trajectory.length < run.arc_length and "folds back" in trajectory.trimmed
    times = np.linspace(0.0, trajectory.length / 0.2, 2001)
    with pytest.warns(tk.TrajectoryTrimmedWarning):
        traj = timing.timed_trajectory(run, timing.constant_speed(0.2), times, order=2)
    assert _dense_distances(chain, path, traj.q).max() <= run.error_limit
    assert np.abs(traj.qd).max() < 2.0 and traj.trimmed == trajectory.trimmed
    with pytest.warns(tk.TrajectoryTrimmedWarning), pytest.raises(tk.InvalidParameterError, match="regular only"):
        timing.timed_trajectory(run, timing.constant_speed(0.2), [run.arc_length / 0.2])


@pytest.mark.parametrize("order, limit", [(1, 1e-2), (2, 1e-2), (3, 1e-5), (4, 1e-3), (5, 1e-4), (6, 1e-5)])
def test_runs_stopping_at_the_edge_of_the_reach_are_smoothed_on_their_regular_stretch(order, limit):
    """Runs along the paper's helix that stop `unreachable` at the edge of the reach (3 m asked):
    smoothing raised scipy's raw ValueError ('x must be strictly increasing': σ(λ) folds back
    there; 33 of 72 such runs, orders 1-6) or, at order 1 (one ds/dλ per step, no fold inside a
    step, P dithering at the edge), gave up with the curve 0.01 m off. Now: a warning, a curve over
    at least 95 % of the run, within the limit at 4001 points (global closest points), and the
    series route refuses past it in the same words."""
    chain = tk.load_chain("spatial_3r")
    path = tk.Helix.from_frenet(chain.position(PAPER_Q0), PAPER_T, PAPER_N, 0.5, 0.5)
    run = tk.track(chain, PAPER_Q0, path, order, error_limit=limit, length=3.0)
    assert run.stop_reason == "unreachable"
    with pytest.warns(tk.TrajectoryTrimmedWarning):
        trajectory = smooth(run)
    assert trajectory.length >= 0.95 * run.arc_length
    s = np.linspace(*trajectory.s_range, 4001)
    assert _dense_distances(chain, path, trajectory.q(s)).max() <= limit
    past = (run.s[-1] - run.s[0]) / 0.1
    with pytest.warns(tk.TrajectoryTrimmedWarning), pytest.raises(tk.InvalidParameterError, match="regular only"):
        timing.timed_trajectory(run, timing.constant_speed(0.1, run.s[0]), [past], order=3)


def test_a_loaded_run_needs_its_chain_and_path(case, tmp_path):
    """A run loaded from a file carries no chain or path: smoothing or timing it unchecked is refused
    (UncheckedRunError); given them it is the same curve as the tracked run's; a chain or a path
    that is not the run's is refused."""
    chain, circle, run = case
    run.save(tmp_path / "run.npz")
    loaded = tk.TrackResult.load(tmp_path / "run.npz")
    law = timing.constant_speed(SPEED, run.s[0])
    with pytest.raises(tk.UncheckedRunError, match="chain= and path="):
        smooth(loaded)
    with pytest.raises(tk.UncheckedRunError, match="chain= and path="):
        timing.timed_trajectory(loaded, law, [0.1])
    with pytest.raises(tk.UncheckedRunError, match="chain= and path="):
        timing.timed_trajectory(loaded, law, [0.1], smooth=False)
    np.testing.assert_array_equal(smooth(loaded, chain, circle).q(run.s[3]), smooth(run).q(run.s[3]))
    np.testing.assert_array_equal(
        timing.timed_trajectory(loaded, law, [0.1], chain=chain, path=circle).qd,
        timing.timed_trajectory(run, law, [0.1]).qd,
    )
    elsewhere = tk.Circle(circle.center + 0.01, circle.radius, normal=(1, 0, 0), start=(0, 0, 1))
    with pytest.raises(tk.UncheckedRunError, match="the path the run was tracked with"):
        smooth(loaded, chain, elsewhere)
    ur5 = tk.load_chain("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
    with pytest.raises(tk.UncheckedRunError, match="chain the run"):
        smooth(loaded, ur5, circle)


@pytest.mark.parametrize("value", ["x", None, np.nan, np.inf, -1e-4, 0.0, True, [1e-4]])
def test_smoothing_refuses_a_bad_error_limit(case, value):
    """error_limit must be a finite number > 0: a string, NaN (which compares False with every
    distance and would switch the check off), ±inf, 0 or a list is an InvalidParameterError naming
    it. None is the run's own limit."""
    _chain, _circle, run = case
    if value is None:
        assert smooth(run, error_limit=None).error_limit == run.error_limit
        return
    with pytest.raises(tk.InvalidParameterError, match="error_limit") as err:
        smooth(run, error_limit=value)
    assert err.value.name == "error_limit"


def test_smoothing_keeps_the_runs_promise_not_a_looser_one(case):
    """A limit above the run's is refused: its poses are only promised within the run's."""
    _chain, _circle, run = case
    with pytest.raises(tk.InvalidParameterError, match="at most the run's"):
        smooth(run, error_limit=2 * run.error_limit)


@pytest.mark.parametrize("value", [None, 0, -3, 2.5, "8", True])
def test_samples_per_segment_must_be_a_whole_number(case, value):
    """samples_per_segment=0 sampled nothing inside the segments (the check passed unseen) and None
    raised numpy's TypeError: both, and every non-whole number, are an InvalidParameterError."""
    chain, circle, run = case
    with pytest.raises(tk.InvalidParameterError, match="samples_per_segment must be a whole number >= 1"):
        smooth(run, samples_per_segment=value)
    trajectory = smooth(run)
    with pytest.raises(tk.InvalidParameterError, match="samples_per_segment"):
        trajectory.path_errors(chain, circle, samples_per_segment=value)


@pytest.mark.parametrize("order", [-1, 6, 2.0, "2", None, True])
def test_derivative_orders_of_the_smooth_curve(case, order):
    """derivatives(order=-1) raised numpy's 'need at least one array to stack': an order outside
    0..5 (the curve is quintic) or not a whole number is an InvalidOrderError saying so."""
    _chain, _circle, run = case
    trajectory = smooth(run)
    with pytest.raises(tk.InvalidOrderError, match=r"whole number in 0\.\.5"):
        trajectory.derivatives(run.s[1], order)
    assert trajectory.derivatives(run.s[1], 0).shape == (1, 1, 3)


def test_a_run_folding_back_from_its_first_step_has_nothing_to_time(case):
    """A run whose path variable runs backwards from its start (its first step's ds/dλ of the
    wrong sign: doctored here, as a run starting at a fold would be) has no regular stretch:
    IrregularRunError, on both routes, saying where."""
    _chain, _circle, run = case
    rates = run.arc_length_rates.copy()
    rates[0] = -rates[0]
    folded = dataclasses.replace(run, arc_length_rates=rates)
    with pytest.raises(tk.IrregularRunError, match="no regular stretch") as err:
        smooth(folded)
    assert err.value.s == run.s[0]
    with pytest.raises(tk.IrregularRunError, match="folds back along the path in step 0"):
        timing.timed_trajectory(folded, timing.constant_speed(SPEED, run.s[0]), [0.0], smooth=False)


@pytest.mark.parametrize("kind", ["circle", "helix"])
def test_runs_in_the_negative_direction(kind):
    """direction=-1 runs (s decreasing; the steps' σ is still the arc length in the direction of
    travel): smoothed and timed on both routes within the limit at 2001 points. The circle is
    covered whole. The helix run ends at a joint limit just short of a fold: in its last two steps
    ds/dλ falls to 0.1 and to 5e-4 of its start value (q'(s) ~ 1/(ds/dλ), and no C² curve through
    those poses kept the limit: TrajectoryOffPathError before), so the curve ends inside step 19,
    where ds/dλ has halved, 2.2 mm short of the run's end, and says so."""
    chain = paper_chain()
    if kind == "circle":
        path = tk.Circle(chain.position(PAPER_Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    else:
        path = tk.Helix.from_frenet(chain.position(PAPER_Q0), PAPER_T, PAPER_N, 0.5, 0.5)
    run = tk.track(chain, PAPER_Q0, path, 3, error_limit=1e-4, length=0.6 if kind == "circle" else 3.0, direction=-1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tk.TrajectoryTrimmedWarning)
        trajectory = smooth(run)
        assert trajectory.direction == -1
        if kind == "circle":
            assert trajectory.trimmed is None and trajectory.length == pytest.approx(run.arc_length, abs=1e-12)
        else:
            assert "nearly a fold" in trajectory.trimmed and run.arc_length - 3e-3 < trajectory.length < run.arc_length
        s = np.linspace(*trajectory.s_range, 2001)
        assert _dense_distances(chain, path, trajectory.q(s)).max() <= run.error_limit
        law = timing.constant_speed(-0.25, run.s[0])
        times = np.linspace(0.0, trajectory.length / 0.25, 2001)
        for smoothed in (True, False):
            traj = timing.timed_trajectory(run, law, times, order=2, smooth=smoothed)
            assert _dense_distances(chain, path, traj.q).max() <= run.error_limit
            np.testing.assert_allclose(traj.s, run.s[0] - 0.25 * times, atol=1e-12)
