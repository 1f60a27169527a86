"""Curves with closed forms: the straight line, the circular helix and the circle.

Their derivatives are written out in plain floats (no per-call numpy overhead beyond the
result array) and their closest points are solved in closed form (line, circle) or by Newton
on the helix angle, never by sampling.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameterError, InvalidPathError
from ._kernels import HELIX, LINE, analytic_closest, helix_closest
from .base import ClosestPoint, Path, check_frame, perpendicular, positive, real, unit, vector

#: the largest radius and |rise| [m] a helix takes: beyond it its points lose more than 1e-10 m
#: to rounding (the centre lies a radius away), use a Line
MAX_SIZE = 1e6
#: the smallest radius [m]
MIN_RADIUS = 1e-6
_TWO_PI = 2.0 * math.pi


class Line(Path):
    """R(s) = point + s d, with d the unit direction; ``length`` bounds s to [0, length]."""

    def __init__(self, point: ArrayLike, direction: ArrayLike, length: float | None = None) -> None:
        self.point = vector(point, "point")
        self.direction = unit(direction, "direction")
        self._p = self.point.tolist()
        self._d = self.direction.tolist()
        if length is not None:
            self.s_range = (0.0, positive(length, "length", " [m]"))
        self.kernel_form = np.array([LINE, *self.s_range, *self._p, *self._d])

    def _derivatives(self, s: float, order: int) -> np.ndarray:
        out = np.zeros((order + 1, 3))
        (px, py, pz), (dx, dy, dz) = self._p, self._d
        out[0] = (px + s * dx, py + s * dy, pz + s * dz)
        if order >= 1:
            out[1] = self._d
        return out

    def _closest(self, x: np.ndarray, s_guess: float | None) -> ClosestPoint:
        # the compiled closed form (s = (X - p)·d clamped to the range, the distance by hypot, no
        # overflow of x²): the one the compiled loops use, so both routes agree to the last bit
        point = np.empty(3)
        s, distance = analytic_closest(self.kernel_form, x, math.nan, point)
        return ClosestPoint(s, point, distance)


class Helix(Path):
    """A circular helix of any placement.

    .. math::  R(s) = c + r\\cos\\theta\\, e_1 + r\\sin\\theta\\, e_2 + h\\theta\\, a,
               \\qquad \\theta = \\omega s,\\ \\omega = 1/\\sqrt{r^2 + h^2},

    with ``center`` c on the axis, unit ``axis`` a, ``radius`` r, ``rise`` h per radian
    (h = pitch / 2π; negative for a left-handed helix), e_1 the unit vector towards the
    start point (``start``, perpendicular to a) and e_2 = a × e_1. Curvature r/(r²+h²),
    torsion h/(r²+h²). ``turns`` bounds s to [0, turns·2π/ω]; default unbounded.

    Derivatives: R^{(k)} = r ω^k (cos(θ + kπ/2) e_1 + sin(θ + kπ/2) e_2) (+ h ω a for k = 1).
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        rise: float = 0.0,
        axis: ArrayLike = (0.0, 0.0, 1.0),
        start: ArrayLike | None = None,
        turns: float | None = None,
    ) -> None:
        radius = positive(radius, "radius", " [m]")
        rise = real(rise, "rise", " [m per radian]")
        if not MIN_RADIUS <= radius <= MAX_SIZE or abs(rise) > MAX_SIZE:
            raise InvalidPathError(
                f"a helix needs {MIN_RADIUS:g} <= radius <= {MAX_SIZE:g} m and |rise| <= "
                f"{MAX_SIZE:g} m (beyond, rounding moves its points; use a Line), got radius "
                f"{radius!r}, rise {rise!r}"
            )
        self.center = vector(center, "center")
        self.axis = unit(axis, "axis")
        e1 = perpendicular(self.axis) if start is None else vector(start, "start")
        e1 = e1 - (e1 @ self.axis) * self.axis
        if np.linalg.norm(e1) < 1e-12:
            raise InvalidPathError("start must not be parallel to the axis")
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = np.cross(self.axis, self.e1)
        self.radius = radius
        self.rise = rise
        self.omega = 1.0 / math.hypot(radius, rise)
        # r ω^k stays finite up to this order (a tiny circle overflows at high orders)
        self.max_order = (
            None
            if self.omega <= 1.0
            else int((math.log(np.finfo(float).max) - math.log(radius)) / math.log(self.omega))
        )
        self._c, self._a = self.center.tolist(), self.axis.tolist()
        self._e1, self._e2 = self.e1.tolist(), self.e2.tolist()
        if turns is not None:
            self.s_range = (0.0, positive(turns, "turns", " (a number of turns > 0)") * _TWO_PI / self.omega)
        #: [m] the arc length of one turn where the curve closes on itself (a circle, unbounded s), else None
        self.period = _TWO_PI / self.omega if rise == 0.0 and turns is None else None
        self.kernel_form = np.array(
            [HELIX, *self.s_range, *self._c, *self._e1, *self._e2, *self._a, radius, rise, self.omega]
        )

    def _order_message(self, order: int) -> str:
        return (
            f"derivatives of a helix of radius {self.radius:g} m overflow past order {self.max_order} "
            f"(r ω^k > 1.8e308), asked for {order}"
        )

    @classmethod
    def from_frenet(
        cls, point: ArrayLike, tangent: ArrayLike, normal: ArrayLike, curvature: float, torsion: float, **kwargs: Any
    ) -> Helix:
        """The helix through ``point`` with the given Frenet frame, κ > 0 and τ, at s = 0."""
        t, n = check_frame(tangent, normal)
        curvature = positive(curvature, "curvature", " [1/m] (a helix has κ > 0)")
        torsion = real(torsion, "torsion", " [1/m]")
        b = np.cross(t, n)
        k2 = math.hypot(curvature, torsion)
        radius, rise = (curvature / k2) / k2, (torsion / k2) / k2
        axis = (torsion * t + curvature * b) / k2
        center = vector(point, "point") + radius * n
        return cls(center, radius, rise, axis=axis, start=-n, **kwargs)

    @property
    def curvature(self) -> float:
        return self.radius * self.omega**2

    @property
    def torsion(self) -> float:
        return self.rise * self.omega**2

    def _derivatives(self, s: float, order: int) -> np.ndarray:
        theta = self.omega * s
        c, si = math.cos(theta), math.sin(theta)
        (e10, e11, e12), (e20, e21, e22) = self._e1, self._e2
        (c0, c1, c2), (a0, a1, a2) = self._c, self._a
        h = self.rise * theta
        scale = self.radius
        a, b = scale * c, scale * si
        rows = [(c0 + h * a0 + a * e10 + b * e20, c1 + h * a1 + a * e11 + b * e21, c2 + h * a2 + a * e12 + b * e22)]
        # (cos, sin)(θ + kπ/2) for k mod 4
        turns = ((c, si), (-si, c), (-c, -si), (si, -c))
        v = self.rise * self.omega
        for k in range(1, order + 1):
            scale *= self.omega
            ck, sk = turns[k & 3]
            a, b = scale * ck, scale * sk
            if k == 1:
                rows.append((v * a0 + a * e10 + b * e20, v * a1 + a * e11 + b * e21, v * a2 + a * e12 + b * e22))
            else:
                rows.append((a * e10 + b * e20, a * e11 + b * e21, a * e12 + b * e22))
        return np.array(rows)

    def _along(self, s: np.ndarray, order: int) -> list[np.ndarray]:
        """R, R', …, R^(order) at many arc lengths at once, each (len(s), 3) (the formula above)."""
        theta = self.omega * s[:, None]
        c, si = np.cos(theta), np.sin(theta)
        out, scale = [], self.radius
        turns = ((c, si), (-si, c), (-c, -si), (si, -c))
        for k in range(order + 1):
            ck, sk = turns[k & 3]
            out.append(scale * (ck * self.e1 + sk * self.e2))
            scale *= self.omega
        out[0] = out[0] + self.center + self.rise * theta * self.axis
        if order >= 1:
            out[1] = out[1] + self.rise * self.omega * self.axis
        return out

    def positions(self, s: ArrayLike) -> np.ndarray:
        s = np.ravel(np.asarray(s, dtype=float))
        if len(s):  # inside s_range, as Path.positions checks each
            self._check_in_range(float(np.min(s)))
            self._check_in_range(float(np.max(s)))
        return self._along(s, 0)[0]

    def distances(self, points: np.ndarray, s_guess: np.ndarray, iterations: int = 30) -> tuple[np.ndarray, np.ndarray]:
        """Vectorized local closest points: Newton on |R(s) - X|² from each guess, for many
        points at once (used for error curves sampled finely). Returns (s, distance)."""
        x = np.asarray(points, dtype=float)
        s = np.asarray(s_guess, dtype=float).copy()
        if (
            x.ndim != 2
            or x.shape[1] != 3
            or s.shape != (len(x),)
            or not (np.all(np.isfinite(x)) and np.all(np.isfinite(s)))
        ):
            raise InvalidParameterError(
                f"distances needs finite points (N, 3) and guesses (N,), got shapes {x.shape} and {s.shape}"
            )
        for _ in range(iterations):
            r, d1, d2 = self._along(s, 2)
            rel = r - x
            grad = np.sum(d1 * rel, axis=1)
            curv = np.sum(d2 * rel, axis=1) + np.sum(d1 * d1, axis=1)
            s = np.clip(s - grad / curv, *self.s_range)
        return s, np.linalg.norm(self.positions(s) - x, axis=1)

    # -- closest point, on the angle θ -----------------------------------------------------

    def _local_coordinates(self, x: np.ndarray) -> tuple[float, float, float]:
        """X - c in (e_1, e_2, a)."""
        x0, x1, x2 = x.tolist()
        c0, c1, c2 = self._c
        r0, r1, r2 = x0 - c0, x1 - c1, x2 - c2
        (e10, e11, e12), (e20, e21, e22), (a0, a1, a2) = self._e1, self._e2, self._a
        return (r0 * e10 + r1 * e11 + r2 * e12, r0 * e20 + r1 * e21 + r2 * e22, r0 * a0 + r1 * a1 + r2 * a2)

    def _closest(self, x: np.ndarray, s_guess: float | None) -> ClosestPoint:
        u, v, z = self._local_coordinates(x)
        w = self.omega
        lo, hi = self.s_range[0] * w, self.s_range[1] * w
        guess = math.nan if s_guess is None else s_guess * w  # tracking, error measurement: from the guess
        theta, f = helix_closest(self.radius, self.rise, u, v, z, guess, lo, hi)
        s = theta / w
        return ClosestPoint(s, self._derivatives(s, 0)[0], math.sqrt(max(f, 0.0)))


class Circle(Helix):
    """A circle: ``center``, ``radius``, plane ``normal`` (right-handed sense), ``start`` direction."""

    def __init__(
        self, center: ArrayLike, radius: float, normal: ArrayLike = (0.0, 0.0, 1.0), start: ArrayLike | None = None
    ) -> None:
        super().__init__(center, radius, 0.0, axis=normal, start=start)
