"""tracker: geometric path tracking with non-redundant manipulators by speed-ratio control."""

from .chain import Chain, Joint, load_chain
from .exceptions import (
    ChainLoadError,
    FrameNotFoundError,
    InvalidConfigurationError,
    InvalidOrderError,
    InvalidPathError,
    JointSelectionError,
    LeadingJointDwellError,
    PathNotTrackableError,
    PointNotOnPathError,
    InvalidParameterError,
    TrackerError,
)
from .paths import Circle, ClosestPoint, FrenetPath, Helix, Line, ParametricPath, Path, SplinePath
from .ratios import SpeedRatios, speed_ratios
from .track import Correction, TrackResult, track

__all__ = [
    "Chain", "Joint", "load_chain",
    "Path", "ClosestPoint", "Line", "Circle", "Helix", "FrenetPath", "ParametricPath", "SplinePath",
    "SpeedRatios", "speed_ratios",
    "TrackerError", "ChainLoadError", "FrameNotFoundError", "InvalidConfigurationError", "InvalidOrderError",
    "InvalidPathError", "JointSelectionError", "LeadingJointDwellError", "PathNotTrackableError",
    "PointNotOnPathError", "InvalidParameterError",
    "TrackResult", "Correction", "track",
]
__version__ = "0.1.0"
