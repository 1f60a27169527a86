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

from ..exceptions import InvalidParameterError, InvalidPathError
from .base import ClosestPoint, Path, check_s, sampled_starts


def arc_length_derivatives(x: np.ndarray, order: int) -> np.ndarray:
    """R, R', …, R^(order) in arc length from the Taylor coefficients x (3, ≥ order+1) of a curve
    in a regular parameter t.

    With v = |x'(t)| and w = 1/v (both as Taylor series in t, v from v² = x'·x' by the square-root
    recurrence), d/ds = w d/dt, so R^{(k+1)} = w · d/dt R^{(k)}: each order one series derivative
    and one truncated product (a lower-triangular Toeplitz matrix of w); R^{(k)}(s) is the constant
    term. Equivalent to reverting σ(τ) = ∫|x'| dτ and composing, at a fraction of the cost.
    """
    x = np.asarray(x, dtype=float)
    out = np.empty((order + 1, 3))
    out[0] = x[:, 0]
    if order == 0:
        return out
    rows = x[:, : order + 1].tolist()
    for row in rows:
        row.extend([0.0] * (order + 1 - len(row)))
    # x'(t) series (plain floats: for these few coefficients numpy's per-call cost dominates)
    vel = [[(j + 1) * row[j + 1] for j in range(order)] for row in rows]
    vx, vy, vz = vel
    square = [
        sum(vx[j] * vx[m - j] + vy[j] * vy[m - j] + vz[j] * vz[m - j] for j in range(m + 1)) for m in range(order)
    ]
    v = [math.sqrt(square[0])] + [0.0] * (order - 1)
    w = [1.0 / v[0]] + [0.0] * (order - 1)
    for m in range(1, order):  # v² = a: 2 v_0 v_m = a_m - Σ_{j=1}^{m-1} v_j v_{m-j};  v w = 1
        v[m] = (square[m] - sum(v[j] * v[m - j] for j in range(1, m))) / (2.0 * v[0])
        w[m] = -sum(v[j] * w[m - j] for j in range(1, m + 1)) * w[0]
    series = vel
    for k in range(1, order + 1):
        size = order - k + 1  # coefficients of R^(k) still needed
        if k > 1:
            series = [[(j + 1) * c[j + 1] for j in range(size)] for c in series]
        series = [[sum(w[i - j] * c[j] for j in range(i + 1)) for i in range(size)] for c in series]
        out[k] = (series[0][0], series[1][0], series[2][0])
    return out


