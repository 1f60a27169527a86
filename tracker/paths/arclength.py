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
from . import _kernels
from .base import ClosestPoint, Path, check_s, sampled_starts

#: at most this many samples check a warm-started closest point (a subset of the table's nodes)
CHECK_SAMPLES = 512
#: the arc-length table's panels are doubled until the last two Chebyshev coefficients of x and
#: |x'| in each are below this share of the curve's size (of the largest speed), up to MAX_PANELS
TAIL_TOLERANCE = 1e-9
MAX_PANELS = 4096
#: x(t) as a piecewise power series: breaks (pieces+1,), origins (pieces,), coefficients
#: (pieces, degree+1, 3) (:mod:`._kernels`)
Pieces = tuple[np.ndarray, np.ndarray, np.ndarray]


def arc_length_derivatives(x: np.ndarray, order: int) -> np.ndarray:
    """R, R', …, R^(order) in arc length from the Taylor coefficients x (3, ≥ order+1) of a curve
    in a regular parameter t.

    With v = |x'(t)| and w = 1/v (both as Taylor series in t, v from v² = x'·x' by the square-root
    recurrence), d/ds = w d/dt, so R^{(k+1)} = w · d/dt R^{(k)}: each order one series derivative
    and one truncated product (a lower-triangular Toeplitz matrix of w); R^{(k)}(s) is the constant
    term. Equivalent to reverting σ(τ) = ∫|x'| dτ and composing, at a fraction of the cost.
    """
    x = np.ascontiguousarray(x, dtype=float)
    if x.shape[1] < order + 1:
        x = np.concatenate([x, np.zeros((3, order + 1 - x.shape[1]))], axis=1)
    out = np.empty((order + 1, 3))
    _kernels.arc_length_rows(x, order, out)
    return out


def power_coefficients(chebyshev: np.ndarray) -> np.ndarray:
    """The power-series coefficients of a Chebyshev series, as many as it has terms.

    numpy's ``cheb2poly`` trims trailing zero coefficients in some releases (2.4 does: a fit of
    x = t on 16 nodes gives 2 power coefficients, not 16), so its output is padded back to the
    input's length."""
    chebyshev = np.asarray(chebyshev, dtype=float)
    power = cheb.cheb2poly(chebyshev)
    out = np.zeros(len(chebyshev))
    out[: len(power)] = power[: len(chebyshev)]
    return out


