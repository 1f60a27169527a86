"""Pose paths: a position path (any :class:`tracker.paths.Path`) and an orientation law along its
arc length s, with the derivatives of the orientation of any order in s.

The laws (each gives the normalized rotation series (3, 3, K+1) of R_d(s + h) in h,
:mod:`tracker.pose.so3`):

* :class:`ConstantOrientation` — R_d(s) = R_0 (by default the start pose's, filled in by
  :func:`tracker.pose.track_pose`);
* :class:`TurningOrientation` — a uniform turn, R_d(s) = Exp((s − s_0) ω) R_0 with a fixed world
  angular rate ω [rad/m] (a tool turning along a line);
* :class:`FrenetOrientation` — the path's Frenet frame with a fixed offset rotation,
  R_d(s) = ``[T N B](s)`` R_off, so a tool keeps its attitude to the seam. With T(s + h) =
  Σ_k R^{(k+1)}(s) h^k/k!, the series follow by series arithmetic (:mod:`tracker.kinematics.jets`):
  κ = (T′·T′)^{1/2}, N = T′/κ, B = T × N. It needs κ > 0 (a straight piece has no normal) and
  the position path's derivatives to order K + 2;
* :class:`KeyOrientations` — a C² rotation spline through key orientations at given arc
  lengths: scipy's :class:`~scipy.spatial.transform.RotationSpline` (continuous angular rate
  and acceleration), whose every piece is R_d(s) = R_i Exp(θ_i(s − s_i)) with θ_i a cubic
  vector polynomial. The cubics are read back from the spline (fitted to its values in each
  piece and checked at other points), so any derivative in s follows from the series of
  Exp(θ_i) (:func:`tracker.pose.so3.exp_series`). The spline is C² at the keys: tracking
  order ≤ 2 there (:attr:`smoothness`);
* :func:`poses_from_csv` — measured poses (x, y, z and a unit quaternion a row): a
  :class:`tracker.paths.SplinePath` through the points and :class:`KeyOrientations` at the
  points' arc lengths along it.

:class:`PosePath` binds a position path and a law; its ``s_range`` is where both are defined.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_order
from ..exceptions import InvalidParameterError, InvalidPathError
from ..kinematics import jets
from ..paths import ClosestPoint, Path, SplinePath
from ..paths.base import check_path, check_s
from . import so3

ROTATION_TOL = 1e-6  # |RᵀR − I| and |det R − 1| allowed in a given rotation
MIN_CURVATURE = 1e-9  # [1/m] the Frenet law needs κ above this
SPLINE_FIT_TOL = 1e-9  # [rad] the cubic read back from scipy's spline must reproduce it to this


def check_rotation(rotation: object, name: str = "rotation") -> np.ndarray:
    """A rotation matrix (3, 3) from a 3×3 array, a scipy Rotation or a pin.SE3's rotation;
    else :class:`InvalidPathError` saying what a rotation is."""
    if hasattr(rotation, "as_matrix"):
        rotation = rotation.as_matrix()
    try:
        r = np.array(rotation, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidPathError(f"{name} must be a 3×3 rotation matrix, got {rotation!r:.80}") from e
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise InvalidPathError(f"{name} must be a finite 3×3 rotation matrix, got shape {r.shape}")
    off = float(np.abs(r.T @ r - np.eye(3)).max())
    if off > ROTATION_TOL or abs(np.linalg.det(r) - 1.0) > ROTATION_TOL:
        raise InvalidPathError(
            f"{name} must be a rotation (RᵀR = I, det R = +1, to {ROTATION_TOL:g}); |RᵀR − I| = {off:.3g}, "
            f"det = {np.linalg.det(r):.6g}"
        )
    return so3.project(r)


class OrientationLaw:
    """An orientation R_d(s) along a position path; subclasses give ``_series(path, s, order)``.

    ``smoothness``: R_d is C^smoothness in s (None: analytic); ``s_range``: where it is defined."""

    smoothness: int | None = None
    s_range: tuple[float, float] = (-math.inf, math.inf)

    def series(self, path: Path, s: float, order: int) -> np.ndarray:
        """Normalized series (3, 3, order+1) of R_d(s + h) in h."""
        raise NotImplementedError  # pragma: no cover

    def rotation(self, path: Path, s: float) -> np.ndarray:
        return self.series(path, s, 0)[..., 0]


class ConstantOrientation(OrientationLaw):
    """R_d(s) = ``rotation`` everywhere; None: the start pose's (set by the tracker)."""

    def __init__(self, rotation: ArrayLike | None = None) -> None:
        self.rotation0 = None if rotation is None else check_rotation(rotation)

    def series(self, path: Path, s: float, order: int) -> np.ndarray:
        if self.rotation0 is None:
            raise InvalidPathError(
                "ConstantOrientation() takes the start pose's orientation: track it with track_pose, or give "
                "ConstantOrientation(rotation) a 3×3 rotation"
            )
        return so3.constant(self.rotation0, order + 1)


