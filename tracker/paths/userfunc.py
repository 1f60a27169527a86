"""A user's function evaluated on a Taylor jet, checked: what it returns, that it is finite,
and that it follows the jet (a function written with ``math.sin`` or ``float(t)`` reads only the
jet's value and returns a constant: its Taylor coefficients would silently be zero)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .. import jets
from ..exceptions import InvalidPathError, TrackerError


def function_name(function: Callable) -> str:
    return getattr(function, "__qualname__", None) or repr(function)


def jet_values(function: Callable, t: float, order: int, count: int) -> np.ndarray:
    """The normalized Taylor coefficients at t of the ``count`` values ``function`` returns,
    shape (count, order+1). A function that cannot be evaluated on a jet, or returns the wrong
    number of values or non-numbers, is an :class:`InvalidPathError` naming it."""
    name = function_name(function)
    try:
        with np.errstate(all="ignore"):  # a NaN is reported below, by name
            value = function(jets.Jet.variable(float(t), order))
    except (TrackerError, TypeError, ValueError, ArithmeticError, AttributeError) as e:
        raise InvalidPathError(
            f"the function {name} cannot be evaluated on a Taylor series at t = {t:.6g} ({type(e).__name__}: {e}); "
            f"write it with arithmetic and numpy functions (np.sin, np.exp, np.sqrt, ...), without comparisons or "
            f"branches on t"
        ) from e
    if count == 1 and not isinstance(value, (list, tuple, np.ndarray)):
        value = [value]
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise InvalidPathError(f"the function {name} must return {count} numbers, got {value!r}")
    if len(value) != count:
        raise InvalidPathError(f"the function {name} must return {count} numbers, got {len(value)}: {value!r}")
    if all(type(v) is jets.Jet and v.c.shape == (order + 1,) for v in value):  # the usual case
        rows = np.array([v.c for v in value])
        if math.isfinite(float(rows.sum())):
            return rows
        raise InvalidPathError(f"the function {name} is not finite at t = {t:.6g}: {rows[:, 0].tolist()}")
    rows = np.zeros((count, order + 1))
    for i, v in enumerate(value):
        if isinstance(v, jets.Jet):
            c = v.c
            rows[i, : len(c)] = c[: order + 1]
        elif isinstance(v, (bool, str, bytes)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise InvalidPathError(
                f"the function {name} must return numbers, got {v!r} of type {type(v).__name__} at index {i}"
            )
        else:
            rows[i, 0] = float(v)
    if not np.isfinite(rows).all():
        raise InvalidPathError(f"the function {name} is not finite at t = {t:.6g}: {rows[:, 0].tolist()}")
    return rows


def check_follows_jet(function: Callable, samples, count: int, scale: float) -> None:
    """At each sample t, the jet's first coefficient must equal a central difference quotient of
    the function's values: a function that ignores the Taylor variable (``math.sin``,
    ``float(t)``) gives a zero derivative where the values change."""
    name = function_name(function)
    for t in samples:
        h = 1e-5 * scale
        rows = jet_values(function, t, 1, count)
        ahead = jet_values(function, t + h, 0, count)[:, 0]
        behind = jet_values(function, t - h, 0, count)[:, 0]
        quotient = (ahead - behind) / (2 * h)
        tol = 1e-5 * (1.0 + np.abs(quotient) + np.abs(rows[:, 1])) + 1e-7 * np.max(np.abs(rows[:, 0])) / scale
        bad = np.flatnonzero(np.abs(rows[:, 1] - quotient) > tol)
        if bad.size:
            i = int(bad[0])
            raise InvalidPathError(
                f"the function {name} does not follow its Taylor variable in value {i} at t = {t:.6g}: its "
                f"derivative there is {rows[i, 1]:.6g} by the series, {quotient[i]:.6g} by a difference quotient. "
                f"It reads only a plain number (math.sin, math.exp, float(t), ...): write it with numpy functions "
                f"(np.sin, np.exp, ...) and arithmetic on t"
            )
        if not math.isfinite(float(np.sum(quotient))):
            raise InvalidPathError(f"the function {name} is not finite near t = {t:.6g}")