class ReparameterizedPath(Path):
    """A curve x(t) in a regular parameter t ∈ [t_min, t_max], re-parameterized by arc length.

    Subclasses give ``taylor(t, order)``: the normalized Taylor coefficients of x at t, shape
    (3, order+1); ``_curve``: x(t) as a piecewise power series (breaks, origins, coefficients
    (pieces, degree+1, 3), see :mod:`._kernels`) for the closest-point Newton, or None for one
    interpolated from the arc-length table's nodes, with ``_curve_exact`` telling whether it is the
    curve itself (else the answer is polished on ``_exact_position``); then they call
    ``_build_map()``.
    """

    #: Chebyshev nodes per panel (the speed is interpolated by a degree-15 polynomial)
    NODES = 16
    #: the panels are doubled until each panel's series converges (an analytic curve's do; a
    #: spline's, C^(degree-1) at its knots, need not: it sets its panels by its knots)
    REFINE = False
    #: x(t) as a piecewise power series for closest points (None: from the table's nodes)
    _curve: Pieces | None = None
    _curve_exact = False

    def __init__(self, t_range: tuple[float, float], panels: int = 64) -> None:
        if isinstance(t_range, (str, bytes)):
            raise InvalidPathError(f"t_range must be two finite numbers (t_min, t_max), got {t_range!r}")
        try:
            values = [float(v) for v in t_range]
        except (TypeError, ValueError) as e:
            raise InvalidPathError(f"t_range must be two finite numbers (t_min, t_max), got {t_range!r}") from e
        if len(values) != 2 or not (math.isfinite(values[0]) and math.isfinite(values[1]) and values[1] > values[0]):
            raise InvalidPathError(f"t_range must be two finite numbers with t_min < t_max, got {t_range!r}")
        self.t_range = (values[0], values[1])
        if isinstance(panels, bool) or not isinstance(panels, (int, np.integer)) or not 1 <= panels <= MAX_PANELS:
            raise InvalidPathError(
                f"panels (of the arc-length table) must be a whole number from 1 to {MAX_PANELS}, got {panels!r}"
            )
        self._panels = int(panels)

    def taylor(self, t: float, order: int) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- the arc-length map, built once ----------------------------------------------------

    def _nodes(self, panels: int) -> tuple:
        """x and |x'| at the Chebyshev nodes of ``panels`` equal panels of t_range."""
        t_min, t_max = self.t_range
        nodes = self.NODES
        edges = np.linspace(t_min, t_max, panels + 1)
        half = (t_max - t_min) / panels / 2
        u = np.cos(np.pi * (np.arange(nodes) + 0.5) / nodes)[::-1]  # Chebyshev nodes on [-1, 1]
        t_nodes = (edges[:-1, None] + edges[1:, None]) / 2 + half * u
        positions = np.empty((panels, nodes, 3))
        speeds = np.empty((panels, nodes))
        for i in range(panels):
            for j in range(nodes):
                c = self.taylor(float(t_nodes[i, j]), 1)
                positions[i, j] = c[:, 0]
                speeds[i, j] = math.sqrt(float(c[:, 1] @ c[:, 1]))
        return edges, half, u, t_nodes, positions, speeds

    @staticmethod
    def _resolved(u: np.ndarray, positions: np.ndarray, speeds: np.ndarray) -> bool:
        """Whether every panel's Chebyshev series of x and |x'| has converged: its last two
        coefficients below TAIL_TOLERANCE of the curve's size (of the largest speed)."""
        size = max(float(np.ptp(positions.reshape(-1, 3), axis=0).max()), float(np.abs(positions).max()), 1e-300)
        top = max(float(np.max(speeds)), 1e-300)
        for i in range(positions.shape[0]):
            tail_x = np.abs(cheb.chebfit(u, positions[i], len(u) - 1)[-2:]).max()
            tail_v = np.abs(cheb.chebfit(u, speeds[i], len(u) - 1)[-2:]).max()
            if tail_x > TAIL_TOLERANCE * size or tail_v > TAIL_TOLERANCE * top:
                return False
        return True

    def _build_map(self) -> None:
        # the panels: as many as asked, doubled (REFINE) until every panel's series has converged (a
        # curve of many turns on 64 panels, a turn or more each, gave closest points a turn off)
        panels = self._panels
        edges, half, u, t_nodes, positions, speeds = self._nodes(panels)
        while self.REFINE and panels < MAX_PANELS and not self._resolved(u, positions, speeds):
            panels = min(2 * panels, MAX_PANELS)
            edges, half, u, t_nodes, positions, speeds = self._nodes(panels)
        self._panels, nodes = panels, self.NODES
        self._edges, self._half = edges, half
        self._speed_cheb = np.array([cheb.chebfit(u, speeds[i], nodes - 1) for i in range(panels)])
        # a zero of the speed between nodes: the interpolated speed on a fine grid of each panel
        fine = np.linspace(-1.0, 1.0, 65)
        dense = np.array([cheb.chebval(fine, c) for c in self._speed_cheb])
        top = float(np.max(speeds))
        if not top > 0 or float(np.min(dense)) <= 1e-6 * top or float(np.min(speeds)) <= 1e-6 * top:
            worst = np.unravel_index(int(np.argmin(dense)), dense.shape)
            where = self._edges[worst[0]] + self._half * (fine[worst[1]] + 1)
            raise InvalidPathError(
                f"the curve is not regular: its speed |x'(t)| falls to {max(dense[worst], 0.0):.3g} near t = "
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
        self._sample_x = np.ascontiguousarray(positions.reshape(-1, 3))
        # the longest arc between two samples (the panels' ends included): a sampled distance is
        # within half of it of the true one, the slack of the closest point's search
        s_samples = np.array([self._arc_length(float(t)) for t in self._sample_t])
        self._sample_gap = float(np.max(np.diff(np.concatenate([[0.0], s_samples, [self.s_range[1]]]))))
        stride = max(1, -(-len(self._sample_t) // CHECK_SAMPLES))
        self._check_x = np.ascontiguousarray(self._sample_x[::stride])
        if self._curve is None:
            # x(t) on each panel as a power series in t - (panel centre), from the Chebyshev
            # interpolant of the positions (u = (t - centre)/h: the coefficient of u^k over h^k)
            scale = self._half ** -np.arange(nodes)
            pieces = np.empty((panels, nodes, 3))
            for i in range(panels):
                for c in range(3):
                    pieces[i, :, c] = power_coefficients(cheb.chebfit(u, positions[i, :, c], nodes - 1)) * scale
            self._curve = (self._edges.copy(), 0.5 * (self._edges[:-1] + self._edges[1:]), pieces)

    def _panel(self, t: float) -> int:
        i = int((t - self.t_range[0]) / (2 * self._half))
        return min(max(i, 0), self._panels - 1)

    def _panel_u(self, t: float) -> tuple[int, float]:
        i = self._panel(t)
        return i, (t - self._edges[i]) / self._half - 1.0

    def _check_t(self, t: object) -> float:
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
        return _kernels.arc_length(t, self.t_range[0], self._half, self._cumulative, self._s_cheb)

    def _speed(self, t: float) -> float:
        i, u = self._panel_u(t)
        return _kernels.clenshaw(u, self._speed_cheb[i])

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
        return self._parameter(s)

    def _parameter(self, s: float) -> float:
        t_min, t_max = self.t_range
        return _kernels.parameter(
            s, t_min, t_max, self._half, self._cumulative, self._lengths, self._t_cheb, self._s_cheb, self._speed_cheb
        )

    # -- the path interface ----------------------------------------------------------------

    def _derivatives(self, s: float, order: int) -> np.ndarray:
        return arc_length_derivatives(self.taylor(self.parameter(s), order), order)

    def _exact_position(self, t: float) -> np.ndarray:
        """x(t) on the curve itself (not the table)."""
        return self.taylor(t, 0)[:, 0]

    def _closest(self, x: np.ndarray, s_guess: float | None) -> ClosestPoint:
        """Newton on |x(t) - X|² over the piecewise series of x(t) (:func:`._kernels.newton_closest`):
        from the guess, kept unless a sample of the curve lies nearer to X than the point reached
        (the guess was in another basin); else, and without a guess, from the sampled distance's
        local minima, the nearest answer. Unless that series is the curve itself, the answer is then
        polished on the curve: Newton steps with x(t) exact and x', x'' from the series until one is
        below 1e-7 (the error left is of the order of its square times the series' error)."""
        t_min, t_max = self.t_range
        breaks, origins, pieces = self._pieces()
        point = np.empty(3)
        starts = []
        best: tuple[float, float, np.ndarray] | None = None  # t, distance, x(t)
        if s_guess is not None:
            start = self._parameter(min(max(s_guess, self.s_range[0]), self.s_range[1]))
            t, d = _kernels.newton_closest(breaks, origins, pieces, x, start, t_min, t_max, point)
            best = t, d, point.copy()
            _, nearest = _kernels.nearest_sample(self._check_x, x)
            if nearest < d * (1.0 - 1e-9) - 1e-12:
                starts = self._search_starts(x)
        else:
            starts = self._search_starts(x)
        for start in starts:
            t, d = _kernels.newton_closest(breaks, origins, pieces, x, float(start), t_min, t_max, point)
            if best is None or d < best[1]:  # the first start counts even at d = inf (a point ~1e300 m off)
                best = t, d, point.copy()
        if best is None:  # no guess and no start: sampled_starts always gives one (the nearest sample)
            raise InvalidPathError(f"no closest point found for {x!r} (the curve has no samples)")
        t, best_d, best_p = best
        if not self._curve_exact:
            t, best_p = self._polish(x, t)
            d = best_p - x
            best_d = math.sqrt(float(d @ d))
        return ClosestPoint(self._arc_length(t), best_p, best_d)

    def _pieces(self) -> Pieces:
        """``_curve``: the subclass's, or the table's (:meth:`_build_map` sets it when None)."""
        if self._curve is None:
            raise InvalidPathError(f"{type(self).__name__} has no arc-length table: its __init__ calls _build_map()")
        return self._curve

    def _search_starts(self, x: np.ndarray) -> list:
        return sampled_starts(self._sample_x, self._sample_t, x, 3, True, self._sample_gap)

    def _polish(self, x: np.ndarray, t: float) -> tuple[float, np.ndarray]:
        t_min, t_max = self.t_range
        breaks, origins, pieces = self._pieces()
        point = np.empty(3)
        for _ in range(8):
            t, done = _kernels.polish_step(breaks, origins, pieces, x, t, self._exact_position(t), t_min, t_max, point)
            if done:
                return t, point
        return t, self._exact_position(t)
