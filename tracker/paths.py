"""Desired paths R(s), parameterized by arc length s.

Every path gives ``derivatives(s, order)`` → array (order+1, 3) holding
R, dR/ds, …, d^order R/ds^order at s, and ``closest(point)`` → :class:`ClosestPoint`,
the point of the path nearest to a given point (the paper's tracking error is its distance).
``s_range`` is the interval of valid arc lengths (possibly infinite).

How the special cases of the Frenet-Serret description are handled: the speed-ratio
solve (:mod:`tracker.ratios`) matches the derivatives R^{(k)}(s) themselves, never T, N,
B, κ or τ individually. Those derivatives are polynomials in κ, τ and their arc-length
derivatives (Frenet-Serret recursion below), with no division by κ. So a straight line
(κ ≡ 0, N undefined: any normal gives the same derivatives) and an inflection point
(κ = 0 with κ' ≠ 0: the normal is the limit normal the user gives) need no special case;
the paper's equations (14)-(16) and its inflection-point equation are what the general
equations reduce to there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import jets
from .exceptions import InvalidPathError

_UNIT_TOL = 1e-6
_QUARTER_TURNS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]] * 16)  # (cos, sin)(kπ/2), k < 64


@dataclass(frozen=True)
class ClosestPoint:
    """Nearest point of a path: its arc length ``s``, position ``point`` and ``distance`` [m]."""

    s: float
    point: np.ndarray
    distance: float


def _vector(v, name: str) -> np.ndarray:
    try:
        arr = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError) as e:
        raise InvalidPathError(f"{name} must be 3 numbers, got {v!r}") from e
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InvalidPathError(f"{name} must be 3 finite numbers, got {v!r}")
    return arr


def _unit(v, name: str) -> np.ndarray:
    arr = _vector(v, name)
    norm = np.linalg.norm(arr)
    if norm < 1e-12:
        raise InvalidPathError(f"{name} must be a non-zero vector, got {v!r}")
    return arr / norm


def _perpendicular(v: np.ndarray) -> np.ndarray:
    trial = np.eye(3)[np.argmin(np.abs(v))]
    w = np.cross(v, trial)
    return w / np.linalg.norm(w)


class Path:
    """Base class: subclasses provide ``derivatives`` and ``closest``; ``s_range`` is (-inf, inf)."""

    s_range: tuple[float, float] = (-np.inf, np.inf)

    def derivatives(self, s: float, order: int) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def closest(self, point, s_guess: float | None = None) -> ClosestPoint:  # pragma: no cover
        raise NotImplementedError

    def position(self, s: float) -> np.ndarray:
        return self.derivatives(s, 0)[0]

    def positions(self, s) -> np.ndarray:
        """R at each arc length of an array, shape (len, 3)."""
        return np.array([self.position(float(v)) for v in np.ravel(s)])

    def frenet(self, s: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Unit tangent T, principal normal N (zero where κ = 0) and curvature κ at s."""
        d = self.derivatives(s, 2)
        tangent = d[1] / np.linalg.norm(d[1])
        kappa = float(np.linalg.norm(d[2]))
        normal = d[2] / kappa if kappa > 1e-12 else np.zeros(3)
        return tangent, normal, kappa

    def _newton_closest(self, point: np.ndarray, s: float, lo: float, hi: float) -> float:
        """Polish a closest-point estimate: minimize |R(s) - X|² by Newton, kept inside [lo, hi]."""
        for _ in range(50):
            d = self.derivatives(s, 2)
            diff = d[0] - point
            grad = d[1] @ diff
            curv = d[2] @ diff + d[1] @ d[1]
            step = -grad / curv if curv > 1e-12 else -grad
            s_new = float(np.clip(s + step, lo, hi))
            if abs(s_new - s) <= 1e-15 * (1.0 + abs(s)):
                return s_new
            s = s_new
        return s

    def _closest_by_search(self, point, lo: float, hi: float, samples: int = 400) -> ClosestPoint:
        point = _vector(point, "point")
        grid = np.linspace(lo, hi, samples)
        dist = np.linalg.norm(self.positions(grid) - point, axis=1)
        # every sampled local minimum is a candidate (a coarse grid can rank them wrongly)
        inner = np.flatnonzero((dist[1:-1] <= dist[:-2]) & (dist[1:-1] <= dist[2:])) + 1
        candidates = np.concatenate([inner, [0, samples - 1]])
        candidates = candidates[np.argsort(dist[candidates])][:6]
        best = None
        for i in candidates:
            s = self._newton_closest(point, float(grid[i]), lo, hi)
            p = self.position(s)
            d = float(np.linalg.norm(p - point))
            if best is None or d < best.distance:
                best = ClosestPoint(s, p, d)
        return best


