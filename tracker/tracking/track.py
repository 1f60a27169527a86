"""Tracking a whole path: one step at a time, each within the error limit.

A :class:`Tracker` makes one step from a pose q_k whose point P is at distance d_k of the
desired path R (closest point s_k):

1. **geometry** — the path followed from P is the corrective path of :mod:`tracker.tracking.correction`,
   C(σ) = R(s_k + dσ) + e^{-σ/ℓ}(P − R(s_k)): it starts at P and rejoins R, so drift never
   builds up (at d_k = 0 it is R itself);
2. **leading joint** — kept while its rate is at least half the best joint's, else the best
   (:mod:`tracker.tracking.leading`), so the first-order ratios stay ≤ 2 in length-scaled units;
3. **speed ratios** of order p + 1 at q_k (:func:`tracker.tracking.coordination.solve`): the motion uses
   orders 1..p; order p + 1 predicts the step's error (:mod:`tracker.tracking.stepping`);
4. **step size** — the largest |λ| whose predicted error keeps the distance under the limit's
   budget, bounded by ``max_step`` (on every joint's motion, in scaled units), twice the last
   step, the end of the path and the joint limits; or the fixed ``step`` if one is given;
5. **measure** — P(q(λ)) is computed and its distance to R measured; a step over the limit,
   or one that would move backwards along R, is shrunk and retried (a fixed step is not: the
   run stops before the breach, with "error limit" where steps from the error law go on from
   there, else with what stops those).

:func:`track` repeats this to the end of the path and applies the stop rules: the end,
a joint limit, a point that cannot advance (the edge of the workspace, a dwell with no joint
to lead; a few steps at most), a step that cannot keep the limit, ``max_steps``, Ctrl-C. What
was computed is always returned (:class:`tracker.tracking.result.TrackResult`), and every pose in it
is within ``error_limit`` of the path.

Timing is not part of this: the result is a joint *path*; see :mod:`tracker.timing.timed`.
"""

from __future__ import annotations

import copy
import math
import os
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_fraction, check_order, check_positive, unchecked
from ..compiling import warm
from ..exceptions import (
    InvalidOrderError,
    InvalidParameterError,
    LeadingJointDwellError,
    OutputFileError,
    PointNotOnPathError,
)
from ..files import check_output_folder, check_output_path
from ..kinematics import _kernels as kinematic_kernels
from ..kinematics.chain import Chain
from ..kinematics.jets import factorials
from ..paths import ClosestPoint, Path
from ..paths._packed import OK as PACKED_OK
from ..paths._packed import packed, packed_closest, packed_order
from ..paths.base import check_path, check_point, check_s
from . import _track_kernel as kernel
from ._solve_kernels import equations_hold
from .coordination import _CONSTANTS, Solution, SpeedRatios, solve, speed_ratios_of
from .correction import corrective_coefficients
from .result import StopReason, TrackResult
from .stepping import AT_LIMIT, NO_FORWARD, joints_at, plan, predicted_error, series_at

SAFETY = 0.25  # a step may add at most this share of error_limit to the distance (predicted)
TARGET = 0.75  # ... and the predicted distance after it stays under this share
DECAY_STEPS = 2.0  # the corrective path's decay length ℓ is this many steps' arc length,
MIN_DECAY_OFFSETS = 20.0  # and at least this many offsets (tangent tilt |e|/ℓ ≤ 0.05)
MAX_RETRIES = 30  # halvings of a step measured over the limit before giving up
PROBE_STEPS = 30  # steps from the error law that decide why a fixed step stops (Tracker._probe)
STALL_STEPS, STALL_SHARE = 5, 1e-4  # stalled: this many steps each below this share of the longest
STALL_GROWTH = 2.0  # and of the path's length scale, the last not this many times the least before it
LARGEST_STEP = 10.0  # [rad, or length scales] the largest step or max_step accepted
DEFAULT_MAX_STEP = 0.5  # [rad, or length scales for prismatic joints] largest motion of any joint per step
NEAR_RTOL = 4e-9  # a ClosestPoint handed to Tracker.step is consistent to this share of the scale 1 + |P|
CHUNK = 256  # steps of a run made in one compiled call (Ctrl-C and memory are looked at between them)
#: steps made by the compiled kernel (tracker.tracking._track_kernel) where it applies; False: the Python
#: route throughout (the tests compare the two)
COMPILED_STEPS = True
_STATE_TYPE, _ROWS_TYPE = np.zeros(kernel.STATE_SIZE), np.zeros((1, 1))  # run_steps' argument types, for warm.ready

__all__ = ["Step", "Stop", "StopReason", "TrackResult", "Tracker", "track"]


