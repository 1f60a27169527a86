"""Keeping a joint curve on the desired path: a sampled bound of its distance, and the regular
stretch of a run that can be timed.

**The bound.** Let q(t) be a joint curve in any parameter t and P(t) = P(q(t)) its point. Take
two samples t_a < t_b (h = t_b − t_a) with closest points R(s_a), R(s_b) on the path at
distances d_a, d_b. For t = t_a + θh (θ ∈ [0, 1]) compare P(t) with the point R(s_a + θΔs),
Δs = s_b − s_a, of the path:

.. math::  P(t) − R(s_a + θΔs) = \\big[(1−θ)(P_a − R_a) + θ(P_b − R_b)\\big]
           + \\big[P(t) − \\ell_P(θ)\\big] − \\big[R(s_a + θΔs) − \\ell_R(θ)\\big],

with ℓ_P, ℓ_R the chords of P and R between the samples. The first bracket is at most
max(d_a, d_b) long (a convex combination); a chord's error is at most θ(1−θ)/2 ≤ 1/8 of the
range's squared length times the largest second derivative (the Peano kernel of linear
interpolation is ≥ 0, so this holds for vectors, in norm). So, at every t between the samples,

.. math::  \\operatorname{dist}(P(t), R) \\le \\max(d_a, d_b)
           + \\tfrac{h^2}{8} \\max_{[t_a, t_b]} |P''| + \\tfrac{Δs^2}{8} \\max_{[s_a, s_b]} |R''|

(|R''| = κ in arc length). The maxima are taken as the larger end value plus the largest
third derivative at the ends times the half-width, times :data:`SAFETY` = 2 on the whole
correction:
M_P = max(|P''_a|, |P''_b|) + h·max(|P'''_a|, |P'''_b|), M_R likewise with R''' and Δs;
P'' and P''' are exact (the jets of P along q's own Taylor series, one compiled call for every
sample), R'' and R''' are the path's own. Intervals whose bound exceeds the limit while their
samples do not are bisected (the correction falls 4× each time) until the bound holds; the
check passes when every interval's bound is within the limit. The one assumption is that
|P''| and |R''| within an interval stay below that estimate, i.e. they do not grow by more than
twice their third-derivative slope between samples — what the bisection makes true as h → 0.

**The regular stretch.** A run's segment k follows q_k(λ), s_k(λ) = s_k + d·σ_k(λ) (σ the
path's arc length in the direction of travel d); timing in s needs λ(s), so σ_k must be
monotone over the step. At a fold of the reach (a run that stops `unreachable` at its edge)
ds/dλ changes sign: there q(s) has an infinite slope (q′ = q_λ/s_λ), and no finite joint rate
moves P along the path at a finite speed. :func:`regular_segments` keeps the segments before the
first one whose ds/dλ changes sign, and of that one the part up to where ds/dλ has fallen to
half its value at the step's start (so q′(s) at most doubles there); a stalled tail (the last
steps each advancing less than :data:`tracker.tracking.track.STALL_SHARE` of the longest, P dithering at
the edge) is dropped too. The rest of the run cannot be timed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import IrregularRunError, UncheckedRunError
from ..kinematics.chain import Chain
from ..kinematics.forward import position_series
from ..kinematics.jets import factorials
from ..paths import Path
from ..tracking.result import TrackResult
from ..tracking.track import STALL_SHARE

SAFETY = 2.0  # on the chord corrections of the bound (module docstring)
MAX_ROUNDS = 24  # bisections of an interval whose bound is over the limit while its samples are not
MAX_SAMPLES = 400_000  # total samples of one check
FOLD_SHARE = 0.5  # a folding step is kept up to where ds/dλ has fallen to this share of its start value
Sampler = Callable[[np.ndarray, np.ndarray], np.ndarray]  # (pieces, t) -> values at each (piece, t)


@dataclass(frozen=True)
class Check:
    """The outcome of :func:`certify`: ``bound`` the largest bound of the distance over every
    interval [m], ``distance`` the largest sampled distance [m] and ``s`` where, ``bad`` the
    pieces with an interval over the limit, ``samples`` how many points were measured."""

    bound: float
    distance: float
    s: float
    bad: np.ndarray
    samples: int

    @property
    def ok(self) -> bool:
        return self.bad.size == 0


def _measure(
    evaluate: Sampler, s_guess: Sampler, chain: Chain, path: Path, piece: np.ndarray, t: np.ndarray
) -> np.ndarray:
    derivs = evaluate(piece, t)  # (4, N, n): q, q', q'', q''' in t
    a = np.ascontiguousarray(np.stack([derivs[0], derivs[1], derivs[2] / 2.0, derivs[3] / 6.0], axis=-1))
    jets = position_series(chain.kinematics, a)  # (N, 3, 4), normalized
    points = jets[:, :, 0]
    p2 = 2.0 * np.linalg.norm(jets[:, :, 2], axis=1)
    p3 = 6.0 * np.linalg.norm(jets[:, :, 3], axis=1)
    lo, hi = path.s_range
    guesses = np.clip(s_guess(piece, t), lo, hi)
    order = 3 if path.max_order is None else min(3, int(path.max_order))
    n = len(t)
    d, s, k2, k3 = np.empty(n), np.empty(n), np.empty(n), np.zeros(n)
    for i in range(n):
        near = path.closest(points[i], s_guess=float(guesses[i]))
        d[i], s[i] = near.distance, near.s
        r = path.derivatives(near.s, order)
        k2[i] = np.linalg.norm(r[2])
        if order >= 3:
            k3[i] = np.linalg.norm(r[3])
    if order < 3:  # no third derivative to bound the curvature's growth: double it instead
        k2 = 2.0 * k2
    return np.stack([d, s, p2, p3, k2, k3])  # (6, N)


def certify(
    evaluate: Sampler,
    s_guess: Sampler,
    starts: ArrayLike,
    ends: ArrayLike,
    chain: Chain,
    path: Path,
    limit: float,
    per_piece: int,
) -> Check:
    """Check a piecewise joint curve against ``limit`` [m] by the bound of the module docstring.

    Piece j runs over the parameter interval [starts[j], ends[j]]; ``evaluate(pieces, t)`` gives
    (4, N, n): q and its first three derivatives in t at each (piece, t) — each piece's own, so
    a curve whose rates jump between pieces is bounded correctly; ``s_guess(pieces, t)`` the
    arc lengths the curve is meant to be at. Each piece starts with ``per_piece`` + 1 samples."""
    starts, ends = np.asarray(starts, dtype=float), np.asarray(ends, dtype=float)
    fractions = np.linspace(0.0, 1.0, per_piece + 1)
    piece = np.repeat(np.arange(len(starts)), per_piece + 1)
    t = (starts[:, None] + (ends - starts)[:, None] * fractions[None, :]).ravel()
    values = _measure(evaluate, s_guess, chain, path, piece, t)
    for round_ in range(MAX_ROUNDS + 1):
        d, s, p2, p3, k2, k3 = values
        a = np.flatnonzero(piece[1:] == piece[:-1])
        b = a + 1
        h, ds = t[b] - t[a], np.abs(s[b] - s[a])
        m_p = np.maximum(p2[a], p2[b]) + h * np.maximum(p3[a], p3[b])
        m_r = np.maximum(k2[a], k2[b]) + ds * np.maximum(k3[a], k3[b])
        sampled = np.maximum(d[a], d[b])
        bound = sampled + SAFETY * (h * h * m_p + ds * ds * m_r) / 8.0
        over_pieces = np.unique(piece[a][sampled > limit])
        unresolved = (bound > limit) & ~np.isin(piece[a], over_pieces) & (h > 0)
        if not unresolved.any() or len(t) > MAX_SAMPLES or round_ == MAX_ROUNDS:
            break  # the bound above is the one of the samples measured
        new_piece, new_t = piece[a][unresolved], 0.5 * (t[a] + t[b])[unresolved]
        new_values = _measure(evaluate, s_guess, chain, path, new_piece, new_t)
        order = np.lexsort((np.concatenate([t, new_t]), np.concatenate([piece, new_piece])))
        piece = np.concatenate([piece, new_piece])[order]
        t = np.concatenate([t, new_t])[order]
        values = np.concatenate([values, new_values], axis=1)[:, order]
    bad = np.unique(piece[a][bound > limit])
    worst = int(np.argmax(d))
    return Check(float(bound.max()), float(d[worst]), float(s[worst]), bad, len(t))


# -- a run's segments ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Segment:
    """Step ``index`` of a run, as timed: q(λ) = q0 + Σ ratios[:, i−1] λ^i/i!, σ(λ) = Σ rates[i−1]
    λ^i/i! (the step's own arc-length series), over λ from 0 to ``lam``; its progress along the
    run u = u0 + scale·σ(λ) runs from ``u0`` to ``u1`` (``scale`` makes it end at the measured
    closest point)."""

    index: int
    q0: np.ndarray
    ratios: np.ndarray
    rates: np.ndarray
    lam: float
    u0: float
    u1: float
    scale: float

    def joint_derivatives(self, lam: ArrayLike, count: int = 4) -> np.ndarray:
        """d^i q/dλ^i, i = 0..count−1, at each λ: shape (count, N, n)."""
        coeffs = np.concatenate([np.asarray(self.q0, dtype=float)[:, None], self.ratios], axis=1)
        return _series_derivatives(coeffs, lam, count)

    def sigma_derivatives(self, lam: ArrayLike, count: int = 3) -> np.ndarray:
        """d^i σ/dλ^i, i = 0..count−1, at each λ: shape (count, N)."""
        coeffs = np.concatenate([[0.0], self.rates])[None, :]
        return _series_derivatives(coeffs, lam, count)[:, :, 0]

    def sigma(self, lam: float) -> float:
        return float(self.sigma_derivatives(lam, 1)[0, 0])


def _series_derivatives(coeffs: np.ndarray, lam: ArrayLike, count: int) -> np.ndarray:
    """d^ν/dλ^ν of Σ_i coeffs[:, i] λ^i/i! (coeffs: derivatives at 0), ν < count: (count, N, rows)."""
    lam = np.atleast_1d(np.asarray(lam, dtype=float))
    p = coeffs.shape[1] - 1
    fact = factorials(p + 1)
    out = np.zeros((count, lam.size, coeffs.shape[0]))
    for nu in range(count):
        for i in range(nu, p + 1):
            out[nu] += np.outer(lam ** (i - nu) / fact[i - nu], coeffs[:, i])
    return out


def _progress_rate(rates: np.ndarray, lam: float, mu: np.ndarray) -> np.ndarray:
    """d(progress)/dμ at λ = μ·lam: σ′(μ lam) · lam (σ is R's arc length in the direction of travel,
    s = s_k + d·σ: :func:`tracker.tracking.correction.corrective_coefficients`)."""
    p = rates.shape[0]
    fact = factorials(p + 1)
    x = mu * lam
    return lam * sum(rates[i] * x**i / fact[i] for i in range(p))


def fmt(x: float) -> str:
    """An arc length for a message: 6 digits, and 0 for a rounding-level one."""
    return f"{x:.6g}" if abs(x) > 1e-12 else "0"


_MU = np.linspace(0.0, 1.0, 2001)


def fold_share(result: TrackResult, k: int) -> float:
    """The smallest ds/dλ of step k over the step, as a share of its value at the step's start
    (≤ 0: the path variable folds back within the step; small: it nearly does)."""
    rate = _progress_rate(result.arc_length_rates[k], float(result.lambdas[k]), _MU)
    return float(rate.min() / rate[0]) if rate[0] > 0 else -np.inf


def fold_cut(result: TrackResult, chain: Chain, path: Path, k: int) -> Segment | None:
    """The part of step k up to where its ds/dλ has fallen to :data:`FOLD_SHARE` of its value at
    the step's start, as a segment ending at the measured closest point of its end (None if
    nothing of the step is left)."""
    s = np.asarray(result.s, dtype=float)
    direction = 1.0 if s[-1] >= s[0] else -1.0
    u = direction * (s - s[0])
    ratios, rates, lam = result.ratios[k], result.arc_length_rates[k], float(result.lambdas[k])
    q0 = np.asarray(result.q[k], dtype=float)
    rate = _progress_rate(rates, lam, _MU)
    if not rate[0] > 0:
        return None
    target = FOLD_SHARE * rate[0]
    j = int(np.argmax(rate <= target))
    lo_mu, hi_mu = _MU[j - 1], _MU[j]
    for _ in range(60):
        mid = 0.5 * (lo_mu + hi_mu)
        if _progress_rate(rates, lam, np.array([mid]))[0] > target:
            lo_mu = mid
        else:
            hi_mu = mid
    cut = lo_mu * lam
    draft = Segment(k, q0, ratios, rates, cut, u[k], u[k], 1.0)
    q_cut = draft.joint_derivatives(cut, 1)[0, 0]
    lo, hi = path.s_range
    guess = float(np.clip(s[k] + direction * draft.sigma(cut), lo, hi))
    u_cut = direction * (path.closest(chain.kinematics.positions(q_cut), s_guess=guess).s - s[0])
    sigma_cut = draft.sigma(cut)
    if not (u_cut > u[k] and sigma_cut > 0):
        return None
    return Segment(k, q0, ratios, rates, cut, u[k], u_cut, (u_cut - u[k]) / sigma_cut)


def trim_message(result: TrackResult, segments: list[Segment], why: str, cut: bool) -> str:
    """Why the curve ends where it does; IrregularRunError if nothing is left."""
    s = np.asarray(result.s, dtype=float)
    direction = 1.0 if s[-1] >= s[0] else -1.0
    if not segments:
        raise IrregularRunError(
            f"the run has no regular stretch to smooth or time: {why}; it stopped: {result.stop_reason or 'unknown'}. "
            "Start the run farther from the edge of the reach or the singular pose",
            float(s[0]),
        )
    end_s = float(s[0] + direction * segments[-1].u1)
    return (
        f"the run is regular only up to s = {fmt(end_s)} m of its {fmt(s[0])} to {fmt(s[-1])} m "
        f"(it stopped: {result.stop_reason or 'unknown'}): {why}"
        + (f"; the curve ends where ds/dλ has fallen to {FOLD_SHARE:g} of its start value" if cut else "")
    )


def regular_segments(result: TrackResult, chain: Chain, path: Path) -> tuple[list[Segment], str | None]:
    """The run's segments up to its regular end (module docstring), and None or a message saying
    where the kept stretch ends and why. A run with no regular stretch is an IrregularRunError.

    Two things end the regular stretch: a stalled tail (the run's last steps each advance less
    than :data:`tracker.tracking.track.STALL_SHARE` of its longest step, as where :func:`tracker.track`
    stops `unreachable`: P dithering at the edge of the reach, where q(s) is no function) and,
    before it, the first step whose ds/dλ changes sign (kept up to where ds/dλ has fallen to
    :data:`FOLD_SHARE` of its value at the step's start: :func:`fold_cut`). A step whose ds/dλ
    nearly vanishes without changing sign is kept here; :func:`tracker.timing.trajectory.smooth` cuts it
    the same way if no curve through it keeps the limit."""
    s = np.asarray(result.s, dtype=float)
    direction = 1.0 if s[-1] >= s[0] else -1.0
    u = direction * (s - s[0])
    advances = np.diff(u)
    n_steps = result.n_steps
    longest = float(np.max(advances))
    stalled = n_steps - 1 - int(np.flatnonzero(advances >= STALL_SHARE * longest)[-1])  # trailing stalled steps
    segments: list[Segment] = []
    for k in range(n_steps - stalled):
        if fold_share(result, k) > 0:
            ratios, rates, lam = result.ratios[k], result.arc_length_rates[k], float(result.lambdas[k])
            q0 = np.asarray(result.q[k], dtype=float)
            sigma_end = Segment(k, q0, ratios, rates, lam, 0, 0, 1).sigma(lam)
            segments.append(Segment(k, q0, ratios, rates, lam, u[k], u[k + 1], (u[k + 1] - u[k]) / sigma_end))
            continue
        kept = fold_cut(result, chain, path, k)
        if kept is not None:
            segments.append(kept)
        why = (
            f"it folds back along the path in step {k} (from s = {fmt(s[k])} m, ds/dλ changes sign: the edge of "
            "the reach or a fold, where q(s) has an infinite slope)"
        )
        return segments, trim_message(result, segments, why, kept is not None)
    if not stalled:
        return segments, None
    steps = "its last step advances" if stalled == 1 else f"its last {stalled} steps each advance"
    why = (
        f"{steps} less than {STALL_SHARE:g} of its longest step (from s = {fmt(s[n_steps - stalled])} m it "
        "barely moves, as at the edge of the reach, a singular pose or a joint limit)"
    )
    return segments, trim_message(result, segments, why, False)


def check_run_context(result: TrackResult, chain: Chain | None, path: Path | None) -> tuple[Chain, Path]:
    """The chain and path to check a run's curves against: given, or the run's own (set by
    :func:`tracker.track`); refused if missing (a loaded run) or if they are not the run's (the
    poses' P must be the chain's, within the limit of the path)."""
    chain = getattr(result, "chain", None) if chain is None else chain
    path = getattr(result, "path", None) if path is None else path
    if chain is None or path is None:
        raise UncheckedRunError(
            "smoothing or timing a run needs the chain and the path it was tracked with, to check the "
            "curve against the path; this run carries none (a run loaded from a file does not): pass "
            "chain= and path="
        )
    if not hasattr(chain, "kinematics") or not hasattr(path, "closest"):
        raise UncheckedRunError(
            f"chain must be a tracker Chain and path a tracker Path, got {type(chain).__name__} and "
            f"{type(path).__name__}"
        )
    if list(chain.joint_names) != list(result.joint_names):
        raise UncheckedRunError(
            f"the chain's joints {chain.joint_names} are not the run's {list(result.joint_names)}: pass the "
            "chain the run was tracked with"
        )
    points = chain.kinematics.positions(np.asarray(result.q, dtype=float))
    gap = np.linalg.norm(points - np.asarray(result.points, dtype=float), axis=1)
    scale = 1.0 + np.linalg.norm(points, axis=1)
    if not np.all(gap <= 1e-9 * scale):
        k = int(np.argmax(gap / scale))
        raise UncheckedRunError(
            f"the chain puts pose {k} of the run {gap[k]:.3g} m from the run's own point: pass the chain the "
            "run was tracked with"
        )
    for k in (0, len(points) // 2, len(points) - 1):
        near = path.closest(points[k], s_guess=float(result.s[k]))
        if not near.distance <= result.error_limit * (1 + 1e-9) + 1e-12:
            raise UncheckedRunError(
                f"pose {k} of the run is {near.distance:.3g} m from this path, over the run's error limit "
                f"{result.error_limit:g} m: pass the path the run was tracked with"
            )
    return chain, path
