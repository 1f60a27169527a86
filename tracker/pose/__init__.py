"""Full-pose tracking: six joints move a frame along a path in position and orientation.

The layers are those of the point case, one level up: :mod:`.so3` (rotation series),
:mod:`.orientation` (pose paths and their orientation laws), :mod:`.chain` (six-joint chains and
their pose jets, compiled in :mod:`._kernels`), :mod:`.ratios` (the 6×6 coordination equations)
and :mod:`.track` (marching with the promise in position and angle), then :mod:`.timing` (a
clock on a run, the angle kept too), :mod:`.optimal` (the fastest clock, toppra) and
:mod:`.control` (the path-following controller).
"""

from .chain import PoseChain, load_pose_chain
from .control import PoseCommand, PoseController
from .optimal import OptimalPoseTiming, check_pose_curve, optimal_pose_timing
from .orientation import (
    ConstantOrientation,
    FrenetOrientation,
    KeyOrientations,
    OrientationLaw,
    PosePath,
    TurningOrientation,
    poses_from_csv,
)
from .ratios import PoseSpeedRatios, pose_speed_ratios
from .timing import TimedPoseTrajectory, timed_pose_trajectory
from .track import PoseTracker, PoseTrackResult, track_pose

__all__ = [
    "ConstantOrientation",
    "FrenetOrientation",
    "KeyOrientations",
    "OptimalPoseTiming",
    "OrientationLaw",
    "PoseChain",
    "PoseCommand",
    "PoseController",
    "PosePath",
    "PoseSpeedRatios",
    "PoseTrackResult",
    "PoseTracker",
    "TimedPoseTrajectory",
    "TurningOrientation",
    "check_pose_curve",
    "load_pose_chain",
    "optimal_pose_timing",
    "pose_speed_ratios",
    "poses_from_csv",
    "timed_pose_trajectory",
    "track_pose",
]
