"""Timing: the joint path is the same at every speed; a speed law gives it a clock.

A tracked run (:class:`tracker.tracking.track.TrackResult`) is a chain of series segments
q_k(λ) = q_k + Σ_i ratios_k[:, i-1] λ^i/i!, each with its arc-length series s_k(λ). A speed
law s(t) fixes λ(t) on each segment by s_k(λ(t)) = s(t); then q(t) = q_k(λ(t)) and every
time derivative follows by the chain rule — here in Taylor form: with δ a small time shift,
the series of s(t + δ), reversed through s_k, gives λ(t + δ) as a series in δ, and composing
q_k with it gives q(t + δ), whose coefficients times i! are q̇, q̈, q⃛, … (Faà di Bruno).

The other direction is the paper's eq. (13): speed ratios from time derivatives of the joints
(:func:`ratios_from_time_derivatives`), and the time derivatives of the joints from the
time-based inverse kinematics, eq. (11) (:func:`time_derivatives`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from math import comb

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_finite, check_finite_list, check_order
from ..exceptions import (
    InvalidConfigurationError,
    InvalidParameterError,
    TrajectoryOffPathError,
    TrajectoryTrimmedWarning,
)
from ..kinematics import jets
from ..kinematics.chain import Chain
from ..kinematics.forward import position_series
from ..kinematics.jets import factorials
from ..paths import Path
from ..tracking.result import TrackResult
from .onpath import check_run_context, regular_segments
from .speed import SpeedLaw, as_speed_law
from .trajectory import DEFAULT_SAMPLES, TimedTrajectory, series_check
from .trajectory import smooth as smooth_path


def constant_speed(speed: float, s0: float = 0.0) -> Callable:
    """The speed law s(t) = s0 + speed·t [m/s]."""
    speed, s0 = check_finite(speed, "speed", "m/s"), check_finite(s0, "s0", "m")
    return lambda t: s0 + speed * t


def _series_in_time(law: SpeedLaw, t: float, order: int) -> np.ndarray:
    """s(t + δ) as a normalized series in δ (:meth:`tracker.timing.speed.SpeedLaw.series`); a law that
    is not finite there is refused."""
    return law.series(float(t), order)


def _poly_shift(coeffs: np.ndarray, x0: float) -> np.ndarray:
    """Coefficients (last axis, ascending) of p(x0 + δ) in δ for a polynomial p."""
    size = coeffs.shape[-1]
    out = np.zeros(coeffs.shape)
    binom = np.array([[float(comb(j, i)) for j in range(size)] for i in range(size)])  # C(j, i), 0 for i > j
    powers = x0 ** np.arange(size)
    for i in range(size):
        j = np.arange(i, size)
        out[..., i] = np.sum(coeffs[..., j] * binom[i, j] * powers[j - i], axis=-1)
    return out


def timed_trajectory(
    result: TrackResult,
    s_of_t: Callable,
    times: ArrayLike,
    order: int = 2,
    smooth: bool = True,
    *,
    chain: Chain | None = None,
    path: Path | None = None,
) -> TimedTrajectory:
    """q(t) and its time derivatives up to ``order`` for a tracked run and a speed law, within the
    run's error limit of the path at every time.

    ``s_of_t`` is a :class:`tracker.timing.speed.SpeedLaw` (:class:`tracker.RampedSpeed`,
    :class:`tracker.timing.optimal.OptimalSpeed`: the controller's laws) or a function s(t) [m] written
    with Python arithmetic and numpy functions, so that it can be evaluated on a
    :class:`tracker.kinematics.jets.Jet` (e.g. :func:`constant_speed`, or ``lambda t: 0.5 * t**2``); it must
    increase along the run (for ``direction=-1`` runs: decrease).

    With ``smooth`` (the default) and ``order`` ≤ 2 the run is sampled along its C² joint path
    q(s) through the poses (:func:`tracker.timing.trajectory.smooth`), so q̇ and q̈ are continuous
    across the steps (each step's own series leaves them jumping, a torque step at every
    segment). Otherwise each segment's own arc-length series is used, rescaled to end where the
    next segment starts, so s is continuous along the run (any order).

    Either curve is checked against the path before it is sampled — its distance bounded between
    samples, :mod:`tracker.timing.onpath` — so ``chain`` and ``path`` are needed: by default the run's
    own (:func:`tracker.track` stores them); a run loaded from a file must be given them
    (:class:`tracker.exceptions.UncheckedRunError` otherwise). A curve that cannot be kept within
    the limit is a :class:`tracker.exceptions.TrajectoryOffPathError`. A run that folds back at its
    end (it stops ``unreachable`` at the edge of the reach) is timed over its regular stretch only:
    a :class:`tracker.exceptions.TrajectoryTrimmedWarning`, the reason in ``trimmed``, and times
    past that stretch are refused. Smoothing runs on every call: to sample one run many times,
    smooth it once and call :meth:`tracker.timing.trajectory.SmoothTrajectory.timed`.
    """
    order = check_order(order)
    if not callable(s_of_t):
        raise InvalidParameterError(f"s_of_t must be a function of time t [s] giving s [m], got {s_of_t!r:.80}")
    s_of_t = as_speed_law(s_of_t)
    times = check_finite_list(times, "times", "[s]")
    if result.n_steps == 0:
        raise InvalidParameterError("the run has no steps to time")
    chain, path = check_run_context(result, chain, path)
    if times.size == 0:
        return TimedTrajectory(times, np.zeros(0), np.zeros((order + 1, 0, len(result.joint_names))))
    for t in times:  # the same refusal on both routes, before any smoothing or sampling
        _check_on_run(result, float(t), _series_in_time(s_of_t, float(t), 0)[0])
    if smooth and order <= 2:
        with warnings.catch_warnings(record=True) as caught:  # said once, from the caller's line
            warnings.simplefilter("always", TrajectoryTrimmedWarning)
            trajectory = smooth_path(result, chain, path)
        for w in caught:
            warnings.warn(w.message, w.category, stacklevel=2)
        with np.errstate(all="ignore"):  # every sample is checked finite below
            timed = trajectory.timed(s_of_t, times)
        if not np.all(np.isfinite(timed.derivatives)):
            raise InvalidParameterError("the speed law gives a non-finite s, ṡ or s̈ at some of the times")
        return TimedTrajectory(timed.times, timed.s, timed.derivatives[: order + 1], trimmed=trajectory.trimmed)
    s_first = float(result.s[0])
    direction = 1.0 if result.s[-1] >= result.s[0] else -1.0
    segments, trimmed = regular_segments(result, chain, path)
    limit = float(result.error_limit)
    check = series_check(segments, chain, path, limit, s_first, direction, DEFAULT_SAMPLES)
    if not check.ok:
        steps = sorted({segments[i].index for i in check.bad})
        raise TrajectoryOffPathError(
            f"the run's own series in step(s) {steps} come {check.bound:.3g} m from the path between the poses "
            f"(near s = {check.s:.6g} m), over its error limit {limit:g} m (the poses were measured, the motion "
            "between them was not): time it with smooth=True and order <= 2 (a curve refined until it holds), "
            "or track with a smaller error_limit",
            check.bound,
            limit,
            check.s,
        )
    if trimmed:
        warnings.warn(trimmed, TrajectoryTrimmedWarning, stacklevel=2)
    out = np.zeros((order + 1, len(times), len(result.joint_names)))
    s_out = np.zeros(len(times))
    with np.errstate(all="ignore"):  # every sample is checked finite below; overflow is reported in words
        _fill_samples(result, segments, trimmed, s_of_t, times, order, out, s_out, direction)
    return TimedTrajectory(times, s_out, out, trimmed=trimmed)


def _check_on_run(result: TrackResult, t: float, s_now: float) -> float:
    """The progress along the run of the speed law's s(t), or an error if s(t) is off the run
    (the motion is known along the run only: no extrapolation)."""
    s_first, s_last = float(result.s[0]), float(result.s[-1])
    slack = 1e-9 * max(1.0, abs(s_last - s_first))  # [m] rounding at the ends of the run
    direction = 1.0 if s_last >= s_first else -1.0
    progress = direction * (s_now - s_first)
    if not -slack <= progress <= abs(s_last - s_first) + slack:
        raise InvalidParameterError(
            f"at t = {t:g} s the speed law gives s = {s_now:.6g} m, outside the run's arc length "
            f"[{min(s_first, s_last):.6g}, {max(s_first, s_last):.6g}] m; the motion is only known along the "
            "run (no extrapolation): choose times within it"
        )
    return progress


def _fill_samples(
    result: TrackResult,
    segments: list,
    trimmed: str | None,
    s_of_t: SpeedLaw,
    times: np.ndarray,
    order: int,
    out: np.ndarray,
    s_out: np.ndarray,
    direction: float,
) -> None:
    s_first = float(result.s[0])
    ends = np.array([seg.u1 for seg in segments])
    slack = 1e-9 * max(1.0, float(ends[-1]))
    for idx, t in enumerate(times):
        st = _series_in_time(s_of_t, t, order)
        s_now = st[0]
        progress = _check_on_run(result, t, s_now)
        if progress > ends[-1] + slack:
            raise InvalidParameterError(
                f"at t = {t:g} s the speed law gives s = {s_now:.6g} m, past the end of the timed stretch "
                f"s = {s_first + direction * ends[-1]:.6g} m ({trimmed}): choose times within it"
            )
        k = int(np.clip(np.searchsorted(ends, progress), 0, len(segments) - 1))
        seg = segments[k]
        p = seg.ratios.shape[1]
        fact = factorials(p + 1)
        # segment polynomials in λ (ascending, normalized): joints (n, p+1) and arc length (p+1,)
        qk = np.concatenate([seg.q0[:, None], seg.ratios / fact[1:]], axis=1)
        sk = np.concatenate([[s_first + direction * seg.u0], direction * seg.scale * seg.rates / fact[1:]])
        # λ* with s_k(λ*) = s(t): Newton from the linear guess
        lam = seg.lam * (progress - seg.u0) / (seg.u1 - seg.u0)
        for _ in range(50):
            val = np.polyval(sk[::-1], lam) - s_now
            slope = np.polyval((sk[1:] * np.arange(1, p + 1))[::-1], lam)
            lam_new = lam - val / slope
            if abs(lam_new - lam) < 1e-15 * (1 + abs(lam)):
                lam = lam_new
                break
            lam = lam_new
        size = order + 1
        s_local = np.zeros(size)
        shifted_s = _poly_shift(sk, lam)[:size]
        s_local[: len(shifted_s)] = shifted_s
        delta_s = st.copy()  # s(t+δ) - s_k(λ*) as a series in δ: zero constant term
        delta_s[0] = 0.0
        inverse = jets.reverse(np.concatenate([[0.0], s_local[1:]])) if size > 1 else np.zeros(1)
        dlam = jets.compose(inverse, delta_s)  # λ(t+δ) - λ*
        q_shift = _poly_shift(qk, lam)  # (n, p+1) in Δλ
        qpad = np.zeros((qk.shape[0], size))
        m = min(size, q_shift.shape[1])
        qpad[:, :m] = q_shift[:, :m]
        q_series = jets.compose(qpad, dlam)  # (n, size) in δ
        out[:, idx, :] = (q_series * factorials(size)).T
        if not np.all(np.isfinite(out[:, idx, :])):
            raise InvalidParameterError(
                f"the joint motion at t = {t:g} s is not finite (order {order} of a speed "
                f"law with s-derivatives {st.tolist()}); lower the order or the speed"
            )
        s_out[idx] = s_now


def ratios_from_time_derivatives(time_derivatives: ArrayLike, leading: int) -> np.ndarray:
    """Speed ratios from time derivatives of the joints: the paper's eq. (13).

    ``time_derivatives[i-1]`` = d^i q/dt^i at t = 0 (shape (p, n)); the leading joint's
    λ(t) = q_lead(t) − q_lead(0) must move (λ̇ ≠ 0). Writing μ(t) = μ(λ(t)) with
    μ(λ) = Σ n^(g) λ^g/g!, Faà di Bruno's formula gives d^p μ/dt^p as n^(p) λ̇^p plus terms in
    n^(1..p-1); so, order by order,
    n^(p) = (d^p μ/dt^p − Σ_{g<p} [Bell terms]) / λ̇^p. In normalized Taylor coefficients the
    Bell terms are the t^p coefficient of Σ_{g<p} (n^(g)/g!) λ(t)^g. Returns ratios (n, p).
    """
    d = np.asarray(time_derivatives, dtype=float)
    if d.ndim != 2 or not np.all(np.isfinite(d)):
        raise InvalidConfigurationError(f"time_derivatives must be a finite (p, n) array, got shape {d.shape}")
    p, n = d.shape
    check_order(p)
    if isinstance(leading, bool) or not isinstance(leading, (int, np.integer)) or not 0 <= leading < n:
        raise InvalidParameterError(f"leading must be a joint index in 0..{n - 1}, got {leading!r:.80}")
    fact = factorials(p + 1)
    mu_t = np.concatenate([np.zeros((n, 1)), (d / fact[1:, None]).T], axis=1)  # (n, p+1) in t
    lam_t = mu_t[leading]
    if abs(lam_t[1]) < 1e-12:
        raise InvalidConfigurationError("the leading joint does not move (its rate is zero): eq. (13) divides by it")
    powers = np.zeros((p + 1, p + 1))  # powers[g] = λ(t)^g as series
    powers[0, 0] = 1.0
    for g in range(1, p + 1):
        powers[g] = jets.mul(powers[g - 1], lam_t)
    ratio_coeffs = np.zeros((n, p + 1))  # normalized: n^(g)/g!
    for order in range(1, p + 1):
        known = ratio_coeffs[:, 1:order] @ powers[1:order, order]
        ratio_coeffs[:, order] = (mu_t[:, order] - known) / lam_t[1] ** order
    return ratio_coeffs[:, 1:] * fact[1:]


def time_derivatives(chain: Chain, q0: ArrayLike, path: Path, s_rates: ArrayLike, s: float | None = None) -> np.ndarray:
    """Joint time derivatives d^i q/dt^i, i = 1..p, that move P along ``path`` with the arc-length
    time derivatives ``s_rates`` = (ṡ, s̈, …): the time-based inverse kinematics of eq. (11),
    J q^{(p)} = r^{(p)} − [known terms], solved order by order (non-singular poses)."""
    q0 = chain.check_q(q0, "q0")
    rates = check_finite_list(s_rates, "s_rates", "(ṡ, s̈, ...)")
    p = check_order(len(rates))
    fact = factorials(p + 1)
    if s is None:
        s = path.closest(chain.position(q0)).s
    taylor_s = path.derivatives(float(s), p) / fact[:, None]  # R in (s - s0)
    sigma_t = np.concatenate([[0.0], rates / fact[1:]])  # s(t) - s0
    r_t = jets.compose(taylor_s.T, sigma_t)  # (3, p+1): R(s(t))
    jac = chain.kinematics.jacobian(q0)
    pinv = np.linalg.pinv(jac)
    a = np.zeros((chain.n_joints, p + 1))  # normalized joint coefficients in t
    a[:, 0] = q0
    for m in range(1, p + 1):  # J a_m = r_m − (P_m with a_m = 0): P_m is affine in a_m with slope J
        known = position_series(chain.kinematics, a[:, : m + 1])[:, m]
        a[:, m] = pinv @ (r_t[:, m] - known)
    return (a[:, 1:] * fact[1:]).T
