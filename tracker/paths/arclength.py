"""Curves in a parameter other than arc length, re-parameterized by arc length once.

A curve x(t), t ∈ [t_min, t_max], has arc length s(t) = ∫ |x'(t)| dt from t_min. The map is
built once: on each of ``panels`` equal panels in t the speed |x'| is interpolated at Chebyshev
nodes and integrated exactly (a Chebyshev series of s(t)); the inverse t(s) is tabled the same way
(Chebyshev series in s on each panel of s). A call then costs two short Chebyshev sums and one
Newton polish, no quadrature.

The derivatives in arc length come by series reversion: from the Taylor coefficients of x at
t_0, σ(τ) = ∫_0^τ |x'(t_0 + u)| du is inverted to τ(σ) and composed, R(s_0 + σ) = x(t_0 + τ(σ))
(:func:`arc_length_derivatives`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import chebyshev as cheb

from .. import jets
from ..exceptions import InvalidParameterError, InvalidPathError
from .base import ClosestPoint, Path, sampled_starts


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
    (3, order+1), and call ``_build_map()`` once x is ready.
    """

    #: Chebyshev nodes per panel (the speed is interpolated by a degree-15 polynomial)
    NODES = 16

    def __init__(self, t_range, panels: int = 64):
        if isinstance(t_range, (str, bytes)):
            raise InvalidPathError(f"t_range must be two finite numbers (t_min, t_max), got {t_range!r}")
        try:
            values = [float(v) for v in t_range]
        except (TypeError, ValueError) as e:
            raise InvalidPathError(f"t_range must be two finite numbers (t_min, t_max), got {t_range!r}") from e
        if len(values) != 2 or not (math.isfinite(values[0]) and math.isfinite(values[1]) and values[1] > values[0]):
            raise InvalidPathError(f"t_range must be two finite numbers with t_min < t_max, got {t_range!r}")
        self.t_range = (values[0], values[1])
        self._panels = int(panels)

    def taylor(self, t: float, order: int) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- the arc-length map, built once ----------------------------------------------------

    def _build_map(self) -> None:
        t_min, t_max = self.t_range
        panels, nodes = self._panels, self.NODES
        self._edges = np.linspace(t_min, t_max, panels + 1)
        self._half = (t_max - t_min) / panels / 2
        u = np.cos(np.pi * (np.arange(nodes) + 0.5) / nodes)[::-1]  # Chebyshev nodes on [-1, 1]
        t_nodes = (self._edges[:-1, None] + self._edges[1:, None]) / 2 + self._half * u
        positions = np.empty((panels, nodes, 3))
        speeds = np.empty((panels, nodes))
        for i in range(panels):
            for j in range(nodes):
                c = self.taylor(float(t_nodes[i, j]), 1)
                positions[i, j] = c[:, 0]
                speeds[i, j] = math.sqrt(float(c[:, 1] @ c[:, 1]))
        self._speed_cheb = np.array([cheb.chebfit(u, speeds[i], nodes - 1) for i in range(panels)])
        # a zero of the speed between nodes: the interpolated speed on a fine grid of each panel
        fine = np.linspace(-1.0, 1.0, 65)
        dense = np.array([cheb.chebval(fine, c) for c in self._speed_cheb])
        top = float(np.max(speeds))
        if not top > 0 or float(np.min(dense)) <= 1e-6 * top or float(np.min(speeds)) <= 1e-6 * top:
            i, j = np.unravel_index(int(np.argmin(dense)), dense.shape)
            where = self._edges[i] + self._half * (fine[j] + 1)
            raise InvalidPathError(
                f"the curve is not regular: its speed |x'(t)| falls to {max(dense[i, j], 0.0):.3g} near t = "
                f"{where:.6g} (largest {top:.3g}); a zero-speed point has no tangent. Give a curve with "
                f"x'(t) != 0 on t_range, or split it there")
        # s(t) on each panel: the speed's Chebyshev series, integrated (ds = |x'| dt = |x'| h du)
        self._s_cheb = np.array([cheb.chebint(c, lbnd=-1) * self._half for c in self._speed_cheb])
        lengths = np.array([cheb.chebval(1.0, c) for c in self._s_cheb])
        self._cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
        self.s_range = (0.0, float(self._cumulative[-1]))
        # t(s) on the same panels, tabled at Chebyshev nodes in s
        inverse = np.empty((panels, nodes))
        for i in range(panels):
            s_nodes = self._cumulative[i] + (u + 1) / 2 * lengths[i]
            for j, s in enumerate(s_nodes):
                inverse[i, j] = self._solve_parameter(float(s), i, float(t_nodes[i, j]))
        self._t_cheb = np.array([cheb.chebfit(u, inverse[i], nodes - 1) for i in range(panels)])
        self._lengths = lengths
        self._sample_t = t_nodes.ravel()
        self._sample_x = positions.reshape(-1, 3)

    def _panel(self, t: float) -> int:
        i = int((t - self.t_range[0]) / (2 * self._half))
        return min(max(i, 0), self._panels - 1)

    def _panel_u(self, t: float) -> tuple[int, float]:
        i = self._panel(t)
        return i, (t - self._edges[i]) / self._half - 1.0

    def arc_length(self, t: float) -> float:
        """s(t), measured from t_min."""
        i, u = self._panel_u(float(t))
        return float(self._cumulative[i] + cheb.chebval(u, self._s_cheb[i]))

    def speed(self, t: float) -> float:
        """|x'(t)| from the table."""
        i, u = self._panel_u(float(t))
        return float(cheb.chebval(u, self._speed_cheb[i]))

    def _solve_parameter(self, s: float, i: int, t: float) -> float:
        for _ in range(50):
            step = (self.arc_length(t) - s) / self.speed(t)
            t -= step
            if abs(step) < 1e-15 * (1 + abs(t)):
                break
        return t

    def parameter(self, s: float) -> float:
        """t(s): the inverse table, then one Newton step on s(t) - s (ds/dt = |x'(t)|)."""
        lo, hi = self.s_range
        s = float(s)
        if not lo - 1e-9 * (1 + hi) <= s <= hi + 1e-9 * (1 + hi):
            raise InvalidParameterError(f"s = {s!r} is outside the path's arc length range [{lo:.6g}, {hi:.6g}] m")
        i = int(np.searchsorted(self._cumulative, s, side="right")) - 1
        i = min(max(i, 0), self._panels - 1)
        u = 2 * (s - self._cumulative[i]) / self._lengths[i] - 1.0
        t = float(cheb.chebval(u, self._t_cheb[i]))
        j, v = self._panel_u(t)
        t -= (self._cumulative[j] + cheb.chebval(v, self._s_cheb[j]) - s) / cheb.chebval(v, self._speed_cheb[j])
        return min(max(t, self.t_range[0]), self.t_range[1])

    # -- the path interface ----------------------------------------------------------------

    def _derivatives(self, s: float, order: int) -> np.ndarray:
        return arc_length_derivatives(self.taylor(self.parameter(s), order + 1), order)

    def _local_in_t(self, t: float, order: int) -> np.ndarray:
        c = self.taylor(t, 2)
        return np.array([c[:, 0], c[:, 1], 2.0 * c[:, 2]])

    def _closest(self, x, s_guess) -> ClosestPoint:
        t_min, t_max = self.t_range
        if s_guess is not None:
            starts = [self.parameter(min(max(s_guess, self.s_range[0]), self.s_range[1]))]
        else:
            dist = np.linalg.norm(self._sample_x - x, axis=1)
            starts = sampled_starts(dist, self._sample_t, 3).tolist() + [t_min, t_max]
        best = None
        for start in starts:
            t = self._newton_closest(x, float(start), t_min, t_max, self._local_in_t)
            p = self.taylor(t, 0)[:, 0]
            d = p - x
            near = ClosestPoint(self.arc_length(t), p, math.sqrt(float(d @ d)))
            if best is None or near.distance < best.distance:
                best = near
        return best
