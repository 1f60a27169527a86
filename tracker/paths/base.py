"""What every desired path shares: the nearest-point record, the input checks, and the choice of
starting points for a closest-point search (the safeguarded Newton on |R(s) - X|² that the curves
without a closed form share is compiled, in :mod:`._kernels`).

A path gives ``derivatives(s, order)`` → array (order+1, 3) holding R, dR/ds, …, d^order R/ds^order
at arc length s, and ``closest(point, s_guess=None)`` → :class:`ClosestPoint`. The public methods
check their arguments (``s`` finite, ``order`` a whole number, ``point`` three finite numbers) and
hand plain floats to the subclass's ``_derivatives`` / ``_closest``, which do the work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_order
from ..exceptions import InvalidOrderError, InvalidParameterError, InvalidPathError
from . import _kernels

_UNIT_TOL = 1e-6


@dataclass(frozen=True)
class ClosestPoint:
    """Nearest point of a path: its arc length ``s``, position ``point`` and ``distance`` [m].

    Checked when made: ``s`` a finite arc length, ``point`` three finite numbers (kept as a float
    array), ``distance`` a number >= 0 (inf for a point too far to measure); else an
    :class:`InvalidParameterError` naming the field (one made by hand for ``Tracker.step`` is
    refused there, not deep in a step)."""

    s: float
    point: np.ndarray
    distance: float

    def __post_init__(self) -> None:
        point, distance = self.point, self.distance
        usual = type(point) is np.ndarray and point.shape == (3,) and point.dtype == np.float64
        if not (usual and math.isfinite(point[0] + point[1] + point[2])):
            try:
                point = vector(point, "point")
            except InvalidPathError as e:
                raise InvalidParameterError(
                    f"ClosestPoint.point must be 3 finite numbers (the path's point at s), got {self.point!r:.80}",
                    "point",
                    self.point,
                ) from e
            object.__setattr__(self, "point", point)
        object.__setattr__(self, "s", check_s(self.s, "ClosestPoint.s"))
        if type(distance) is not float:
            number = isinstance(distance, (int, float, np.integer, np.floating))
            if isinstance(distance, (bool, str, bytes)) or not number:
                raise InvalidParameterError(
                    f"ClosestPoint.distance must be a distance >= 0 [m], got {distance!r:.80} of type "
                    f"{type(distance).__name__}",
                    "distance",
                    distance,
                )
            distance = float(distance)
            object.__setattr__(self, "distance", distance)
        if not distance >= 0.0:
            raise InvalidParameterError(
                f"ClosestPoint.distance must be a distance >= 0 [m], got {distance!r}", "distance", distance
            )


def real(value: object, name: str, unit: str = "") -> float:
    """A finite real number (not a string, not a bool); else :class:`InvalidPathError`."""
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidPathError(
            f"{name} must be a finite real number{unit}, got {value!r} of type {type(value).__name__}"
        )
    out = float(value)
    if not math.isfinite(out):
        raise InvalidPathError(f"{name} must be a finite real number{unit}, got {value!r}")
    return out


def positive(value: object, name: str, unit: str = "") -> float:
    """A finite real number > 0; else :class:`InvalidPathError`."""
    out = real(value, name, unit)
    if not out > 0:
        raise InvalidPathError(f"{name} must be > 0{unit}, got {value!r}")
    return out


def real_array(values: object, name: str, shape: str) -> np.ndarray:
    """``values`` as a float64 array, refusing what a cast would change silently: complex numbers
    (their imaginary part dropped), booleans and strings (numeric ones converted), as a chain's
    joint vector does; ``shape`` says what is valid, for the message."""
    if isinstance(values, (str, bytes)):
        raise InvalidPathError(f"{name} must be {shape}, got the string {values!r:.80}")
    try:
        raw = np.asarray(values)
    except (TypeError, ValueError) as e:  # ragged lists
        raise InvalidPathError(f"{name} must be {shape}, got {values!r:.80}") from e
    kinds = {"c": "complex numbers (a cast would drop their imaginary part)", "b": "booleans", "U": "strings"}
    if raw.dtype.kind not in "iufO":
        what = kinds.get(raw.dtype.kind, f"an array of {raw.dtype}")
        raise InvalidPathError(f"{name} must be {shape} (real numbers), got {what}: {values!r:.80}")
    try:
        return np.array(raw, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:  # objects: None, complex, ...
        raise InvalidPathError(f"{name} must be {shape} (real numbers), got {values!r:.80}") from e


def vector(v: ArrayLike, name: str) -> np.ndarray:
    """Three finite numbers as a float array (3,)."""
    arr = real_array(v, name, "3 finite numbers").reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidPathError(f"{name} must be 3 finite numbers, got {v!r}")
    return arr


def unit(v: ArrayLike, name: str) -> np.ndarray:
    arr = vector(v, name)
    norm = math.sqrt(float(arr @ arr))
    if norm < 1e-12:
        raise InvalidPathError(f"{name} must be a non-zero vector, got {v!r}")
    return arr / norm


def perpendicular(v: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to the unit vector v."""
    trial = np.eye(3)[np.argmin(np.abs(v))]
    w = np.cross(v, trial)
    return w / np.linalg.norm(w)