class Line(Path):
    """R(s) = point + s d, with d the unit direction; ``length`` bounds s to [0, length]."""

    def __init__(self, point, direction, length: float | None = None):
        self.point = _vector(point, "point")
        self.direction = _unit(direction, "direction")
        if length is not None:
            if not length > 0:
                raise InvalidPathError(f"length must be > 0 [m], got {length!r}")
            self.s_range = (0.0, float(length))

    def derivatives(self, s: float, order: int) -> np.ndarray:
        out = np.zeros((order + 1, 3))
        out[0] = self.point + s * self.direction
        if order >= 1:
            out[1] = self.direction
        return out

    def closest(self, point, s_guess=None) -> ClosestPoint:
        x = _vector(point, "point")
        s = float(np.clip((x - self.point) @ self.direction, *self.s_range))
        p = self.position(s)
        return ClosestPoint(s, p, float(np.linalg.norm(p - x)))


class Helix(Path):
    """A circular helix of any placement.

    .. math::  R(s) = c + r\\cos\\theta\\, e_1 + r\\sin\\theta\\, e_2 + h\\theta\\, a,
               \\qquad \\theta = \\omega s + \\theta_0,\\ \\omega = 1/\\sqrt{r^2 + h^2},

    with ``center`` c on the axis, unit ``axis`` a, ``radius`` r, ``rise`` h per radian
    (h = pitch / 2π; negative for a left-handed helix), e_1 the unit vector towards the
    start point (``start``, perpendicular to a) and e_2 = a × e_1. Curvature r/(r²+h²),
    torsion h/(r²+h²). ``turns`` bounds s to [0, turns·2π/ω]; default unbounded.
    """

    def __init__(self, center, radius: float, rise: float = 0.0, axis=(0.0, 0.0, 1.0), start=None,
                 turns: float | None = None):
        if not radius > 0:
            raise InvalidPathError(f"radius must be > 0 [m], got {radius!r}")
        self.center = _vector(center, "center")
        self.axis = _unit(axis, "axis")
        e1 = _perpendicular(self.axis) if start is None else _vector(start, "start")
        e1 = e1 - (e1 @ self.axis) * self.axis
        if np.linalg.norm(e1) < 1e-12:
            raise InvalidPathError("start must not be parallel to the axis")
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = np.cross(self.axis, self.e1)
        self._plane = np.stack([self.e1, self.e2])
        self.radius = float(radius)
        self.rise = float(rise)
        self.omega = 1.0 / np.hypot(self.radius, self.rise)
        self._scales = self.radius * self.omega ** np.arange(len(_QUARTER_TURNS))  # r ω^k
        if turns is not None:
            self.s_range = (0.0, float(turns) * 2 * np.pi / self.omega)

    @classmethod
    def from_frenet(cls, point, tangent, normal, curvature: float, torsion: float, **kwargs) -> "Helix":
        """The helix through ``point`` with the given Frenet frame, κ > 0 and τ, at s = 0."""
        t, n = _check_frame(tangent, normal)
        if not curvature > 0:
            raise InvalidPathError(f"a helix has curvature > 0, got {curvature!r}")
        b = np.cross(t, n)
        k2 = curvature**2 + torsion**2
        radius, rise = curvature / k2, torsion / k2
        axis = (torsion * t + curvature * b) / np.sqrt(k2)
        center = _vector(point, "point") + radius * n
        return cls(center, radius, rise, axis=axis, start=-n, **kwargs)

    @property
    def curvature(self) -> float:
        return self.radius * self.omega**2

    @property
    def torsion(self) -> float:
        return self.rise * self.omega**2

    def derivatives(self, s: float, order: int) -> np.ndarray:
        theta = self.omega * s
        quarter = _QUARTER_TURNS[: order + 1]  # (cos, sin)(k π/2), k = 0..order
        c, si = math.cos(theta), math.sin(theta)
        # (cos, sin)(θ + kπ/2) = rotation of (cos θ, sin θ) by k quarter turns
        rotated = quarter @ np.array([[c, si], [-si, c]])
        out = self._scales[: order + 1, None] * (rotated @ self._plane)
        out[0] += self.center + self.rise * theta * self.axis
        if order >= 1:
            out[1] += self.rise * self.omega * self.axis
        return out

    def positions(self, s) -> np.ndarray:
        theta = self.omega * np.ravel(np.asarray(s, dtype=float))[:, None]
        return (self.center + self.radius * (np.cos(theta) * self.e1 + np.sin(theta) * self.e2)
                + self.rise * theta * self.axis)

    def distances(self, points: np.ndarray, s_guess: np.ndarray, iterations: int = 30) -> tuple[np.ndarray, np.ndarray]:
        """Vectorized local closest points: Newton on |R(s) - X|² from each guess, for many
        points at once (used for error curves sampled finely). Returns (s, distance)."""
        x = np.asarray(points, dtype=float)
        s = np.asarray(s_guess, dtype=float).copy()
        for _ in range(iterations):
            theta = self.omega * s[:, None]
            rel = self.center + self.radius * (np.cos(theta) * self.e1 + np.sin(theta) * self.e2) \
                + self.rise * theta * self.axis - x
            d1 = self.omega * (self.radius * (-np.sin(theta) * self.e1 + np.cos(theta) * self.e2) + self.rise * self.axis)
            d2 = -self.omega**2 * self.radius * (np.cos(theta) * self.e1 + np.sin(theta) * self.e2)
            grad = np.sum(d1 * rel, axis=1)
            curv = np.sum(d2 * rel, axis=1) + np.sum(d1 * d1, axis=1)
            s = np.clip(s - grad / curv, *self.s_range)
        return s, np.linalg.norm(self.positions(s) - x, axis=1)

    def closest(self, point, s_guess=None) -> ClosestPoint:
        x = _vector(point, "point")
        lo, hi = self.s_range
        if s_guess is not None:  # a local answer near a good guess (tracking, error measurement)
            s = self._newton_closest(x, float(np.clip(s_guess, lo, hi)), lo, hi)
            p = self.position(s)
            return ClosestPoint(s, p, float(np.linalg.norm(p - x)))
        if self.rise == 0.0:  # a circle: the nearest angle, by projection
            rel = x - self.center
            theta = np.arctan2(rel @ self.e2, rel @ self.e1)
            period = 2 * np.pi / self.omega
            s = theta / self.omega
            ref = s_guess if s_guess is not None else (lo if np.isfinite(lo) else 0.0)
            s += period * np.round((ref - s) / period)
            s = float(np.clip(s, lo, hi))
            return self._closest_by_search(x, max(lo, s - 0.1 * period), min(hi, s + 0.1 * period), 21)
        height = (x - self.center) @ self.axis
        theta_mid = height / self.rise
        turn = 2 * np.pi / self.omega
        s_mid = theta_mid / self.omega
        window_lo = max(lo, s_mid - 1.5 * turn)
        window_hi = min(hi, s_mid + 1.5 * turn)
        if window_lo > window_hi:  # the point is past an end of a bounded helix
            window_lo = window_hi = lo if s_mid < lo else hi
            window_hi = window_lo + 1e-12
        return self._closest_by_search(x, window_lo, window_hi, 200)


