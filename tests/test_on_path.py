"""Timed trajectories on the path: on random robots, paths and orders, every curve that smoothing or
timing returns is within the run's error limit at every point — checked here by an independent
sampling 200 points per piece, distance by the path's own closest point with no guess (a global
search) — whatever the run's stop reason; and the bound that makes it so (tracker.timing.onpath) bounds."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from problems import PAPER_Q0, curve_through, paper_chain, random_frame, well_conditioned_pose, write_random_chain

import tracker as tk
from tracker.timing import timed as timing
from tracker.timing.trajectory import smooth

KINDS = ["helix", "varying", "inflection", "line", "parametric", "helix"]
RUNS = 36
DENSE = 200  # independent samples per piece of the smoothed curve, or per step of the run's series


def _global_distances(chain, path, q) -> np.ndarray:
    return np.array([path.closest(p).distance for p in chain.kinematics.positions(q)])


def _random_run(tmp_path, seed: int):
    rng = np.random.default_rng(9000 + seed)
    chain = write_random_chain(tmp_path, rng)
    t, n = random_frame(rng)
    q0 = well_conditioned_pose(chain, rng, lambda point, jac: t)
    kind = KINDS[seed % len(KINDS)]
    path = curve_through(kind, chain.position(q0), t, n, rng)
    order = 1 + seed % 6
    limit = float(10 ** rng.uniform(-6, -2))
    length = None if kind == "parametric" else float(rng.uniform(0.2, 1.2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # singular or dwell warnings of the run itself
        run = tk.track(chain, q0, path, order, error_limit=limit, length=length, max_steps=150)
    return chain, path, run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("chains")
    out = []
    for seed in range(RUNS):
        chain, path, run = _random_run(tmp_path, seed)
        if run.n_steps >= 2:
            out.append((seed, chain, path, run))
    return out


def test_random_runs_cover_what_they_should(runs):
    """Not vacuous: most runs make it, with every order 1-6, and both runs that reach the end and runs
    that stop at the edge of the reach (measured: 36 of 36 runs, 20 `unreachable`, each smoothed over
    its regular stretch)."""
    assert len(runs) >= 30
    assert {run.order for _, _, _, run in runs} == set(range(1, 7))
    reasons = {run.stop_reason for _, _, _, run in runs}
    assert "unreachable" in reasons and "end of path" in reasons


def test_smoothed_curves_of_random_runs_stay_within_the_limit(runs):
    """smooth(run) — the curve timed_trajectory samples by default — is within the run's error limit at
    200 points of every piece (a global closest point each), on every run, regular or stopped at a
    fold (then over its regular stretch, and said). Before the bound, timed trajectories of such runs
    went up to 2.5e7 times over the limit (123 times on runs that reached the end), and the 8-sample
    check missed 1.001-1.006x between its samples."""
    worst = 0.0
    for seed, chain, path, run in runs:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", tk.TrajectoryTrimmedWarning)
            trajectory = smooth(run)
        assert (trajectory.trimmed is not None) == bool(caught), seed
        u = trajectory.knots
        fractions = np.arange(DENSE) / DENSE
        dense_u = np.append((u[:-1, None] + np.diff(u)[:, None] * fractions).ravel(), u[-1])
        distances = _global_distances(chain, path, trajectory.q(trajectory.s0 + trajectory.direction * dense_u))
        ratio = distances.max() / run.error_limit
        assert ratio <= 1.0, (seed, run.order, run.stop_reason, ratio)
        assert distances.max() <= trajectory.error_bound * (1 + 1e-9) + 1e-15  # the bound bounds
        worst = max(worst, ratio)
    assert worst > 0.5  # the check is near its limit somewhere: not vacuous


def test_the_runs_own_series_are_timed_within_the_limit(runs):
    """The series route (order 3 here, any order) samples each step's own q_k(λ): checked by the same
    bound before it is sampled, within the limit at 50 times per step."""
    for seed, chain, path, run in runs[::3]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", tk.TrajectoryTrimmedWarning)
            end = smooth(run).length
            times = np.linspace(0.0, end, 50 * run.n_steps + 1)
            law = timing.constant_speed(1.0 if run.s[-1] >= run.s[0] else -1.0, float(run.s[0]))
            traj = timing.timed_trajectory(run, law, times, order=3)
        assert _global_distances(chain, path, traj.q).max() <= run.error_limit, seed


def test_a_curve_over_the_limit_between_samples_is_caught():
    """A limit between the smoothed curve's largest distance at 8 samples per piece and its largest
    at 400: the 8-sample check passed that curve as it was, over the limit between its samples. The
    bound sees the gap and refines the curve until it holds at 400 samples too."""
    chain = paper_chain()
    circle = tk.Circle(chain.position(PAPER_Q0) + np.array([0.0, 0.0, -0.5]), 0.5, normal=(1, 0, 0), start=(0, 0, 1))
    run = tk.track(chain, PAPER_Q0, circle, 2, error_limit=1e-4, length=0.6)
    first = smooth(run)
    sampled = first.sampled_max_error(chain, circle, samples_per_segment=8)
    dense = first.sampled_max_error(chain, circle, samples_per_segment=400)
    assert dense > 1.0001 * sampled  # the curve's worst point is between the 8 samples
    limit = 0.5 * (sampled + dense)
    assert first.check(chain, circle, limit).ok is False
    refined = smooth(run, error_limit=limit)
    assert refined.sampled_max_error(chain, circle, samples_per_segment=400) <= limit
    assert len(refined.knots) > len(first.knots)


# the generator's state at run 94 of a 242-run sweep (seed 12345, the kinds above in turn)
RUN_94 = {
    "bit_generator": "PCG64",
    "state": {"state": 312385440781839499430396986149452106734, "inc": 268209174141567072605526753992732310247},
    "has_uint32": 0,
    "uinteger": 690606393,
}


def test_a_step_just_short_of_a_fold_ends_the_curve(tmp_path):
    """Found by a 242-run sweep: a random chain on a parametric curve, order 3, 9.3e-3 m, stopping
    `unreachable`. Step 4's ds/dλ falls to 0.0021 of its start value and step 5 folds back; step 5
    was cut where its ds/dλ halves, but the pose it shares with step 4 takes step 4's near-infinite
    slope, and no curve through it kept the limit even split 64 times (TrajectoryOffPathError). Now
    the curve ends inside step 4 (0.591 of the run's 0.602 m), within the limit at 200 points per
    piece, and says so."""
    rng = np.random.default_rng()
    rng.bit_generator.state = RUN_94
    chain = write_random_chain(tmp_path, rng)
    t, n = random_frame(rng)
    q0 = well_conditioned_pose(chain, rng, lambda point, jac: t)
    path = curve_through("parametric", chain.position(q0), t, n, rng)
    order, limit = int(rng.integers(1, 7)), float(10 ** rng.uniform(-6, -2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = tk.track(chain, q0, path, order, error_limit=limit, max_steps=300)
    assert (order, run.stop_reason) == (3, "unreachable")
    with pytest.warns(tk.TrajectoryTrimmedWarning, match="in step 4 .* nearly a fold"):
        trajectory = smooth(run)
    assert 0.9 * run.arc_length < trajectory.length < run.arc_length
    u = trajectory.knots
    dense_u = np.append((u[:-1, None] + np.diff(u)[:, None] * np.arange(DENSE) / DENSE).ravel(), u[-1])
    assert _global_distances(chain, path, trajectory.q(trajectory.s0 + dense_u)).max() <= limit
