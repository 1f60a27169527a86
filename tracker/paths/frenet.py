"""Curves given by their curvature κ(s) and torsion τ(s): the Frenet-Serret description.

.. math::  T' = κ N,\\qquad N' = -κ T + τ B,\\qquad B' = -τ N,\\qquad R' = T.

The curve is integrated by a Taylor integrator on these equations: at each knot s_i the series
of T, N, B (and R) follow coefficient by coefficient from the series of κ and τ,

.. math::  (k+1) T_{k+1} = \\sum_j κ_j N_{k-j},\\quad (k+1) N_{k+1} = \\sum_j (τ_j B_{k-j} - κ_j T_{k-j}),
           \\quad (k+1) B_{k+1} = -\\sum_j τ_j N_{k-j},\\quad (k+1) R_{k+1} = T_k,

the step to the next knot is the one where the last kept terms fall below 1e-16, and knots are
added on demand in either direction, so the curve has any length. The derivatives at any s come
from the Frenet-Serret recursion (:func:`frenet_derivatives`) with the frame at s and the local
derivatives of κ and τ.

Special cases: the recursion matches R^{(k)} themselves, polynomials in κ, τ and their
derivatives with no division by κ, so a straight line (κ ≡ 0, any normal gives the same
derivatives) and an inflection point (κ = 0, κ' ≠ 0: the normal given is the limit normal) need
no special case; the paper's equations (14)-(16) are what the general recursion reduces to.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_order
from ..exceptions import InvalidParameterError, InvalidPathError
from . import _kernels
from .base import ClosestPoint, Path, check_frame, perpendicular, sampled_starts, unit, vector
from .userfunc import check_follows_jet, jet_values

#: a curvature or torsion law: κ, [κ, κ′, …] at s = 0, or a function of s written with numpy
#: functions (differentiated on a Taylor jet)
Derivatives = float | Sequence[float] | np.ndarray
Law = Derivatives | Callable[[Any], Any]
#: the largest |κ|, |τ| and their derivatives a FrenetPath takes [1/m]: beyond, the step of the
#: integrator (about 1/κ) is below the rounding of the arc length
MAX_CURVATURE = 1e6
#: [m] of an unbounded FrenetPath integrated at once, each way from s = 0 (a closest-point search
#: without a guess covers what is integrated: this, and any arc length asked for since) ...
INITIAL_EXTENT = 5.0
#: ... or this many knots each way, if fewer: a curve of curvature 1e4 /m steps ~1e-4 m, and would
#: otherwise integrate 20,000 knots (18 s) towards arc lengths nobody asked for
INITIAL_KNOTS = 256
#: an arc length is refused at once (not after MAX_KNOTS knots) when it lies farther than this many
#: times the recent steps could reach with the knots left
REACH_FACTOR = 1.5
#: the most knots a FrenetPath integrates (~2.4 kB each at degree 24; a few km of a curve of
#: curvature ~1/m): beyond, an arc length is refused rather than integrated for ever
MAX_KNOTS = 20_000
#: [m] the longest step of the integrator
MAX_STEP = 4.0
#: samples of the curve per knot, for the closest-point search and for checking a warm start
SAMPLES_PER_KNOT = 8
#: κ(s), τ(s) given as functions: their Taylor coefficients up to this many come from the knots'
#: series (shifted), checked against jets at the ends of each knot's piece; more take a jet at s
LAW_SIZE = 5


def _series(values: Sequence[float], size: int) -> list:
    """Derivatives [f, f', f'', …] → normalized Taylor coefficients, padded with zeros to ``size``."""
    out = [0.0] * size
    fact = 1.0
    for j, v in enumerate(values[:size]):
        out[j] = float(v) / fact
        fact *= j + 1
    return out


def frenet_derivatives(
    tangent: ArrayLike, normal: ArrayLike, curvature: Derivatives, torsion: Derivatives, order: int
) -> np.ndarray:
    """R^{(k)}(0), k = 1..order, shape (order, 3), from the Frenet-Serret formulas (eq. 1).

    Writing R^{(k)} = α T + β N + γ B with α, β, γ functions of s, differentiation gives
    α ← α' − κβ, β ← β' + κα − τγ, γ ← γ' + τβ, starting from R' = T (α = 1). κ(s) and
    τ(s) are the Taylor series of the given derivatives ``curvature = [κ, κ', …]``,
    ``torsion = [τ, τ', …]``, so the recursion is exact at s = 0. ``order`` is 1 … MAX_ORDER
    (an InvalidOrderError otherwise: the recursion costs O(order²), and an order of 10⁶ ran for
    minutes before a caller's own check could refuse it).
    """
    order = check_order(order)
    t, n = check_frame(tangent, normal)
    kappa, tau = _derivative_list(curvature, "curvature"), _derivative_list(torsion, "torsion")
    return _frame_derivatives(t, n, np.cross(t, n), _series(kappa, order), _series(tau, order), order)


def _frame_derivatives(t: np.ndarray, n: np.ndarray, b: np.ndarray, kappa: list, tau: list, order: int) -> np.ndarray:
    """The recursion of :func:`frenet_derivatives` (the compiled one of the FrenetPath's knots,
    :func:`tracker.paths._kernels.frenet_rows`, on the frame alone)."""
    if not order:
        return np.zeros((0, 3))
    table = np.concatenate([np.zeros(3), t, n, b])[None, :]
    out = np.empty((order + 1, 3))
    _kernels.frenet_rows(table, 0.0, np.asarray(kappa, dtype=float), np.asarray(tau, dtype=float), order, out)
    return out[1:]


def _derivative_list(values: object, name: str) -> list:
    """The arc-length derivatives [f, f', …] at s = 0: one or more finite numbers of moderate size."""
    if isinstance(values, (str, bytes)):
        raise InvalidPathError(f"{name} must be numbers [f, f', f'', …] (a list), got the string {values!r}")
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidPathError(f"{name} must be numbers [f, f', f'', …], got {values!r}") from e
    if arr.ndim > 1 or arr.size == 0:
        raise InvalidPathError(f"{name} must be a flat list of one or more numbers [f, f', f'', …], got {values!r}")
    arr = np.atleast_1d(arr)
    if not np.all(np.isfinite(arr)) or np.max(np.abs(arr)) > MAX_CURVATURE:
        raise InvalidPathError(
            f"{name} values must be finite with |value| <= {MAX_CURVATURE:g} (1/m units), got {values!r}"
        )
    return arr.tolist()


class _Polynomial:
    """f(s) = Σ f^{(m)}(0) s^m / m!, from its derivatives at 0; ``series(s, size)`` is the
    normalized Taylor series at s (a Taylor shift)."""

    def __init__(self, derivatives: list):
        self.coefficients = np.array(_series(derivatives, len(derivatives)))
        self.constant = len(derivatives) == 1

    def series(self, s: float, size: int) -> np.ndarray:
        out = np.zeros(max(size, 1))
        if self.constant:
            out[0] = self.coefficients[0]
        else:  # c_m s^(m-j) C(m, j) summed over m >= j: a Taylor shift
            _kernels.taylor_shift(self.coefficients, s, size, out)
        return out


class _Function:
    """f(s) given as a function of s, written with numpy functions: its series from a jet."""

    def __init__(self, function: Callable):
        self.function = function
        self.constant = False

    def series(self, s: float, size: int) -> np.ndarray:
        return jet_values(self.function, s, max(size, 1) - 1, 1)[0]


class FrenetPath(Path):
    """A curve from its Frenet description: ``point``, unit ``tangent`` T and principal ``normal``
    N at s = 0, ``curvature`` κ(s) and ``torsion`` τ(s), each either its arc-length derivatives at
    s = 0, ``[κ, κ', κ'', …]`` (a polynomial; missing ones are zero), or a function of s written with
    numpy functions (``lambda s: 0.5 + 0.1 * np.sin(s)``).

    The curve is integrated by a Taylor integrator on the Frenet-Serret equations over any length
    (knots added on demand); ``s_range`` bounds it (default unbounded). ``degree`` is the degree of
    the integrator's local series (8 to 40). ``normal`` may be omitted for a straight line (all
    curvature zero), where any normal gives the same derivatives.
    """

    def __init__(
        self,
        point: ArrayLike,
        tangent: ArrayLike,
        normal: ArrayLike | None = None,
        curvature: Law = (0.0,),
        torsion: Law = (0.0,),
        degree: int = 24,
        s_range: tuple[float, float] | None = None,
    ) -> None:
        self.point = vector(point, "point")
        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or not 8 <= degree <= 40:
            raise InvalidPathError(
                f"degree (of the integrator's local series) must be a whole number from 8 to 40, got {degree!r}"
            )
        self.degree = int(degree)
        self._kappa = self._law(curvature, "curvature")
        self._tau = self._law(torsion, "torsion")
        self.curvature = curvature if callable(curvature) else np.array(_derivative_list(curvature, "curvature"))
        self.torsion = torsion if callable(torsion) else np.array(_derivative_list(torsion, "torsion"))
        if normal is None:
            if callable(curvature) or np.any(self.curvature != 0):
                raise InvalidPathError(
                    "normal is required when the curvature is not identically zero "
                    "(at an inflection point give the limit normal)"
                )
            t = unit(tangent, "tangent")
            normal = perpendicular(t)
            tangent = t
        self.tangent, self.normal = check_frame(tangent, normal)
        if s_range is not None:
            try:
                lo, hi = (float(v) for v in s_range)
            except (TypeError, ValueError):
                lo = hi = math.nan
            if not (lo <= 0.0 <= hi and lo < hi):
                raise InvalidPathError(f"s_range must be (lo, hi) with lo <= 0 <= hi, lo < hi, got {s_range!r}")
            self.s_range = (lo, hi)
        # knots: ascending arc lengths, each with a table (degree+1, 12) of the series of R, T, N, B
        self._knots = [0.0]
        first, laws = self._table(0.0, self.point, self.tangent, self.normal, np.cross(self.tangent, self.normal))
        self._tables, self._laws = [first], [laws]
        self._law_verdicts: dict[float, bool] = {}  # knot → its laws' series agree with jets at its piece's ends
        self._steps = [self._step(first)]
        self._powers = np.arange(self.degree + 1)
        self._samples_s = np.zeros(0)
        self._samples_x = np.zeros((0, 3))
        # a bounded end is integrated to; an unbounded side over INITIAL_EXTENT (at most INITIAL_KNOTS
        # knots), then on demand
        lo, hi = self.s_range
        self._extend_to(
            lo if math.isfinite(lo) else -INITIAL_EXTENT,
            hi if math.isfinite(hi) else INITIAL_EXTENT,
            (math.inf if math.isfinite(lo) else INITIAL_KNOTS, math.inf if math.isfinite(hi) else INITIAL_KNOTS),
        )

    def _law(self, law: Law, name: str) -> _Function | _Polynomial:
        if callable(law):
            check_follows_jet(law, (0.0, 0.37, -0.61), 1, 1.0)
            return _Function(law)
        return _Polynomial(_derivative_list(law, name))

    # -- the Taylor integrator -------------------------------------------------------------

    def _table(
        self, s: float, r: np.ndarray, t: np.ndarray, n: np.ndarray, b: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The series (degree+1, 12) of R, T, N, B at s from the frame there, and those of κ, τ
        (2, degree+1)."""
        size = self.degree + 1
        kappa = np.array(self._kappa.series(s, size))
        tau = np.array(self._tau.series(s, size))
        if np.max(np.abs(kappa[:2])) > MAX_CURVATURE or np.max(np.abs(tau[:2])) > MAX_CURVATURE:
            raise InvalidPathError(f"the curvature or torsion exceeds {MAX_CURVATURE:g} 1/m at s = {s:.6g} m")
        rows = np.zeros((size, 4, 3))
        rows[0] = (r, t, n, b)
        for k in range(size - 1):
            kr, tr = kappa[k::-1], tau[k::-1]
            ts, ns, bs = rows[: k + 1, 1], rows[: k + 1, 2], rows[: k + 1, 3]
            rows[k + 1, 0] = rows[k, 1] / (k + 1)
            rows[k + 1, 1] = (kr @ ns) / (k + 1)
            rows[k + 1, 2] = (tr @ bs - kr @ ts) / (k + 1)
            rows[k + 1, 3] = -(tr @ ns) / (k + 1)
        if not np.all(np.isfinite(rows)):
            raise InvalidPathError(f"the Frenet-Serret series is not finite at s = {s:.6g} m")
        return rows.reshape(size, 12), np.array([kappa, tau])

    def _step(self, table: np.ndarray) -> float:
        """The step where the last two kept terms of the frame's series are below 1e-16."""
        d = self.degree
        out = MAX_STEP
        for k in (d - 1, d):
            size = float(np.max(np.abs(table[k, 3:])))
            if size > 0:
                out = min(out, (1e-16 / size) ** (1.0 / k))
        return out

    def _extend_to(self, lo: float, hi: float, budget: tuple[float, float] = (math.inf, math.inf)) -> None:
        """Add knots until [lo, hi] is covered, or ``budget`` (downwards, upwards) knots were added
        each way; an InvalidParameterError where that needs more than MAX_KNOTS knots (an arc length
        far beyond the curve's scale: 1e300 would integrate for ever), said before they are
        integrated (:meth:`_check_size`). What was added is kept, ready for use."""
        added = False
        try:
            # a side with a budget is bounded by it, not checked against MAX_KNOTS in advance
            check_lo = lo if math.isinf(budget[0]) else self._knots[0]
            check_hi = hi if math.isinf(budget[1]) else self._knots[-1]
            pushed = 0
            while self._knots[-1] + 0.5 * self._steps[-1] < hi and pushed < budget[1]:
                self._check_size(check_lo, check_hi)
                self._push(-1)
                added, pushed = True, pushed + 1
            pushed = 0
            while self._knots[0] - 0.5 * self._steps[0] > lo and pushed < budget[0]:
                self._check_size(check_lo, check_hi)
                self._push(0)
                added, pushed = True, pushed + 1
        finally:
            if added or not len(self._samples_s):
                self._rebuild()

    def _check_size(self, lo: float, hi: float) -> None:
        covered = (self._knots[0] - 0.5 * self._steps[0], self._knots[-1] + 0.5 * self._steps[-1])
        # each knot adds at most MAX_STEP, and about what the last ones did (REACH_FACTOR times
        # that, for a curve that straightens): a range that far needs more knots than are left
        left = MAX_KNOTS - len(self._knots)
        reach_hi = left * min(MAX_STEP, REACH_FACTOR * max(self._steps[-16:]))
        reach_lo = left * min(MAX_STEP, REACH_FACTOR * max(self._steps[:16]))
        if len(self._knots) >= MAX_KNOTS or hi - covered[1] > reach_hi or covered[0] - lo > reach_lo:
            raise InvalidParameterError(
                f"arc lengths [{lo:.6g}, {hi:.6g}] m lie beyond what a FrenetPath integrates ({MAX_KNOTS} knots, "
                f"here [{covered[0]:.6g}, {covered[1]:.6g}] m, with steps of about "
                f"{max(self._steps[-16:] if hi - covered[1] > reach_hi else self._steps[:16]):.3g} m): "
                "ask for s nearer the start point",
                "s",
                hi if hi > covered[1] else lo,
            )

    def _rebuild(self) -> None:
        """The knots as one piecewise power series for the compiled kernels (each knot's series
        serves half way to its neighbours), and samples of R every 1/SAMPLES_PER_KNOT of a step,
        inside ``s_range``."""
        knots, steps = np.array(self._knots), np.array(self._steps)
        self._origins = knots
        self._breaks = np.concatenate(
            [[knots[0] - 0.5 * steps[0]], 0.5 * (knots[:-1] + knots[1:]), [knots[-1] + 0.5 * steps[-1]]]
        )
        self._pieces = np.ascontiguousarray(np.array(self._tables))
        self._law_series = np.ascontiguousarray(np.array(self._laws))  # (knots, 2, degree+1)
        functions = isinstance(self._kappa, _Function) or isinstance(self._tau, _Function)
        self._law_ok = np.array([functions and self._law_verdict(i) for i in range(len(knots))], dtype=bool)
        lo, hi = max(self.s_range[0], self._breaks[0]), min(self.s_range[1], self._breaks[-1])
        edges = np.concatenate([[lo], self._breaks[1:-1][(self._breaks[1:-1] > lo) & (self._breaks[1:-1] < hi)], [hi]])
        grid = np.concatenate(
            [np.linspace(a, b, SAMPLES_PER_KNOT, endpoint=False) for a, b in itertools.pairwise(edges)] + [[hi]]
        )
        self._samples_s = grid
        self._sample_gap = float(np.max(np.diff(grid))) if len(grid) > 1 else 0.0  # the longest arc between samples
        self._samples_x = np.empty((len(grid), 3))
        local = np.empty((1, 3))
        for k, s in enumerate(grid):
            _kernels.curve_derivatives(self._breaks, self._origins, self._pieces, float(s), 0, local)
            self._samples_x[k] = local[0]

    def _law_verdict(self, i: int) -> bool:
        """Whether knot i's series of κ and τ, shifted to the ends of its piece (where the shift is
        longest), agree with jets of the laws there: each of the first LAW_SIZE coefficients to
        1e-13 of its size plus 1e-14 of the law's size over the shift. A knot's piece keeps its
        ends as knots are added (each new knot is a step from the last), so a verdict stands."""
        knot = self._knots[i]
        if knot not in self._law_verdicts:
            ok = True
            for end in (self._breaks[i], self._breaks[i + 1]):
                w = abs(end - knot)
                powers = w ** np.arange(LAW_SIZE)
                for law, series in zip((self._kappa, self._tau), self._laws[i], strict=True):
                    exact = law.series(float(end), LAW_SIZE)
                    shifted = np.empty(LAW_SIZE)
                    _kernels.taylor_shift(series, end - knot, LAW_SIZE, shifted)
                    scale = float(np.max(np.abs(exact) * powers))
                    ok = ok and bool(np.all(np.abs(shifted - exact) <= 1e-13 * np.abs(exact) + 1e-14 * scale / powers))
            self._law_verdicts[knot] = ok
        return self._law_verdicts[knot]

    def _push(self, end: int) -> None:
        s0, table, h = self._knots[end], self._tables[end], self._steps[end]
        h = h if end == -1 else -h
        powers = h**self._powers
        r, t, n, b = (powers @ table).reshape(4, 3)
        # re-orthonormalize the frame against rounding (Gram-Schmidt)
        t = t / np.linalg.norm(t)
        n = n - (n @ t) * t
        n /= np.linalg.norm(n)
        b = np.cross(t, n)
        s = s0 + h
        new, laws = self._table(s, r, t, n, b)
        if end == -1:
            self._knots.append(s)
            self._tables.append(new)
            self._laws.append(laws)
            self._steps.append(self._step(new))
        else:
            self._knots.insert(0, s)
            self._tables.insert(0, new)
            self._laws.insert(0, laws)
            self._steps.insert(0, self._step(new))

    def _knot(self, s: float) -> int:
        if not self._breaks[0] <= s <= self._breaks[-1]:
            self._extend_to(min(s, self._knots[0]), max(s, self._knots[-1]))
        return _kernels.locate(self._breaks, s)

    def _derivatives(self, s: float, order: int) -> np.ndarray:
        i = self._knot(s)
        out = np.empty((order + 1, 3))
        size = max(order, 1)
        delta = s - self._knots[i]
        if size <= LAW_SIZE and self._law_ok[i]:  # laws given as functions: the knot's series
            kappa, tau = self._law_at(0, i, delta, s, size), self._law_at(1, i, delta, s, size)
        else:
            kappa, tau = self._kappa.series(s, size), self._tau.series(s, size)
        _kernels.frenet_rows(self._tables[i], delta, kappa, tau, order, out)
        return out

    def _law_at(self, which: int, i: int, delta: float, s: float, size: int) -> np.ndarray:
        law = self._tau if which else self._kappa
        if not isinstance(law, _Function):
            return law.series(s, size)
        out = np.empty(size)
        _kernels.taylor_shift(self._law_series[i, which], delta, size, out)
        return out

    def _closest(self, x: np.ndarray, s_guess: float | None) -> ClosestPoint:
        """Newton from ``s_guess`` (:func:`._kernels.newton_closest` on the knots' series), kept
        unless a sample of the curve lies nearer to X than the point it reached (then the guess was
        in another basin: the search below, with the point reached among its starts). Without a
        guess: Newton from the sampled distance's local minima, the nearest answer."""
        lo, hi = self.s_range
        starts = []
        if s_guess is not None:
            near = self._newton(x, s_guess, lo, hi)
            _, nearest = _kernels.nearest_sample(self._samples_x, x)
            if not nearest < near.distance * (1.0 - 1e-9) - 1e-12:
                return near
            starts.append(near.s)
        ends = math.isfinite(lo) and math.isfinite(hi)
        starts.extend(sampled_starts(self._samples_x, self._samples_s, x, 2, ends, self._sample_gap))
        # the nearest of the Newton answers (the first of equals); sampled_starts is never empty
        return min((self._newton(x, float(start), lo, hi) for start in starts), key=lambda near: near.distance)

    def _newton(self, x: np.ndarray, s: float, lo: float, hi: float) -> ClosestPoint:
        """The local minimum of |R(s) - X|² reached by Newton from s, on the integrated knots;
        a minimum at the end of what is integrated (inside ``s_range``) integrates further on."""
        point = np.empty(3)
        s = min(max(s, lo), hi)
        if not self._breaks[0] <= s <= self._breaks[-1]:
            self._extend_to(min(s, self._knots[0]), max(s, self._knots[-1]))
        for _ in range(1000):
            a, b = max(lo, self._breaks[0]), min(hi, self._breaks[-1])
            s, distance = _kernels.newton_closest(self._breaks, self._origins, self._pieces, x, s, a, b, point)
            if s <= a and a > lo:  # stopped where the integration stops, not where the path does
                self._extend_to(s - INITIAL_EXTENT, self._knots[-1])
            elif s >= b and b < hi:
                self._extend_to(self._knots[0], s + INITIAL_EXTENT)
            else:
                break
        return ClosestPoint(s, point, distance)