class Circle(Helix):
    """A circle: ``center``, ``radius``, plane ``normal`` (right-handed sense), ``start`` direction."""

    def __init__(self, center, radius: float, normal=(0.0, 0.0, 1.0), start=None):
        super().__init__(center, radius, 0.0, axis=normal, start=start)


def _check_frame(tangent, normal) -> tuple[np.ndarray, np.ndarray]:
    t = _vector(tangent, "tangent")
    n = _vector(normal, "normal")
    if abs(np.linalg.norm(t) - 1) > _UNIT_TOL or abs(np.linalg.norm(n) - 1) > _UNIT_TOL or abs(t @ n) > _UNIT_TOL:
        raise InvalidPathError(
            f"tangent and normal must be orthonormal (unit length, T·N = 0, tolerance {_UNIT_TOL}); got "
            f"|T| = {np.linalg.norm(t):.6g}, |N| = {np.linalg.norm(n):.6g}, T·N = {t @ n:.3g}")
    return t / np.linalg.norm(t), n / np.linalg.norm(n)


def frenet_derivatives(tangent, normal, curvature, torsion, order: int) -> np.ndarray:
    """R^{(k)}(0), k = 1..order, shape (order, 3), from the Frenet-Serret formulas (eq. 1).

    Writing R^{(k)} = α T + β N + γ B with α, β, γ functions of s, differentiation gives
    α ← α' − κβ, β ← β' + κα − τγ, γ ← γ' + τβ, starting from R' = T (α = 1). κ(s) and
    τ(s) are the Taylor series of the given derivatives, so the recursion is exact at s = 0.
    """
    t, n = _check_frame(tangent, normal)
    b = np.cross(t, n)
    size = order + 1
    fact = jets.factorials(size)

    def series(values) -> np.ndarray:
        out = np.zeros(size)
        vals = np.atleast_1d(np.asarray(values, dtype=float))[:size]
        out[: len(vals)] = vals / fact[: len(vals)]
        return out

    kappa, tau = series(curvature), series(torsion)
    alpha, beta, gamma = np.zeros(size), np.zeros(size), np.zeros(size)
    alpha[0] = 1.0
    out = np.zeros((order, 3))
    for k in range(order):
        out[k] = alpha[0] * t + beta[0] * n + gamma[0] * b
        alpha, beta, gamma = (
            jets.derivative(alpha) - jets.mul(kappa, beta),
            jets.derivative(beta) + jets.mul(kappa, alpha) - jets.mul(tau, gamma),
            jets.derivative(gamma) + jets.mul(tau, beta),
        )
    return out


