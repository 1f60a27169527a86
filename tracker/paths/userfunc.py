"""A user's function evaluated on a Taylor jet, checked: what it returns, that it is finite,
and that it follows the jet (a function written with ``math.sin`` or ``float(t)`` reads only the
jet's value and returns a constant: its Taylor coefficients would silently be zero)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ..exceptions import InvalidPathError, TrackerError
from ..kinematics import jets


def function_name(function: Callable) -> str:
    return getattr(function, "__qualname__", None) or repr(function)


def _said(error: BaseException) -> str:
    """An error's own words, short (a RecursionError's or a KeyError's may be long, or empty)."""
    text = str(error) or repr(error)
    return text if len(text) <= 200 else text[:200] + " ..."


def jet_values(function: Callable, t: float, order: int, count: int) -> np.ndarray:
    """The normalized Taylor coefficients at t of the ``count`` values ``function`` returns,
    shape (count, order+1). A function that cannot be evaluated on a jet, or returns the wrong
    number of values or non-numbers, is an :class:`InvalidPathError` naming it."""
    name = function_name(function)
    try:
        with np.errstate(all="ignore"):  # a NaN is reported below, by name
            value = function(jets.Jet.variable(float(t), order))
    except (TrackerError, TypeError, ValueError, AttributeError) as e:
        raise InvalidPathError(
            f"the function {name} cannot be evaluated on a Taylor series at t = {t:.6g} ({type(e).__name__}: "
            f"{_said(e)}); write it with arithmetic and numpy functions (np.sin, np.exp, np.sqrt, ...), without "
            f"comparisons or branches on t"
        ) from e
    except Exception as e:  # the user's own (ZeroDivisionError, KeyError, RecursionError, ...): named, not raw
        raise InvalidPathError(
            f"the function {name} raised {type(e).__name__} at t = {t:.6g}: {_said(e)}; a path function must "
            "return its numbers for every t of its range"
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


#: order of the jet a difference quotient is compared with: its terms up to this order predict
#: the quotient, the last one bounds what is left out
FOLLOW_ORDER = 7
#: the step h of the quotient is shortened (halved) until the series falls off over it: its last
#: term |c_7| h^7 at most this share of the sum of |c_k| h^k
FOLLOW_DECAY = 1e-8
#: roundings of a machine epsilon granted to one value of a user's function (and to the jet's
#: derivative): a few dozen operations, each rounding once
FOLLOW_ROUNDINGS = 64
#: relative slack of the comparison, for what the rounding model leaves out (cancellation inside
#: a long function)
FOLLOW_RTOL = 1e-6
_EPS = float(np.finfo(float).eps)


def follow_tolerance(rows: np.ndarray, t: float, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """What a difference quotient of a function that follows its jet gives, and how far from it
    rounding and truncation can put it: for the quotient (f(t + a) - f(t + b)) / (a - b), with
    ``rows`` the series c_0..c_K at t (count, K+1), returns (prediction, tolerance), each (count,).

    The prediction is the series' own quotient, Σ_k c_k (a^k - b^k)/(a - b): its odd terms carry
    the truncation error of a central difference (c_3 h² + c_5 h⁴ + …), so a long step is no
    error; what the series leaves out is bounded by its last term, |c_K| h^(K-1), h = max(|a|, |b|).

    Rounding: each value f(t ± h) is off by up to ``FOLLOW_ROUNDINGS`` ε (|f| + |t| |f'|), with f'
    the largest over the step (Σ k |c_k| h^(k-1)): the function's own rounding, and that of its
    argument, which at |t| = 2000 is ε |t| = 4.5e-13 and grows with any factor inside (in
    sin(1e4 t) the argument 1e4 t is rounded by ε 1e4 |t|, and f' carries the 1e4). The quotient
    is off by twice that over |a - b|. The jet's f' is off by as many roundings of itself and of
    its argument (ε |t| |f''|).
    """
    order = rows.shape[1] - 1
    c = rows
    powers = np.arange(order + 1)
    weights = (a**powers - b**powers) / (a - b)
    prediction = c @ weights
    h = max(abs(a), abs(b))
    slope = np.abs(c[:, 1:]) @ (powers[1:] * h ** (powers[1:] - 1))  # the largest |f'| over t ± h, by the series
    value_error = FOLLOW_ROUNDINGS * _EPS * (np.abs(c[:, 0]) + np.max(np.abs(c[:, 0])) + abs(t) * slope)
    jet_error = FOLLOW_ROUNDINGS * _EPS * (np.abs(c[:, 1]) + 2.0 * abs(t) * np.abs(c[:, 2]))
    truncation = np.abs(c[:, order]) * h ** (order - 1)
    tolerance = 2.0 * value_error / abs(a - b) + jet_error + truncation
    return prediction, tolerance


def follow_step(rows: np.ndarray, longest: float) -> float:
    """The step of the difference quotient: ``longest``, halved until the series of every value
    falls off over it (|c_K| h^K <= FOLLOW_DECAY Σ_k |c_k| h^k, k >= 1). A function that reads only
    a plain number has a flat series and keeps the longest step (where its values do change)."""
    size = np.abs(rows[:, 1:])
    powers = np.arange(1, rows.shape[1])
    h = longest
    for _ in range(1100):  # from any float down to the smallest: h stops halving long before
        terms = size * h**powers
        if np.all(terms[:, -1] <= FOLLOW_DECAY * np.sum(terms, axis=1)) or h == 0.0:
            break
        h *= 0.5
    return h


def check_follows_jet(function: Callable, samples: Sequence[float] | np.ndarray, count: int, scale: float) -> None:
    """At each sample t, the jet's derivative must agree with a central difference quotient of the
    function's values, to what rounding and truncation allow at that argument (:func:`follow_tolerance`):
    a function that ignores the Taylor variable (``math.sin``, ``float(t)``) gives a zero derivative
    where the values change. The step is at most 1e-5 of ``scale`` (the parameter's span), shorter
    where the series says the curve turns faster (:func:`follow_step`)."""
    name = function_name(function)
    for t in samples:
        t = float(t)
        rows = jet_values(function, t, FOLLOW_ORDER, count)
        h = follow_step(rows, 1e-5 * scale)
        ahead_t, behind_t = t + h, t - h
        a, b = ahead_t - t, behind_t - t  # the steps as rounded: exact offsets of the points used
        if a == b:  # t so large that the step is lost in its rounding: nothing to compare
            continue
        ahead = jet_values(function, ahead_t, 0, count)[:, 0]
        behind = jet_values(function, behind_t, 0, count)[:, 0]
        quotient = (ahead - behind) / (a - b)
        if not math.isfinite(float(np.sum(quotient))):
            raise InvalidPathError(f"the function {name} is not finite near t = {t:.6g}")
        prediction, tol = follow_tolerance(rows, t, a, b)
        tol = tol + FOLLOW_RTOL * (np.abs(quotient) + np.abs(prediction))
        bad = np.flatnonzero(~(np.abs(quotient - prediction) <= tol))
        if bad.size:
            i = int(bad[0])
            raise InvalidPathError(
                f"the function {name} does not follow its Taylor variable in value {i} at t = {t:.6g}: its "
                f"derivative there is {rows[i, 1]:.6g} by the series, {quotient[i]:.6g} by a difference quotient "
                f"(over t ± {h:.3g}; the series predicts {prediction[i]:.6g} for it, to {tol[i]:.2g}). It reads only "
                f"a plain number (math.sin, math.exp, float(t), ...): write it with numpy functions "
                f"(np.sin, np.exp, ...) and arithmetic on t"
            )
