"""Validation of the plain values every layer takes (orders, numbers): the lowest module of the
house, importing nothing of tracker's but the errors, so that paths, chains, ratios and tracking
validate the same way."""

from __future__ import annotations

import numpy as np

from .exceptions import InvalidOrderError

MAX_ORDER = 40
"""The largest supported derivative or coordination order. Measured on the bundled 3R and the
paper's helix: the ratios stay finite to order 60 (size ~1e73) with relative coordination residuals
~1e-16, but their Taylor terms q^(p) λ^p / p! are then sums of numbers far larger than their
result; 40 keeps a margin below that and far below 171, where p! overflows float64."""


def check_order(order) -> int:
    """A derivative or coordination order: a whole number in 1..:data:`MAX_ORDER`."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= order <= MAX_ORDER:
        err = InvalidOrderError(
            f"order must be a whole number >= 1 and <= {MAX_ORDER} (the largest supported order), got {order!r:.80}"
        )
        err.value, err.valid = order, (1, MAX_ORDER)
        raise err
    return int(order)