class FrenetPath(Path):
    """The paper's local description at P: point, unit tangent T, principal normal N,
    ``curvature = [κ, κ', κ'', …]`` and ``torsion = [τ, τ', …]`` (arc-length derivatives at
    s = 0; missing ones are zero).

    The derivatives at s = 0 are exact (Frenet-Serret recursion, :func:`frenet_derivatives`).
    Away from s = 0 the curve is its Taylor polynomial of degree ``degree`` (default 24),
    accurate well inside the radius of convergence (about 1/κ). ``normal`` may be omitted for
    a straight line (all curvature zero), where any normal gives the same derivatives.
    """

    def __init__(self, point, tangent, normal=None, curvature=(0.0,), torsion=(0.0,), degree: int = 24):
        self.point = _vector(point, "point")
        kappa = np.atleast_1d(np.asarray(curvature, dtype=float))
        tau = np.atleast_1d(np.asarray(torsion, dtype=float))
        if not (np.all(np.isfinite(kappa)) and np.all(np.isfinite(tau))):
            raise InvalidPathError("curvature and torsion derivatives must be finite")
        if normal is None:
            if np.any(kappa != 0):
                raise InvalidPathError("normal is required when the curvature is not identically zero "
                                       "(at an inflection point give the limit normal)")
            t = _unit(tangent, "tangent")
            normal = _perpendicular(t)
            tangent = t
        self.tangent, self.normal = _check_frame(tangent, normal)
        self.curvature, self.torsion = kappa, tau
        self.degree = int(degree)
        self._taylor = np.vstack([self.point, frenet_derivatives(self.tangent, self.normal, kappa, tau, self.degree)])
        self._taylor /= jets.factorials(self.degree + 1)[:, None]
        self.s_range = (-self._radius(), self._radius())

    def _radius(self) -> float:
        scale = max(np.max(np.abs(self.curvature)), np.max(np.abs(self.torsion)), 1e-9)
        return 1.0 / scale

    def derivatives(self, s: float, order: int) -> np.ndarray:
        if s == 0.0:
            out = np.zeros((order + 1, 3))
            out[0] = self.point
            out[1:] = frenet_derivatives(self.tangent, self.normal, self.curvature, self.torsion, order)
            return out
        coeffs = self._taylor
        out = np.zeros((order + 1, 3))
        powers = s ** np.arange(self.degree + 1)
        for k in range(min(order, self.degree) + 1):
            # d^k/ds^k of Σ c_j s^j = Σ_j c_j j!/(j-k)! s^(j-k)
            j = np.arange(k, self.degree + 1)
            fall = jets.factorials(self.degree + 1)[j] / jets.factorials(self.degree + 1)[j - k]
            out[k] = (fall * powers[j - k]) @ coeffs[j]
        return out

    def closest(self, point, s_guess=None) -> ClosestPoint:
        x = _vector(point, "point")
        lo, hi = self.s_range
        s = self._newton_closest(x, 0.0 if s_guess is None else float(s_guess), lo, hi)
        p = self.position(s)
        return ClosestPoint(s, p, float(np.linalg.norm(p - x)))


def arc_length_derivatives(x: np.ndarray, order: int) -> np.ndarray:
    """R, R', …, R^(order) in arc length from the Taylor coefficients x (3, order+2) of a curve
    in a regular parameter τ: σ(τ) = ∫|x'| dτ is reversed to τ(σ) and composed, R(σ) = x(τ(σ))."""
    velocity = jets.derivative(x)
    speed = jets.power(np.sum(jets.mul(velocity, velocity), axis=0), 0.5)
    sigma = jets.integral(speed)[: order + 1]  # σ(τ), σ_0 = 0
    coeffs = jets.compose(x[:, : order + 1], jets.reverse(sigma))  # (3, order+1) in σ
    coeffs[:, 0] = x[:, 0]
    return (coeffs * jets.factorials(order + 1)).T


class ReparameterizedPath(Path):
    """A curve x(t) in a regular parameter t ∈ [t_min, t_max], re-parameterized by arc length.

    Subclasses give ``taylor(t, order)``: the normalized Taylor coefficients of x at t, shape
    (3, order+1). Arc length is measured from t_min by Gauss-Legendre quadrature of |x'(t)|;
    the derivatives in arc length come by series reversion: σ(τ) = ∫|x'| dτ is inverted to
    τ(σ), and R(s0 + σ) = x(t0 + τ(σ)).
    """

    _NODES, _WEIGHTS = np.polynomial.legendre.leggauss(10)

    def __init__(self, t_range: tuple[float, float], panels: int = 256):
        t_min, t_max = (float(v) for v in t_range)
        if not (np.isfinite(t_min) and np.isfinite(t_max) and t_max > t_min):
            raise InvalidPathError(f"t_range must be two finite numbers with t_min < t_max, got {t_range!r}")
        self.t_range = (t_min, t_max)
        self._PANELS = int(panels)
        self._edges = np.linspace(t_min, t_max, self._PANELS + 1)
        lengths = [self._arc(a, b) for a, b in zip(self._edges[:-1], self._edges[1:])]
        self._cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
        self.s_range = (0.0, float(self._cumulative[-1]))

    def taylor(self, t: float, order: int) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _speed(self, t: float) -> float:
        return float(np.linalg.norm(self.taylor(t, 1)[:, 1]))

    def _arc(self, a: float, b: float) -> float:
        mid, half = (a + b) / 2, (b - a) / 2
        return half * sum(w * self._speed(mid + half * x) for x, w in zip(self._NODES, self._WEIGHTS))

    def arc_length(self, t: float) -> float:
        """s(t), measured from t_min."""
        i = int(np.clip(np.searchsorted(self._edges, t) - 1, 0, self._PANELS - 1))
        return float(self._cumulative[i] + self._arc(self._edges[i], t))

    def parameter(self, s: float) -> float:
        """t(s): the table brackets it, Newton on ds/dt = |x'(t)| polishes it."""
        i = int(np.clip(np.searchsorted(self._cumulative, s) - 1, 0, self._PANELS - 1))
        a, b = self._edges[i], self._edges[i + 1]
        span = self._cumulative[i + 1] - self._cumulative[i]
        t = a + (b - a) * (s - self._cumulative[i]) / span if span > 0 else a
        for _ in range(30):
            step = (self.arc_length(t) - s) / self._speed(t)
            t -= step
            if abs(step) < 1e-15 * (1 + abs(t)):
                break
        return float(t)

    def derivatives(self, s: float, order: int) -> np.ndarray:
        return arc_length_derivatives(self.taylor(self.parameter(s), order + 1), order)

    def closest(self, point, s_guess=None) -> ClosestPoint:
        x = _vector(point, "point")
        t_min, t_max = self.t_range
        if s_guess is not None:
            t = self.parameter(float(np.clip(s_guess, *self.s_range)))
        else:
            grid = np.linspace(t_min, t_max, 4 * self._PANELS + 1)
            pts = np.array([self.taylor(t, 0)[:, 0] for t in grid])
            t = float(grid[int(np.argmin(np.linalg.norm(pts - x, axis=1)))])
        for _ in range(50):
            c = self.taylor(t, 2)
            diff = c[:, 0] - x
            grad = c[:, 1] @ diff
            curv = 2 * c[:, 2] @ diff + c[:, 1] @ c[:, 1]
            t_new = float(np.clip(t - grad / curv if curv > 1e-12 else t - grad, t_min, t_max))
            if abs(t_new - t) < 1e-15 * (1 + abs(t)):
                t = t_new
                break
            t = t_new
        p = self.taylor(t, 0)[:, 0]
        return ClosestPoint(self.arc_length(t), p, float(np.linalg.norm(p - x)))


class ParametricPath(ReparameterizedPath):
    """A user's curve x(t) in any regular parameter t ∈ [t_min, t_max].

    ``function(t)`` returns 3 coordinates and must be written with Python arithmetic and numpy
    functions (``np.sin``, ``np.cos``, ``np.exp``, ``np.sqrt``, ...): it is evaluated on a
    :class:`tracker.jets.Jet` to get its Taylor coefficients in t, of any order; arc length
    comes by series reversion (:class:`ReparameterizedPath`), so it need not be given.
    """

    def __init__(self, function: Callable, t_range: tuple[float, float]):
        self.function = function
        super().__init__(t_range)

    def taylor(self, t: float, order: int) -> np.ndarray:
        """Normalized Taylor coefficients of x at t, shape (3, order+1)."""
        value = self.function(jets.Jet.variable(float(t), order))
        try:
            rows = [v.c if isinstance(v, jets.Jet) else np.r_[float(v), np.zeros(order)] for v in value]
        except TypeError as e:
            raise InvalidPathError("the path function must return 3 coordinates") from e
        if len(rows) != 3:
            raise InvalidPathError(f"the path function must return 3 coordinates, got {len(rows)}")
        return np.array(rows)