class TurningOrientation(OrientationLaw):
    """R_d(s) = Exp((s − ``s0``) ``rate``) ``rotation``: a turn at the fixed world angular rate
    ``rate`` (3,) [rad/m] about a fixed axis, through ``rotation`` at ``s0``."""

    def __init__(self, rotation: ArrayLike, rate: ArrayLike, s0: float = 0.0) -> None:
        self.rotation0 = check_rotation(rotation)
        try:
            self.rate = np.array(rate, dtype=float).reshape(3)
        except (TypeError, ValueError) as e:
            raise InvalidPathError(f"rate must be 3 numbers [rad/m], got {rate!r:.80}") from e
        if not np.all(np.isfinite(self.rate)):
            raise InvalidPathError(f"rate must be finite [rad/m], got {self.rate.tolist()}")
        self.s0 = check_s(s0, "s0")

    def series(self, path: Path, s: float, order: int) -> np.ndarray:
        v = np.zeros((3, order + 1))
        v[:, 0] = (s - self.s0) * self.rate
        if order >= 1:
            v[:, 1] = self.rate
        return np.einsum("ijk,jl->ilk", so3.exp_series(v), self.rotation0)


class FrenetOrientation(OrientationLaw):
    """R_d(s) = ``[T N B](s)`` ``offset``: the Frenet frame (columns tangent, normal, binormal) with a
    fixed offset rotation (module docstring)."""

    def __init__(self, offset: ArrayLike | None = None) -> None:
        self.offset = np.eye(3) if offset is None else check_rotation(offset, "offset")

    def frame_series(self, path: Path, s: float, order: int) -> np.ndarray:
        """The series (3, 3, order+1) of ``[T N B](s + h)``."""
        d = path.derivatives(s, order + 2)
        fact = jets.factorials(order + 1)
        t = (d[1 : order + 2] / fact[:, None]).T  # (3, K+1): T(s+h)
        dt = (d[2 : order + 3] / fact[:, None]).T  # T'(s+h)
        kappa2 = jets.mul(dt[0], dt[0]) + jets.mul(dt[1], dt[1]) + jets.mul(dt[2], dt[2])
        if not kappa2[0] > MIN_CURVATURE**2:
            raise InvalidPathError(
                f"the Frenet frame needs a curved path: the curvature at s = {s:.6g} m is {math.sqrt(kappa2[0]):.3g} "
                f"1/m (at most {MIN_CURVATURE:g}); use ConstantOrientation or KeyOrientations on straight pieces"
            )
        kappa = jets.power(kappa2, 0.5)
        n = np.array([jets.div(dt[i], kappa) for i in range(3)])
        b = np.array(
            [jets.mul(t[(i + 1) % 3], n[(i + 2) % 3]) - jets.mul(t[(i + 2) % 3], n[(i + 1) % 3]) for i in range(3)]
        )
        return np.stack([t, n, b], axis=1)

    def series(self, path: Path, s: float, order: int) -> np.ndarray:
        return np.einsum("ijk,jl->ilk", self.frame_series(path, s, order), self.offset)


