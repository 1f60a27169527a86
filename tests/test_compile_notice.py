"""Compile waits are said: a line on stderr whenever numba compiles one of tracker's kernels,
not only on the very first run (tracker.compiling.notice)."""

import logging
import os
import subprocess
import sys
import time

import numba
import pytest

import tracker  # noqa: F401 (registers the listener)
from tracker.compiling import notice as compile_notice


def _kernel(module: str):
    """A fresh numba function whose module is ``module`` (as tracker's kernels have theirs)."""
    space = {"__name__": module}
    exec("def kernel(x):\n    return x * 2.0 + 1.0\n", space)  # a fixed text
    return numba.njit(cache=False)(space["kernel"])


def test_a_compile_of_a_tracker_kernel_is_said_and_a_foreign_one_is_not(caplog, monkeypatch):
    """A kernel of a tracker module compiling after a quiet spell gives one WARNING line naming its
    family; calling it again (compiled) says nothing; a kernel of another library says nothing."""
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("nothing compiles under NUMBA_DISABLE_JIT")
    monkeypatch.setitem(compile_notice._STATE, "last_end", time.monotonic() - 10 * compile_notice.QUIET_SPELL)
    caplog.set_level(logging.WARNING, logger="tracker")
    kernel = _kernel("tracker.paths._kernels")
    kernel(1.0)
    lines = [r.getMessage() for r in caplog.records if r.name == "tracker"]
    assert len(lines) == 1 and "compiling numba kernels for path geometry (kernel)" in lines[0]
    caplog.clear()
    kernel(2.0)
    monkeypatch.setitem(compile_notice._STATE, "last_end", time.monotonic() - 10 * compile_notice.QUIET_SPELL)
    _kernel("somebody_else")(1.0)
    assert not [r for r in caplog.records if r.name == "tracker"]


def test_a_long_wait_says_how_long_it_has_lasted(caplog, monkeypatch):
    """Compiles following one another: a reminder with the time waited once REMINDER has passed."""
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("nothing compiles under NUMBA_DISABLE_JIT")
    caplog.set_level(logging.WARNING, logger="tracker")
    now = time.monotonic()
    monkeypatch.setitem(compile_notice._STATE, "last_end", now)  # a compile just ended: the same wait
    monkeypatch.setitem(compile_notice._STATE, "last_line", now - 2 * compile_notice.REMINDER)
    monkeypatch.setitem(compile_notice._STATE, "wait_start", now - 12.0)
    _kernel("tracker.tracking.stepping")(1.0)
    lines = [r.getMessage() for r in caplog.records if r.name == "tracker"]
    assert len(lines) == 1 and "still compiling" in lines[0] and "tracking steps" in lines[0]
    assert "12 s so far" in lines[0]


@pytest.mark.slow
def test_a_later_first_use_in_a_new_process_is_said(tmp_path):
    """One process fills numba's cache with the speed ratios' kernels; a second, with that cache,
    calls workspace_map for the first time: it compiles more kernels and says so on stderr; a
    third, all cached, says nothing."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    env.pop("NUMBA_DISABLE_JIT", None)
    ratios = (
        "import numpy as np, tracker as tk; c = tk.load_chain('spatial_3r'); q = np.radians([40, 10, 70]);"
        "tk.speed_ratios(c, q, tk.Line(c.position(q), [0, 1, 0]), 2)"
    )
    batch = (
        ratios + "; from tracker.tracking.batch import workspace_map; workspace_map(c, np.tile(q, (3, 1)), [0, 1, 0])"
    )
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
        for code in (ratios, batch, batch)
    ]
    assert all(run.returncode == 0 for run in runs), [run.stderr for run in runs]
    assert "compiling numba kernels" in runs[0].stderr
    assert "compiling numba kernels" in runs[1].stderr
    assert "compiling" not in runs[2].stderr