@dataclass(frozen=True)
class Step:
    """One step made by :meth:`Tracker.step`: the new pose ``q``, its ``point`` P and closest
    point ``near``; ``lam`` the signed step of the leading joint ``lead``, ``max_ratio`` the
    largest first-order ratio of the series used (scaled), ``predicted`` the predicted error
    of the step [m], ``retries`` how often it was shrunk, ``finishing`` whether it reached the
    end of the path. ``solution`` is the order-(p+1) solve at the ``start`` pose (normalized
    coefficients, :class:`tracker.tracking.coordination.Solution`); :attr:`ratios` the order-p series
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
    reasons, a :class:`StopReason`) and a ``message`` that says where and what to do."""

    reason: StopReason
    message: str


class Tracker:
    """Step-by-step tracking of ``path`` with order-``order`` speed ratios (module docstring).

    ``error_limit`` [m] is the largest distance from the path any pose may have. ``step``
    [rad or m of the leading joint]: None (default) chooses every step from the error law;
    a number fixes it. ``max_step`` bounds the motion of every joint in one step (default
    0.5 rad; prismatic joints in units of the chain's length scale). ``leading`` names (or indexes) the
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
        leading: str | int | None = None,
        fixed_leading: bool = False,
        direction: int = 1,
        rejoin_length: float | None = None,
        correct_at: float = 0.0,
    ):
        path = check_path(path)  # a SPEC text, dict, None, number: the path kinds and tracker.cli.spec.build named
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
        self._last_arc: float | None = None  # arc length of the last full step [m]
        self._last_lam: float | None = None  # |λ| of the last full step

    # -- the pieces of a step ------------------------------------------------------------
    def _decay_length(self, distance: float) -> float:
        if self.rejoin_length is not None:
            return self.rejoin_length
        return max(DECAY_STEPS * (self._last_arc or 0.0), MIN_DECAY_OFFSETS * distance)

    def followed_coefficients(self, point: np.ndarray, near: ClosestPoint) -> np.ndarray:
        """Normalized coefficients (order+2, 3) at P, in R's arc length σ from s_k, of the path
        followed from P: R in the direction of travel, or the corrective path once P is off R
        (:mod:`tracker.tracking.correction`). The first step follows R: its decay length would have no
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

    def path_scale(self, s: float) -> float:
        """The path's own length scale at arc length s [m]: the least |R^(j)(s)|^(-1/(j-1)), j = 2..p+1
        (1/κ from R''; inf on a straight line). Steps far below it are not the path's doing."""
        derivatives = self.path.derivatives(s, self.order + 1)
        scale = math.inf
        for j in range(2, derivatives.shape[0]):
            size = float(np.linalg.norm(derivatives[j]))
            if size > 0:
                scale = min(scale, size ** (-1.0 / (j - 1)))
        return scale

    # -- the compiled route ----------------------------------------------------------------
    def _kernel_path(self) -> np.ndarray | None:
        """The path packed for the compiled steps, or None where they do not apply (a path kind
        without compiled geometry or too rough for its table, an order past the path's derivatives
        or past its packed tables: a ParametricPath's TABLE_ORDER, a curvature law's LAW_SIZE)."""
        if not COMPILED_STEPS:
            return None
        max_order = self.path.max_order
        if max_order is not None and self.order + 1 > max_order:
            return None
        blob = packed(self.path)
        if blob is None or self.order + 1 > packed_order(blob):  # a jet past the path's tables at every step
            return None
        arguments = (self.chain.kernel_form, _CONSTANTS, blob, _STATE_TYPE, _STATE_TYPE[:3], 1, _ROWS_TYPE)
        return blob if warm.ready(kernel.run_steps, arguments) else None  # None: compiling in the background

    def _kernel_state(
        self, point: np.ndarray, near: ClosestPoint, end: float, advances: deque | None = None, longest: float = 0.0
    ) -> np.ndarray:
        """The tracker, the pose's P and closest point as :mod:`tracker.tracking._track_kernel`'s state;
        with ``advances`` (track's deque) the run's checks too."""
        # the slots in order (_STATE_SLOTS checks the kernel's layout), set from one list into zeros: each
        # item set in a numpy array costs what the whole list does, and np.array of all 96 slots 2.5x this
        near_point = near.point
        state = np.zeros(kernel.STATE_SIZE)
        state[: kernel.RUN] = [
            -1 if self.lead is None else self.lead,
            self.fixed_leading,
            math.nan if self._last_arc is None else self._last_arc,
            math.nan if self._last_lam is None else self._last_lam,
            math.nan if self.rejoin_length is None else self.rejoin_length,
            self.correct_at,
            self.error_limit,
            self.step_size or 0.0,
            self.max_step,
            self.direction,
            self.order,
            end,
            near.s,
            near.distance,
            near_point[0],
            near_point[1],
            near_point[2],
            point[0],
            point[1],
            point[2],
            SAFETY,
            TARGET,
            DECAY_STEPS,
            MIN_DECAY_OFFSETS,
            MAX_RETRIES,
            STALL_STEPS,
            STALL_SHARE,
            STALL_GROWTH,
        ]
        if advances is not None:  # RUN, LONGEST, ADVANCES, then RETRIES (0) and the ring, oldest first
            state[kernel.RUN : kernel.RETRIES] = 1.0, longest, len(advances)
            if advances:
                recent = list(advances)[-kernel.RING :]
                state[kernel.RING_AT : kernel.RING_AT + len(recent)] = recent
        return state

    def _from_kernel_state(self, state: np.ndarray) -> None:
        """What a compiled step changed of the tracker: its leading joint, the last step."""
        lead = int(state[kernel.LEAD])
        self.lead = None if lead < 0 else lead
        self._last_arc = None if math.isnan(state[kernel.LAST_ARC]) else float(state[kernel.LAST_ARC])
        self._last_lam = None if math.isnan(state[kernel.LAST_LAM]) else float(state[kernel.LAST_LAM])

    def _step_of_row(self, row: np.ndarray, start: np.ndarray) -> Step:
        """The Step a compiled row describes (the same fields as the Python route's)."""
        n, p = self.chain.n_joints, self.order
        at = kernel.row_offsets(n, p).tolist()
        solution = Solution(
            row[at[kernel.R_JAC] : at[kernel.R_JAC] + 3 * n].reshape(3, n),
            n,
            row[at[kernel.R_TAN] : at[kernel.R_TAN] + 3],
            int(row[at[kernel.R_LEAD]]),
            row[at[kernel.R_A] : at[kernel.R_A] + n * (p + 2)].reshape(n, p + 2),
            row[at[kernel.R_SIGMA] : at[kernel.R_SIGMA] + p + 2],
            row[at[kernel.R_RES] : at[kernel.R_RES] + p + 1],
            float(row[at[kernel.R_COND]]),
            float(row[at[kernel.R_CERT]]),
        )
        near = unchecked(
            ClosestPoint,
            s=float(row[at[kernel.R_S]]),
            point=row[at[kernel.R_NEAR] : at[kernel.R_NEAR] + 3],
            distance=float(row[at[kernel.R_DIST]]),
        )
        return Step(
            row[at[kernel.R_Q] : at[kernel.R_Q] + n],
            row[at[kernel.R_POINT] : at[kernel.R_POINT] + 3],
            near,
            float(row[at[kernel.R_LAM]]),
            int(row[at[kernel.R_LEAD]]),
            float(row[at[kernel.R_MAXR]]),
            float(row[at[kernel.R_PRED]]),
            int(row[at[kernel.R_RETRIES]]),
            bool(row[at[kernel.R_FIN]]),
            solution,
            start,
            p,
            self.chain,
        )

    # -- one step --------------------------------------------------------------------------
    def step(self, q: ArrayLike, point: ArrayLike, near: ClosestPoint, end: float) -> Step | Stop:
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
        self._check_near(point, near)
        end = check_s(end, "end")
        return self._step(q, point, near, end)

    def _check_near(self, point: np.ndarray, near: ClosestPoint) -> None:
        """``near`` consistent with the path and P: its point the path's at its s, its distance
        |P − point|, to NEAR_RTOL of the scale (1 + the largest of |P|, |R(s)|) [m]."""
        on_path = self.path.position(near.s)  # near.s outside a bounded path: InvalidParameterError
        scale = 1.0 + max(float(np.linalg.norm(point)), float(np.linalg.norm(on_path)))
        tol = NEAR_RTOL * scale
        off = float(np.linalg.norm(near.point - on_path))
        if not off <= tol:
            raise InvalidParameterError(
                f"near.point is {off:.3g} m from the path's point at near.s = {near.s:.6g} m "
                f"({np.round(on_path, 9).tolist()}; tolerance {tol:.3g} m): pass path.closest(point)",
                "near",
                near,
            )
        gap = float(np.linalg.norm(point - near.point))
        if not abs(near.distance - gap) <= tol:
            raise InvalidParameterError(
                f"near.distance is {near.distance!r} m but |P - near.point| is {gap:.12g} m (off by "
                f"{abs(near.distance - gap):.3g} m, tolerance {tol:.3g} m): pass path.closest(point)",
                "near",
                near,
            )

    def _step(self, q: np.ndarray, point: np.ndarray, near: ClosestPoint, end: float) -> Step | Stop:
        """:meth:`step` on inputs already checked (the run of :func:`track`): one compiled call
        (:func:`tracker.tracking._track_kernel.run_steps`) where it applies, else :meth:`_python_step`."""
        blob = self._kernel_path()
        if blob is not None:
            state = self._kernel_state(point, near, end)
            rows = np.empty((1, _row_width(self.chain.n_joints, self.order)))
            made, _ = kernel.run_steps(self.chain.kernel_form, _CONSTANTS, blob, state, q.copy(), 1, rows)
            if made:
                self._from_kernel_state(state)
                return self._step_of_row(rows[0], q)
        return self._python_step(q, point, near, end)

    def _python_step(self, q: np.ndarray, point: np.ndarray, near: ClosestPoint, end: float) -> Step | Stop:
        """:meth:`_step` by the Python route (the module docstring's five parts)."""
        chain, p = self.chain, self.order
        taylor = self.followed_coefficients(point, near)  # in σ, the arc length of R from s_k
        fixed = self.lead if self.fixed_leading and self.lead is not None else -1
        current = -1 if self.lead is None else self.lead
        solution = solve(chain, q, taylor, p + 1, fixed, current)
        rank, lead = solution.rank, solution.lead
        regular = rank == chain.n_joints and math.isfinite(solution.condition)
        if not (regular and equations_hold(solution.a, solution.sigma, solution.residuals, factorials(p + 2), p + 1)):
            try:  # a dwell (a fixed leading joint's), a singular pose, a 2-joint chain's path leaving its surface
                speed_ratios_of(chain, q, solution, 0.0)
            except LeadingJointDwellError as e:
                return Stop(StopReason.UNREACHABLE, f"at s = {near.s:.6g} m: {e}")
        a, sigma = solution.a[:, : p + 1], solution.sigma[: p + 1]  # the order-p series, normalized
        kin = chain.kinematics
        status, lam, finishing, max_ratio, coefficients, q_new, progress, point_new = plan(
            solution.a, solution.sigma, solution.residuals, solution.jac, solution.tangent, lead, chain.joint_scale,
            self.max_step, self._last_lam or 0.0, self.budget(near.distance), self.step_size or 0.0,
            abs(end - near.s), chain.lower_limits, chain.upper_limits, kin.tensor, kin.prismatic,
        )  # fmt: skip
        if status == NO_FORWARD:
            return Stop(
                StopReason.UNREACHABLE,
                f"P cannot move forward along the path at s = {near.s:.6g} m (a dwell of "
                f"every joint, or the edge of the workspace; Jacobian rank {rank})",
            )
        if status == AT_LIMIT:
            beyond = (q_new < chain.lower_limits) | (q_new > chain.upper_limits)
            names = [chain.joint_names[j] for j in np.flatnonzero(beyond)]
            return Stop(StopReason.JOINT_LIMIT, f"{names} at their limits at s = {near.s:.6g} m")
        retries = 0
        lo, hi = self.path.s_range
        while True:
            s_guess = near.s + self.direction * progress
            near_new = self.path.closest(point_new, s_guess=min(max(s_guess, lo), hi))
            advanced = self.direction * (near_new.s - near.s) > 0
            if near_new.distance <= self.error_limit and advanced:
                break
            if self.step_size is not None:
                return self._fixed_refusal(q, point, near, near_new, end)
            if retries >= MAX_RETRIES:
                return self._refusal(near, advanced, rank, retries)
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

    def _fixed_refusal(
        self, q: np.ndarray, point: np.ndarray, near: ClosestPoint, missed: ClosestPoint, end: float
    ) -> Stop:
        """Why a fixed step that missed (P over the limit, or its closest point not ahead of s_k)
        stops the run: "error limit" where steps from the error law carry P on from here (the step
        is too long), else what stops those (:meth:`_probe`): P does not stop for a step's size."""
        first, stop = self._probe(q, point, near, end)
        if stop is not None and (first is None or stop.reason == StopReason.UNREACHABLE):
            return stop  # no step from the error law either: its reason is the run's
        where = f"at s = {near.s:.6g} m"
        if missed.distance > self.error_limit:
            what = f"put P {missed.distance:.3g} m from the path {where}, over the limit {self.error_limit:g} m"
        else:
            what = f"move P back along the path {where} (its closest point at s = {missed.s:.6g} m)"
        return Stop(
            StopReason.ERROR_LIMIT,
            f"the fixed step {self.step_size:g} would {what}; steps from the error law go on from here (the "
            f"first {first:.3g}): use step=None or a smaller step",
        )

    def _probe(
        self, q: np.ndarray, point: np.ndarray, near: ClosestPoint, end: float
    ) -> tuple[float | None, Stop | None]:
        """Steps from the error law from this pose, none of them kept: up to PROBE_STEPS, until they
        have covered the last step's arc length (one step, before any) or reached ``end``. Returns
        the first step's |λ| (None if there was none) and the Stop they met (None if they went on;
        "unreachable" also where they stalled, as :func:`track` would say)."""
        probe = copy.copy(self)  # its own step history and leading joint; this tracker's stay as they are
        probe.step_size = None
        start, first = near.s, None
        yardstick = self._last_arc or 0.0  # the first step of a run: one step from the error law decides
        advances: deque = deque(maxlen=64)
        for _ in range(PROBE_STEPS):
            made = probe._step(q, point, near, end)
            if isinstance(made, Stop):
                return first, made
            first = abs(made.lam) if first is None else first
            advances.append(abs(made.near.s - near.s))
            q, point, near = made.q, made.point, made.near
            if made.finishing or abs(near.s - start) >= yardstick:
                break
            if _stalled(advances) and _stalled(advances, probe.path_scale(near.s)):
                return first, Stop(StopReason.UNREACHABLE, f"P stopped advancing at s = {near.s:.6g} m ({EDGE})")
        return first, None

    def _refusal(self, near: ClosestPoint, advanced: bool, rank: int, retries: int) -> Stop:
        where = f"at s = {near.s:.6g} m"
        if not advanced:
            return Stop(
                StopReason.UNREACHABLE,
                f"P cannot advance along the path {where} (the edge of the workspace or a "
                f"singular pose; Jacobian rank {rank})",
            )
        if rank < self.chain.n_joints:
            return Stop(
                StopReason.UNREACHABLE,
                f"no step keeps P within {self.error_limit:g} m of the path {where} at a "
                f"singular pose (Jacobian rank {rank}): the path leaves the workspace",
            )
        return Stop(
            StopReason.ERROR_LIMIT,
            f"no step keeps P within {self.error_limit:g} m of the path {where} "
            f"({retries} retries; distance {near.distance:.3g} m)",
        )