def _as_matrices(rotations: Any, count_name: str) -> np.ndarray:
    if hasattr(rotations, "as_matrix"):
        rotations = rotations.as_matrix()
    try:
        arr = np.array(rotations, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidPathError(f"{count_name} must be (N, 3, 3) rotation matrices or a scipy Rotation") from e
    if arr.ndim != 3 or arr.shape[1:] != (3, 3):
        raise InvalidPathError(f"{count_name} must be (N, 3, 3) rotation matrices, got shape {arr.shape}")
    return np.array([check_rotation(r, f"{count_name}[{i}]") for i, r in enumerate(arr)])


class KeyOrientations(OrientationLaw):
    """A C² rotation spline through ``rotations`` (N, 3, 3) (or a scipy Rotation of N) at the
    increasing arc lengths ``s`` (N,) [m], N ≥ 2 (module docstring)."""

    smoothness = 2

    def __init__(self, s: ArrayLike, rotations: Any) -> None:
        from scipy.spatial.transform import Rotation, RotationSpline

        try:
            knots = np.array(s, dtype=float).reshape(-1)
        except (TypeError, ValueError) as e:
            raise InvalidPathError(f"s must be increasing arc lengths [m], got {s!r:.80}") from e
        mats = _as_matrices(rotations, "rotations")
        if knots.shape[0] != mats.shape[0] or knots.shape[0] < 2:
            raise InvalidPathError(
                f"give as many arc lengths as rotations, at least 2; got {knots.shape[0]} and {mats.shape[0]}"
            )
        if not np.all(np.isfinite(knots)) or np.any(np.diff(knots) <= 0):
            raise InvalidPathError(f"s must be finite and strictly increasing [m], got {knots.tolist()}")
        steps = [so3.angle_between(mats[i], mats[i + 1]) for i in range(len(mats) - 1)]
        wide = [i for i, a in enumerate(steps) if a > math.pi - 1e-3]
        if wide:
            raise InvalidPathError(
                f"key rotations {wide[0]} and {wide[0] + 1} are {steps[wide[0]]:.4f} rad apart: consecutive keys must "
                f"be less than π apart (the turn between them is ambiguous); add a key between them"
            )
        self.knots, self.rotations = knots, mats
        self.s_range = (float(knots[0]), float(knots[-1]))
        spline = RotationSpline(knots, Rotation.from_matrix(mats))
        self.cubics = np.array([self._read_cubic(spline, i) for i in range(len(knots) - 1)])  # (pieces, 4, 3)

    def _read_cubic(self, spline: Callable[[np.ndarray], Any], i: int) -> np.ndarray:
        """θ_i's coefficients (4, 3) in δ = s − s_i, from the spline's values in piece i (module
        docstring), checked at other points of the piece."""
        from scipy.spatial.transform import Rotation

        lo, width = self.knots[i], self.knots[i + 1] - self.knots[i]
        base = Rotation.from_matrix(self.rotations[i]).inv()

        def theta(fractions: ArrayLike) -> np.ndarray:
            return (base * spline(lo + width * np.asarray(fractions))).as_rotvec()

        fit = np.array([1.0 / 3.0, 2.0 / 3.0, 1.0])
        deltas = width * fit
        vander = deltas[:, None] ** np.arange(1, 4)
        coeffs = np.zeros((4, 3))
        coeffs[1:] = np.linalg.solve(vander, theta(fit))
        check = np.array([0.1, 0.5, 0.9])
        got = (width * check)[:, None] ** np.arange(4) @ coeffs
        off = float(np.abs(got - theta(check)).max())
        if off > SPLINE_FIT_TOL * (1.0 + float(np.abs(got).max())):
            raise InvalidPathError(
                f"scipy's RotationSpline is not R_i Exp(cubic) in piece {i} (off by {off:.3g} rad): this scipy's "
                "spline is not the one tracker reads"
            )
        return coeffs

    def series(self, path: Path, s: float, order: int) -> np.ndarray:
        lo, hi = self.s_range
        slack = 1e-9 * (1.0 + abs(lo) + abs(hi))
        if not lo - slack <= s <= hi + slack:
            raise InvalidParameterError(
                f"s = {s!r} is outside the key orientations' arc lengths [{lo:.6g}, {hi:.6g}] m", "s", s
            )
        i = int(np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, len(self.knots) - 2))
        delta = s - self.knots[i]
        size = order + 1
        c = self.cubics[i]
        shifted = np.zeros((3, size))  # θ(δ + h) = Σ_m b_m h^m, b_m = Σ_{p ≥ m} C(p, m) c_p δ^(p−m)
        for m in range(min(size, 4)):
            shifted[:, m] = sum(math.comb(p, m) * c[p] * delta ** (p - m) for p in range(m, 4))
        return np.einsum("ij,jkl->ikl", self.rotations[i], so3.exp_series(shifted))


