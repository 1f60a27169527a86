"""The errors of tracker: one root, one subclass for each kind of bad input.

Each error says what was wrong and what would have been valid. Errors raised while
wrapping a library (Pinocchio, yourdfpy) chain the original with ``raise ... from``.
"""

from __future__ import annotations

from collections.abc import Iterable


class TrackerError(Exception):
    """Root of every error that tracker raises on purpose; ``value`` the input refused and ``valid``
    what would have been accepted, where the raiser knows them."""

    value: object = None
    valid: object = None


class ChainLoadError(TrackerError):
    """The robot source could not be loaded (missing file, malformed URDF, unknown name)."""


class JointSelectionError(TrackerError):
    """The joints asked for do not form a tracked chain (unknown, wrong count, off the chain);
    ``valid`` lists the joints that could have been named."""

    def __init__(self, message: str, valid: Iterable[str] = ()) -> None:
        super().__init__(message)
        self.valid: list[str] = list(valid)


class FrameNotFoundError(TrackerError):
    """The tracked frame is not a frame of the robot; ``valid`` lists the robot's frames."""

    def __init__(self, message: str, valid: Iterable[str] = ()) -> None:
        super().__init__(message)
        self.valid: list[str] = list(valid)


class InvalidConfigurationError(TrackerError):
    """A joint vector or joint series has the wrong shape or non-finite entries."""


class InvalidOrderError(TrackerError):
    """The requested derivative or coordination order is not a whole number >= 1."""


class InvalidPathError(TrackerError):
    """A desired path is described inconsistently (e.g. a non-orthonormal Frenet frame)."""


class InvalidOrientationLawError(InvalidPathError):
    """A pose path's orientation law (a SPEC's ``tool=``) is unknown or cannot hold on its path
    (``tool=frenet`` on a straight line); ``value`` is what was given, ``valid`` the laws."""

    def __init__(self, message: str, value: object = None, valid: Iterable[str] = ()) -> None:
        super().__init__(message)
        self.value, self.valid = value, list(valid)


class PointNotOnPathError(TrackerError):
    """The tracked point is farther from the desired path than the tolerance."""

    def __init__(self, message: str, distance: float):
        super().__init__(message)
        self.distance = distance


class LeadingJointDwellError(TrackerError):
    """The leading joint ``joint`` is at a dwell: its rate vanishes for the desired tangent;
    ``valid`` lists the joints that could lead there."""

    def __init__(self, message: str, joint: str = "", valid: Iterable[str] = ()) -> None:
        super().__init__(message)
        self.joint, self.valid = joint, list(valid)


class PathNotTrackableError(TrackerError):
    """The desired path leaves the space the chain can move its point in (planar chains)."""


class InvalidParameterError(TrackerError):
    """A tracking or timing parameter is out of its valid range (step, error limit, length...):
    ``name`` is the parameter, ``value`` what was given."""

    def __init__(self, message: str, name: str = "", value: object = None) -> None:
        super().__init__(message)
        self.name, self.value = name, value


class JetOperationError(TrackerError, TypeError):
    """A Taylor jet was used where its derivatives would be silently dropped: a comparison, a
    truth test, ``float(jet)`` (so also ``math.sin(jet)``), or a numpy function it does not carry."""


class OutputFileError(TrackerError):
    """An output file or folder cannot be written (missing folder, not a regular file, disk full)."""

    def __init__(self, message: str, path: str = ""):
        super().__init__(message)
        self.path = path


class RunFileError(TrackerError):
    """A saved run (.npz) cannot be read back: no such file, not a zip of arrays, truncated, or
    without the arrays :meth:`tracker.TrackResult.save` writes; ``path`` is the file."""

    def __init__(self, message: str, path: str = ""):
        super().__init__(message)
        self.path = path


class ViewerError(TrackerError):
    """The Meshcat viewer could not be started or fed (its server did not come up, a mesh is missing)."""


class JointLimitError(InvalidConfigurationError):
    """A joint coordinate lies outside the joint's limits [lower, upper]."""

    def __init__(self, message: str, joint: str, value: float, lower: float, upper: float):
        super().__init__(message)
        self.joint, self.value, self.lower, self.upper = joint, value, lower, upper


class SpeedLawError(InvalidParameterError):
    """A speed law s(t) gave something other than a finite arc length and finite rates (NaN, inf,
    a wrong shape or type), or cannot be evaluated at a time."""


class MeasurementError(InvalidConfigurationError):
    """A measured joint vector (or velocity) cannot be a state of the robot: outside the joints'
    limits by more than it can move in a cycle, or not finite."""


class TrajectoryError(TrackerError):
    """A smoothed or timed trajectory cannot be given on the desired path (the three below)."""


class UncheckedRunError(TrajectoryError):
    """A run is to be smoothed or timed without the chain and path to check the result against
    (a run loaded from a file carries neither), or with a chain or path that is not the run's."""


class TrajectoryOffPathError(TrajectoryError):
    """No curve through the run's poses could be kept within ``limit`` [m] of the path: ``distance``
    [m] is how far the best one went, at arc length ``s`` [m]."""

    def __init__(
        self, message: str, distance: float = float("nan"), limit: float = float("nan"), s: float | None = None
    ) -> None:
        super().__init__(message)
        self.distance, self.limit, self.s = distance, limit, s


class IrregularRunError(TrajectoryError):
    """The run has no regular stretch to time: the path variable folds back (ds/dλ changes sign)
    from its first step; ``s`` is where [m]."""

    def __init__(self, message: str, s: float | None = None) -> None:
        super().__init__(message)
        self.s = s


class TrajectoryTrimmedWarning(UserWarning):
    """The smoothed (and timed) curve ends before the run does: past that point the run folds back
    along the path (ds/dλ changes sign: the edge of the reach, a fold), where no finite joint rate
    moves P at a finite path speed. The message says where the curve ends and why."""


class OrientationNotOnPathError(TrackerError):
    """The tracked frame's orientation is farther from the pose path's than the tolerance: ``angle``
    [rad] is the geodesic angle between them."""

    def __init__(self, message: str, angle: float):
        super().__init__(message)
        self.angle = angle


class SimulationError(TrackerError):
    """The simulated robot cannot be built from the chain's URDF (what MuJoCo said, and why)."""


class TimingInfeasibleError(TrackerError):
    """No speed law moves along the path within the limits (e.g. a torque limit below gravity's)."""
