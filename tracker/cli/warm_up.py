"""``python -m tracker.cli.warm_up [LOCK]``: compile (or load) every whole-call kernel of tracker into
numba's cache, at low priority, then remove ``LOCK`` — the background process that
:mod:`tracker.compiling.warm` starts on a cold cache. Each kernel is compiled by calling the API once, on
the paper's 3R and helix and on ur5 with a pose path: the kernels' argument types do not depend
on the robot or the path, so these calls compile what every later call loads."""

from __future__ import annotations

import contextlib
import os
import sys
import traceback

import numpy as np

from ..control.controller import Controller
from ..paper import paper_chain, paper_helix, paper_q0
from ..paths import Line, ParametricPath
from ..pose import ConstantOrientation, PosePath, load_pose_chain, track_pose
from ..timing.speed import RampedSpeed
from ..tracking.coordination import speed_ratios
from ..tracking.track import track


def _point() -> None:
    chain, q0 = paper_chain(), paper_q0()
    path = paper_helix(chain)
    speed_ratios(chain, q0, path, 3)
    point, tangent = chain.position(q0), path.derivatives(path.closest(chain.position(q0)).s, 1)[1]
    line = ParametricPath(lambda t: [point[i] + t * tangent[i] for i in range(3)], (-0.5, 0.5))
    speed_ratios(chain, q0, line, 3)  # a ParametricPath's packed table
    track(chain, q0, path, 3, error_limit=1e-3, length=0.01)
    Controller(chain, path, 3, 1e-3, RampedSpeed(0.05))


def _pose() -> None:
    arm = load_pose_chain("ur5")
    q = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, rotation = arm.placement(q)
    line = PosePath(Line(point, [0.0, 0.0, 1.0]), ConstantOrientation(rotation))
    track_pose(arm, q, line, 2, error_limit=1e-4, angle_limit=1e-3, length=0.01)


def warm_up() -> int:
    """Call speed_ratios, track and a Controller on the paper's 3R, and track_pose on ur5, once
    each, compiling where needed; a part that fails is said on stderr (the log beside the lock)
    and the other still runs. Returns the number of parts that failed."""
    os.environ["TRACKER_COMPILE"] = "eager"
    failed = 0
    for part in (_point, _pose):
        try:
            part()
        except Exception:  # said, then the next part: one failure should not leave the rest uncompiled
            traceback.print_exc()
            failed += 1
    return failed


def main(argv: list[str]) -> int:
    """:func:`warm_up` at low priority, then remove the lock file ``argv[0]`` (if given)."""
    with contextlib.suppress(AttributeError, OSError):  # no os.nice on Windows
        os.nice(10)
    try:
        failed = warm_up()
    finally:
        if argv:
            with contextlib.suppress(OSError):
                os.remove(argv[0])
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
