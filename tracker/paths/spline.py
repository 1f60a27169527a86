"""A path through (or, smoothed, near) measured points: a parametric B-spline from
:func:`scipy.interpolate.splprep`, re-parameterized by arc length.

The spline x(u) is fitted in the chord-length parameter u ∈ [0, 1] (u_i ∝ Σ |p_i - p_{i-1}|),
converted to its piecewise polynomial form (:meth:`scipy.interpolate.PPoly.from_spline`), so
that the Taylor coefficients at any u are the local polynomial's, shifted:

.. math::  x(u_i + Δ + τ) = \\sum_m b_m τ^m,\\qquad b_m = \\sum_{p \\ge m} \\binom{p}{m} a_p Δ^{p-m},

and arc length comes by the table and series reversion of :class:`ReparameterizedPath`. The
same piecewise polynomial carries the closest-point Newton (:func:`._kernels.newton_closest`): a
closest point lies on the spline itself, with no polish.

Smoothness: a degree-k spline is C^(k-1) at its knots; its k-th derivative is piecewise
constant, so R^(k)(s) exists everywhere (one-sided at knots) and nothing beyond it. ``derivatives``
gives orders up to k; a tracking order p uses derivatives up to p + 1 (the rejoining correction
differentiates once more), so the tracking order for which every derivative used is continuous is
p ≤ k - 1 (:attr:`SplinePath.smoothness`). The default degree 5 (scipy's largest) tracks to order 4.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidPathError
from . import _kernels
from .arclength import ReparameterizedPath
from .base import real, real_array

#: the largest |coordinate| of a spline's points [m]: the fit squares distances, and 1e150² is
#: past float64 (points at 1e300 were reported as coinciding, their chords overflowed)
MAX_COORDINATE = 1e150


class SplinePath(ReparameterizedPath):
    """A parametric spline of ``degree`` k (1 to 5) through ``points`` (N, 3), N > k, consecutive
    points distinct; ``smoothing`` ≥ 0 is scipy's bound on Σ |x(u_i) - p_i|² [m²] (0: through every
    point; for points with noise σ about N σ²)."""

    def __init__(self, points: ArrayLike, degree: int = 5, smoothing: float = 0.0, panels: int | None = None) -> None:
        from scipy.interpolate import PPoly, splprep

        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or not 1 <= degree <= 5:
            raise InvalidPathError(f"degree must be a whole number from 1 to 5 (scipy's splines), got {degree!r}")
        smoothing = real(smoothing, "smoothing", " [m²]")
        if smoothing < 0:
            raise InvalidPathError(f"smoothing must be >= 0 [m²], got {smoothing!r}")
        pts = real_array(points, "points", "an (N, 3) array of numbers [m]")
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] <= degree:
            raise InvalidPathError(f"points must be an (N, 3) array with N > degree = {degree}, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise InvalidPathError("points must be finite")
        largest = float(np.max(np.abs(pts)))
        if largest > MAX_COORDINATE:
            i = int(np.argmax(np.max(np.abs(pts), axis=1)))
            raise InvalidPathError(
                f"point {i} has a coordinate of {largest:.3g} m: points lie within ±{MAX_COORDINATE:g} m (beyond, "
                "the spline's fit squares them past float64)"
            )
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.min(chords) <= 1e-12 * max(1.0, float(np.max(chords))):
            i = int(np.argmin(chords))
            raise InvalidPathError(
                f"points {i} and {i + 1} coincide ({pts[i].tolist()}): consecutive points must be distinct"
            )
        u = np.concatenate([[0.0], np.cumsum(chords)]) / np.sum(chords)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                (knots, coeffs, k), _ = splprep(pts.T, u=u, k=int(degree), s=smoothing)
            except (ValueError, TypeError, RuntimeWarning, UserWarning) as e:
                raise InvalidPathError(
                    f"scipy could not fit a degree-{degree} spline with smoothing {smoothing:g} "
                    f"to these {len(pts)} points: {e}"
                ) from e
        self.points, self.degree, self.smoothing = pts, int(degree), smoothing
        self.smoothness = self.degree - 1
        self.max_order = self.degree
        pieces = [PPoly.from_spline((knots, np.asarray(c), k)) for c in coeffs]
        # the intervals of non-zero length (the end knots repeat), a_p of each, power p ascending:
        # x(u) = Σ_p a_p (u - u_i)^p on [u_i, u_{i+1}], shape (pieces, k+1, 3)
        keep = np.flatnonzero(np.diff(pieces[0].x) > 0)
        origins = pieces[0].x[keep]
        breaks = np.concatenate([origins, [pieces[0].x[keep[-1] + 1]]])
        local = np.ascontiguousarray(np.stack([pp.c[::-1, keep].T for pp in pieces], axis=-1))
        self._curve = (breaks, origins, local)  # the spline itself: closest points need no polish
        self._curve_exact = True
        super().__init__((0.0, 1.0), panels or max(16, min(256, 4 * len(pts))))
        self._build_map()

    def _order_message(self, order: int) -> str:
        return (
            f"a degree-{self.degree} spline has derivatives up to order {self.degree} (C^{self.smoothness} at its "
            f"knots), asked for {order}; track with order <= {self.smoothness} or fit a higher degree (up to 5)"
        )

    def taylor(self, t: float, order: int) -> np.ndarray:
        """Normalized Taylor coefficients of x at u = t, shape (3, order+1) (zero past the degree):
        the local polynomial of t's interval, shifted (:func:`._kernels.shifted_series`)."""
        breaks, origins, local = self._pieces()
        i = _kernels.locate(breaks, t)
        out = np.empty((3, order + 1))
        _kernels.shifted_series(local, i, t - origins[i], order + 1, out)
        return out
