"""Tracking a whole path: marching by steps of the leading joint, with correction.

Each step starts at the current pose q_k: the closest point s_k of the path being followed
gives its local geometry R'(s_k), R''(s_k), …; the order-p ratios are solved there
(:func:`tracker.ratios.solve_local`) and the joints move along their series,
q_{k+1} = q(λ) with |λ| = ``step``, the sign of λ chosen so that s increases (or decreases,
``direction=-1``). The tracking error is the paper's: the distance from P to the desired
path. When it passes half of ``error_limit`` (``correct_at``) the tracker follows a corrective path
that rejoins the desired path smoothly (:mod:`tracker.correction`: re-planned every step from the
offset actually present, so drift does not accumulate while correcting).

The leading joint is re-chosen each step with hysteresis: the current one is kept while its
coordination matrix is at least half as well conditioned as the best joint's; otherwise the
best one takes over (approaching a dwell, the leading joint's rate, and so that
conditioning, goes to zero). Each step restarts from the pose reached, so a switch never
makes the joint path jump.

Timing is not part of this: the result is a joint *path*; see :mod:`tracker.timing`.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path as FilePath

import numpy as np

from .chain import Chain, check_order
from .correction import correction_derivatives
from .exceptions import InvalidParameterError, PointNotOnPathError
from .paths import Path
from .ratios import leading_scores, solve_local

SWITCH_RATIO = 0.5  # switch the leading joint when its conditioning falls below this share of the best's


@dataclass
class Correction:
    """One correction: at step ``step`` the error was ``error`` [m] at arc length ``s``; the
    corrective path rejoins after ``length`` [m]."""

    step: int
    s: float
    error: float
    length: float


@dataclass
class TrackResult:
    """A tracked joint path. Arrays have one row per pose (``steps + 1``) or per step.

    ``q`` joint coordinates, ``points`` P [m], ``s`` arc length of P's closest point on the
    desired path [m], ``errors`` the distance from P to the desired path [m], ``correcting``
    whether the pose was reached while following a corrective path. Per step: ``leading``
    (index of the leading joint), ``lambdas`` (signed step of the leading joint),
    ``ratios`` (n, order) and ``arc_length_rates`` (order,) of the series used.
    ``stop_reason`` is one of "end of path", "joint limit", "unreachable", "error diverged",
    "max steps", "interrupted"; ``message`` says more.
    """

    joint_names: list[str]
    order: int
    step: float
    error_limit: float
    q: np.ndarray
    points: np.ndarray
    s: np.ndarray
    errors: np.ndarray
    correcting: np.ndarray
    leading: np.ndarray
    lambdas: np.ndarray
    ratios: np.ndarray
    arc_length_rates: np.ndarray
    corrections: list[Correction] = field(default_factory=list)
    stop_reason: str = ""
    message: str = ""
    warnings: list[str] = field(default_factory=list)

    @property
    def n_steps(self) -> int:
        return int(len(self.lambdas))

    @property
    def arc_length(self) -> float:
        """Arc length covered along the desired path [m]."""
        return float(abs(self.s[-1] - self.s[0]))

    @property
    def max_error(self) -> float:
        return float(np.max(self.errors))

    @property
    def leading_names(self) -> list[str]:
        return [self.joint_names[i] for i in self.leading]

    def summary(self) -> str:
        return (f"{self.n_steps} steps, arc length {self.arc_length:.4g} m, max error {self.max_error:.3g} m "
                f"(limit {self.error_limit:g} m), {len(self.corrections)} corrections, stopped: {self.stop_reason}"
                + (f" ({self.message})" if self.message else ""))

    def save(self, path) -> None:
        """Write to a .npz file atomically: a temporary file in the same folder, then a rename,
        so an interrupted write never leaves a half-written file."""
        target = FilePath(path)
        arrays = {k: getattr(self, k) for k in ("q", "points", "s", "errors", "correcting", "leading", "lambdas",
                                                 "ratios", "arc_length_rates")}
        meta = {"joint_names": np.array(self.joint_names), "order": self.order, "step": self.step,
                "error_limit": self.error_limit, "stop_reason": self.stop_reason, "message": self.message,
                "warnings": np.array(self.warnings, dtype=str),
                "corrections": np.array([[c.step, c.s, c.error, c.length] for c in self.corrections]).reshape(-1, 4)}
        fd, tmp = tempfile.mkstemp(prefix=target.name + ".", suffix=".tmp", dir=target.parent or ".")
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez(handle, **arrays, **meta)
            os.replace(tmp, target)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path) -> "TrackResult":
        with np.load(path, allow_pickle=False) as data:
            corrections = [Correction(int(c[0]), float(c[1]), float(c[2]), float(c[3])) for c in data["corrections"]]
            return cls(joint_names=[str(n) for n in data["joint_names"]], order=int(data["order"]),
                       step=float(data["step"]), error_limit=float(data["error_limit"]), q=data["q"],
                       points=data["points"], s=data["s"], errors=data["errors"], correcting=data["correcting"],
                       leading=data["leading"], lambdas=data["lambdas"], ratios=data["ratios"],
                       arc_length_rates=data["arc_length_rates"], corrections=corrections,
                       stop_reason=str(data["stop_reason"]), message=str(data["message"]),
                       warnings=[str(w) for w in data["warnings"]])


def _positive(value, name: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"{name} must be a number > 0 [{unit}], got {value!r}") from e
    if not (np.isfinite(v) and v > 0):
        raise InvalidParameterError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
    return v


def _choose_lead(jac, tangent, current: int | None, fixed: bool) -> int:
    scores = leading_scores(jac, tangent)
    best = int(np.argmax(scores))
    if current is None:
        return best
    if fixed or scores[current] >= SWITCH_RATIO * scores[best]:
        return current
    return best


def _lambda_to_reach(progress_of, target: float, lam: float) -> float:
    """The λ between 0 and ``lam`` where progress_of(λ) reaches ``target`` (bisection)."""
    lo, hi = 0.0, lam
    f_lo = progress_of(lo) - target
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        f_mid = progress_of(mid) - target
        if np.sign(f_mid) == np.sign(f_lo):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def track(chain: Chain, q_start, path: Path, order: int, step: float, error_limit: float, *,
          length: float | None = None, leading: str | None = None, fixed_leading: bool = False,
          direction: int = 1, s_start: float | None = None, max_steps: int = 100_000,
          rejoin_length: float | None = None, correct_at: float = 0.5, progress=None) -> TrackResult:
    """Track ``path`` from pose ``q_start`` with order-``order`` speed ratios.

    ``step`` [rad or m of the leading joint] is the size of each step; ``error_limit`` [m] the
    largest distance from the path to allow. A correction starts when the error passes
    ``correct_at × error_limit`` (default half the limit): triggered at the limit itself the
    error would already be past it, so the margin keeps the whole run under the limit as long
    as the drift of a few steps is below the margin (a step small enough for the order). The run covers ``length`` [m] of
    arc length (default: to the end of a bounded path). ``leading`` names the first leading
    joint (default: the best conditioned); it is kept throughout if ``fixed_leading``.
    ``rejoin_length`` [m] is the length of a corrective path (default 20× the offset, at
    least 20 steps). ``progress(s_done, s_total)`` is called after each step.

    The run stops at the end, at a joint limit, where the path becomes unreachable, when the
    error diverges (100× the limit) or after ``max_steps``; Ctrl-C stops it too. In every case
    what was computed is returned, with the reason in ``stop_reason``.
    """
    order = check_order(order)
    step = _positive(step, "step", "rad or m of the leading joint")
    error_limit = _positive(error_limit, "error_limit", "m")
    if not 0 < correct_at <= 1:
        raise InvalidParameterError(f"correct_at must be in (0, 1] (a fraction of error_limit), got {correct_at!r}")
    direction = 1 if direction >= 0 else -1
    q = chain.check_q(q_start, "q_start")
    if leading is not None and leading not in chain.joint_names:
        raise InvalidParameterError(f"leading joint {leading!r} is not in the chain; joints: {chain.joint_names}")
    point = chain.position(q)
    near = path.closest(point, s_guess=s_start)
    if near.distance > error_limit:
        raise PointNotOnPathError(
            f"the start pose puts P {near.distance:.3g} m from the path (error_limit {error_limit:g} m); start on "
            f"the path", near.distance)
    s0 = near.s
    lo, hi = path.s_range
    if length is None:
        end = hi if direction > 0 else lo
        if not np.isfinite(end):
            raise InvalidParameterError("the path is unbounded: give length= (the arc length to track, in m)")
    else:
        end = s0 + direction * _positive(length, "length", "m")
        end = float(np.clip(end, lo, hi))
    total = abs(end - s0)
    if total <= 0:
        raise InvalidParameterError(f"nothing to track: the start is at the end of the path (s = {s0:.6g} m)")

    n = chain.n_joints
    qs, points, ss, errors, correcting = [q], [point], [s0], [near.distance], [False]
    leads, lambdas, ratio_rows, rate_rows = [], [], [], []
    corrections: list[Correction] = []
    warnings: list[str] = []
    lead = None if leading is None else chain.joint_names.index(leading)
    correction: Correction | None = None
    stop, message = "max steps", ""
    reference_progress, best_progress, stalled, step_arc = None, 0.0, 0, 0.0
    try:
        for k in range(max_steps):
            if correction is not None:
                phase = abs(near.s - correction.s) / correction.length
                if correction.length * (1.0 - phase) < 2 * step_arc:
                    correction = None  # rejoined: the planned offset left is w(1 - 2Δ/L) <= 1% of the start
            if correction is None:
                derivs = path.derivatives(near.s, order)
            else:
                derivs = correction_derivatives(path, near.s, point - near.point, correction.length, phase, order,
                                                direction)
            tangent = derivs[1] / np.linalg.norm(derivs[1])
            lead = _choose_lead(chain.kinematics.jacobian(q), tangent, lead, fixed_leading)
            ratios = solve_local(chain, q, derivs, order, chain.joint_names[lead], near.s)
            if ratios.warning:
                note = f"s = {near.s:.6g} m: {ratios.warning}"
                if not warnings or warnings[-1].split(": ", 1)[1] != ratios.warning:
                    warnings.append(note)
            rates = ratios.arc_length_rates
            # λ's sign makes s grow along the direction of travel (C_k runs the way R is travelled)
            forward = direction if correction is None else 1
            if abs(rates[0]) > 1e-9:
                lam = step * np.sign(rates[0]) * forward
            elif order >= 2 and rates[1] * forward > 1e-9:
                lam = step  # the path variable dwells; P still moves forward at second order
            else:
                stop, message = "unreachable", f"P cannot move forward along the path at s = {near.s:.6g} m"
                break
            # progress along the direction of travel, as the series predicts it
            sign = direction if correction is None else 1

            def progress_of(lam_):
                return sign * (float(ratios.arc_length(lam_)) - near.s)

            to_end = abs(end - near.s)
            limit = to_end if correction is None else min(to_end, correction.length * (1.0 - phase))
            finishing = False
            if progress_of(lam) >= limit:  # do not run past the end, nor past the rejoin point
                lam = _lambda_to_reach(progress_of, limit, lam)
                finishing = limit == to_end
            s_pred = near.s + direction * progress_of(lam)
            if not finishing:
                step_arc = abs(progress_of(lam))  # arc length of a full step [m]
            q_new = ratios.joint_positions(lam)
            beyond = (q_new < chain.lower_limits) | (q_new > chain.upper_limits)
            if np.any(beyond):
                names = [chain.joint_names[j] for j in np.flatnonzero(beyond)]
                stop, message = "joint limit", f"{names} would leave their limits at s = {near.s:.6g} m"
                break
            q = q_new
            point = chain.position(q)
            near = path.closest(point, s_guess=float(np.clip(s_pred, lo, hi)))
            qs.append(q)
            points.append(point)
            ss.append(near.s)
            errors.append(near.distance)
            correcting.append(correction is not None)
            leads.append(lead)
            lambdas.append(lam)
            ratio_rows.append(ratios.ratios)
            rate_rows.append(ratios.arc_length_rates)
            if progress is not None:
                progress(min(abs(near.s - s0), total), total)
            if correction is None and near.distance > correct_at * error_limit:
                remaining = abs(end - near.s)
                rejoin = min(rejoin_length or max(20 * near.distance, 20 * step_arc), remaining)
                if rejoin > 0:
                    correction = Correction(k + 1, near.s, near.distance, rejoin)
                    corrections.append(correction)
            progress_made = direction * (near.s - s0)
            reference_progress = reference_progress or abs(progress_made)
            if progress_made > best_progress + 1e-3 * reference_progress:
                best_progress, stalled = progress_made, 0
            else:
                stalled += 1  # no new ground: stepping back and forth at the edge of the workspace
            if stalled >= 10:
                stop, message = "unreachable", (f"P stopped advancing at s = {near.s:.6g} m (the edge of the workspace "
                                                f"or a singular pose; Jacobian rank {ratios.rank})")
                break
            if near.distance > 100 * error_limit:
                stop, message = "error diverged", f"error {near.distance:.3g} m > 100× the limit; use a smaller step"
                break
            if finishing or (near.s - end) * direction >= -1e-12:
                stop = "end of path"
                break
    except KeyboardInterrupt:
        stop, message = "interrupted", "stopped by the user"
    ratios_arr = np.array(ratio_rows).reshape(-1, n, order)
    rates_arr = np.array(rate_rows).reshape(-1, order)
    return TrackResult(
        joint_names=chain.joint_names, order=order, step=step, error_limit=error_limit,
        q=np.array(qs), points=np.array(points), s=np.array(ss), errors=np.array(errors),
        correcting=np.array(correcting), leading=np.array(leads, dtype=int), lambdas=np.array(lambdas),
        ratios=ratios_arr, arc_length_rates=rates_arr, corrections=corrections, stop_reason=stop,
        message=message, warnings=warnings)