def _stalled(advances: deque, scale: float = math.inf) -> bool:
    """The last STALL_STEPS steps each advanced less than STALL_SHARE of the longest step so far
    and of ``scale`` (the path's own length scale there, :meth:`Tracker.path_scale`), and they do
    not grow again (the last is not over STALL_GROWTH times the least before it). Short steps
    where the path itself turns on a short scale (a hairpin, a spline's sharp knot), or steps that
    start over small and double (past a cusp), are no stall: P goes on."""
    if len(advances) < STALL_STEPS + 1:
        return False
    recent = list(advances)[-STALL_STEPS:]
    if recent[-1] > STALL_GROWTH * min(recent[:-1]):
        return False
    floor = STALL_SHARE * min(max(advances), scale)
    return all(a < floor for a in recent)


EDGE = "the edge of the workspace or a singular pose"


def _start_closest(path: Path, point: np.ndarray, s_start: float | None) -> ClosestPoint:
    """``path.closest(point, s_guess=s_start)``, by one compiled call where the path is packed (the
    same kernels, the same numbers: tests/test_packed.py), without the method's Python around them."""
    blob = packed(path) if COMPILED_STEPS else None
    if blob is not None:
        near_point = np.empty(3)
        arguments = (blob, point, math.nan if s_start is None else s_start, near_point)
        closest = warm.entry(packed_closest, arguments)
        if closest is not None:
            status, s, distance = closest(*arguments)
            if status == PACKED_OK:
                return unchecked(ClosestPoint, s=s, point=near_point, distance=distance)
    return path.closest(point, s_guess=s_start)


