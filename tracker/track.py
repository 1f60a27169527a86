"""Tracking a whole path: one step at a time, each within the error limit.

A :class:`Tracker` makes one step from a pose q_k whose point P is at distance d_k of the
desired path R (closest point s_k):

1. **geometry** — the path followed from P is the corrective path of :mod:`tracker.correction`,
   C(σ) = R(s_k + dσ) + e^{-σ/ℓ}(P − R(s_k)): it starts at P and rejoins R, so drift never
   builds up (at d_k = 0 it is R itself);
2. **leading joint** — kept while its rate is at least half the best joint's, else the best
   (:mod:`tracker.leading`), so the first-order ratios stay ≤ 2 in length-scaled units;
3. **speed ratios** of order p + 1 at q_k (:func:`tracker.coordination.solve`): the motion uses
   orders 1..p; order p + 1 predicts the step's error (:mod:`tracker.stepping`);
4. **step size** — the largest |λ| whose predicted error keeps the distance under the limit's
   budget, bounded by ``max_step`` (on every joint's motion, in scaled units), twice the last
   step, the end of the path and the joint limits; or the fixed ``step`` if one is given;
5. **measure** — P(q(λ)) is computed and its distance to R measured; a step over the limit,
   or one that would move backwards along R, is shrunk and retried (a fixed step is not: the
   run stops before the breach, and says so).

:func:`track` repeats this to the end of the path and applies the stop rules: the end,
a joint limit, a point that cannot advance (the edge of the workspace, a dwell with no joint
to lead; a few steps at most), a step that cannot keep the limit, ``max_steps``, Ctrl-C. What
was computed is always returned (:class:`tracker.result.TrackResult`), and every pose in it
is within ``error_limit`` of the path.

Timing is not part of this: the result is a joint *path*; see :mod:`tracker.timing`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .chain import Chain
from .checks import check_fraction, check_order, check_positive
from .coordination import Solution, SpeedRatios, solve, speed_ratios_of
from .correction import corrective_coefficients
from .exceptions import (
    InvalidOrderError,
    InvalidParameterError,
    LeadingJointDwellError,
    PointNotOnPathError,
)
from .jets import factorials
from .paths import ClosestPoint, Path
from .paths.base import check_point, check_s
from .result import TrackResult
from .stepping import AT_LIMIT, NO_FORWARD, joints_at, plan, predicted_error, series_at

SAFETY = 0.25  # a step may add at most this share of error_limit to the distance (predicted)
TARGET = 0.75  # ... and the predicted distance after it stays under this share
DECAY_STEPS = 2.0  # the corrective path's decay length ℓ is this many steps' arc length,
MIN_DECAY_OFFSETS = 20.0  # and at least this many offsets (tangent tilt |e|/ℓ ≤ 0.05)
MAX_RETRIES = 30  # halvings of a step measured over the limit before giving up
STALL_STEPS, STALL_SHARE = 5, 1e-4  # stalled: this many steps each below this share of the longest
LARGEST_STEP = 10.0  # [rad, or length scales] the largest step or max_step accepted
DEFAULT_MAX_STEP = 0.5  # [rad, or length scales for prismatic joints] largest motion of any joint per step

__all__ = ["Step", "Stop", "TrackResult", "Tracker", "track"]


@dataclass(frozen=True)
class Step:
    """One step made by :meth:`Tracker.step`: the new pose ``q``, its ``point`` P and closest
    point ``near``; ``lam`` the signed step of the leading joint ``lead``, ``max_ratio`` the
    largest first-order ratio of the series used (scaled), ``predicted`` the predicted error
    of the step [m], ``retries`` how often it was shrunk, ``finishing`` whether it reached the
    end of the path. ``solution`` is the order-(p+1) solve at the ``start`` pose (normalized
    coefficients, :class:`tracker.coordination.Solution`); :attr:`ratios` the order-p series
    used, as :class:`SpeedRatios`."""

    q: np.ndarray
    point: np.ndarray
    near: ClosestPoint
    lam: float
    lead: int
    max_ratio: float
    predicted: float
    retries: int
    finishing: bool
    solution: Solution = field(repr=False)
    start: np.ndarray = field(repr=False)
    order: int = field(repr=False)
    chain: Chain = field(repr=False)

    @cached_property
    def ratios(self) -> SpeedRatios:
        """The speed ratios of orders 1..p used by the step, at its start pose."""
        return speed_ratios_of(self.chain, self.start, self.solution, 0.0, order=self.order)


@dataclass(frozen=True)
class Stop:
    """Why :meth:`Tracker.step` could not make a step: ``reason`` (one of the TrackResult stop
    reasons) and a ``message`` that says where and what to do."""

    reason: str
    message: str


class Tracker:
    """Step-by-step tracking of ``path`` with order-``order`` speed ratios (module docstring).

    ``error_limit`` [m] is the largest distance from the path any pose may have. ``step``
    [rad or m of the leading joint]: None (default) chooses every step from the error law;
    a number fixes it. ``max_step`` bounds the motion of every joint in one step (default
    0.5 rad; prismatic joints in units of the chain's length scale). ``leading`` names the
    first leading joint (default: the best), kept throughout if ``fixed_leading``.
    ``direction`` is +1 (s increasing) or -1. ``rejoin_length`` [m] fixes the corrective
    path's decay length ℓ (default: two steps, at least 20 offsets); ``correct_at`` is the
    share of error_limit above which the corrective path is followed (default 0: always).
    """

    def __init__(
        self,
        chain: Chain,
        path: Path,
        order: int,
        error_limit: float,
        *,
        step: float | None = None,
        max_step: float = DEFAULT_MAX_STEP,
        leading: str | None = None,
        fixed_leading: bool = False,
        direction: int = 1,
        rejoin_length: float | None = None,
        correct_at: float = 0.0,
    ):
        self.chain, self.path = chain, path
        self.order = check_order(order)
        smoothness = getattr(path, "smoothness", None)  # a spline's: derivatives continuous up to this order
        if smoothness is not None and self.order > smoothness:
            raise InvalidOrderError(
                f"the path is C^{smoothness} (a degree-{smoothness + 1} spline): track it with "
                f"order <= {smoothness} (each step also uses order + 1), or fit a higher degree"
            )
        self.error_limit = check_positive(error_limit, "error_limit", "m")
        self.step_size = None if step is None else check_positive(step, "step", "rad or m of the leading joint")
        self.max_step = check_positive(max_step, "max_step", "rad or length scales")
        for name, value in (("step", self.step_size), ("max_step", self.max_step)):
            if value is not None and value > LARGEST_STEP:
                raise InvalidParameterError(
                    f"{name} must be at most {LARGEST_STEP:g} [rad or length scales] (a joint series is far "
                    f"outside its convergence beyond), got {value!r}",
                    name,
                    value,
                )
        if isinstance(direction, bool) or direction not in (1, -1):
            raise InvalidParameterError(
                f"direction must be 1 (s increasing) or -1 (s decreasing), got {direction!r}", "direction", direction
            )
        self.direction = int(direction)
        self.rejoin_length = None if rejoin_length is None else check_positive(rejoin_length, "rejoin_length", "m")
        self.correct_at = check_fraction(correct_at, "correct_at")
        self.lead = None if leading is None else chain.joint_index(leading)
        self.fixed_leading = bool(fixed_leading)
        self._last_arc = None  # arc length of the last full step [m]
        self._last_lam = None  # |λ| of the last full step

    # -- the pieces of a step ------------------------------------------------------------
    def _decay_length(self, distance: float) -> float:
        if self.rejoin_length is not None:
            return self.rejoin_length
        return max(DECAY_STEPS * (self._last_arc or 0.0), MIN_DECAY_OFFSETS * distance)

    def followed_coefficients(self, point: np.ndarray, near: ClosestPoint) -> np.ndarray:
        """Normalized coefficients (order+2, 3) at P, in R's arc length σ from s_k, of the path
        followed from P: R in the direction of travel, or the corrective path once P is off R
        (:mod:`tracker.correction`). The first step follows R: its decay length would have no
        step to be measured from, and one much shorter than the step turns the offset's terms
        e (−1/ℓ)^j into the largest of the series (a rounding-level offset, 1e-17 m, at ℓ = 1e-8 m
        made order-12 steps of 4e-7 rad, doubling for 18 steps)."""
        offset = point - near.point
        distance = near.distance
        derivatives = self.path.derivatives(near.s, self.order + 1)
        first = self._last_arc is None and self.rejoin_length is None
        if first or distance <= max(self.correct_at * self.error_limit, 1e-12 * self.error_limit):
            return corrective_coefficients(derivatives, offset * 0.0, 1.0, float(self.direction))  # R itself
        return corrective_coefficients(derivatives, offset, self._decay_length(distance), float(self.direction))

    def budget(self, distance: float) -> float:
        """The error a step may add [m]: SAFETY·limit, less where P is already off the path,
        so that the predicted distance after the step, ρ d + ε, stays under TARGET·limit."""
        rho = 1.0
        if self._last_arc and distance > 0:
            rho = math.exp(-self._last_arc / self._decay_length(distance))
        return max(min(SAFETY * self.error_limit, TARGET * self.error_limit - rho * distance), 0.02 * self.error_limit)

    # -- one step --------------------------------------------------------------------------
    def step(self, q, point, near: ClosestPoint, end: float) -> Step | Stop:
        """One step from pose q (P = ``point``, closest point ``near`` on the path) towards arc
        length ``end`` [m]; the inputs are checked (q: the chain's joint vector inside its limits,
        ``point`` P at q, ``near`` a :class:`ClosestPoint`, ``end`` a finite arc length)."""
        q = np.array(self.chain.check_q(q, "q", within_limits=True))  # a copy: Step.start outlives the caller's edits
        point = check_point(point)
        actual = self.chain.kinematics.positions(q)
        if not np.linalg.norm(point - actual) <= 1e-9 * (1.0 + np.linalg.norm(actual)):
            raise InvalidParameterError(
                f"point must be P at q, {np.round(actual, 9).tolist()} (chain.position(q)), got "
                f"{np.round(point, 9).tolist()}",
                "point",
                point,
            )
        if not isinstance(near, ClosestPoint):
            raise InvalidParameterError(
                f"near must be the ClosestPoint of P on the path (path.closest(point)), got {near!r:.80}", "near", near
            )
        check_s(near.s, "near.s")
        end = check_s(end, "end")
        return self._step(q, point, near, end)

    def _step(self, q: np.ndarray, point: np.ndarray, near: ClosestPoint, end: float) -> Step | Stop:
        """:meth:`step` on inputs already checked (the run of :func:`track`)."""
        chain, p = self.chain, self.order
        taylor = self.followed_coefficients(point, near)  # in σ, the arc length of R from s_k
        fixed = self.lead if self.fixed_leading and self.lead is not None else -1
        current = -1 if self.lead is None else self.lead
        solution = solve(chain, q, taylor, p + 1, fixed, current)
        rank, lead = solution.rank, solution.lead
        if not rank == chain.n_joints == 3:  # what a regular 3-joint pose needs no word on
            try:  # a dwell, a singular pose, a 2-joint chain's path leaving its surface (to order p + 1)
                speed_ratios_of(chain, q, solution, 0.0)
            except LeadingJointDwellError as e:
                return Stop("unreachable", f"at s = {near.s:.6g} m: {e}")
        a, sigma = solution.a[:, : p + 1], solution.sigma[: p + 1]  # the order-p series, normalized
        kin = chain.kinematics
        status, lam, finishing, max_ratio, coefficients, q_new, progress, point_new = plan(
            solution.a, solution.sigma, solution.residuals, solution.jac, solution.tangent, lead, chain.joint_scale,
            self.max_step, self._last_lam or 0.0, self.budget(near.distance), self.step_size or 0.0,
            abs(end - near.s), chain.lower_limits, chain.upper_limits, kin.tensor, kin.prismatic,
        )  # fmt: skip
        if status == NO_FORWARD:
            return Stop(
                "unreachable",
                f"P cannot move forward along the path at s = {near.s:.6g} m (a dwell of "
                f"every joint, or the edge of the workspace; Jacobian rank {rank})",
            )
        if status == AT_LIMIT:
            beyond = (q_new < chain.lower_limits) | (q_new > chain.upper_limits)
            names = [chain.joint_names[j] for j in np.flatnonzero(beyond)]
            return Stop("joint limit", f"{names} at their limits at s = {near.s:.6g} m")
        retries = 0
        lo, hi = self.path.s_range
        while True:
            s_guess = near.s + self.direction * progress
            near_new = self.path.closest(point_new, s_guess=min(max(s_guess, lo), hi))
            advanced = self.direction * (near_new.s - near.s) > 0
            if near_new.distance <= self.error_limit and advanced:
                break
            if self.step_size is not None or retries >= MAX_RETRIES:
                return self._refusal(near, near_new, advanced, rank, retries)
            lam *= 0.5
            finishing = False
            retries += 1
            q_new, progress = joints_at(a, lam), series_at(sigma, lam)
            point_new = kin.positions(q_new)
        if not finishing:
            self._last_arc, self._last_lam = abs(progress), abs(lam)
        if not self.fixed_leading or self.lead is None:
            self.lead = lead
        return Step(
            q_new,
            point_new,
            near_new,
            float(lam),
            lead,
            max_ratio,
            predicted_error(coefficients, lam),
            retries,
            finishing,
            solution,
            q,
            p,
            chain,
        )

    def _refusal(self, near: ClosestPoint, near_new: ClosestPoint, advanced: bool, rank: int, retries: int) -> Stop:
        where = f"at s = {near.s:.6g} m"
        if not advanced:
            return Stop(
                "unreachable",
                f"P cannot advance along the path {where} (the edge of the workspace or a "
                f"singular pose; Jacobian rank {rank})",
            )
        if self.step_size is not None:
            return Stop(
                "error limit",
                f"the fixed step {self.step_size:g} would put P {near_new.distance:.3g} m from "
                f"the path {where}, over the limit {self.error_limit:g} m; use step=None "
                "(steps from the error law) or a smaller step",
            )
        if rank < self.chain.n_joints:
            return Stop(
                "unreachable",
                f"no step keeps P within {self.error_limit:g} m of the path {where} at a "
                f"singular pose (Jacobian rank {rank}): the path leaves the workspace",
            )
        return Stop(
            "error limit",
            f"no step keeps P within {self.error_limit:g} m of the path {where} "
            f"({retries} retries; distance {near.distance:.3g} m)",
        )


def _stalled(advances: deque) -> bool:
    """The last STALL_STEPS steps each advanced less than STALL_SHARE of the longest step so far."""
    if len(advances) < STALL_STEPS + 1:
        return False
    longest = max(advances)
    recent = list(advances)[-STALL_STEPS:]
    return all(a < STALL_SHARE * longest for a in recent)


def track(
    chain: Chain,
    q_start,
    path: Path,
    order: int,
    step: float | None = None,
    error_limit: float = 1e-3,
    *,
    length: float | None = None,
    max_step: float = DEFAULT_MAX_STEP,
    leading: str | None = None,
    fixed_leading: bool = False,
    direction: int = 1,
    s_start: float | None = None,
    max_steps: int = 100_000,
    rejoin_length: float | None = None,
    correct_at: float = 0.0,
    progress=None,
) -> TrackResult:
    """Track ``path`` from pose ``q_start`` with order-``order`` speed ratios, every pose within
    ``error_limit`` [m] of the path.

    ``step`` None (default) chooses each step from the error law; a number fixes it [rad or m
    of the leading joint] (a fixed step that would break the limit stops the run, with stop
    reason "error limit"). The run covers ``length`` [m] of arc length (default: to the end of
    a bounded path), from the closest point to P (or ``s_start``, a guess of it). ``max_steps``
    bounds the number of steps; ``progress(s_done, s_total)`` is called after each step; the
    other parameters are :class:`Tracker`'s.

    The run stops at the end, at a joint limit, where P cannot advance, where no step keeps the
    limit, or after ``max_steps``; Ctrl-C stops it too. In every case what was computed is
    returned, with the reason in ``stop_reason``.
    """
    tracker = Tracker(
        chain,
        path,
        order,
        error_limit,
        step=step,
        max_step=max_step,
        leading=leading,
        fixed_leading=fixed_leading,
        direction=direction,
        rejoin_length=rejoin_length,
        correct_at=correct_at,
    )
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise InvalidParameterError(f"max_steps must be a whole number >= 1, got {max_steps!r}", "max_steps", max_steps)
    q = chain.check_q(q_start, "q_start", within_limits=True)
    lo, hi = path.s_range
    if s_start is not None:
        if isinstance(s_start, (bool, str, bytes)) or not isinstance(s_start, (int, float, np.integer, np.floating)):
            raise InvalidParameterError(
                f"s_start must be a number [m] in {path.s_range}, got {s_start!r:.80}", "s_start", s_start
            )
        s_start = float(s_start)
        if not (np.isfinite(s_start) and lo <= s_start <= hi):
            raise InvalidParameterError(
                f"s_start must be a finite arc length [m] in {path.s_range}, got {s_start!r}", "s_start", s_start
            )
    point = chain.kinematics.positions(q)
    near = path.closest(point, s_guess=s_start)
    if near.distance > tracker.error_limit:
        raise PointNotOnPathError(
            f"the start pose puts P {near.distance:.3g} m from the path (error_limit {tracker.error_limit:g} m); start "
            f"on the path",
            near.distance,
        )
    s0 = near.s
    if length is None:
        end = hi if tracker.direction > 0 else lo
        if not np.isfinite(end):
            raise InvalidParameterError("the path is unbounded: give length= (the arc length to track, in m)")
    else:
        end = float(np.clip(s0 + tracker.direction * check_positive(length, "length", "m"), lo, hi))
    total = abs(end - s0)
    if total <= 0:
        raise InvalidParameterError(f"nothing to track: the start is at the end of the path (s = {s0:.6g} m)")

    qs, points, ss, errors = [q], [point], [s0], [near.distance]
    leads, lambdas, ratio_rows, rate_rows, max_ratios = [], [], [], [], []
    warnings: list[str] = []
    advances: deque = deque(maxlen=64)
    longest = 0.0  # no step is stalled unless it is below STALL_SHARE of this
    retries = 0
    stop, message = "max steps", f"{max_steps} steps made"
    try:
        for _ in range(max_steps):
            made = tracker._step(q, point, near, end)
            if isinstance(made, Stop):
                stop, message = made.reason, made.message
                break
            if made.solution.rank < chain.n_joints:
                note = (
                    f"singular pose (Jacobian rank {made.ratios.rank}): equations solved in the least-squares "
                    f"sense, matched to order {made.ratios.matched_order}, geometry to order "
                    f"{made.ratios.geometric_order}"
                )
                if not warnings or not warnings[-1].endswith(note):
                    warnings.append(f"s = {near.s:.6g} m: {note}")
            advance = abs(made.near.s - near.s)
            advances.append(advance)
            longest = max(longest, advance)
            q, point, near = made.q, made.point, made.near
            qs.append(q)
            points.append(point)
            ss.append(near.s)
            errors.append(near.distance)
            leads.append(made.lead)
            lambdas.append(made.lam)
            ratio_rows.append(made.solution.a[:, 1 : tracker.order + 1])  # normalized: × i! below
            rate_rows.append(made.solution.sigma[1 : tracker.order + 1])
            max_ratios.append(made.max_ratio)
            retries += made.retries
            if progress is not None:
                progress(min(abs(near.s - s0), total), total)
            if made.finishing or (near.s - end) * tracker.direction >= -1e-12:
                stop, message = "end of path", ""
                break
            if advance < STALL_SHARE * longest and _stalled(advances):
                stop, message = (
                    "unreachable",
                    (f"P stopped advancing at s = {near.s:.6g} m (the edge of the workspace or a singular pose)"),
                )
                break
    except KeyboardInterrupt:
        stop, message = "interrupted", "stopped by the user"
    if stop == "error limit":
        warnings.append(message)
    n = chain.n_joints
    fact = factorials(tracker.order + 1)[1:]
    return TrackResult(
        joint_names=chain.joint_names,
        order=tracker.order,
        step=tracker.step_size,
        error_limit=tracker.error_limit,
        q=np.array(qs),
        points=np.array(points),
        s=np.array(ss),
        errors=np.array(errors),
        leading=np.array(leads, dtype=int),
        lambdas=np.array(lambdas),
        ratios=np.array(ratio_rows).reshape(-1, n, tracker.order) * fact,
        arc_length_rates=np.array(rate_rows).reshape(-1, tracker.order) * fact,
        max_ratios=np.array(max_ratios),
        stop_reason=stop,
        message=message,
        warnings=warnings,
        retries=retries,
        chain=chain,
        path=path,
    )
