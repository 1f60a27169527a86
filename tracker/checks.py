"""Validation of the plain values every layer takes (orders, numbers): the lowest module of the
house, importing nothing of tracker's but the errors, so that paths, chains, ratios and tracking
validate the same way."""

from __future__ import annotations

import numpy as np

from .exceptions import InvalidOrderError


def check_order(order) -> int:
    """A derivative or coordination order: a whole number >= 1."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise InvalidOrderError(f"order must be a whole number >= 1, got {order!r}")
    return int(order)