def _start_of_a_closed_curve(path: Path, point: np.ndarray, near: ClosestPoint, direction: int) -> ClosestPoint:
    """The start on a closed curve (its two ends at one point, a loop of spline points whose
    first is its last): P at that point is as near to both ends, and the search may find the end
    the run is going to, where nothing is left to track. The end the run leaves from is taken
    instead when P is as near to it (s_min going forward, s_max going backward)."""
    lo, hi = path.s_range
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return near
    begin, finish = (lo, hi) if direction > 0 else (hi, lo)
    if abs(near.s - finish) >= abs(near.s - begin):
        return near  # nearer the end it leaves from already
    first, last = path.position(lo), path.position(hi)
    size = 1.0 + float(np.linalg.norm(first))
    if float(np.linalg.norm(first - last)) > 1e-12 * size:
        return near  # not closed
    leaving = path.closest(point, s_guess=begin)
    if abs(leaving.s - begin) < abs(leaving.s - finish) and leaving.distance <= near.distance + 1e-12 * size:
        return leaving
    return near


def track(
    chain: Chain,
    q_start: ArrayLike,
    path: Path,
    order: int,
    *,
    error_limit: float = 1e-3,
    step: float | None = None,
    length: float | None = None,
    max_step: float = DEFAULT_MAX_STEP,
    leading: str | int | None = None,
    fixed_leading: bool = False,
    direction: int = 1,
    s_start: float | None = None,
    max_steps: int = 100_000,
    rejoin_length: float | None = None,
    correct_at: float = 0.0,
    progress: Callable[[float, float], object] | None = None,
    stream: str | os.PathLike[str] | None = None,
) -> TrackResult:
    """Track ``path`` from pose ``q_start`` with order-``order`` speed ratios, every pose within
    ``error_limit`` [m] of the path.

    Everything after ``order`` is given by name (``error_limit=1e-3``, ``step=0.01``): two floats
    side by side were easy to swap, ``track(chain, q, path, 3, 1e-3)`` once ran fixed steps of
    1e-3 rad, and a call written for that order now raises a TypeError instead of meaning another
    thing. ``step`` None (default) chooses each step from the error law; a number fixes it [rad or m
    of the leading joint] (a fixed step that would break the limit stops the run, with stop
    reason "error limit", where steps from the error law go on from there). The run covers
    ``length`` [m] of arc length (default: to the end of a bounded path), from the closest point
    to P (or ``s_start``, a guess of it; on a closed curve started at its junction, the end the
    run leaves from: s_min forward, s_max backward). ``max_steps`` bounds the number of steps;
    ``progress(s_done, s_total)`` is called after each step; ``stream`` (a folder) writes the
    poses and steps to ``poses.npy`` and ``steps.npy`` there as they are made (CHUNK steps in
    memory at a time), the result's arrays then being read-only memory maps of those files; the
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
    kin = chain.kinematics
    point = kinematic_kernels.position_one(kin.tensor, kin.prismatic, q)  # positions(q)'s kernel, for one pose
    near = _start_closest(path, point, s_start)
    if s_start is None:
        near = _start_of_a_closed_curve(path, point, near, tracker.direction)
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
        # np.clip's value on floats (NaN passes through both), without its ~3 µs on a scalar
        end = float(min(max(s0 + tracker.direction * check_positive(length, "length", "m"), lo), hi))
    total = abs(end - s0)
    if total <= 0:
        raise InvalidParameterError(f"nothing to track: the start is at the end of the path (s = {s0:.6g} m)")

    n, p = chain.n_joints, tracker.order
    columns = _Columns(n, p, stream)
    columns.add_pose(q, point, near)
    warnings: list[str] = []
    advances: deque = deque(maxlen=64)
    longest = 0.0  # no step is stalled unless it is below STALL_SHARE of this
    retries = 0
    stop, message = StopReason.MAX_STEPS, f"{max_steps} steps made"
    width = _row_width(n, p)
    made_steps = 0
    try:
        while made_steps < max_steps:
            outcome = kernel.FALLBACK
            blob = tracker._kernel_path()  # again each time: a FrenetPath may have integrated further
            if blob is not None:  # compiled steps, CHUNK at a time (one at a time with a progress callback)
                count = 1 if progress is not None else min(CHUNK, max_steps - made_steps)
                state = tracker._kernel_state(point, near, end, advances, longest)
                rows = np.empty((count, width))
                q = q.copy()  # the kernel moves it to the last step's pose, and P and its closest point in state
                made, outcome = kernel.run_steps(chain.kernel_form, _CONSTANTS, blob, state, q, count, rows)
                if made:
                    columns.add_rows(rows if made == count else rows[:made])
                    retries += int(state[kernel.RETRIES])
                    made_steps += made
                if outcome == kernel.END_OF_PATH and progress is None:  # the usual end: nothing else is read
                    stop, message = StopReason.END_OF_PATH, ""
                    break
                tracker._from_kernel_state(state)
                if made:
                    point = state[kernel.POINT : kernel.POINT + 3].copy()
                    near = unchecked(
                        ClosestPoint,
                        s=float(state[kernel.NEAR_S]),
                        point=state[kernel.NEAR_P : kernel.NEAR_P + 3].copy(),
                        distance=float(state[kernel.NEAR_D]),
                    )
                    kept = min(int(state[kernel.ADVANCES]), kernel.RING)
                    advances.extend(state[kernel.RING_AT : kernel.RING_AT + kept].tolist()[-made:])
                    longest = float(state[kernel.LONGEST])
                    if progress is not None:
                        progress(min(abs(near.s - s0), total), total)
                if outcome == kernel.END_OF_PATH:
                    stop, message = StopReason.END_OF_PATH, ""
                    break
                stalled = outcome == kernel.STALLED
                if outcome == kernel.STALL_CHECK:
                    stalled = _stalled(advances, tracker.path_scale(near.s))
                if stalled:
                    stop, message = StopReason.UNREACHABLE, f"P stopped advancing at s = {near.s:.6g} m ({EDGE})"
                    break
                if outcome != kernel.FALLBACK or made_steps >= max_steps:
                    continue
            made = tracker._python_step(q, point, near, end)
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
            columns.add_step(made)
            retries += made.retries
            made_steps += 1
            if progress is not None:
                progress(min(abs(near.s - s0), total), total)
            if made.finishing or (near.s - end) * tracker.direction >= -1e-12:
                stop, message = StopReason.END_OF_PATH, ""
                break
            if (
                advance < STALL_SHARE * longest
                and _stalled(advances)
                and _stalled(advances, tracker.path_scale(near.s))
            ):
                stop, message = StopReason.UNREACHABLE, f"P stopped advancing at s = {near.s:.6g} m ({EDGE})"
                break
    except KeyboardInterrupt:
        stop, message = StopReason.INTERRUPTED, "stopped by the user"
    if stop == StopReason.ERROR_LIMIT:
        warnings.append(message)
    arrays = columns.arrays()
    return TrackResult(
        joint_names=chain.joint_names,
        order=tracker.order,
        step=tracker.step_size,
        error_limit=tracker.error_limit,
        q=arrays["q"],
        points=arrays["points"],
        s=arrays["s"],
        errors=arrays["errors"],
        leading=arrays["leading"],
        lambdas=arrays["lambdas"],
        ratios=arrays["ratios"],
        arc_length_rates=arrays["arc_length_rates"],
        max_ratios=arrays["max_ratios"],
        stop_reason=stop,
        message=message,
        warnings=warnings,
        retries=retries,
        chain=chain,
        path=path,
    )


def _row_width(n: int, p: int) -> int:
    return _offsets(n, p)[0][kernel.R_WIDTH]


# Tracker._kernel_state's list, slot by slot: the kernel's slots 0..27, then RUN, LONGEST, ADVANCES, RETRIES
# and the ring of advances
_STATE_SLOTS = (
    kernel.LEAD, kernel.FIXED, kernel.LAST_ARC, kernel.LAST_LAM, kernel.REJOIN, kernel.CORRECT_AT, kernel.LIMIT,
    kernel.STEP, kernel.MAX_STEP, kernel.DIRECTION, kernel.ORDER, kernel.END, kernel.NEAR_S, kernel.NEAR_D,
    kernel.NEAR_P, kernel.NEAR_P + 1, kernel.NEAR_P + 2, kernel.POINT, kernel.POINT + 1, kernel.POINT + 2,
    kernel.SAFETY, kernel.TARGET, kernel.DECAY_STEPS, kernel.MIN_DECAY, kernel.MAX_RETRIES, kernel.STALL_STEPS,
    kernel.STALL_SHARE, kernel.STALL_GROWTH, kernel.RUN, kernel.LONGEST, kernel.ADVANCES, kernel.RETRIES,
)  # fmt: skip
if tuple(range(len(_STATE_SLOTS))) != _STATE_SLOTS or len(_STATE_SLOTS) != kernel.RING_AT:
    raise ImportError("tracker.tracking._track_kernel's state slots moved: Tracker._kernel_state lays them in order")
_OFFSETS: dict = {}  # (n, p) -> row_offsets(n, p) as a list and an array, and i! for i = 1..p: _offsets


def _offsets(n: int, p: int) -> tuple[list, np.ndarray, np.ndarray]:
    """:func:`tracker.tracking._track_kernel.row_offsets` (n, p) as a list and as an array (not to
    be written), and ``factorials(p + 1)[1:]`` (read-only), made once per (n, p): a run asked for
    each twice, ~3 µs of its fixed cost."""
    found = _OFFSETS.get((n, p))
    if found is None:
        at = kernel.row_offsets(n, p)  # writeable: a read-only array is another type to numba, another compile
        found = _OFFSETS[n, p] = (at.tolist(), at, factorials(p + 1)[1:])
    return found


_COLUMNS = ("q", "points", "s", "errors", "leading", "lambdas", "max_ratios", "ratios", "arc_length_rates")
STREAM_FILES = tuple(f"{name}.npy" for name in _COLUMNS)  # what track(..., stream=folder) writes there


class _Columns:
    """A run's poses and steps as they are made (the start pose, the compiled steps' rows, a
    Python step), laid into the run's arrays once at the end: per pose q, P, s and the distance;
    per step the leading joint, λ, the largest ratio, the ratios (n, p) and arc-length rates (p,),
    scaled by i!. Rows are unpacked by one compiled call (:func:`tracker.tracking._track_kernel.unpack_rows`).

    With ``stream`` (a folder) each part is laid into arrays of its own and written to one .npy
    file per array there (q.npy, points.npy, …) as it is made, and the run's arrays are read-only
    memory maps of those files: a long run holds CHUNK steps in memory, not all of them."""

    def __init__(self, n: int, p: int, stream: str | os.PathLike[str] | None = None) -> None:
        self.n, self.p = n, p
        _, self._at, self.fact = _offsets(n, p)
        # ("pose", q, P, near) | ("step", q, P, near, lead, λ, largest ratio, ratios, rates) | ("rows", rows)
        self.parts: list = []
        self.poses = self.steps = 0
        self.files = None
        if stream is not None:  # every file checked before any is made: a bad name is an OutputFileError
            folder = check_output_folder(stream, "stream folder")
            try:
                os.makedirs(folder, exist_ok=True)
                targets = [check_output_path(folder / f"{name}.npy", "stream file") for name in _COLUMNS]
                self.files = {name: _NpyStream(str(target)) for name, target in zip(_COLUMNS, targets, strict=True)}
            except OSError as e:
                text = f"stream folder {folder} cannot be written: {e.strerror or e}"
                raise OutputFileError(text, str(folder)) from e

    def _take(self, part: tuple, poses: int, steps: int) -> None:
        if self.files is None:
            self.parts.append(part)
            self.poses += poses
            self.steps += steps
            return
        out = self._empty(poses, steps)
        self._lay(out, part, 0, 0)
        for name, block in out.items():
            try:
                self.files[name].write(block)
            except OSError as e:  # a disk full mid-run
                target = self.files[name].name
                raise OutputFileError(f"stream file {target} cannot be written: {e.strerror or e}", target) from e

    def add_pose(self, q: np.ndarray, point: np.ndarray, near: ClosestPoint) -> None:
        self._take(("pose", q, point, near), 1, 0)

    def add_step(self, made: Step) -> None:
        # what the arrays keep of the step, not the Step (its solution, Jacobian and start pose: ~10x the bytes)
        p = self.p
        ratios = made.solution.a[:, 1 : p + 1] * self.fact
        rates = made.solution.sigma[1 : p + 1] * self.fact
        self._take(("step", made.q, made.point, made.near, made.lead, made.lam, made.max_ratio, ratios, rates), 1, 1)

    def add_rows(self, rows: np.ndarray) -> None:
        """Rows of :func:`tracker.tracking._track_kernel.run_steps`."""
        self._take(("rows", rows), len(rows), len(rows))

    def _empty(self, poses: int, steps: int) -> dict:
        n, p = self.n, self.p
        return {
            "q": np.empty((poses, n)), "points": np.empty((poses, 3)), "s": np.empty(poses),
            "errors": np.empty(poses), "leading": np.empty(steps, dtype=int), "lambdas": np.empty(steps),
            "max_ratios": np.empty(steps), "ratios": np.empty((steps, n, p)), "arc_length_rates": np.empty((steps, p)),
        }  # fmt: skip

    def _lay(self, out: dict, part: tuple, pose: int, step: int) -> tuple[int, int]:
        """``part`` into ``out`` from pose ``pose`` and step ``step``; returns the next ones."""
        kind = part[0]
        if kind == "rows":
            rows = part[1]
            kernel.unpack_rows(rows, self._at, self.fact, pose, step, *(out[name] for name in _COLUMNS))
            return pose + len(rows), step + len(rows)
        if kind == "pose":
            _, q, point, near = part
        else:
            _, q, point, near, lead, lam, max_ratio, ratios, rates = part
            out["leading"][step] = lead
            out["lambdas"][step] = lam
            out["max_ratios"][step] = max_ratio
            out["ratios"][step] = ratios
            out["arc_length_rates"][step] = rates
            step += 1
        out["q"][pose] = q
        out["points"][pose] = point
        out["s"][pose] = near.s
        out["errors"][pose] = near.distance
        return pose + 1, step

    def arrays(self) -> dict:
        if self.files is not None:
            n, p = self.n, self.p
            shapes = {"q": (n,), "points": (3,), "ratios": (n, p), "arc_length_rates": (p,)}
            return {
                name: self.files[name].close(shapes.get(name, ()), int if name == "leading" else float)
                for name in _COLUMNS
            }
        out = self._empty(self.poses, self.steps)
        pose = step = 0
        for part in self.parts:
            pose, step = self._lay(out, part, pose, step)
        return out


class _NpyStream:
    """A .npy file appended block by block: a header of fixed size is reserved first and written
    with the final shape on close, so that np.load reads the file as it is (memory-mapped)."""

    HEADER = 128  # bytes: magic, version, length and the padded header dictionary

    def __init__(self, name: str):
        self.name = name
        self.rows = 0
        self.kind: str | None = None
        self.handle = open(name, "wb")  # noqa: SIM115 (kept open for the run's blocks, closed by close())
        self.handle.write(b"\0" * self.HEADER)

    def write(self, block: np.ndarray) -> None:
        block = np.asarray(block)
        self.kind = "<i8" if block.dtype.kind in "iu" else "<f8"
        self.handle.write(np.ascontiguousarray(block, dtype=self.kind).tobytes())
        self.rows += len(block)

    def close(self, shape: tuple, dtype: type) -> np.ndarray:
        kind = self.kind or ("<i8" if dtype is int else "<f8")
        text = repr({"descr": kind, "fortran_order": False, "shape": (self.rows, *shape)})
        body = text.encode("latin1").ljust(self.HEADER - 10 - 1) + b"\n"
        self.handle.seek(0)
        self.handle.write(b"\x93NUMPY\x01\x00" + len(body).to_bytes(2, "little") + body)
        self.handle.close()
        if self.rows == 0:
            return np.zeros((0, *shape), dtype=dtype)
        return np.load(self.name, mmap_mode="r")
