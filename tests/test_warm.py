"""tracker.compiling.warm: on a cold cache the whole-call kernels compile in a background process while the
calls take their Python routes, with the same numbers; once cached, the calls take the kernels."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from tracker.compiling import warm

# speed_ratios, a track run and a few controller commands on the paper's 3R; prints what each
# whole-call kernel did in this process (compiled here, loaded from the cache, or not run) and
# writes the numbers to the file given
RUN = r"""
import json, sys
import numpy as np
from numba.core import event
from tracker import paper
from tracker.control import _controller_kernel
from tracker.tracking import _ratios_kernel, _track_kernel
from tracker.control.controller import Controller
from tracker.tracking.coordination import speed_ratios
from tracker.timing.speed import RampedSpeed
from tracker.tracking.track import track

compiled = []
class Listener(event.Listener):
    def on_start(self, e):
        compiled.append(e.data["dispatcher"].py_func.__name__)
    def on_end(self, e):
        pass
event.register("numba:compile", Listener())

chain, q0 = paper.paper_chain(), paper.paper_q0()
path = paper.paper_helix(chain)
ratios = speed_ratios(chain, q0, path, 4)
run = track(chain, q0, path, 3, error_limit=1e-3, length=0.3)
controller = Controller(chain, path, 3, 1e-3, RampedSpeed(0.05))
q, commands = q0.copy(), []
for i in range(20):
    command = controller.command(q, 0.01 * i, 0.01)
    commands.append(command.q)
    q = command.q
from tracker.paths import Line
from tracker.pose import ConstantOrientation, PosePath, _step_kernels, load_pose_chain, track_pose
arm = load_pose_chain("ur5")
qa = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
point, rotation = arm.placement(qa)
pose_run = track_pose(arm, qa, PosePath(Line(point, [0.0, 0.6, 0.8]), ConstantOrientation(rotation)), 3,
                      error_limit=1e-5, angle_limit=1e-4, length=0.05)
np.savez(sys.argv[1], ratios=ratios.ratios, rates=ratios.arc_length_rates, q=run.q, errors=run.errors,
         commands=np.array(commands), pose_q=pose_run.q, pose_errors=pose_run.errors)
kernels = {k.py_func.__name__: {"signatures": len(k.signatures), "compiled_here": k.py_func.__name__ in compiled}
           for k in (_ratios_kernel.speed_ratios_path, _track_kernel.run_steps, _controller_kernel.cycle,
                     _step_kernels.step)}
