"""Validation of the plain values every layer takes (orders, positive numbers, shares, finite
lists): the lowest module of the house, importing nothing of tracker's but the errors, so that
paths, chains, the solve, tracking and timing validate the same way, in the same words."""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np

from .exceptions import InvalidOrderError, InvalidParameterError

T = TypeVar("T")

MAX_ORDER = 40
"""The largest supported derivative or coordination order. Measured on the bundled 3R and the
paper's helix: the ratios stay finite to order 60 (size ~1e73) with relative coordination residuals
~1e-16, but their Taylor terms q^(p) λ^p / p! are then sums of numbers far larger than their
result; 40 keeps a margin below that and far below 171, where p! overflows float64."""


def check_order(order: object) -> int:
    """A derivative or coordination order: a whole number in 1..:data:`MAX_ORDER`."""
    if type(order) is int and 1 <= order <= MAX_ORDER:  # the usual case, at once
        return order
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= MAX_ORDER:
        err = InvalidOrderError(
            f"order must be a whole number >= 1 and <= {MAX_ORDER} (the largest supported order), got {order!r:.80}"
        )
        err.value, err.valid = order, (1, MAX_ORDER)
        raise err
    return int(order)


def check_positive(value: float, name: str, unit: str) -> float:
    """A finite number > 0 [unit], or an InvalidParameterError naming ``name``."""
    if type(value) is float and 0.0 < value < math.inf:  # the usual case, at once
        return value
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as e:
        raise InvalidParameterError(f"{name} must be a number > 0 [{unit}], got {value!r}", name, value) from e
    if isinstance(value, bool) or not (math.isfinite(v) and v > 0):
        raise InvalidParameterError(f"{name} must be a finite number > 0 [{unit}], got {value!r}", name, value)
    return v


def check_fraction(value: float, name: str) -> float:
    """A finite number in [0, 1), or an InvalidParameterError naming ``name``."""
    if type(value) is float and 0.0 <= value < 1.0:  # the usual case, at once
        return value
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"{name} must be a number in [0, 1), got {value!r}", name, value) from e
    if isinstance(value, bool) or not (np.isfinite(v) and 0 <= v < 1):
        raise InvalidParameterError(f"{name} must be a finite number in [0, 1), got {value!r}", name, value)
    return v


def check_finite(value: float, name: str, unit: str) -> float:
    """A finite number [unit] (not a bool), or an InvalidParameterError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        v = np.nan
    if isinstance(value, bool) or not math.isfinite(v):
        raise InvalidParameterError(f"{name} must be a finite number [{unit}], got {value!r:.80}", name, value)
    return v


def check_finite_list(values: object, name: str, unit: str) -> np.ndarray:
    """A flat array of finite numbers [unit], or an InvalidParameterError naming ``name``."""
    try:
        out = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"{name} must be numbers {unit}, got {values!r:.80}", name, values) from e
    if out.ndim != 1 or not np.all(np.isfinite(out)):
        raise InvalidParameterError(
            f"{name} must be a flat list of finite numbers {unit}, got shape {out.shape}", name, values
        )
    return out


def unchecked(cls: type[T], **fields: Any) -> T:
    """An instance of the dataclass ``cls`` with ``fields`` (all of them, defaults included), made
    without its ``__init__`` and checks: for results a compiled kernel made from checked inputs,
    where building a frozen dataclass field by field costs more than the kernel's arithmetic."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj
