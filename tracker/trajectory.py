"""A smooth joint path: one C² curve q(s) through a tracked run's poses, in the path's arc length.

A run (:class:`tracker.result.TrackResult`) is a chain of series segments q_k(λ), σ_k(λ); where
two segments meet, their positions agree but their derivatives do not quite (each segment is
solved afresh at its own start, on its own corrective path), so a clock put on the run makes q̇
and q̈ jump at every pose. Here each pose s_k gets one value, slope and curvature in s,

.. math::  q_k, \\qquad q'_k = \\frac{q_\\lambda}{s_\\lambda}, \\qquad
           q''_k = \\frac{q_{\\lambda\\lambda} s_\\lambda - q_\\lambda s_{\\lambda\\lambda}}{s_\\lambda^3},

from the series (s = s_k + c_k σ_k(λ), with c_k the rescaling that makes segment k end at
s_{k+1}, as :func:`tracker.timing.timed_trajectory` does; at an interior pose the mean of the
segment ending there and the one starting there), and consecutive poses are joined by the
quintic Hermite polynomial with those six conditions (scipy's ``BPoly.from_derivatives``): the
curve is C² by construction. The smoothed curve is a new joint path, so its own distance from
the desired path is measured (:meth:`SmoothTrajectory.path_errors`), not assumed.

A speed law s(t) then gives q̇ = q'(s) ṡ and q̈ = q''(s) ṡ² + q'(s) s̈ (:meth:`SmoothTrajectory.timed`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.interpolate import BPoly

from .chain import Chain
from .exceptions import InvalidParameterError
from .jets import Jet, factorials
from .paths import Path
from .timing import TimedTrajectory

__all__ = ["SmoothTrajectory", "smooth"]


def _segment_derivatives(q0, ratios, rates, lam, scale):
    """(q, dq/ds, d²q/ds²) of one segment at λ, for s − s_k = scale · σ(λ)."""
    p = ratios.shape[1]
    fact = factorials(p + 1)
    powers = lam ** np.arange(p + 1)
    q = q0 + ratios @ (powers[1:] / fact[1:])
    q_l = ratios @ (powers[:p] / fact[:p])
    q_ll = ratios[:, 1:] @ (powers[: p - 1] / fact[: p - 1]) if p >= 2 else np.zeros(len(q0))
    s_l = scale * float(rates @ (powers[:p] / fact[:p]))
    s_ll = scale * float(rates[1:] @ (powers[: p - 1] / fact[: p - 1])) if p >= 2 else 0.0
    return q, q_l / s_l, (q_ll * s_l - q_l * s_ll) / s_l**3, s_l


class SmoothTrajectory:
    """The C² joint path q(s) of a run (module docstring): ``q(s)``, ``derivatives(s, order)``
    (order ≤ 2, w.r.t. s), ``s_range``, ``knots`` (the poses' arc lengths)."""

    def __init__(
        self,
        knots: np.ndarray,
        values: np.ndarray,
        slopes: np.ndarray,
        curvatures: np.ndarray,
        direction: float,
        s0: float,
    ):
        self.direction = direction
        self.knots = knots  # increasing progress u = direction (s - s0)
        self._s0 = float(s0)
        conditions = np.stack([values, slopes, curvatures], axis=1)  # (K, 3, n)
        self._poly = BPoly.from_derivatives(knots, conditions)

    @property
    def s0(self) -> float:
        """The arc length of the first pose [m]; the curve runs from there in ``direction`` (±1)."""
        return self._s0

    @property
    def n_joints(self) -> int:
        return int(self._poly.c.shape[-1])

    @property
    def length(self) -> float:
        """The arc length covered [m]."""
        return float(self.knots[-1])

    @property
    def s_range(self) -> tuple[float, float]:
        lo, hi = self._s(self.knots[0]), self._s(self.knots[-1])
        return (min(lo, hi), max(lo, hi))

    def _s(self, u):
        return self._s0 + self.direction * u

    def _u(self, s) -> np.ndarray:
        try:
            s = np.asarray(s, dtype=float)
        except (TypeError, ValueError) as e:
            raise InvalidParameterError(f"arc lengths must be numbers [m], got {s!r:.80}", "s", s) from e
        if not np.all(np.isfinite(s)):
            raise InvalidParameterError(f"arc lengths must be finite [m], got {s!r:.80}", "s", s)
        u = self.direction * (s - self._s0)
        tol = 1e-12 * max(1.0, abs(self.knots[-1]))
        if np.any(u < self.knots[0] - tol) or np.any(u > self.knots[-1] + tol):
            lo, hi = self.s_range
            bad = np.atleast_1d(np.asarray(s, dtype=float))[
                (np.atleast_1d(u) < self.knots[0] - tol) | (np.atleast_1d(u) > self.knots[-1] + tol)
            ]
            raise InvalidParameterError(f"arc length {bad[0]:.6g} m is outside the trajectory [{lo:.6g}, {hi:.6g}] m")
        return np.clip(u, self.knots[0], self.knots[-1])

    def q(self, s) -> np.ndarray:
        """q(s), shape (len(s), n) (or (n,))."""
        return self._poly(self._u(s))

    def derivatives(self, s, order: int = 2) -> np.ndarray:
        """d^i q/ds^i, i = 0..order (≤ 5), shape (order+1, len(s), n), in the path's arc length s."""
        u = np.atleast_1d(self._u(s))
        return np.stack([self._poly(u, nu=i) * self.direction**i for i in range(order + 1)])

    def path_errors(self, chain: Chain, path: Path, samples_per_segment: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """(s, distance) of the smoothed curve's P from the desired path [m] at ``samples_per_segment``
        points inside every segment and at the poses."""
        fractions = np.arange(samples_per_segment) / samples_per_segment
        u = (self.knots[:-1, None] + np.diff(self.knots)[:, None] * fractions[None, :]).ravel()
        u = np.append(u, self.knots[-1])
        s = self._s(u)
        points = chain.kinematics.positions(self._poly(u))
        distances = np.array([path.closest(p, s_guess=float(si)).distance for p, si in zip(points, s, strict=False)])
        return s, distances

    def max_error(self, chain: Chain, path: Path, samples_per_segment: int = 8) -> float:
        return float(self.path_errors(chain, path, samples_per_segment)[1].max())

    def timed(self, s_of_t: Callable, times) -> TimedTrajectory:
        """q, q̇, q̈ at ``times`` [s] for a speed law s(t) [m] (a function written with Python
        arithmetic and numpy functions, as :func:`tracker.timing.constant_speed`, or an object with
        ``rates(t)`` → (s, ṡ, s̈)). A time whose s(t) is outside the trajectory is an error."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        rates = np.array([_rates(s_of_t, t) for t in times])  # (T, 3)
        d = self.derivatives(rates[:, 0], 2)
        sd, sdd = rates[:, 1:2], rates[:, 2:3]
        out = np.stack([d[0], d[1] * sd, d[2] * sd**2 + d[1] * sdd])
        return TimedTrajectory(times, rates[:, 0], out)


def _rates(s_of_t, t: float) -> np.ndarray:
    if hasattr(s_of_t, "rates"):
        return np.asarray(s_of_t.rates(float(t)), dtype=float)
    value = s_of_t(Jet.variable(float(t), 2))
    if isinstance(value, Jet):
        return value.c[:3] * factorials(3)
    return np.array([float(value), 0.0, 0.0])


MAX_REFINEMENTS = 6  # halvings of a segment whose smoothed curve leaves the error limit


def smooth(
    result,
    chain: Chain | None = None,
    path: Path | None = None,
    error_limit: float | None = None,
    samples_per_segment: int = 8,
) -> SmoothTrajectory:
    """The C² joint path through the poses of a tracked run (module docstring).

    With ``chain`` and ``path`` the smoothed curve's distance from the path is measured
    (:meth:`SmoothTrajectory.path_errors`) and every segment where it exceeds ``error_limit``
    (default: the run's) gets knots inside it, taken from the segment's own series (which is
    within the limit), halving it up to MAX_REFINEMENTS times; the limit is then checked and an
    error raised if it still does not hold."""
    n_seg = result.n_steps
    if n_seg == 0:
        raise InvalidParameterError("the run has no steps to smooth")
    s = np.asarray(result.s, dtype=float)
    direction = 1.0 if s[-1] >= s[0] else -1.0
    u = direction * (s - s[0])
    if np.any(np.diff(u) <= 0):
        k = int(np.flatnonzero(np.diff(u) <= 0)[0])
        raise InvalidParameterError(
            f"the run does not advance between poses {k} and {k + 1} (s = {s[k]:.6g} m): "
            "no curve in the arc length through it"
        )
    limit = float(result.error_limit if error_limit is None else error_limit)
    pieces = np.ones(n_seg, dtype=int)  # knots per segment: at λ = j λ_k / pieces_k
    for _ in range(MAX_REFINEMENTS + 1):
        trajectory = _build(result, u, direction, float(s[0]), pieces)
        if chain is None or path is None:
            return trajectory
        ss, errors = trajectory.path_errors(chain, path, samples_per_segment)
        over = errors > limit
        if not np.any(over):
            return trajectory
        # the segments of the run holding the samples over the limit
        progress = direction * (ss[over] - s[0])
        bad = np.unique(np.clip(np.searchsorted(u, progress, side="right") - 1, 0, n_seg - 1))
        pieces[bad] *= 2
    raise InvalidParameterError(
        f"the smoothed curve is {errors.max():.3g} m from the path (limit {limit:g} m) even "
        f"with segments split {2**MAX_REFINEMENTS} times; track with a smaller error_limit"
    )


def _build(result, u: np.ndarray, direction: float, s0: float, pieces: np.ndarray) -> SmoothTrajectory:
    n_seg, _n = result.n_steps, result.q.shape[1]
    knots, values, slopes, curvatures = [], [], [], []
    previous_end = None  # (q', q'') of the segment ending at the current knot
    for k in range(n_seg):
        ratios, rates, lam = result.ratios[k], result.arc_length_rates[k], float(result.lambdas[k])
        p = ratios.shape[1]
        fact = factorials(p + 1)
        sigma_end = float(rates @ (lam ** np.arange(1, p + 1) / fact[1:]))
        scale = (u[k + 1] - u[k]) / sigma_end if sigma_end != 0 else 1.0
        for j in range(pieces[k] + 1):
            at = lam * j / pieces[k]
            q, dq, ddq, s_l = _segment_derivatives(result.q[k], ratios, rates, at, scale)
            if not np.isfinite(s_l) or abs(s_l) < 1e-12:
                raise InvalidParameterError(
                    f"segment {k} has a dwell of the path variable (ds/dλ = 0) near s = "
                    f"{s0 + direction * u[k]:.6g} m, a singular pose: q(s) has no finite "
                    "slope there"
                )
            if j == pieces[k]:
                previous_end = (dq, ddq)
                continue
            sigma = float(rates @ (at ** np.arange(1, p + 1) / fact[1:]))
            if j == 0 and previous_end is not None:  # a pose between two segments: the mean
                dq, ddq = 0.5 * (previous_end[0] + dq), 0.5 * (previous_end[1] + ddq)
            knots.append(u[k] + scale * sigma)
            values.append(result.q[k] if j == 0 else q)
            slopes.append(dq)
            curvatures.append(ddq)
    knots.append(u[-1])
    values.append(result.q[-1])
    slopes.append(previous_end[0])
    curvatures.append(previous_end[1])
    return SmoothTrajectory(
        np.array(knots), np.array(values, dtype=float), np.array(slopes), np.array(curvatures), direction, s0
    )
