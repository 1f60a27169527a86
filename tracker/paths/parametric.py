"""A user's curve x(t) in any regular parameter, written with numpy functions."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..exceptions import InvalidPathError
from .arclength import ReparameterizedPath
from .userfunc import check_follows_jet, function_name, jet_values


class ParametricPath(ReparameterizedPath):
    """A user's curve x(t) in any regular parameter t ∈ [t_min, t_max].

    ``function(t)`` returns 3 coordinates and must be written with Python arithmetic and numpy
    functions (``np.sin``, ``np.cos``, ``np.exp``, ``np.sqrt``, ...): it is evaluated on a
    :class:`tracker.jets.Jet` to get its Taylor coefficients in t, of any order; arc length
    comes from a table built once and series reversion (:class:`ReparameterizedPath`), so it
    need not be given.

    Refused (:class:`InvalidPathError`): a function that reads only the value of t (``math.sin``,
    ``float(t)``: its series would be constant), that branches on t, returns other than 3
    numbers, is not finite, or whose speed |x'(t)| vanishes somewhere on t_range.
    """

    def __init__(self, function: Callable, t_range: tuple[float, float], panels: int = 64):
        if not callable(function):
            raise InvalidPathError(f"function must be a callable t -> (x, y, z), got {function!r}")
        self.function = function
        super().__init__(t_range, panels)
        t_min, t_max = self.t_range
        span = t_max - t_min
        check_follows_jet(function, t_min + span * np.array([0.013, 0.31, 0.5, 0.77, 0.987]), 3, span)
        self._build_map()

    def taylor(self, t: float, order: int) -> np.ndarray:
        """Normalized Taylor coefficients of x at t, shape (3, order+1)."""
        return jet_values(self.function, t, order, 3)

    def _exact_position(self, t: float) -> np.ndarray:
        """x(t) from the function called on the number t (a fraction of the cost of a jet; the
        function was checked on jets when the path was built); on a jet where that fails."""
        try:
            with np.errstate(all="ignore"):  # a NaN goes to the checked route below
                value = np.array(self.function(t), dtype=float)
        except (TypeError, ValueError, ArithmeticError, AttributeError):
            value = None
        if value is None or value.shape != (3,) or not math.isfinite(value[0] + value[1] + value[2]):
            return jet_values(self.function, t, 0, 3)[:, 0]  # the checked route names what is wrong
        return value

    def __repr__(self):
        return f"ParametricPath({function_name(self.function)}, t_range={self.t_range})"
