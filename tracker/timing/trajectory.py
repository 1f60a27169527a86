"""A smooth joint path: one C² curve q(s) through a tracked run's poses, in the path's arc length,
kept within the run's error limit of the path at every s.

A run (:class:`tracker.tracking.result.TrackResult`) is a chain of series segments q_k(λ), σ_k(λ); where
two segments meet, their positions agree but their derivatives do not quite (each segment is
solved afresh at its own start, on its own corrective path), so a clock put on the run makes q̇
and q̈ jump at every pose. Here each pose s_k gets one value, slope and curvature in s,

.. math::  q_k, \\qquad q'_k = \\frac{q_\\lambda}{s_\\lambda}, \\qquad
           q''_k = \\frac{q_{\\lambda\\lambda} s_\\lambda - q_\\lambda s_{\\lambda\\lambda}}{s_\\lambda^3},

from the series (s = s_k + c_k σ_k(λ), with c_k the rescaling that makes segment k end at
s_{k+1}, as :func:`tracker.timing.timed.timed_trajectory` does; at an interior pose the mean of the
segment ending there and the one starting there), and consecutive poses are joined by the
quintic Hermite polynomial with those six conditions (scipy's ``BPoly.from_derivatives``): the
curve is C² by construction.

The smoothed curve is a new joint path, so its own distance from the desired path is *bounded*,
not assumed (:func:`tracker.timing.onpath.certify`): between samples h apart (in the curve's progress
u) with closest points Δs apart, the distance exceeds the larger sampled one by at most
2·(h²/8·max|d²P/du²| + Δs²/8·max κ), and intervals are bisected until that bound is within the
limit. Where it is not, the segment gets knots inside it, taken from its own series (q, q′, q″
of q_k(λ) at λ = j λ_k / m), doubling m up to 2^MAX_REFINEMENTS; a segment that still cannot be
kept is an error (:class:`tracker.exceptions.TrajectoryOffPathError`), never a curve off the
path — except in a step whose ds/dλ nearly vanishes (a fold just ahead), where the curve ends
instead. A run that folds back at its end (it stops ``unreachable`` at the edge of the reach) is
smoothed over its regular stretch only (:func:`tracker.timing.onpath.regular_segments`), with a
:class:`tracker.exceptions.TrajectoryTrimmedWarning` and the reason in
:attr:`SmoothTrajectory.trimmed`.

A speed law s(t) then gives q̇ = q'(s) ṡ and q̈ = q''(s) ṡ² + q'(s) s̈ (:meth:`SmoothTrajectory.timed`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from math import comb
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import BPoly

from ..checks import check_positive
from ..exceptions import (
    InvalidOrderError,
    InvalidParameterError,
    IrregularRunError,
    TrajectoryError,
    TrajectoryOffPathError,
    TrajectoryTrimmedWarning,
)
from ..kinematics.chain import Chain
from ..paths import Path
from ..tracking.result import TrackResult
from .onpath import (
    FOLD_SHARE,
    Check,
    Segment,
    certify,
    check_run_context,
    fmt,
    fold_cut,
    fold_share,
    regular_segments,
    trim_message,
)
from .speed import as_speed_law


@dataclass(frozen=True)
class TimedTrajectory:
    """Joint motion sampled at ``times`` [s]: ``derivatives[i]`` is d^i q/dt^i, shape
    (order+1, len(times), n); ``s`` the arc length at each time [m]; ``trimmed`` None, or why the
    motion covers only part of the run (it folds back at its end: :mod:`tracker.timing.onpath`)."""

    times: np.ndarray
    s: np.ndarray
    derivatives: np.ndarray
    trimmed: str | None = None

    @property
    def q(self) -> np.ndarray:
        return self.derivatives[0]

    @property
    def qd(self) -> np.ndarray:
        return self.derivatives[1]

    @property
    def qdd(self) -> np.ndarray:
        return self.derivatives[2]


__all__ = ["SmoothTrajectory", "TimedTrajectory", "smooth"]

MAX_REFINEMENTS = 6  # doublings of the knots inside a segment whose smoothed curve leaves the error limit
DEFAULT_SAMPLES = 16  # samples per piece the bound starts from (it bisects where it needs more)
MAX_DERIVATIVE = 5  # a quintic: derivatives of order > 5 vanish
U = TypeVar("U", float, np.ndarray)  # progress along the curve: one value or an array of them


def check_samples(value: object, name: str = "samples_per_segment") -> int:
    """A whole number of samples >= 1 (0, None or a float would switch a check off or crash)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidParameterError(
            f"{name} must be a whole number >= 1 (samples inside each piece of the curve), got {value!r:.80}",
            name,
            value,
        )
    return int(value)