print(json.dumps(kernels))
"""


def _run(tmp_path, name: str, cache: str, mode: str):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, TRACKER_COMPILE=mode)
    out = tmp_path / f"{name}.npz"
    done = subprocess.run(
        [sys.executable, "-c", RUN, str(out)], env=env, capture_output=True, text=True, timeout=900, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1]), np.load(out), done.stderr


def _same(a, b) -> None:
    """Speed ratios and track runs bit for bit; the controller's commands and a pose run to 1e-12
    (their routes order a few sums differently: tests/test_controller_kernel.py,
    tests/test_pose_compiled.py)."""
    for key in b.files:
        if key == "commands" or key.startswith("pose_"):
            assert a[key].shape == b[key].shape, key  # the same steps
            np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-12, err_msg=key)
        else:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def _lock(cache: str) -> list[str]:
    return [os.path.join(r, f) for r, _, fs in os.walk(cache) for f in fs if f == warm.LOCK_FILE]


@pytest.mark.slow
def test_a_cold_cache_takes_the_python_routes_then_the_cached_kernels_with_the_same_numbers(tmp_path):
    cache = str(tmp_path / "cache")
    cold, cold_numbers, said = _run(tmp_path, "cold", cache, "background")
    assert "in the background" in said
    for name, kernel in cold.items():  # none of the three compiled, nor ran, in the caller
        assert kernel == {"signatures": 0, "compiled_here": False}, name
    assert _lock(cache), "no background compile running"

    deadline = time.monotonic() + 900
    while _lock(cache) and time.monotonic() < deadline:
        time.sleep(2)
    assert not _lock(cache), "the background compile did not end in 15 min"
    logs = [os.path.join(r, f) for r, _, fs in os.walk(cache) for f in fs if f == warm.LOG_FILE]
    assert logs and "Error" not in Path(logs[0]).read_text()

    warmed, warmed_numbers, said = _run(tmp_path, "warmed", cache, "background")
    assert "in the background" not in said
    for name, kernel in warmed.items():  # loaded from the cache, not compiled
        assert kernel == {"signatures": 1, "compiled_here": False}, name
    _same(warmed_numbers, cold_numbers)  # the kernels give the Python routes' numbers


class _Popen:
    started: ClassVar[list] = []

    def __init__(self, argv, **kwargs):
        self.pid = 12345
        _Popen.started.append(argv)


def test_one_background_compile_per_folder_and_a_stale_lock_replaced(tmp_path, monkeypatch):
    monkeypatch.setattr(warm.subprocess, "Popen", _Popen)
    monkeypatch.setattr(warm, "_started", set())
    _Popen.started = []
    fresh, stale = tmp_path / "fresh", tmp_path / "stale"
    fresh.mkdir()
    (fresh / warm.LOCK_FILE).write_text("")  # another process compiles here
    assert warm._compile_in_background(str(fresh)) and not _Popen.started
    stale.mkdir()
    (stale / warm.LOCK_FILE).write_text("")
    old = time.time() - 2 * warm.STALE_AFTER
    os.utime(stale / warm.LOCK_FILE, (old, old))  # left by a killed process
    assert warm._compile_in_background(str(stale))
    assert _Popen.started == [[sys.executable, "-m", "tracker.cli.warm_up", str(stale / warm.LOCK_FILE)]]
    assert os.path.getmtime(stale / warm.LOCK_FILE) > old + warm.STALE_AFTER
    assert warm._compile_in_background(str(stale)) and len(_Popen.started) == 1  # once per process


def test_a_cache_folder_that_cannot_be_written_compiles_in_the_caller(tmp_path, monkeypatch):
    monkeypatch.setattr(warm.subprocess, "Popen", _Popen)
    monkeypatch.setattr(warm, "_started", set())
    _Popen.started = []
    blocked = tmp_path / "a-file"
    blocked.write_text("")  # a file where the folder should be
    assert not warm._compile_in_background(str(blocked / "cache"))
    assert not _Popen.started


def test_an_unknown_mode_is_said_and_read_as_the_default(monkeypatch, caplog):
    monkeypatch.setenv("TRACKER_COMPILE", "sometimes")
    monkeypatch.setattr(warm, "_looked", {})
    assert warm.mode() == "background"
    assert "TRACKER_COMPILE='sometimes'" in caplog.text and "eager" in caplog.text
    monkeypatch.setenv("TRACKER_COMPILE", " Eager ")
    assert warm.mode() == "eager"


def test_a_part_of_the_warm_up_that_fails_is_said_and_the_other_still_runs(monkeypatch, capsys):
    from tracker.cli import warm_up

    monkeypatch.setenv("TRACKER_COMPILE", "eager")  # warm_up sets it: restored after the test
    ran = []

    def broken():
        raise RuntimeError("no ur5 here")

    monkeypatch.setattr(warm_up, "_point", broken)
    monkeypatch.setattr(warm_up, "_pose", lambda: ran.append("pose"))
    assert warm_up.warm_up() == 1 and ran == ["pose"]
    assert "RuntimeError: no ur5 here" in capsys.readouterr().err
    monkeypatch.setattr(warm_up, "_point", lambda: ran.append("point"))
    assert warm_up.warm_up() == 0 and ran == ["pose", "point", "pose"]


def test_entry_is_the_compiled_function_for_the_first_call_types_and_a_stand_in_is_itself():
    """warm.entry: the kernel's compiled entry for its arguments' types (the same numbers as numba's
    dispatch), kept once found; a kernel not compiled for them yet is the dispatcher (which compiles
    them); a plain function (a test's stand-in, NUMBA_DISABLE_JIT) is itself."""
    import math

    from tracker import paper
    from tracker.paths import Line
    from tracker.paths._packed import packed
    from tracker.tracking import _ratios_kernel
    from tracker.tracking.coordination import _CONSTANTS

    chain, q0 = paper.paper_chain(), paper.paper_q0()
    blob = packed(Line(chain.position(q0), paper.TANGENT))
    expected_out, got_out = np.empty((5, 3)), np.empty((5, 3))
    arguments = (chain.kernel_form, _CONSTANTS, blob, q0, math.nan, 3, -1, expected_out)
    kernel = _ratios_kernel.speed_ratios_path
    expected = kernel(*arguments)
    found = warm.entry(kernel, arguments)
    got = found(*arguments[:-1], got_out)
    assert got == expected and expected[0] == _ratios_kernel.REGULAR and np.array_equal(got_out, expected_out)
    if getattr(kernel, "overloads", None):  # compiled (not NUMBA_DISABLE_JIT)
        assert found is not kernel and warm.entry(kernel, arguments) is found

    def stand_in(*args):
        return args

    assert warm.entry(stand_in, (1,)) is stand_in
