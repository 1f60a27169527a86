"""Which route a call takes while numba's cache is cold, and the background process that fills it.

Four calls of the API are each one compiled kernel for the whole call: :func:`speed_ratios`
(:func:`tracker.tracking._ratios_kernel.speed_ratios_path`), the loop of a :func:`track` run
(:func:`tracker.tracking._track_kernel.run_steps`), a :class:`Controller`'s usual cycle
(:func:`tracker.control._controller_kernel.cycle`) and a :func:`tracker.pose.track_pose` step
(:func:`tracker.pose._step_kernels.step`). Each has a route made of smaller kernels and numpy
that gives the same numbers (bit for bit for speed_ratios and track; to rounding for the
controller's commands and a pose run: the tests compare them), 2-20× slower per call. Compiling
the whole-call kernels is what a fresh install waited for: `tracker demo` took 52-89 s on a cold
cache of this 2-core machine with them, 18 s without; the README's six-joint example 64 s of CPU.

So, by default, a whole-call kernel runs only once it is compiled in this process or found in
numba's cache (:func:`ready`). Until then the call takes its Python route, and the first such call
starts one background process, ``python -m tracker.cli.warm_up``, at low priority, that compiles the
whole-call kernels into the cache (about two minutes of one core) and then ends. Calls
made after it ended take the compiled kernels, in the same process too (the cache is looked at
again at most once a second).

``TRACKER_COMPILE=eager`` compiles a whole-call kernel where it is first needed instead, in the
calling process (the tests run so; a benchmark should). Where numba cannot write its cache, the
kernels are compiled in the calling process too: a background compile would be lost.
"""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import time
from typing import Any

LOGGER = logging.getLogger("tracker")
MODES = ("background", "eager")
LOOK_EVERY = 1.0  # [s] a kernel not ready is looked for in the cache at most this often
STALE_AFTER = 900.0  # [s] a background compile's lock older than this was left by a killed process
LOCK_FILE, LOG_FILE = "tracker-warming.lock", "tracker-warming.log"  # in numba's cache folder
_looked: dict = {}  # kernel -> monotonic time of its last look in the cache
_started: set = set()  # cache folders whose background compile this process started or saw running
_compiled: set = set()  # kernels found compiled in this process (ready for good)
_entries: dict = {}  # kernel -> its compiled entry point (entry)


def mode() -> str:
    """``TRACKER_COMPILE`` (default ``"background"``); an unknown value is said once and read as
    the default."""
    value = os.environ.get("TRACKER_COMPILE", "background").strip().lower() or "background"
    if value not in MODES:
        if "unknown" not in _looked:
            _looked["unknown"] = True
            LOGGER.warning(f"tracker: TRACKER_COMPILE={value!r} is not one of {MODES}; read as 'background'")
        return "background"
    return value


def ready(kernel: Any, args: tuple) -> bool:
    """True when ``kernel`` (a numba dispatcher) runs ``args`` without compiling now: compiled in
    this process, found in numba's cache (then loaded), or in eager mode. False starts the
    background compile (once per process) — unless numba cannot cache, which is True."""
    if kernel in _compiled:  # a set look-up: numba's ``signatures`` builds its list anew, ~3 µs a call
        return True
    if getattr(kernel, "signatures", True):  # compiled here already (or NUMBA_DISABLE_JIT: a plain function)
        _compiled.add(kernel)  # compiled stays compiled
        return True
    if mode() == "eager":
        return True
    now = time.monotonic()
    if now < _looked.get(kernel, -math.inf) + LOOK_EVERY:
        return False
    _looked[kernel] = now
    try:
        signature = tuple(kernel.typeof_pyval(a) for a in args)
        cached = kernel._cache.load_overload(signature, kernel.targetctx) is not None
        folder = kernel._cache._cache_path
    except AttributeError:  # a numba without this cache layout: compile as numba does
        return True
    if cached:
        kernel.compile(signature)  # loads it from the cache (no compile)
        return True
    return not _compile_in_background(folder)


def entry(kernel: Any, args: tuple) -> Any:
    """``kernel``'s compiled function for the types of ``args``, called without numba's dispatch
    (the type of every argument looked up at each call: ~1 µs of a call's ~1.7), once
    :func:`ready`; None while it is not. The same machine code as ``kernel(*args)``, so for a
    caller whose checks give every argument the same type at each call (float64 C arrays,
    floats, ints): it is kept for the first call's types, and no later call's are looked at. A
    kernel without compiled overloads (NUMBA_DISABLE_JIT, a test's stand-in) is itself."""
    found = _entries.get(kernel)
    if found is not None:
        return found
    if not ready(kernel, args):
        return None
    try:
        found = kernel.overloads[tuple(kernel.typeof_pyval(a) for a in args)].entry_point
    except AttributeError:  # a plain function
        found = kernel
    except KeyError:  # compiled, but not (yet) for these types: numba's dispatch compiles them
        return kernel
    _entries[kernel] = found
    return found


def _compile_in_background(folder: str) -> bool:
    """Start ``python -m tracker.cli.warm_up`` for ``folder`` unless this process did already or another
    one runs (its lock file is there and fresh); False when the folder cannot be written (then
    the caller compiles: a background compile could not be cached)."""
    if folder in _started:
        return True
    lock = os.path.join(folder, LOCK_FILE)
    try:
        os.makedirs(folder, exist_ok=True)
        try:
            os.close(os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            if time.time() - os.path.getmtime(lock) < STALE_AFTER:
                _started.add(folder)  # another process compiles them
                return True
            os.remove(lock)  # left by a process that was killed
            os.close(os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except OSError:
        return False
    try:
        with open(os.path.join(folder, LOG_FILE), "w") as log:
            process = subprocess.Popen(
                [sys.executable, "-m", "tracker.cli.warm_up", lock],
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=log,
                start_new_session=True,  # Ctrl-C in the caller's terminal leaves it compiling
            )
    except OSError:
        os.remove(lock)
        return False
    _started.add(folder)
    LOGGER.warning(
        f"tracker: compiling the one-call kernels in the background (pid {process.pid}, about two minutes); "
        f"until they are cached, calls take their Python routes (the same numbers, slower). TRACKER_COMPILE=eager "
        f"compiles them here instead"
    )
    return True