class SmoothTrajectory:
    """The C² joint path q(s) of a run (module docstring): ``q(s)``, ``derivatives(s, order)``
    (w.r.t. s), ``s_range``, ``knots`` (the progress u = direction·(s − s0) of every knot).

    Made by :func:`smooth`, which sets ``error_limit`` (the limit kept [m]), ``error_bound`` (the
    bound of the curve's distance from the path that was certified under it [m]) and ``trimmed``
    (None, or why the curve ends before the run does); built directly, it is unchecked."""

    def __init__(
        self,
        knots: np.ndarray,
        values: np.ndarray,
        slopes: np.ndarray,
        curvatures: np.ndarray,
        direction: float,
        s0: float,
        *,
        error_limit: float | None = None,
        error_bound: float | None = None,
        trimmed: str | None = None,
    ):
        self.direction = direction
        self.knots = knots  # increasing progress u = direction (s - s0)
        self._s0 = float(s0)
        conditions = np.stack([values, slopes, curvatures], axis=1)  # (K, 3, n)
        self._poly = BPoly.from_derivatives(knots, conditions)
        self._pieces = [self._poly] + [self._poly.derivative(nu) for nu in (1, 2, 3)]
        self.error_limit, self.error_bound, self.trimmed = error_limit, error_bound, trimmed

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

    def _s(self, u: U) -> U:
        return self._s0 + self.direction * u

    def _u(self, s: ArrayLike) -> np.ndarray:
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
            raise InvalidParameterError(
                f"arc length {bad[0]:.6g} m is outside the trajectory [{fmt(lo)}, {fmt(hi)}] m"
                + (f" ({self.trimmed})" if self.trimmed else ""),
                "s",
                bad[0],
            )
        return np.clip(u, self.knots[0], self.knots[-1])

    def q(self, s: ArrayLike) -> np.ndarray:
        """q(s), shape (len(s), n) (or (n,))."""
        return self._poly(self._u(s))

    def derivatives(self, s: ArrayLike, order: int = 2) -> np.ndarray:
        """d^i q/ds^i, i = 0..order (order a whole number in 0..5), shape (order+1, len(s), n), in the
        path's arc length s."""
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order <= MAX_DERIVATIVE:
            err = InvalidOrderError(
                f"order must be a whole number in 0..{MAX_DERIVATIVE} (the curve is quintic in s), got {order!r:.80}"
            )
            err.value, err.valid = order, (0, MAX_DERIVATIVE)
            raise err
        u = np.atleast_1d(self._u(s))
        return np.stack([self._poly(u, nu=i) * self.direction**i for i in range(order + 1)])

    def _evaluate(self, pieces: np.ndarray, u: np.ndarray) -> np.ndarray:
        """q, q', q'', q''' in u at each (piece, u), each from the piece's own polynomial (q''' jumps
        at the knots, so a sample at a knot takes the side of its interval): (4, N, n)."""
        x = self._poly.x
        t = np.clip((u - x[pieces]) / (x[pieces + 1] - x[pieces]), 0.0, 1.0)
        out = []
        for poly in self._pieces:
            c = poly.c  # (k+1, m, n): Bernstein coefficients of each piece, on its own [0, 1]
            k = c.shape[0] - 1
            basis = np.stack([comb(k, i) * t**i * (1.0 - t) ** (k - i) for i in range(k + 1)])  # (k+1, N)
            out.append(np.einsum("iN,iNj->Nj", basis, c[:, pieces, :]))
        return np.stack(out)

    def check(self, chain: Chain, path: Path, limit: float, samples_per_segment: int = DEFAULT_SAMPLES) -> Check:
        """The bound of the curve's distance from ``path`` against ``limit`` [m]
        (:func:`tracker.timing.onpath.certify`); ``Check.ok`` says whether it holds everywhere, ``Check.bound``
        is the largest bound [m]."""
        per = check_samples(samples_per_segment)
        limit = check_positive(limit, "limit", "m")
        return certify(
            self._evaluate, lambda pieces, u: self._s(u), self.knots[:-1], self.knots[1:], chain, path, limit, per
        )

    def path_errors(self, chain: Chain, path: Path, samples_per_segment: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """(s, distance) of the smoothed curve's P from the desired path [m] at ``samples_per_segment``
        points inside every piece and at the knots (samples only: :meth:`check` bounds between them)."""
        per = check_samples(samples_per_segment)
        fractions = np.arange(per) / per
        u = (self.knots[:-1, None] + np.diff(self.knots)[:, None] * fractions[None, :]).ravel()
        u = np.append(u, self.knots[-1])
        s = self._s(u)
        points = chain.kinematics.positions(self._poly(u))
        distances = np.array([path.closest(p, s_guess=float(si)).distance for p, si in zip(points, s, strict=False)])
        return s, distances

    def sampled_max_error(self, chain: Chain, path: Path, samples_per_segment: int = 8) -> float:
        """The largest distance [m] of the curve's point from ``path`` over
        :meth:`path_errors`' samples (a measure of a chain and a path, hence a method; a result's
        ``max_error`` is a property)."""
        return float(self.path_errors(chain, path, samples_per_segment)[1].max())

    def timed(self, s_of_t: Callable, times: ArrayLike) -> TimedTrajectory:
        """q, q̇, q̈ at ``times`` [s] for a speed law s(t) [m] (a function written with Python
        arithmetic and numpy functions, as :func:`tracker.timing.timed.constant_speed`, or a
        :class:`tracker.timing.speed.SpeedLaw`). A time whose s(t) is outside the trajectory is an error."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        law = as_speed_law(s_of_t)
        rates = np.array([law.rates(float(t)) for t in times], dtype=float).reshape(-1, 3)  # (T, 3)
        d = self.derivatives(rates[:, 0], 2)
        sd, sdd = rates[:, 1:2], rates[:, 2:3]
        out = np.stack([d[0], d[1] * sd, d[2] * sd**2 + d[1] * sdd])
        return TimedTrajectory(times, rates[:, 0], out, trimmed=self.trimmed)


def smooth(
    result: TrackResult,
    chain: Chain | None = None,
    path: Path | None = None,
    error_limit: float | None = None,
    samples_per_segment: int = DEFAULT_SAMPLES,
) -> SmoothTrajectory:
    """The C² joint path through the poses of a tracked run, within ``error_limit`` [m] of the path
    at every arc length (module docstring).

    ``chain`` and ``path`` default to the run's own (a run from :func:`tracker.track` carries
    them; a run loaded from a file does not, and is refused without them — the curve is only
    returned checked: :class:`tracker.exceptions.UncheckedRunError`). ``error_limit`` defaults
    to the run's and may be smaller, not larger (its poses are only promised within the run's).
    ``samples_per_segment`` (a whole number >= 1) are the samples inside each piece the bound
    starts from; it bisects wherever it needs more.

    Where the curve leaves the limit, the segment gets knots from its own series, doubled up to
    MAX_REFINEMENTS times; if it still does not hold, :class:`tracker.exceptions.TrajectoryOffPathError`.
    A run that folds back at its end is smoothed over its regular stretch, with a
    :class:`tracker.exceptions.TrajectoryTrimmedWarning` and the reason in ``trimmed``; so is a run
    with a step whose ds/dλ nearly vanishes (below FOLD_SHARE of its start value: a fold just
    ahead, q′(s) ~ 1/(ds/dλ)) where even the most refined curve leaves the limit — the curve ends
    in that step, where ds/dλ has fallen to FOLD_SHARE. A run with no regular stretch is an
    :class:`tracker.exceptions.IrregularRunError`."""
    per = check_samples(samples_per_segment)
    if result.n_steps == 0:
        raise InvalidParameterError("the run has no steps to smooth")
    run_limit = float(result.error_limit)
    if error_limit is None:
        limit = run_limit
    else:
        limit = check_positive(error_limit, "error_limit", "m")
        if limit > run_limit:
            raise InvalidParameterError(
                f"error_limit must be > 0 and at most the run's {run_limit:g} m (its poses are only promised "
                f"within it), got {error_limit!r}",
                "error_limit",
                error_limit,
            )
    chain, path = check_run_context(result, chain, path)
    s = np.asarray(result.s, dtype=float)
    direction = 1.0 if s[-1] >= s[0] else -1.0
    u = direction * (s - s[0])
    if np.any(np.diff(u) <= 0):
        k = int(np.flatnonzero(np.diff(u) <= 0)[0])
        raise InvalidParameterError(
            f"the run does not advance between poses {k} and {k + 1} (s = {s[k]:.6g} m): "
            "no curve in the arc length through it"
        )
    segments, trimmed = regular_segments(result, chain, path)
    pieces = np.ones(len(segments), dtype=int)  # knots per segment: at λ = j λ_k / pieces_k
    while True:
        trajectory, owner = _build(segments, pieces, direction, float(s[0]), _end_pose(result, segments))
        check = trajectory.check(chain, path, limit, per)
        if check.ok:
            trajectory.error_limit, trajectory.error_bound, trajectory.trimmed = limit, check.bound, trimmed
            if trimmed:
                warnings.warn(trimmed, TrajectoryTrimmedWarning, stacklevel=2)
            return trajectory
        bad = np.unique(owner[check.bad])
        widths = np.array([seg.u1 - seg.u0 for seg in segments])[bad]
        room = (pieces[bad] < 2**MAX_REFINEMENTS) & (widths / (2 * pieces[bad]) > 1e-10 * max(1.0, u[-1]))
        # a segment split as far as it goes, in or just after a step whose ds/dλ nearly vanishes (q'(s) ~
        # 1/(ds/dλ): a fold just ahead, whose slope also skews the pose they share): end the curve there,
        # where ds/dλ has fallen to FOLD_SHARE
        stuck = [i for i, r in zip(bad, room, strict=True) if not r]
        folding = sorted(
            j
            for j in {*stuck, *(i - 1 for i in stuck if i > 0)}
            if segments[j].lam == result.lambdas[segments[j].index]
            and fold_share(result, segments[j].index) < FOLD_SHARE
        )
        if folding:
            i = folding[0]
            k = segments[i].index
            kept = fold_cut(result, chain, path, k)
            segments = segments[:i] + ([kept] if kept is not None else [])
            why = (
                f"in step {k} (from s = {fmt(s[k])} m) ds/dλ falls to {fold_share(result, k):.2g} of its value at "
                "the step's start, nearly a fold, where no C² curve through the poses kept the limit"
            )
            trimmed = trim_message(result, segments, why, kept is not None)
            pieces = pieces[:i] if kept is None else np.append(pieces[:i], 1)
            continue
        if not room.any():  # every segment over the limit is split as far as it goes
            break
        pieces[bad[room]] *= 2
    steps = sorted({segments[i].index for i in bad})
    series = series_check(segments, chain, path, limit, float(s[0]), direction, per, only=bad)
    why = (
        f"the run's own motion in step(s) {steps} comes {series.bound:.3g} m from the path between its poses "
        "(the poses were measured, the motion between them was not)"
        if not series.ok
        else f"through step(s) {steps}, split into {2**MAX_REFINEMENTS} pieces each, the curve still leaves it"
    )
    raise TrajectoryOffPathError(
        f"no C² curve through the run's poses keeps {limit:g} m from the path: {why}; the smoothed curve's "
        f"bound is {check.bound:.3g} m near s = {check.s:.6g} m. Track with a smaller error_limit",
        check.bound,
        limit,
        check.s,
    )


def series_check(
    segments: list[Segment],
    chain: Chain,
    path: Path,
    limit: float,
    s0: float,
    direction: float,
    per: int,
    only: Iterable[int] | None = None,
) -> Check:
    """The bound of the run's own series q_k(λ) over its segments (all, or those listed in
    ``only``) against ``limit`` [m]: each segment in μ = λ/λ_k ∈ [0, 1], d^ν q/dμ^ν = λ_k^ν d^ν q/dλ^ν."""
    chosen = [segments[i] for i in (range(len(segments)) if only is None else only)]

    def evaluate(pieces: np.ndarray, mu: np.ndarray) -> np.ndarray:
        out = np.zeros((4, len(mu), len(chosen[0].q0)))
        for j in np.unique(pieces):
            at = pieces == j
            seg = chosen[j]
            out[:, at] = seg.joint_derivatives(mu[at] * seg.lam, 4) * (seg.lam ** np.arange(4))[:, None, None]
        return out

    def s_guess(pieces: np.ndarray, mu: np.ndarray) -> np.ndarray:
        out = np.zeros(len(mu))
        for j in np.unique(pieces):
            at = pieces == j
            seg = chosen[j]
            out[at] = s0 + direction * (seg.u0 + seg.scale * seg.sigma_derivatives(mu[at] * seg.lam, 1)[0, :])
        return out

    return certify(evaluate, s_guess, np.zeros(len(chosen)), np.ones(len(chosen)), chain, path, limit, per)


def _end_pose(result: TrackResult, segments: list[Segment]) -> np.ndarray | None:
    """The run's pose where the last kept segment ends, or None if it ends inside its step."""
    last = segments[-1]
    return np.asarray(result.q[last.index + 1], dtype=float) if last.lam == result.lambdas[last.index] else None