def _law(orientation: OrientationLaw | ArrayLike | None) -> OrientationLaw:
    if orientation is None:
        return ConstantOrientation()
    if isinstance(orientation, OrientationLaw):
        return orientation
    if isinstance(orientation, str):
        named = {"constant": ConstantOrientation, "frenet": FrenetOrientation}
        if orientation in named:
            return named[orientation]()
        raise InvalidPathError(f"orientation {orientation!r} is not a law; give one of {sorted(named)} or a law object")
    return ConstantOrientation(orientation)  # a rotation


class PosePath:
    """A desired pose along arc length s: ``path`` for the position, ``orientation`` for the
    rotation of the tracked frame (an :class:`OrientationLaw`, ``"constant"``, ``"frenet"``, a
    3×3 rotation for a constant one, or None: the start pose's)."""

    def __init__(self, path: Path | str | dict, orientation: OrientationLaw | ArrayLike | None = None) -> None:
        self.path = check_path(path)
        self.orientation = _law(orientation)
        lo = max(self.path.s_range[0], self.orientation.s_range[0])
        hi = min(self.path.s_range[1], self.orientation.s_range[1])
        if not lo < hi:
            raise InvalidPathError(
                f"the orientation law is defined on {self.orientation.s_range} m, the position path on "
                f"{self.path.s_range} m: they share no arc length"
            )
        self.s_range = (lo, hi)
        smooth = [v for v in (getattr(self.path, "smoothness", None), self.orientation.smoothness) if v is not None]
        self.smoothness = min(smooth) if smooth else None
        from ._series_kernels import law_form

        #: (position path form, law form) for compiled loops (:mod:`._series_kernels`), or None
        self.kernel_forms = None
        law = law_form(self.orientation)
        if self.path.kernel_form is not None and law is not None:
            self.kernel_forms = (self.path.kernel_form, law)

    def with_start_orientation(self, rotation: np.ndarray) -> PosePath:
        """This path, its ConstantOrientation() (no rotation given) set to ``rotation``."""
        law = self.orientation
        if isinstance(law, ConstantOrientation) and law.rotation0 is None:
            return PosePath(self.path, ConstantOrientation(rotation))
        return self

    def _check(self, s: object) -> float:
        s = check_s(s)
        lo, hi = self.s_range
        slack = 1e-9 * (1.0 + max((abs(v) for v in (lo, hi) if math.isfinite(v)), default=0.0))
        if not lo - slack <= s <= hi + slack:
            raise InvalidParameterError(f"s = {s!r} is outside the pose path's arc lengths [{lo:.6g}, {hi:.6g}] m")
        return min(max(s, lo), hi)

    def derivatives(self, s: float, order: int) -> np.ndarray:
        """The position path's R, R′, …, R^(order) at s, (order+1, 3)."""
        return self.path.derivatives(self._check(s), order)

    def rotation_series(self, s: float, order: int) -> np.ndarray:
        """Normalized series (3, 3, order+1) of the desired rotation R_d(s + h)."""
        return self.orientation.series(self.path, self._check(s), int(order))

    def rotation_derivatives(self, s: float, order: int) -> np.ndarray:
        """R_d, R_d′, …, R_d^(order) at s, (order+1, 3, 3)."""
        order = check_order(order) if order else 0
        return so3.derivatives_from_series(self.rotation_series(s, order))

    def rotation(self, s: float) -> np.ndarray:
        return self.rotation_series(s, 0)[..., 0]

    def angular_rate(self, s: float) -> np.ndarray:
        """ω(s) = vee(R_d′ R_dᵀ) [rad/m], world frame."""
        return so3.angular_rate(self.rotation_derivatives(s, 1))

    def position(self, s: float) -> np.ndarray:
        return self.path.position(self._check(s))

    def closest(self, point: ArrayLike, s_guess: float | None = None) -> ClosestPoint:
        """The closest point of the position path (the pose's arc length is the position's)."""
        return self.path.closest(point, s_guess)

    def __repr__(self) -> str:
        return f"PosePath({type(self.path).__name__}, {type(self.orientation).__name__})"


