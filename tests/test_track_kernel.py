"""The compiled tracking steps (tracker.tracking._track_kernel) against the Python route of Tracker._step
and track's loop.

The kernel makes the same operations in the same order, so where it applies a whole run must be
the Python route's to the last bit — every pose, closest point, step, ratio, retry and the stop —
on every path kind it covers, with the tracker's options; the Python route must still make what
the kernel hands back (stops, singular poses, a FrenetPath integrating further). And the kernel
must be what a regular run actually takes, or the speed it buys is not there."""

import importlib

import numpy as np
import pytest
from problems import PAPER_N, PAPER_T, TRACK_FIELDS, both_routes, paper_chain, random_frame, workspace_helix_start

import tracker as tk
from tracker.paths.frenet import LAW_SIZE

track_module = importlib.import_module("tracker.tracking.track")


def _assert_same_run(a, b):
    for name in TRACK_FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert getattr(a, name).dtype == getattr(b, name).dtype, name
    assert (a.stop_reason, a.message, a.retries, a.warnings) == (b.stop_reason, b.message, b.retries, b.warnings)


def _ur5():
    return tk.load_chain("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])


def _paths(point, t, n):
    b = np.cross(t, n)

    def curve(u):  # a user's curve through point with tangent t
        return [point[i] + t[i] * u + 0.6 * n[i] * u * u + 0.2 * b[i] * np.sin(u) * u for i in range(3)]

    return {
        "line": tk.Line(point, t, length=0.4),
        "circle": tk.Circle(point - 0.3 * n, 0.3, normal=np.cross(t, n), start=n),
        "helix": tk.Helix.from_frenet(point, t, n, 2.5, 0.6),
        "frenet": tk.FrenetPath(point, t, n, [2.0, 0.5, -0.3], [0.5, 0.2]),
        "frenet κ(s)": tk.FrenetPath(point, t, n, lambda s: 2.0 + 0.3 * np.sin(s), [0.4]),
        "spline": tk.SplinePath(tk.Helix.from_frenet(point, t, n, 2.0, 0.4).positions(np.linspace(0.0, 1.2, 30))),
        "parametric": tk.ParametricPath(curve, (0.0, 0.6)),
    }


@pytest.mark.parametrize("robot", ["spatial_3r", "ur5"])
@pytest.mark.parametrize("order", [2, 5])
def test_compiled_runs_are_the_python_route(robot, order, monkeypatch):
    """On every path kind the kernel covers, both robots, orders 2 and 5: the same run to the last
    bit, and the compiled steps make nearly all of it (none where a curvature law needs a jet)."""
    chain = paper_chain() if robot == "spatial_3r" else _ur5()
    q0 = np.radians([20.0, 35.0, 70.0]) if robot == "spatial_3r" else np.array([0.3, -1.0, 1.4])
    point = chain.position(q0)
    t = chain.jacobian(q0)[:, 0] / np.linalg.norm(chain.jacobian(q0)[:, 0])
    n = np.cross(t, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n)
    for name, path in _paths(point, t, n).items():
        if order > getattr(path, "smoothness", 99):
            continue
        compiled, python, counts = both_routes(monkeypatch, chain, q0, path, order, error_limit=1e-6, length=0.4)
        _assert_same_run(compiled, python)
        assert compiled.n_steps >= 3, (name, compiled.summary())
        if name == "frenet κ(s)" and order + 1 > LAW_SIZE:  # its law's series past LAW_SIZE: a jet, in Python
            assert counts["compiled"] == counts["fallback"] == 0  # not even tried at each step
        else:
            assert counts["compiled"] >= compiled.n_steps - 2, (name, counts, compiled.summary())


def test_orders_past_a_parametric_table_are_the_python_route_from_the_start(monkeypatch):
    """A ParametricPath tracked at order 8 needs derivatives of order 9, past its table (a jet at
    every step): the run is the Python route's, and the compiled steps are not tried (a FALLBACK
    at every step cost a kernel call each); at order 7 they make it."""
    chain = paper_chain()
    q0 = np.radians([20.0, 35.0, 70.0])
    point = chain.position(q0)
    path = _paths(point, PAPER_T, PAPER_N)["parametric"]
    for order, compiled_steps in ((8, False), (7, True)):
        compiled, python, counts = both_routes(monkeypatch, chain, q0, path, order, error_limit=1e-6, length=0.3)
        _assert_same_run(compiled, python)
        assert compiled.n_steps >= 3
        if compiled_steps:
            assert counts["compiled"] >= compiled.n_steps - 2
        else:
            assert counts["compiled"] == counts["fallback"] == 0


@pytest.mark.parametrize(
    "options",
    [
        {"direction": -1},
        {"step": 0.01},
        {"step": 0.4},  # too long: a fixed step that misses, the Python route's Stop
        {"fixed_leading": True, "leading": "joint2"},
        {"rejoin_length": 0.05},
        {"correct_at": 0.5},
        {"max_step": 0.05},
        {"max_steps": 7},
    ],
)
def test_compiled_runs_with_the_tracker_options(options, monkeypatch):
    """The tracker's options change the compiled steps as they change the Python route's."""
    chain = paper_chain()
    q0 = np.radians([20.0, 35.0, 70.0])
    path = tk.Helix.from_frenet(chain.position(q0), PAPER_T, PAPER_N, 1.5, 0.5)
    compiled, python, _ = both_routes(monkeypatch, chain, q0, path, 3, error_limit=1e-5, length=0.5, **options)
    _assert_same_run(compiled, python)
    assert compiled.n_steps >= 1 or compiled.stop_reason == "error limit"


def test_stops_are_the_python_route(monkeypatch):
    """A joint limit, the edge of the workspace and a stall are made by the Python route from the
    kernel's FALLBACK (or by the kernel's own stall test) with the same run and message."""
    chain, q0 = paper_chain(), np.radians([20.0, 35.0, 70.0])
    point = chain.position(q0)
    reasons = set()
    rng = np.random.default_rng(3)
    for _ in range(6):
        t, n = random_frame(rng)
        path = tk.Helix.from_frenet(point, t, n, rng.uniform(0.5, 3.0), rng.uniform(-1, 1))
        compiled, python, _ = both_routes(monkeypatch, chain, q0, path, 3, error_limit=1e-4, length=30.0)
        _assert_same_run(compiled, python)
        reasons.add(compiled.stop_reason)
    assert reasons - {"end of path"}, reasons


def test_tracker_step_is_the_python_step():
    """Tracker.step by the kernel gives the Python route's Step, field for field (its Solution and
    the ratios it reports), and leaves the tracker in the same state."""
    chain = paper_chain()
    helix, q0 = workspace_helix_start(chain)
    point = chain.position(q0)
    near = helix.closest(point)
    a = tk.Tracker(chain, helix, 4, 1e-6)
    b = tk.Tracker(chain, helix, 4, 1e-6)
    for _ in range(5):
        x = a.step(q0, point, near, 10.0)
        y = b._python_step(np.array(q0), point, near, 10.0)
        for name in ("q", "point", "lam", "lead", "max_ratio", "predicted", "retries", "finishing"):
            np.testing.assert_array_equal(getattr(x, name), getattr(y, name), err_msg=name)
        assert (x.near.s, x.near.distance) == (y.near.s, y.near.distance)
        np.testing.assert_array_equal(x.near.point, y.near.point)
        for field in x.solution._fields:
            np.testing.assert_array_equal(getattr(x.solution, field), getattr(y.solution, field), err_msg=field)
        np.testing.assert_array_equal(x.ratios.ratios, y.ratios.ratios)
        assert (a.lead, a._last_arc, a._last_lam) == (b.lead, b._last_arc, b._last_lam)
        q0, point, near = x.q, x.point, x.near


def test_progress_is_called_after_every_compiled_step(monkeypatch):
    """With a progress callback the compiled steps are made one at a time, each reported."""
    chain = paper_chain()
    q0 = np.radians([20.0, 35.0, 70.0])
    path = tk.Helix.from_frenet(chain.position(q0), PAPER_T, PAPER_N, 1.5, 0.5)
    calls = []
    compiled, python, counts = both_routes(
        monkeypatch, chain, q0, path, 3, error_limit=1e-6, length=0.5, progress=lambda d, t: calls.append(d)
    )
    _assert_same_run(compiled, python)
    assert len(calls) == 2 * compiled.n_steps  # once per step in each run
    assert counts["compiled"] == compiled.n_steps


def test_streamed_run_is_the_held_run(tmp_path, monkeypatch):
    """A run streamed to disk (stream=folder) has the held run's arrays, values and dtypes, as
    read-only memory maps of .npy files np.load reads as they are; its steps span several
    compiled blocks (CHUNK made small) and the Python route's steps alike."""
    monkeypatch.setattr(track_module, "CHUNK", 7)
    chain = paper_chain()
    q0 = np.radians([20.0, 35.0, 70.0])
    path = tk.Helix.from_frenet(chain.position(q0), PAPER_T, PAPER_N, 1.5, 0.5)
    held = tk.track(chain, q0, path, 3, error_limit=1e-6, length=0.6)
    streamed = tk.track(chain, q0, path, 3, error_limit=1e-6, length=0.6, stream=tmp_path / "run")
    assert held.n_steps > 3 * 7
    _assert_same_run(streamed, held)
    for name in TRACK_FIELDS:
        value = getattr(streamed, name)
        assert isinstance(value, np.memmap) and not value.flags.writeable, name
        np.testing.assert_array_equal(np.load(tmp_path / "run" / f"{name}.npy"), value)
    monkeypatch.setattr(track_module, "COMPILED_STEPS", False)
    python = tk.track(chain, q0, path, 3, error_limit=1e-6, length=0.6, stream=tmp_path / "python")
    _assert_same_run(python, held)


def test_a_stream_that_cannot_be_written_is_an_output_file_error(tmp_path):
    """track(stream=...) to a file, a device, a folder under a file, a folder whose q.npy is a
    folder, or a name that is not a path: an OutputFileError naming it, before any step (the
    OSError or TypeError it was), and nothing written."""
    from tracker.exceptions import OutputFileError

    chain = paper_chain()
    q0 = np.radians([20.0, 35.0, 70.0])
    path = tk.Helix.from_frenet(chain.position(q0), PAPER_T, PAPER_N, 1.5, 0.5)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    taken = tmp_path / "taken"
    (taken / "q.npy").mkdir(parents=True)
    for target in (a_file, "/dev/null", a_file / "sub", taken, 5, ""):
        with pytest.raises(OutputFileError):
            tk.track(chain, q0, path, 3, error_limit=1e-6, length=0.2, stream=target)
    assert sorted(p.name for p in taken.iterdir()) == ["q.npy"] and a_file.read_text() == "x"
    run = tk.track(chain, q0, path, 3, error_limit=1e-6, length=0.2, stream=tmp_path / "new" / "folder")
    np.testing.assert_array_equal(np.load(tmp_path / "new" / "folder" / "q.npy"), run.q)