def _clenshaw(u: float, c: list) -> float:
    """Σ c_k T_k(u) (Clenshaw's recurrence, plain floats)."""
    b1 = b2 = 0.0
    u2 = 2.0 * u
    for ck in reversed(c[1:]):
        b1, b2 = u2 * b1 - b2 + ck, b1
    return u * b1 - b2 + c[0]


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
        if isinstance(panels, bool) or not isinstance(panels, (int, np.integer)) or not 1 <= panels <= 4096:
            raise InvalidPathError(
                f"panels (of the arc-length table) must be a whole number from 1 to 4096, got {panels!r}"
            )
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
                f"x'(t) != 0 on t_range, or split it there"
            )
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
        # x(t) on each panel (Chebyshev series of the three coordinates, and of x', x''): the
        # closest-point search runs on these, the user's curve only polishes the result
        table = np.array([[cheb.chebfit(u, positions[i, :, c], nodes - 1) for c in range(3)] for i in range(panels)])
        first = np.array([[cheb.chebder(table[i, c]) / self._half for c in range(3)] for i in range(panels)])
        second = np.array([[cheb.chebder(first[i, c]) / self._half for c in range(3)] for i in range(panels)])
        pad = np.zeros((panels, 3, nodes))
        pad[:, :, : nodes - 1] = first
        self._x_cheb = np.concatenate([table, pad, np.zeros((panels, 3, nodes))], axis=1)
        self._x_cheb[:, 6:, : nodes - 2] = second
        self._x_cheb = self._x_cheb.transpose(0, 2, 1).copy()  # (panels, nodes, 9): T_k(u) weights
        self._s_list = [c.tolist() for c in self._s_cheb]
        self._speed_list = [c.tolist() for c in self._speed_cheb]
        self._t_list = [c.tolist() for c in self._t_cheb]

    def _panel(self, t: float) -> int:
        i = int((t - self.t_range[0]) / (2 * self._half))
        return min(max(i, 0), self._panels - 1)

    def _panel_u(self, t: float) -> tuple[int, float]:
        i = self._panel(t)
        return i, (t - self._edges[i]) / self._half - 1.0

    def _check_t(self, t) -> float:
        lo, hi = self.t_range
        if (
            isinstance(t, (bool, str, bytes))
            or not isinstance(t, (int, float, np.integer, np.floating))
            or not lo <= float(t) <= hi
        ):
            raise InvalidParameterError(f"t must be a number in t_range [{lo:.6g}, {hi:.6g}], got {t!r}")
        return float(t)

    def arc_length(self, t: float) -> float:
        """s(t), measured from t_min."""
        return self._arc_length(self._check_t(t))

    def speed(self, t: float) -> float:
        """|x'(t)| from the table."""
        return self._speed(self._check_t(t))

    def _arc_length(self, t: float) -> float:
        i, u = self._panel_u(t)
        if hasattr(self, "_s_list"):
            return float(self._cumulative[i]) + _clenshaw(u, self._s_list[i])
        return float(self._cumulative[i] + cheb.chebval(u, self._s_cheb[i]))

    def _speed(self, t: float) -> float:
        i, u = self._panel_u(t)
        if hasattr(self, "_speed_list"):
            return _clenshaw(u, self._speed_list[i])
        return float(cheb.chebval(u, self._speed_cheb[i]))

    def _table_local(self, t: float) -> np.ndarray:
        """x(t), x'(t), x''(t) from the table, shape (3, 3)."""
        i, u = self._panel_u(t)
        nodes = self.NODES
        basis = [1.0, u] + [0.0] * (nodes - 2)
        u2 = 2.0 * u
        for k in range(2, nodes):
            basis[k] = u2 * basis[k - 1] - basis[k - 2]
        return (np.array(basis) @ self._x_cheb[i]).reshape(3, 3)

    def _solve_parameter(self, s: float, i: int, t: float) -> float:
        for _ in range(50):
            step = (self._arc_length(t) - s) / self._speed(t)
            t = min(max(t - step, self.t_range[0]), self.t_range[1])
            if abs(step) < 1e-15 * (1 + abs(t)):
                break
        return t

    def parameter(self, s: float) -> float:
        """t(s): the inverse table, then one Newton step on s(t) - s (ds/dt = |x'(t)|)."""
        lo, hi = self.s_range
        s = check_s(s)
        if not lo - 1e-9 * (1 + hi) <= s <= hi + 1e-9 * (1 + hi):
            raise InvalidParameterError(f"s = {s!r} is outside the path's arc length range [{lo:.6g}, {hi:.6g}] m")
        i = int(np.searchsorted(self._cumulative, s, side="right")) - 1
        i = min(max(i, 0), self._panels - 1)
        u = 2 * (s - self._cumulative[i]) / self._lengths[i] - 1.0
        t = _clenshaw(u, self._t_list[i])
        j, v = self._panel_u(t)
        t -= (float(self._cumulative[j]) + _clenshaw(v, self._s_list[j]) - s) / _clenshaw(v, self._speed_list[j])
        return min(max(t, self.t_range[0]), self.t_range[1])

    # -- the path interface ----------------------------------------------------------------

    def _derivatives(self, s: float, order: int) -> np.ndarray:
        return arc_length_derivatives(self.taylor(self.parameter(s), order), order)

    def _local_in_t(self, t: float, order: int) -> np.ndarray:
        return self._table_local(t)

    def _closest(self, x, s_guess) -> ClosestPoint:
        """Newton on |x(t) - X|² over the table from each start, the best answer polished on the
        curve itself (Newton steps on its exact series until one is below 1e-7: the error it leaves
        is of the order of its square)."""
        t_min, t_max = self.t_range
        if s_guess is not None:
            starts = [self.parameter(min(max(s_guess, self.s_range[0]), self.s_range[1]))]
        else:
            dist = np.linalg.norm(self._sample_x - x, axis=1)
            starts = sampled_starts(dist, self._sample_t, 3).tolist()
        best_t, best_d = None, math.inf
        for start in starts:
            t = self._newton_closest(x, float(start), t_min, t_max, self._local_in_t)
            p = self._table_local(t)[0]
            d = math.sqrt(float((p - x) @ (p - x)))
            if d < best_d:
                best_t, best_d = t, d
        t = best_t
        for _ in range(8):
            c = self.taylor(t, 2)
            diff = c[:, 0] - x
            grad = float(c[:, 1] @ diff)
            curv = float(2.0 * c[:, 2] @ diff + c[:, 1] @ c[:, 1])
            new = min(max(t - grad / curv, t_min), t_max) if curv > 0 else t
            if abs(new - t) <= 1e-7 * (1.0 + abs(t)):  # Newton's next error ~ step²: below rounding
                delta = new - t
                p = c[:, 0] + delta * (c[:, 1] + delta * c[:, 2])
                t = new
                break
            t = new
        else:
            p = self.taylor(t, 0)[:, 0]
        d = p - x
        return ClosestPoint(self._arc_length(t), p, math.sqrt(float(d @ d)))
