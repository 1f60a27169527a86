"""The smooth joint path: C² across the poses of a run, its own path error measured under the
limit, and a clock on it without the jumps of the segment-by-segment timing."""

import numpy as np
import pytest
from problems import PAPER_Q0, paper_chain

import tracker as tk
from tracker import timing
from tracker.trajectory import smooth

SPEED = 0.25  # [m/s]


@pytest.fixture(scope="module", params=[2, 3])
def case(request):
    chain = paper_chain()
    circle = tk.Circle(chain.position(PAPER_Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    run = tk.track(chain, PAPER_Q0, circle, request.param, None, 1e-4, length=0.6)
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
    assert smooth(run, chain, circle).max_error(chain, circle) <= run.error_limit
    tight = 1.01 * run.max_error
    refined = smooth(run, chain, circle, tight)
    assert refined.max_error(chain, circle) <= tight and len(refined.knots) >= len(run.s)
    with pytest.raises(tk.InvalidParameterError, match="smaller error_limit"):
        smooth(run, chain, circle, 0.5 * run.max_error)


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
