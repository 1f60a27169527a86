"""A user's curve x(t) in any regular parameter, written with numpy functions.

The function is evaluated on jets (:class:`tracker.kinematics.jets.Jet`) once, when the path is built: at
knots t_i it gives the Taylor series of x to degree :data:`TABLE_DEGREE`, and between knots

.. math::  x(t_i + Δ + τ) = \\sum_m b_m τ^m,\\qquad b_m = \\sum_{j \\ge m} \\binom{j}{m} c_{i,j} Δ^{j-m}

(the nearest knot's series, shifted) gives the coefficients up to order :data:`TABLE_ORDER` with
no jet per call. Knots are spaced so that the terms dropped are below rounding where they are
used (as in :mod:`.frenet`), and the table is checked: half way between knots, where the shift is
longest, both neighbours' series must agree with a jet evaluated there, order by order, to
:data:`TABLE_TOLERANCE`; a knot is added where they do not. Orders above TABLE_ORDER, and a curve
too rough for the table, take a jet at t.

The table is the curve to that tolerance, position included (order 0 of the check), so a tabled
path's closest points are Newton on the table alone: the point found lies on the user's curve to
1e-13 of its size, no call of the function is needed after the build, and the compiled routes
(:mod:`tracker.paths._packed`) answer a ParametricPath as they answer a spline. A curve too rough
for the table keeps its closest points polished on the function (Newton steps with x(t) exact).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..exceptions import InvalidPathError
from . import _kernels
from .arclength import ReparameterizedPath
from .userfunc import check_follows_jet, function_name, jet_values

#: degree of the exact Taylor series kept at each knot
TABLE_DEGREE = 24
#: the highest order of Taylor coefficients taken from the knots' series
TABLE_ORDER = 8
#: relative agreement (per order, as vectors) of the table with a jet half way between knots
TABLE_TOLERANCE = 1e-13
#: most knots a table may take; a rougher curve takes a jet at every call instead
MAX_KNOTS = 2048


class ParametricPath(ReparameterizedPath):
    """A user's curve x(t) in any regular parameter t ∈ [t_min, t_max].

    ``function(t)`` returns 3 coordinates and must be written with Python arithmetic and numpy
    functions (``np.sin``, ``np.cos``, ``np.exp``, ``np.sqrt``, ...): it is evaluated on a
    :class:`tracker.kinematics.jets.Jet` to get its Taylor coefficients in t, of any order; arc length
    comes from a table built once and series reversion (:class:`ReparameterizedPath`), so it
    need not be given.

    Refused (:class:`InvalidPathError`): a function that reads only the value of t (``math.sin``,
    ``float(t)``: its series would be constant), that branches on t, returns other than 3
    numbers, is not finite, or whose speed |x'(t)| vanishes somewhere on t_range.

    ``panels``: the arc-length table's panels to start from; they are doubled (up to
    MAX_PANELS) until every panel's Chebyshev series of x and |x'| has converged.
    """

    REFINE = True  # an analytic curve: as many panels as its arc-length series need

    def __init__(self, function: Callable, t_range: tuple[float, float], panels: int = 64):
        if not callable(function):
            raise InvalidPathError(f"function must be a callable t -> (x, y, z), got {function!r}")
        self.function = function
        super().__init__(t_range, panels)
        t_min, t_max = self.t_range
        span = t_max - t_min
        check_follows_jet(function, t_min + span * np.array([0.013, 0.31, 0.5, 0.77, 0.987]), 3, span)
        self._tabled = self._build_table()
        # the knots' series are the curve to rounding (checked above): closest points need no polish on the
        # function itself; a curve too rough for the table keeps the polish (ReparameterizedPath._closest)
        self._curve_exact = self._tabled
        self._build_map()

    # -- the knots' series, built once -------------------------------------------------------

    def _step(self, series: np.ndarray, scale: float) -> float:
        """Half the step at which the last two kept terms fall below 1e-16 of the curve's size
        (the half keeps the shifted coefficients up to TABLE_ORDER at rounding level too)."""
        t_min, t_max = self.t_range
        out = t_max - t_min
        for k in (TABLE_DEGREE - 1, TABLE_DEGREE):
            size = float(np.max(np.abs(series[:, k])))
            if size > 0:
                out = min(out, 0.5 * (1e-16 * scale / size) ** (1.0 / k))
        return out

    def _mismatch(self, coeffs: np.ndarray, knots: list, i: int) -> bool:
        """Whether knots i and i+1 disagree with a jet half way between them."""
        middle = 0.5 * (knots[i] + knots[i + 1])
        exact = jet_values(self.function, middle, TABLE_ORDER, 3)
        half = 0.5 * (knots[i + 1] - knots[i])
        size = np.linalg.norm(exact, axis=0)
        floor = 1e-15 * float(np.max(size * half ** np.arange(TABLE_ORDER + 1))) / half ** np.arange(TABLE_ORDER + 1)
        shifted = np.empty((3, TABLE_ORDER + 1))
        for j in (i, i + 1):
            _kernels.shifted_series(coeffs, j, middle - knots[j], TABLE_ORDER + 1, shifted)
            if np.any(np.linalg.norm(shifted - exact, axis=0) > TABLE_TOLERANCE * size + floor):
                return True
        return False

    def _build_table(self) -> bool:
        """Knots from t_min to t_max, each with the series of x to TABLE_DEGREE; False when the
        curve needs more than MAX_KNOTS (then every call takes a jet)."""
        t_min, t_max = self.t_range
        first = jet_values(self.function, t_min, TABLE_DEGREE, 3)
        scale = max(float(np.max(np.abs(first[:, 1]))) * (t_max - t_min), float(np.max(np.abs(first[:, 0]))), 1e-300)
        knots, series = [t_min], [first]
        while knots[-1] < t_max and len(knots) <= MAX_KNOTS:
            t = min(knots[-1] + self._step(series[-1], scale), t_max)
            knots.append(t)
            series.append(jet_values(self.function, t, TABLE_DEGREE, 3))
        checked = 0  # knots[:checked + 1] agree pairwise
        while checked < len(knots) - 1 and len(knots) <= MAX_KNOTS:
            coeffs = np.ascontiguousarray(np.array(series).transpose(0, 2, 1))
            for i in range(checked, len(knots) - 1):
                if self._mismatch(coeffs, knots, i):
                    middle = 0.5 * (knots[i] + knots[i + 1])
                    knots.insert(i + 1, middle)
                    series.insert(i + 1, jet_values(self.function, middle, TABLE_DEGREE, 3))
                    break
                checked = i + 1
        coeffs = np.ascontiguousarray(np.array(series).transpose(0, 2, 1))  # (knots, degree+1, 3)
        origins = np.array(knots)
        breaks = np.concatenate([[t_min], 0.5 * (origins[:-1] + origins[1:]), [t_max]])
        tabled = len(knots) <= MAX_KNOTS
        # a curve too rough for the table: the closest-point Newton on the arc-length table's nodes
        self._curve = (breaks, origins, coeffs) if tabled else None
        return tabled

    def taylor(self, t: float, order: int) -> np.ndarray:
        """Normalized Taylor coefficients of x at t, shape (3, order+1): from the knots' series up to
        TABLE_ORDER, else from a jet at t."""
        curve = self._curve  # the knots' series where tabled (else the arc-length table's nodes')
        if order > TABLE_ORDER or not self._tabled or curve is None:
            return jet_values(self.function, t, order, 3)
        breaks, origins, coeffs = curve
        i = _kernels.locate(breaks, t)
        out = np.empty((3, order + 1))
        _kernels.shifted_series(coeffs, i, t - origins[i], order + 1, out)
        return out

    def _exact_position(self, t: float) -> np.ndarray:
        """x(t) from the function called on the number t (a fraction of the cost of a jet; the
        function was checked on jets when the path was built); on a jet where that fails."""
        try:
            with np.errstate(all="ignore"):  # a NaN goes to the checked route below
                value = np.array(self.function(t), dtype=float)
        except Exception:  # whatever the function raises on a number: the jet route names it
            value = None
        if value is None or value.shape != (3,) or not math.isfinite(value[0] + value[1] + value[2]):
            return jet_values(self.function, t, 0, 3)[:, 0]  # the checked route names what is wrong
        return value

    def __repr__(self) -> str:
        return f"ParametricPath({function_name(self.function)}, t_range={self.t_range})"