def check_frame(tangent: ArrayLike, normal: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """A unit tangent T and unit normal N with T·N = 0 (to :data:`_UNIT_TOL`)."""
    t = vector(tangent, "tangent")
    n = vector(normal, "normal")
    if abs(np.linalg.norm(t) - 1) > _UNIT_TOL or abs(np.linalg.norm(n) - 1) > _UNIT_TOL or abs(t @ n) > _UNIT_TOL:
        raise InvalidPathError(
            f"tangent and normal must be orthonormal (unit length, T·N = 0, tolerance {_UNIT_TOL}); got "
            f"|T| = {np.linalg.norm(t):.6g}, |N| = {np.linalg.norm(n):.6g}, T·N = {t @ n:.3g}"
        )
    return t / np.linalg.norm(t), n / np.linalg.norm(n)


def check_s(s: object, name: str = "s") -> float:
    """An arc length: a finite real number [m]."""
    if type(s) is float and math.isfinite(s):  # the usual case, without the general checks
        return s
    if isinstance(s, (bool, str, bytes)) or not isinstance(s, (int, float, np.integer, np.floating)):
        raise InvalidParameterError(f"{name} must be a finite arc length [m], got {s!r} of type {type(s).__name__}")
    out = float(s)
    if not math.isfinite(out):
        raise InvalidParameterError(f"{name} must be a finite arc length [m], got {s!r}")
    return out


def check_derivative_order(order: object) -> int:
    """0 (the position alone) or a coordination order (:func:`tracker.checks.check_order`)."""
    if type(order) is int and order >= 0:
        return order
    if isinstance(order, (int, np.integer)) and not isinstance(order, bool) and order == 0:
        return 0
    return check_order(order)


def check_path(path: object, name: str = "path") -> Path:
    """A desired path: an instance of :class:`Path` (Helix, Line, FrenetPath, ...). A SPEC text or
    dict is refused with the way to build one (:func:`tracker.cli.spec.build`)."""
    if isinstance(path, Path):
        return path
    hint = (
        f"; a SPEC {'text' if isinstance(path, str) else 'dict'} is built into one by "
        "tracker.cli.spec.build(spec, point), point = chain.position(q0)"
        if isinstance(path, (str, dict))
        else ""
    )
    raise InvalidPathError(
        f"{name} must be a tracker path (Helix, Circle, Line, FrenetPath, ParametricPath, SplinePath), got "
        f"{type(path).__name__} {path!r:.80}{hint}"
    )


def check_point(point: ArrayLike) -> np.ndarray:
    if (
        type(point) is np.ndarray
        and point.shape == (3,)
        and point.dtype == np.float64
        and math.isfinite(point[0] + point[1] + point[2])
    ):
        return point
    return vector(point, "point")


class Path:
    """Base class: subclasses provide ``_derivatives(s, order)`` and ``_closest(x, s_guess)``;
    ``s_range`` is the interval of valid arc lengths, (-inf, inf) unless bounded."""

    s_range: tuple[float, float] = (-math.inf, math.inf)
    #: the highest order of ``derivatives`` (None: any order)
    max_order: int | None = None
    #: the path as one array for compiled loops (:func:`._kernels.analytic_derivatives`), or None
    kernel_form: np.ndarray | None = None
    #: [m] the arc length after which the curve repeats itself (a circle), or None
    period: float | None = None

    def derivatives(self, s: float, order: int) -> np.ndarray:
        """R, R', …, R^(order) at arc length ``s``, shape (order+1, 3); ``s`` outside a bounded
        ``s_range`` is an :class:`InvalidParameterError` (never an extrapolation)."""
        s = self._check_in_range(check_s(s))
        order = check_derivative_order(order)
        if self.max_order is not None and order > self.max_order:
            raise InvalidOrderError(self._order_message(order))
        return self._derivatives(s, order)

    def _order_message(self, order: int) -> str:
        return f"this path has derivatives up to order {self.max_order}, asked for {order}"

    def _check_in_range(self, s: float) -> float:
        """``s`` itself, if it lies in ``s_range`` (to 1e-9 of its ends' size: the rounding of an
        end computed elsewhere), else an :class:`InvalidParameterError` naming the range."""
        lo, hi = self.s_range
        if lo == -math.inf and hi == math.inf:
            return s
        slack = 1e-9 * (1.0 + max(abs(v) for v in (lo, hi) if math.isfinite(v)))
        if not lo - slack <= s <= hi + slack:
            raise InvalidParameterError(
                f"s = {s!r} is outside the path's arc length range [{lo:.6g}, {hi:.6g}] m", "s", s
            )
        return s

    def closest(self, point: ArrayLike, s_guess: float | None = None) -> ClosestPoint:
        """The point of the path nearest to ``point``; ``s_guess`` (an arc length near the answer,
        e.g. the previous one while tracking) starts a local Newton there, kept unless the path is
        known to come nearer elsewhere (a sample of it nearer than the answer; for a helix, a turn
        nearer the point's height): then the search without a guess decides."""
        x = check_point(point)
        if s_guess is not None:
            s_guess = check_s(s_guess, "s_guess")
        return self._closest(x, s_guess)

    def _derivatives(self, s: float, order: int) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _closest(self, x: np.ndarray, s_guess: float | None) -> ClosestPoint:  # pragma: no cover
        raise NotImplementedError

    def position(self, s: float) -> np.ndarray:
        return self._derivatives(self._check_in_range(check_s(s)), 0)[0]

    def positions(self, s: ArrayLike) -> np.ndarray:
        """R at each arc length of an array, shape (len, 3)."""
        return np.array([self.position(float(v)) for v in np.ravel(s)]).reshape(-1, 3)

    def frenet(self, s: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Unit tangent T, principal normal N (zero where κ = 0) and curvature κ at s."""
        d = self.derivatives(s, 2)
        tangent = d[1] / np.linalg.norm(d[1])
        kappa = float(np.linalg.norm(d[2]))
        normal = d[2] / kappa if kappa > 1e-12 else np.zeros(3)
        return tangent, normal, kappa


def sampled_starts(
    samples_x: np.ndarray, samples_s: np.ndarray, x: np.ndarray, count: int, ends: bool, gap: float = 0.0
) -> list:
    """The parameters of the samples where the distance to x has a local minimum, nearest first
    (every one is a candidate: a coarse sampling can rank them wrongly): the ``count`` nearest and
    every other within ``gap`` [m] of the nearest — ``gap`` the longest arc between two samples,
    so that the nearest point's basin is always among them (a curve of many turns sampled a few
    times a turn put the nearest turn fourth); the two ends count too when ``ends`` (a bounded
    path), and the nearest sample when there is no other (:func:`._kernels.sampled_minima`)."""
    return samples_s[_kernels.sampled_minima(samples_x, x, count, ends, gap)].tolist()
