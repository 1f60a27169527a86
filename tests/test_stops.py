"""Why a run stops, said truly: a fixed step too long for the limit is "error limit" (and the CLI
exits 1), "unreachable" only where P cannot go on, and a closed curve started at its junction is
tracked all the way round."""

import importlib
from collections import deque

import numpy as np
import pytest
from problems import PAPER_N, PAPER_Q0, PAPER_T, SPATIAL_3R, paper_chain, paper_helix
from test_promise import assert_promise, independent_distances

import tracker as tk
from tracker.cli import commands as cli
from tracker.tracking.track import _stalled

README_HELIX = "helix tangent=0,1,1 normal=-1,0,0 curvature=0.5 torsion=0.5"


# -- a fixed step too long for the limit ------------------------------------------------------


@pytest.mark.parametrize("step", [0.5, 3.0, 5.0, 10.0])
def test_a_fixed_step_too_long_stops_with_error_limit(step):
    """The README's helix (1 m of it, the 3R leaves its reach at s ≈ 0.53 m) with a fixed step of
    0.5-10 rad: the first step would break the 1 mm limit, steps from the error law go on from
    there, so the run stops before it with "error limit", kept_limit False and a warning (steps of
    3-10 landed P where its closest point was behind it, and were called unreachable)."""
    chain = paper_chain()
    run = tk.track(chain, PAPER_Q0, paper_helix(chain), 3, step=step, error_limit=1e-3, length=1.0)
    assert run.stop_reason == "error limit" and not run.kept_limit, run.summary()
    assert run.n_steps == 0 and run.errors.max() <= 1e-3
    assert f"the fixed step {step:g} would" in run.message and "steps from the error law go on" in run.message
    assert run.warnings == [run.message]


@pytest.mark.parametrize("step", [0.02, 0.05])
def test_a_fixed_step_at_the_edge_of_the_workspace_is_unreachable(step):
    """Where steps from the error law cannot go on either — the README's helix leaving the 3R's
    reach at s ≈ 0.53 m — a fixed step still stops as unreachable, there, not as "error limit"."""
    chain = paper_chain()
    helix = paper_helix(chain)
    run = tk.track(chain, PAPER_Q0, helix, 3, step=step, error_limit=1e-3, length=5.0)
    assert run.stop_reason == "unreachable" and run.kept_limit, run.summary()
    assert 0.52 < run.arc_length < 0.54
    assert_promise(chain, helix, run)


def test_the_cli_exits_1_for_a_fixed_step_too_long(capsys):
    """`tracker track --step 5` on the README's helix prints the "error limit" stop and exits 1;
    the same run with steps from the error law exits 0."""
    args = ["track", str(SPATIAL_3R), "--q0", "40", "10", "70", "--degrees", "--path", README_HELIX]
    args += ["--order", "3", "--length", "0.5", "--quiet"]
    assert cli.main([*args, "--step", "5"]) == 1
    out, err = capsys.readouterr()
    assert "stopped: error limit" in out and "tracker: error: the fixed step 5 would" in err
    assert cli.main(args) == 0
    assert "stopped: end of path" in capsys.readouterr().out


# -- unreachable only where P cannot go on ------------------------------------------------------


def hairpin(height: float = 0.2, points: int = 11, curvature: float = 1.5e4) -> tk.SplinePath:
    """A quintic spline through ``points`` points of the parabola y = κ x²/2 (κ = 1.5e4 m⁻¹ at its
    vertex, legs ``height`` long), from P at the paper's pose, in the plane of the paper's T, N.
    The fit has a sharper knot of its own beside the vertex (κ ≈ 5e5 m⁻¹ over ~10 µm), where the
    speed in the chord parameter changes fast."""
    p = paper_chain().position(PAPER_Q0)
    half = np.sqrt(2 * height / curvature)
    x = np.linspace(-half, half, points)
    y = curvature / 2 * x**2
    return tk.SplinePath(p - np.outer(y - y[0], PAPER_T) + np.outer(x - x[0], PAPER_N))


def test_a_closest_point_and_the_derivatives_at_its_arc_length_are_one_point():
    """Along the hairpin, P's closest point and R(s) at its arc length coincide to rounding: the
    inverse of the arc-length table is solved to convergence (one Newton step from the table left
    them 3.7e-4 m apart at the fit's sharp knot, so each step followed another point's geometry)."""
    path = hairpin()
    lo, hi = path.s_range
    worst = 0.0
    for s in np.concatenate([np.linspace(lo, hi, 400), np.linspace(0.2185, 0.2195, 200)]):
        near = path.closest(path.position(float(s)), s_guess=float(s))
        worst = max(worst, float(np.linalg.norm(path.derivatives(near.s, 0)[0] - near.point)), abs(near.s - s))
    assert worst < 1e-12, worst


@pytest.mark.parametrize("limit", [1e-5, 1e-6])
@pytest.mark.parametrize("order", [2, 3, 4])
def test_a_reachable_hairpin_is_tracked_to_its_end(order, limit):
    """The κ = 1.5e4 m⁻¹ hairpin at 1e-5 and 1e-6 m, orders 2-4: the run reaches the end within the
    limit (it stopped as unreachable at s ≈ 0.22 m, or past the vertex where the steps start over
    small and double)."""
    chain = paper_chain()
    path = hairpin()
    run = tk.track(chain, PAPER_Q0, path, order, error_limit=limit)
    assert run.stop_reason == "end of path", run.summary()
    assert run.arc_length == pytest.approx(path.s_range[1], abs=limit)
    assert np.all(np.diff(run.s) > 0) and run.max_error <= limit
    # measured independently on a sampling fine enough for legs a few mm apart near the vertex
    assert independent_distances(chain, path, run, samples=100_000).max() <= limit * (1 + 1e-9)


