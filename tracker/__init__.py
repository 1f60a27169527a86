"""tracker: geometric path tracking with non-redundant manipulators by speed-ratio control."""

from .chain import Chain, Joint
from .compile_notice import announce_compiles
from .coordination import SpeedRatios, speed_ratios
from .exceptions import (
    ChainLoadError,
    FrameNotFoundError,
    InvalidConfigurationError,
    InvalidOrderError,
    InvalidParameterError,
    InvalidPathError,
    IrregularRunError,
    JetOperationError,
    JointLimitError,
    JointSelectionError,
    LeadingJointDwellError,
    MeasurementError,
    OutputFileError,
    PathNotTrackableError,
    PointNotOnPathError,
    RunFileError,
    SpeedLawError,
    TrackerError,
    TrajectoryError,
    TrajectoryOffPathError,
    TrajectoryTrimmedWarning,
    UncheckedRunError,
    ViewerError,
)
from .loading import load_chain
from .paths import Circle, ClosestPoint, FrenetPath, Helix, Line, ParametricPath, Path, SplinePath
from .result import TrackResult
from .track import Tracker, track

__all__ = [
    "Chain",
    "ChainLoadError",
    "Circle",
    "ClosestPoint",
    "FrameNotFoundError",
    "FrenetPath",
    "Helix",
    "InvalidConfigurationError",
    "InvalidOrderError",
    "InvalidParameterError",
    "InvalidPathError",
    "IrregularRunError",
    "JetOperationError",
    "Joint",
    "JointLimitError",
    "JointSelectionError",
    "LeadingJointDwellError",
    "Line",
    "MeasurementError",
    "OutputFileError",
    "ParametricPath",
    "Path",
    "PathNotTrackableError",
    "PointNotOnPathError",
    "RunFileError",
    "SpeedLawError",
    "SpeedRatios",
    "SplinePath",
    "TrackResult",
    "Tracker",
    "TrackerError",
    "TrajectoryError",
    "TrajectoryOffPathError",
    "TrajectoryTrimmedWarning",
    "UncheckedRunError",
    "ViewerError",
    "load_chain",
    "speed_ratios",
    "track",
]
__version__ = "0.1.0"

announce_compiles()  # a line on stderr whenever numba compiles tracker's kernels (first uses only)
