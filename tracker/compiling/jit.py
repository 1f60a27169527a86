"""numba's ``njit`` as tracker uses it: every kernel cached on disk, and the cache dropped as a
whole when any kernel module of tracker changed (numba checks a cached kernel against its own
module only).

Under ``NUMBA_DISABLE_JIT=1`` the kernels run as plain Python: the same code either way, which
the tests use to check them against themselves.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba


def njit(fn: Callable[..., Any]) -> Any:  # numba's dispatcher (numba has no types: Any)
    """Compiled with numba (cached on disk); run as plain Python under NUMBA_DISABLE_JIT=1, for
    debugging: the same code either way."""
    dispatcher = numba.njit(cache=True, fastmath=False)(fn)
    fresh_cache(dispatcher)
    return dispatcher


_STAMP_FILE = "tracker-kernels.stamp"
_checked_folders: set = set()
_stamp: list = []  # the digest, once computed


def kernel_stamp() -> str:
    """A digest of the source of every module of tracker that holds compiled kernels."""
    if not _stamp:
        root = Path(__file__).resolve().parent.parent  # the tracker package
        digest = hashlib.sha256()
        for path in sorted(root.rglob("*.py")):
            text = path.read_bytes()
            if b"njit" in text:
                digest.update(path.relative_to(root).as_posix().encode() + b"\0" + text)
        _stamp.append(digest.hexdigest()[:20])
    return _stamp[0]


def fresh_cache(dispatcher: Any) -> None:
    """Drop the kernels cached in ``dispatcher``'s cache folder when any of tracker's kernel
    modules changed since they were cached. numba checks a cached kernel against its own
    module's file only, not against the kernels it calls from other modules: after a change to
    tracker.tracking._solve_kernels, tracker.tracking.stepping's cached kernels still ran the old code (a git pull that
    leaves a module untouched keeps its cache; measured: runs that must be equal differed by
    5e-13, until the cache was cleared). Checked once per folder, before any kernel there loads
    (kernels load at their first call); a folder that cannot be written is left as it is."""
    try:
        folder = dispatcher._cache._cache_path
    except AttributeError:  # NUMBA_DISABLE_JIT, or a numba without this cache layout
        return
    if folder in _checked_folders:
        return
    _checked_folders.add(folder)
    stamp_path = os.path.join(folder, _STAMP_FILE)
    try:
        with open(stamp_path) as f:
            if f.read().strip() == kernel_stamp():
                return
    except OSError:
        pass
    try:
        os.makedirs(folder, exist_ok=True)
        for name in os.listdir(folder):
            if name.endswith((".nbi", ".nbc")):
                os.remove(os.path.join(folder, name))
        temporary = f"{stamp_path}.{os.getpid()}"
        with open(temporary, "w") as f:
            f.write(kernel_stamp())
        os.replace(temporary, stamp_path)
    except OSError:
        pass
