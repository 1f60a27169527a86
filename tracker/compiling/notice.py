"""Saying that numba compiles: every kernel of tracker is compiled on its first use after an
install (then read from numba's cache), and each family is first used at a different moment —
the speed ratios, then tracking, ``workspace_map``, Frenet, spline and parametric paths — each a
wait of a few seconds to ~15 s. One line on stderr (logger ``"tracker"``, level WARNING, shown
without any logging set up) is said when a compile starts after a quiet spell, whichever family
it is, and again every few seconds while compiles follow one another: no wait passes in silence,
and a long one says how long it has lasted.

numba's ``"numba:compile"`` event fires only when a kernel is really compiled, not when it is
loaded from the cache, so a warm cache says nothing.
"""

from __future__ import annotations

import logging
import time
from typing import Any

LOGGER = logging.getLogger("tracker")
QUIET_SPELL = 2.0  # [s] a compile starting this long after the last one ended starts a new wait
REMINDER = 5.0  # [s] during a long wait, a compile starting this long after the last line is said too
FAMILIES = {  # module of the kernels -> what the user is waiting for
    "tracker.kinematics._kernels": "kinematics",
    "tracker.tracking._solve_kernels": "speed ratios",
    "tracker.tracking.stepping": "tracking steps",
    "tracker.tracking.correction": "path correction",
    "tracker.paths._kernels": "path geometry",
}
_STATE = {"registered": False, "depth": 0, "last_end": -float("inf"), "last_line": 0.0, "wait_start": 0.0}


def family(module: str) -> str | None:
    """What kernels of ``module`` compute, or None when the module is not tracker's."""
    if module in FAMILIES:
        return FAMILIES[module]
    return module if module == "tracker" or module.startswith("tracker.") else None


def notice(module: str, name: str, waited: float | None) -> str:
    """The line said when kernel ``name`` of ``module`` starts compiling: ``waited`` [s] since the
    wait began, None at its start."""
    if waited is None:
        return f"tracker: compiling numba kernels for {family(module)} ({name}); once after an install, then cached"
    return f"tracker: still compiling numba kernels, now for {family(module)} ({name}), {waited:.0f} s so far"


def _listener() -> object:
    import numba.core.event as ev

    class _CompileNotice(ev.Listener):
        def on_start(self, event: Any) -> None:
            _STATE["depth"] += 1
            if _STATE["depth"] > 1:  # a kernel called by the one being compiled
                return
            func = getattr(event.data.get("dispatcher"), "py_func", None)
            module = getattr(func, "__module__", "") or ""
            if family(module) is None:
                return
            now, name = time.monotonic(), getattr(func, "__name__", "?")
            if now - _STATE["last_end"] > QUIET_SPELL:
                _STATE["wait_start"] = _STATE["last_line"] = now
                LOGGER.warning(notice(module, name, None))
            elif now - _STATE["last_line"] >= REMINDER:
                _STATE["last_line"] = now
                LOGGER.warning(notice(module, name, now - _STATE["wait_start"]))
            _STATE["last_end"] = float("inf")  # compiling now: no quiet spell until it ends

        def on_end(self, event: Any) -> None:
            _STATE["depth"] = max(0, _STATE["depth"] - 1)
            if _STATE["depth"] == 0 and _STATE["last_end"] == float("inf"):
                _STATE["last_end"] = time.monotonic()

    return _CompileNotice()


def announce_compiles() -> None:
    """Listen to numba's compile events (once per process; numba without its event API: silent)."""
    if _STATE["registered"]:
        return
    try:
        import numba.core.event as ev

        ev.register("numba:compile", _listener())
    except (ImportError, AttributeError):  # an older numba: no events, nothing said
        return
    _STATE["registered"] = True