def _build(
    segments: list[Segment], pieces: np.ndarray, direction: float, s0: float, end_q: np.ndarray | None = None
) -> tuple[SmoothTrajectory, np.ndarray]:
    """The quintic Hermite curve through the segments' poses (and ``pieces`` − 1 knots inside each,
    from its own series), ending at ``end_q`` (default: the last series' end), and the segment each
    piece of it belongs to."""
    knots: list = []
    values: list = []
    slopes: list = []
    curvatures: list = []
    owner: list = []
    previous_end: tuple | None = None  # (q', q'', q) of the segment ending at the current knot
    for i, (seg, m) in enumerate(zip(segments, pieces, strict=True)):
        ats = seg.lam * np.arange(m + 1) / m
        qd = seg.joint_derivatives(ats, 3)  # (3, m+1, n): q and its λ-derivatives
        sd = seg.sigma_derivatives(ats, 3) * seg.scale  # (3, m+1): u − u0 and its λ-derivatives
        s_l, s_ll = sd[1][:, None], sd[2][:, None]
        if not np.all(np.isfinite(s_l)) or np.any(np.abs(s_l) < 1e-12):
            raise IrregularRunError(
                f"step {seg.index} has a dwell of the path variable (ds/dλ = 0) near s = "
                f"{s0 + direction * seg.u0:.6g} m, a singular pose: q(s) has no finite slope there",
                s0 + direction * seg.u0,
            )
        dq = qd[1] / s_l
        ddq = (qd[2] * s_l - qd[1] * s_ll) / s_l**3
        for j in range(m):
            slope, curvature = dq[j], ddq[j]
            if j == 0 and previous_end is not None:  # a pose between two segments: the mean
                slope, curvature = 0.5 * (previous_end[0] + slope), 0.5 * (previous_end[1] + curvature)
            knots.append(seg.u0 if j == 0 else seg.u0 + sd[0][j])
            values.append(seg.q0 if j == 0 else qd[0][j])
            slopes.append(slope)
            curvatures.append(curvature)
            owner.append(i)
        previous_end = (dq[m], ddq[m], qd[0][m])
    last = segments[-1]
    assert previous_end is not None  # a run has at least one segment
    knots.append(last.u1)
    values.append(previous_end[2] if end_q is None else end_q)
    slopes.append(previous_end[0])
    curvatures.append(previous_end[1])
    knots_array = np.array(knots)
    if not np.all(np.diff(knots_array) > 0):
        k = int(np.flatnonzero(np.diff(knots_array) <= 0)[0])
        raise TrajectoryError(
            f"the knots of the smoothed curve do not increase at s = {s0 + direction * knots_array[k]:.6g} m (the "
            "run's arc-length series fold there)"
        )
    trajectory = SmoothTrajectory(
        knots_array, np.array(values, dtype=float), np.array(slopes), np.array(curvatures), direction, s0
    )
    return trajectory, np.array(owner, dtype=int)
