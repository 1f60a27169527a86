"""tracker's numba cache is dropped when any kernel module changes: numba checks a cached kernel
against its own module only, and a kernel calling another module's kernels kept their old code."""

import os
import subprocess
import sys

import pytest

from tracker.compiling import jit

CALL = (
    "import numpy as np, tracker.kinematics._kernels as c; "
    "print(c.position_one(np.zeros((3, 27)), np.zeros(3, bool), np.zeros(3)))"
)


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="no cache without the compiler")
def test_a_changed_kernel_module_drops_the_cached_kernels(tmp_path):
    env = os.environ | {"NUMBA_CACHE_DIR": str(tmp_path)}
    assert subprocess.run([sys.executable, "-c", CALL], env=env, capture_output=True, timeout=300).returncode == 0
    stamps = list(tmp_path.rglob(jit._STAMP_FILE))
    assert stamps and all(s.read_text() == jit.kernel_stamp() for s in stamps)
    stamp = next(s for s in stamps if list(s.parent.glob("_kernels.position_one*")))
    folder = stamp.parent
    cached = {p.name: p.stat().st_mtime_ns for p in folder.glob("_kernels.position_one*")}
    assert cached, sorted(p.name for p in folder.iterdir())
    # the same sources: the cache is kept
    subprocess.run([sys.executable, "-c", CALL], env=env, check=True, capture_output=True, timeout=300)
    assert {p.name: p.stat().st_mtime_ns for p in folder.glob("_kernels.position_one*")} == cached
    # a kernel module changed since (another stamp): every cached kernel there is dropped and made again
    stamp.write_text("an older tracker")
    subprocess.run([sys.executable, "-c", CALL], env=env, check=True, capture_output=True, timeout=300)
    again = {p.name: p.stat().st_mtime_ns for p in folder.glob("_kernels.position_one*")}
    assert again and all(again[name] > cached.get(name, 0) for name in again)
    assert stamp.read_text() == jit.kernel_stamp()
