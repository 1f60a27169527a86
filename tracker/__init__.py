"""tracker: geometric path tracking with non-redundant manipulators by speed-ratio control."""

from .chain import Chain, Joint, load_chain
from .exceptions import (
    ChainLoadError,
    FrameNotFoundError,
    InvalidConfigurationError,
    InvalidOrderError,
    InvalidPathError,
    JetOperationError,
    JointLimitError,
    JointSelectionError,
    LeadingJointDwellError,
    PathNotTrackableError,
    PointNotOnPathError,
    InvalidParameterError,
    OutputFileError,
    TrackerError,
    ViewerError,
)
from .paths import Circle, ClosestPoint, FrenetPath, Helix, Line, ParametricPath, Path, SplinePath
from .ratios import SpeedRatios, speed_ratios
from .result import TrackResult
from .track import Tracker, track

__all__ = [
    "Chain", "Joint", "load_chain",
    "Path", "ClosestPoint", "Line", "Circle", "Helix", "FrenetPath", "ParametricPath", "SplinePath",
    "SpeedRatios", "speed_ratios",
    "TrackerError", "ChainLoadError", "FrameNotFoundError", "InvalidConfigurationError", "InvalidOrderError",
    "InvalidPathError", "JointSelectionError", "LeadingJointDwellError", "PathNotTrackableError",
    "PointNotOnPathError", "InvalidParameterError", "JetOperationError", "JointLimitError", "OutputFileError",
    "ViewerError",
    "TrackResult", "Tracker", "track",
]
__version__ = "0.1.0"