_QUATERNION = ("qx", "qy", "qz", "qw")


def poses_from_csv(file: str | os.PathLike[str], degree: int = 5, smoothing: float = 0.0) -> PosePath:
    """A pose path through measured poses: a CSV with a header naming the columns x, y, z [m] and
    qx, qy, qz, qw (a unit quaternion, scalar qw; any column order, other columns ignored), one
    pose a row. The position is a :class:`SplinePath` of ``degree`` through the points, the
    orientation :class:`KeyOrientations` at the points' arc lengths along it."""
    from scipy.spatial.transform import Rotation

    name = os.fspath(file)
    try:
        with open(name, newline="") as handle:
            rows = list(csv.reader(handle))
    except OSError as e:
        raise InvalidPathError(f"cannot read poses from {name!r}: {e.strerror or e}") from e
    if not rows:
        raise InvalidPathError(f"{name!r} is empty: it needs a header (x, y, z, qx, qy, qz, qw) and a pose a row")
    header = [h.strip().lower() for h in rows[0]]
    wanted = ("x", "y", "z", *_QUATERNION)
    missing = [w for w in wanted if w not in header]
    if missing:
        raise InvalidPathError(
            f"{name!r}'s header {rows[0]} lacks columns {missing}; it must name x, y, z, qx, qy, qz, qw"
        )
    columns = [header.index(w) for w in wanted]
    values = []
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        try:
            values.append([float(row[c]) for c in columns])
        except (ValueError, IndexError) as e:
            raise InvalidPathError(f"{name!r} line {line}: x, y, z, qx, qy, qz, qw must be numbers, got {row}") from e
    data = np.array(values).reshape(-1, 7)
    if not np.all(np.isfinite(data)):
        raise InvalidPathError(f"{name!r} has non-finite numbers")
    norms = np.linalg.norm(data[:, 3:], axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
    if bad.size:
        raise InvalidPathError(
            f"{name!r} line {int(bad[0]) + 2}: the quaternion has norm {norms[bad[0]]:.6g}; give unit quaternions "
            "(qx, qy, qz, qw)"
        )
    path = SplinePath(data[:, :3], degree=degree, smoothing=smoothing)
    chords = np.linalg.norm(np.diff(data[:, :3], axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(chords)]) / np.sum(chords)
    s = np.array([path.arc_length(float(t)) for t in u])
    rotations = Rotation.from_quat(data[:, 3:] / norms[:, None]).as_matrix()
    return PosePath(path, KeyOrientations(s, rotations))