@pytest.mark.parametrize("q0", [PAPER_Q0, np.array([0.3, 0.2, 1.0]), np.array([-1.9, 1.25, 1.65])])
def test_a_line_down_joint_1s_axis_tracks_as_its_neighbours_by_rounding(q0):
    """A line through P along joint 1's axis (P off the axis; joint 1 then dwells) and the same
    direction off by 2e-16: the same steps and stop either way, and the run does not stop at once
    (reported by an outside probe as a stop at once for the off direction; not reproduced here,
    kept as a guard)."""
    chain = paper_chain()
    point = chain.position(q0)
    for sign in (1, -1):
        runs = [
            tk.track(chain, q0, tk.Line(point, (dx, dy, sign)), 3, error_limit=1e-3, length=0.1)
            for dx, dy in ((0, 0), (2e-16, 0), (-2e-16, 0), (0, 2e-16), (0, -2e-16))
        ]
        assert runs[0].n_steps > 0, runs[0].summary()
        for run in runs[1:]:
            assert (run.n_steps, run.stop_reason) == (runs[0].n_steps, runs[0].stop_reason), run.summary()


def test_what_is_a_stall():
    """Five tiny advances that collapse or chatter are a stall; five that double again (past a
    cusp), or that are long for the path's own length scale (a tight turn), are not."""

    def history(*recent):
        return deque([0.03, *recent])

    assert _stalled(history(1.4e-6, 1.2e-7, 1.6e-9, 6.4e-11, 6.1e-12))  # the edge of the workspace
    assert _stalled(history(1.0e-9, 8.2e-10, 1.0e-9, 8.2e-10, 1.0e-9))  # chattering at it
    assert not _stalled(history(3.4e-7, 2.4e-9, 9.5e-8, 5.8e-7, 1.2e-6))  # growing again past a cusp
    steady = history(1.3e-6, 1.2e-6, 1.3e-6, 1.2e-6, 1.3e-6)
    assert _stalled(steady) and not _stalled(steady, 6.7e-5)  # steps of 2 % of a 67 µm radius


# -- a closed curve -----------------------------------------------------------------------------


def loop(points: int = 17, degree: int = 5) -> tk.SplinePath:
    """A closed spline (first point = last) through P at the paper's pose, 0.2 m across."""
    p = paper_chain().position(PAPER_Q0)
    b = np.cross(PAPER_T, PAPER_N)
    th = np.linspace(0, 2 * np.pi, points)
    pts = p + 0.2 * (
        np.outer(np.sin(th), PAPER_T) + np.outer(1 - np.cos(th), PAPER_N) + np.outer(0.3 * np.sin(2 * th), b)
    )
    pts[-1] = pts[0]
    return tk.SplinePath(pts, degree=degree)


@pytest.mark.parametrize(("points", "degree", "direction"), [(17, 5, 1), (9, 3, 1), (13, 3, -1), (41, 5, -1)])
def test_a_closed_curve_started_at_its_junction_is_tracked_round(points, degree, direction):
    """P at the junction of a closed spline is as near to both ends: the run starts at the end it
    leaves from (s_min forward, s_max backward) and goes all the way round (it said "nothing to
    track: the start is at the end", or made one step of 2e-16 m)."""
    chain = paper_chain()
    path = loop(points, degree)
    run = tk.track(chain, PAPER_Q0, path, 2, error_limit=1e-4, direction=direction)
    assert run.stop_reason == "end of path", run.summary()
    assert run.arc_length == pytest.approx(path.s_range[1], abs=1e-4)
    assert run.s[0] == pytest.approx(path.s_range[0] if direction > 0 else path.s_range[1], abs=1e-9)
    assert_promise(chain, path, run)


def test_s_start_still_chooses_the_end(tmp_path, capsys):
    """s_start (and the CLI's --s-start) picks the start on a closed curve: at s_max going forward
    nothing is left to track (an InvalidParameterError, the CLI's exit 2); at 0 the whole loop. A
    non-finite --s-start names the option."""
    chain = paper_chain()
    path = loop()
    with pytest.raises(tk.InvalidParameterError, match="nothing to track"):
        tk.track(chain, PAPER_Q0, path, 2, error_limit=1e-4, s_start=path.s_range[1])
    points = tmp_path / "loop.csv"
    np.savetxt(points, path.points, delimiter=",")
    args = ["track", str(SPATIAL_3R), "--q0", "40", "10", "70", "--degrees", "--path", f"spline points={points}"]
    args += ["--order", "2", "--error-limit", "1e-4", "--quiet"]
    assert cli.main([*args, "--s-start", str(path.s_range[1])]) == 2
    assert "nothing to track" in capsys.readouterr().err
    assert cli.main([*args, "--s-start", "0"]) == 0
    assert "stopped: end of path" in capsys.readouterr().out
    assert cli.main([*args, "--s-start", "nan"]) == 2
    assert "--s-start must be a finite number" in capsys.readouterr().err


def test_view_takes_s_start_for_the_run_it_tracks(monkeypatch):
    """`tracker view --length L --s-start S` hands S to track, as `tracker track` does."""
    seen = {}

    def fake_track(*args, **kwargs):
        seen.update(kwargs)
        raise KeyboardInterrupt  # stop there: the view itself is not under test

    monkeypatch.setattr(importlib.import_module("tracker.tracking.track"), "track", fake_track)
    args = ["view", str(SPATIAL_3R), "--q0", "40", "10", "70", "--degrees", "--path", README_HELIX]
    assert cli.main([*args, "--length", "0.2", "--s-start", "0.05", "--quiet"]) == 130
    assert seen["s_start"] == 0.05 and seen["length"] == 0.2
