"""Tracking a pose path: one step at a time, each within the position and the angle limit.

A :class:`PoseTracker` makes one step from a pose q_k whose frame is at distance d_k from the
position path (closest point s_k) and at geodesic angle α_k = |log(R_d(s_k)ᵀ R)| from the path's
orientation there — the pose's error is measured at the closest point of its origin:

1. **geometry** — from the frame's pose the followed path is the corrective pose path, in R's
   arc length σ from s_k: C(σ) = R(s_k + dσ) + e^{-σ/ℓ} e_0 (:mod:`tracker.tracking.correction`) and
   R_c(σ) = R_d(s_k + dσ) Exp(e^{-σ/ℓ} θ_0), θ_0 = log(R_d(s_k)ᵀ R): it starts at the frame's
   pose and rejoins the path in both position and orientation (at d_k = α_k = 0 it is the path);
2. **speed ratios** of order p + 1 (:func:`tracker.pose.ratios.solve`): the motion uses orders
   1..p, order p + 1 predicts the step's errors. The order-(p+1) mismatch of the order-p series is
   e = [T σ_{p+1} − J_v a_{p+1}; ω σ_{p+1} − J_ω a_{p+1}]. Its part along T shifts the closest point
   by T·e_v, and so the desired orientation by ω T·e_v; what is left is the error law

   .. math::  \\varepsilon_v(\\lambda) \\approx |(I - T T^\\top) J_v a_{p+1}|\\,|\\lambda|^{p+1},

   .. math::  \\varepsilon_\\omega(\\lambda) \\approx |J_\\omega a_{p+1}
              - \\omega\\,(T \\cdot J_v a_{p+1})|\\,|\\lambda|^{p+1},

   plus the residuals r_m |λ|^m of orders the least-squares solve could not match (singular
   poses), as in :mod:`tracker.tracking.stepping`;
3. **step size** — the largest |λ| with both predictions within their budgets (a share of
   ``error_limit`` [m] and ``angle_limit`` [rad], less where the pose is already off), under
   ``max_step`` on every joint, twice the last step, the end of the path and the joint limits
   (:func:`tracker.tracking.stepping.plan` with that step);
4. **measure** — the frame's pose at q(λ), its closest point s* and both errors; a step over
   either limit, or not ahead along the path, is halved and retried (a fixed step is not: the run
   stops before the breach, with "error limit").

:func:`track_pose` repeats this with the stop rules of :func:`tracker.track` and returns a
:class:`PoseTrackResult`: every pose in it is within both limits.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_order, check_positive
from ..compiling import warm
from ..exceptions import (
    InvalidOrderError,
    InvalidParameterError,
    InvalidPathError,
    LeadingJointDwellError,
    OrientationNotOnPathError,
    PointNotOnPathError,
)
from ..kinematics.jets import factorials
from ..paths import ClosestPoint
from ..paths.base import check_s
from ..tracking.correction import corrective_coefficients
from ..tracking.result import StopReason, TrackResult
from ..tracking.stepping import AT_LIMIT, GROWTH, NO_FORWARD, joints_at, largest_step, plan, series_at
from ..tracking.track import (
    DECAY_STEPS,
    DEFAULT_MAX_STEP,
    EDGE,
    LARGEST_STEP,
    MAX_RETRIES,
    MIN_DECAY_OFFSETS,
    SAFETY,
    STALL_SHARE,
    TARGET,
    _stalled,
)
from . import _step_kernels, so3
from .chain import PoseChain
from .orientation import PosePath
from .ratios import ratios_of, solve

__all__ = ["PoseTrackResult", "PoseTracker", "track_pose"]


@dataclass
class PoseTrackResult(TrackResult):
    """A tracked pose path: :class:`tracker.TrackResult`'s fields (``points`` the frame's origin,
    ``errors`` its distance to the position path), and per pose ``rotations`` (N, 3, 3) of the frame
    and ``angle_errors`` [rad], the geodesic angle to the path's orientation at the closest point
    ``s`` (every one ≤ ``angle_limit``)."""

    rotations: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))
    angle_errors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    angle_limit: float = math.inf

    @property
    def max_angle_error(self) -> float:
        return float(np.max(self.angle_errors, initial=0.0))

    @property
    def kept_limit(self) -> bool:
        return bool(self.max_error <= self.error_limit and self.max_angle_error <= self.angle_limit)

    def summary(self) -> str:
        return super().summary() + f"; max angle error {self.max_angle_error:.3g} rad (limit {self.angle_limit:g} rad)"


@dataclass(frozen=True)
class PoseStep:
    """One step of :meth:`PoseTracker.step`: the new pose ``q``, the frame's ``point`` and
    ``rotation``, the closest point ``near`` and the ``angle`` error there; ``lam`` the signed
    step of the leading joint ``lead``; ``predicted`` (position [m], angle [rad]) errors."""

    q: np.ndarray
    point: np.ndarray
    rotation: np.ndarray
    near: ClosestPoint
    angle: float
    lam: float
    lead: int
    max_ratio: float
    predicted: tuple
    retries: int
    finishing: bool
    ratios: np.ndarray = field(repr=False)  # (n, p) normalized coefficients of the series used
    rates: np.ndarray = field(repr=False)  # (p,) normalized
    singular: bool = False


@dataclass(frozen=True)
class Stop:
    reason: StopReason
    message: str


def check_pose_task(pchain: object, pose_path: object) -> None:
    """A :class:`PoseChain` of six joints and a :class:`PosePath`, or the error that says which is
    not (the pose tracker's and the pose controller's first check)."""
    if not isinstance(pchain, PoseChain):
        raise InvalidParameterError(
            f"pchain must be a PoseChain (tracker.pose.load_pose_chain), got {type(pchain).__name__}", "pchain"
        )
    if pchain.n_joints != 6:
        raise InvalidParameterError(f"a pose path needs 6 joints, the chain has {pchain.n_joints}", "pchain")
    if not isinstance(pose_path, PosePath):
        raise InvalidPathError(
            f"pose_path must be a PosePath (a position path and an orientation law), got {type(pose_path).__name__}"
        )


class PoseTracker:
    """Step-by-step tracking of ``pose_path`` with order-``order`` pose speed ratios (module
    docstring); the parameters are :class:`tracker.Tracker`'s, with ``angle_limit`` [rad]."""

    def __init__(
        self,
        pchain: PoseChain,
        pose_path: PosePath,
        order: int,
        error_limit: float,
        angle_limit: float,
        *,
        step: float | None = None,
        max_step: float = DEFAULT_MAX_STEP,
        leading: str | int | None = None,
        fixed_leading: bool = False,
        direction: int = 1,
        rejoin_length: float | None = None,
        compiled: bool = True,
    ):
        check_pose_task(pchain, pose_path)
        self.pchain, self.path = pchain, pose_path
        self.order = check_order(order)
        if pose_path.smoothness is not None and self.order > pose_path.smoothness:
            raise InvalidOrderError(
                f"the pose path is C^{pose_path.smoothness}: track it with order <= {pose_path.smoothness} (each step "
                "also uses order + 1)"
            )
        self.error_limit = check_positive(error_limit, "error_limit", "m")
        self.angle_limit = check_positive(angle_limit, "angle_limit", "rad")
        self.step_size = None if step is None else check_positive(step, "step", "rad or m of the leading joint")
        self.max_step = check_positive(max_step, "max_step", "rad or length scales")
        for name, value in (("step", self.step_size), ("max_step", self.max_step)):
            if value is not None and value > LARGEST_STEP:
                raise InvalidParameterError(f"{name} must be at most {LARGEST_STEP:g}, got {value!r}", name, value)
        if isinstance(direction, bool) or direction not in (1, -1):
            raise InvalidParameterError(
                f"direction must be 1 (s increasing) or -1 (s decreasing), got {direction!r}", "direction", direction
            )
        self.direction = int(direction)
        self.rejoin_length = None if rejoin_length is None else check_positive(rejoin_length, "rejoin_length", "m")
        self.lead = None if leading is None else pchain.chain.joint_index(leading)
        self.fixed_leading = bool(fixed_leading)
        self._last_arc = None
        self._last_lam = None
        #: the compiled step's path and law forms (None: every step by the numpy route)
        self.kernel_forms = pose_path.kernel_forms if compiled else None

    # -- the pieces of a step ------------------------------------------------------------
    def _decay_length(self, distance: float, angle: float) -> float:
        if self.rejoin_length is not None:
            return self.rejoin_length
        offsets = MIN_DECAY_OFFSETS * max(distance, angle * self.pchain.length_scale)
        return max(DECAY_STEPS * (self._last_arc or 0.0), offsets)

    def followed_coefficients(
        self, point: np.ndarray, rotation: np.ndarray, near: ClosestPoint, angle: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Normalized coefficients (order+2, 3) and (order+2, 3, 3) in σ of the followed pose path
        from the frame's pose (module docstring, step 1)."""
        size = self.order + 2
        derivatives = np.ascontiguousarray(self.path.derivatives(near.s, size - 1), dtype=float)
        desired = self.path.rotation_series(near.s, size - 1) * self.direction ** np.arange(size)
        offset = point - near.point
        first = self._last_arc is None and self.rejoin_length is None
        tiny = near.distance <= 1e-12 * self.error_limit and angle <= 1e-12 * self.angle_limit
        if first or tiny:
            taylor = corrective_coefficients(derivatives, offset * 0.0, 1.0, float(self.direction))
            return taylor, np.ascontiguousarray(np.moveaxis(desired, -1, 0))
        decay = self._decay_length(near.distance, angle)
        taylor = corrective_coefficients(derivatives, offset, decay, float(self.direction))
        theta = _log3(desired[..., 0].T @ rotation)
        size_theta = float(np.linalg.norm(theta))
        if size_theta > 0.0:
            alpha = size_theta * (-1.0 / decay) ** np.arange(size) / factorials(size)  # |θ_0| e^{-σ/ℓ}
            rot = so3.matmul(desired, so3.exp_axis_series(theta / size_theta, alpha))
        else:
            rot = desired
        return taylor, np.ascontiguousarray(np.moveaxis(rot, -1, 0))

    def _budget(self, limit: float, error: float, distance: float, angle: float) -> float:
        """The error a step may add: SAFETY·limit, less where the pose is already off, so that the
        predicted error after the step, ρ·error + ε, stays under TARGET·limit (:meth:`tracker.Tracker.budget`)."""
        rho = 1.0
        if self._last_arc and error > 0:
            rho = math.exp(-self._last_arc / max(self._decay_length(distance, angle), 1e-300))
        return max(min(SAFETY * limit, TARGET * limit - rho * error), 0.02 * limit)

    def _measure(self, q: np.ndarray, point_guess_s: float) -> tuple[np.ndarray, np.ndarray, ClosestPoint, float]:
        point, rotation = self.pchain.placement(q)
        lo, hi = self.path.s_range
        near = self.path.closest(point, s_guess=min(max(point_guess_s, lo), hi))
        near = _clip_near(self.path, point, near)
        return point, rotation, near, so3.angle_between(self.path.rotation(near.s), rotation)

    # -- one step --------------------------------------------------------------------------
    def step(
        self, q: np.ndarray, point: np.ndarray, rotation: np.ndarray, near: ClosestPoint, angle: float, end: float
    ) -> PoseStep | Stop:
        """One step from pose q (frame at ``point``, ``rotation``; closest point ``near`` and angle
        error ``angle`` there) towards arc length ``end``: a :class:`PoseStep` or a :class:`Stop`.

        By the compiled step (:mod:`tracker.pose._step_kernels`) where the path has kernel forms,
        else, or where that step falls back (singular poses, dwells, limits, stops), by
        :meth:`reference_step` from the same state."""
        if self.kernel_forms is None:
            return self.reference_step(q, point, rotation, near, angle, end)
        pchain, (form, law) = self.pchain, self.kernel_forms
        nan = math.nan
        arguments = (
            pchain.links, pchain.tip, pchain.axes, pchain.prismatic, pchain.lower_limits, pchain.upper_limits,
            pchain.joint_scale, pchain.row_scale, pchain.length_scale, form, law, *self.path.s_range,
            np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(point, dtype=float),
            np.ascontiguousarray(rotation, dtype=float), float(near.s), np.ascontiguousarray(near.point, dtype=float),
            float(near.distance), float(angle), float(end), self.order, float(self.direction), self.error_limit,
            self.angle_limit, -1.0 if self.step_size is None else self.step_size, self.max_step,
            nan if self.rejoin_length is None else self.rejoin_length,
            nan if self._last_arc is None else self._last_arc, nan if self._last_lam is None else self._last_lam,
            -1 if self.lead is None else self.lead, self.fixed_leading,
        )  # fmt: skip
        if not warm.ready(_step_kernels.step, arguments):  # compiling in the background
            return self.reference_step(q, point, rotation, near, angle, end)
        made = _step_kernels.step(*arguments)
        status, q_new, point_new, rotation_new, near_point, floats, ints, ratios, rates = made
        if status != _step_kernels.SOLVED:
            return self.reference_step(q, point, rotation, near, angle, end)
        s_new, distance, angle_new, lam, max_ratio, pred_pos, pred_ang, progress = floats.tolist()
        lead, retries, finishing = int(ints[0]), int(ints[1]), bool(ints[2])
        if not finishing:
            self._last_arc, self._last_lam = abs(progress), abs(lam)
        if not self.fixed_leading or self.lead is None:
            self.lead = lead
        return PoseStep(
            q_new, point_new, rotation_new, ClosestPoint(s_new, near_point, distance), angle_new, lam, lead, max_ratio,
            (pred_pos, pred_ang), retries, finishing, ratios, rates,
        )  # fmt: skip

    def reference_step(
        self, q: np.ndarray, point: np.ndarray, rotation: np.ndarray, near: ClosestPoint, angle: float, end: float
    ) -> PoseStep | Stop:
        """:meth:`step` by the numpy route (the reference the compiled step is tested against)."""
        pchain, p = self.pchain, self.order
        taylor, rot_taylor = self.followed_coefficients(point, rotation, near, angle)
        fixed = self.lead if self.fixed_leading and self.lead is not None else -1
        current = -1 if self.lead is None else self.lead
        solution = solve(pchain, q, taylor, rot_taylor, p + 1, fixed, current)
        try:
            ratios_of(pchain, q, solution, 0.0)
        except LeadingJointDwellError as e:
            return Stop(StopReason.UNREACHABLE, f"at s = {near.s:.6g} m: {e}")
        lead, a_next, sigma_next, res = solution.lead, solution.a, solution.sigma, solution.residuals
        jac, velocity = solution.jac, solution.velocity
        tangent, omega = velocity[:3], velocity[3:]
        mismatch_v = jac[:3] @ a_next[:, p + 1]
        mismatch_w = jac[3:] @ a_next[:, p + 1]
        along = float(tangent @ mismatch_v)
        c_pos = res[0].copy()
        c_pos[-1] += float(np.linalg.norm(mismatch_v - along * tangent))
        c_ang = res[1].copy()
        c_ang[-1] += float(np.linalg.norm(mismatch_w - omega * along))
        scale = pchain.joint_scale
        cap = self.max_step * min(scale[j] / max(abs(a_next[j, 1]), 1e-300) for j in range(pchain.n_joints))
        if self.step_size is not None:
            magnitude = self.step_size
        else:
            if self._last_lam:
                cap = min(cap, GROWTH * self._last_lam)
            magnitude = min(
                largest_step(c_pos, self._budget(self.error_limit, near.distance, near.distance, angle), cap),
                largest_step(c_ang, self._budget(self.angle_limit, angle, near.distance, angle), cap),
            )
        kin = pchain.chain.kinematics
        status, lam, finishing, max_ratio, _, q_new, progress, _ = plan(
            a_next, sigma_next, res[0], np.ascontiguousarray(jac[:3]), np.ascontiguousarray(tangent), lead, scale,
            self.max_step, 0.0, 1.0, max(magnitude, 1e-300), abs(end - near.s), pchain.lower_limits,
            pchain.upper_limits, kin.tensor, kin.prismatic,
        )  # fmt: skip
        if status == NO_FORWARD:
            return Stop(
                StopReason.UNREACHABLE,
                f"the frame cannot move forward along the path at s = {near.s:.6g} m (a dwell of every joint, or the "
                f"edge of the workspace; Jacobian rank {solution.rank})",
            )
        if status == AT_LIMIT:
            beyond = (q_new < pchain.lower_limits) | (q_new > pchain.upper_limits)
            names = [pchain.joint_names[j] for j in np.flatnonzero(beyond)]
            return Stop(StopReason.JOINT_LIMIT, f"{names} at their limits at s = {near.s:.6g} m")
        a, sigma = a_next[:, : p + 1], sigma_next[: p + 1]
        retries = 0
        while True:
            point_new, rotation_new, near_new, angle_new = self._measure(q_new, near.s + self.direction * progress)
            advanced = self.direction * (near_new.s - near.s) > 0
            if near_new.distance <= self.error_limit and angle_new <= self.angle_limit and advanced:
                break
            if self.step_size is not None:
                what = (
                    f"put the frame {near_new.distance:.3g} m and {angle_new:.3g} rad from the path"
                    if advanced
                    else "move the frame back along the path"
                )
                return Stop(
                    StopReason.ERROR_LIMIT,
                    f"the fixed step {self.step_size:g} would {what} at s = {near.s:.6g} m (limits "
                    f"{self.error_limit:g} m, {self.angle_limit:g} rad): use step=None or a smaller step",
                )
            if retries >= MAX_RETRIES:
                if not advanced:
                    where = f"at s = {near.s:.6g} m"
                    return Stop(StopReason.UNREACHABLE, f"the frame cannot advance along the path {where} ({EDGE})")
                return Stop(
                    StopReason.UNREACHABLE if solution.rank < pchain.n_joints else StopReason.ERROR_LIMIT,
                    f"no step keeps the frame within {self.error_limit:g} m and {self.angle_limit:g} rad of the path "
                    f"at s = {near.s:.6g} m ({retries} retries; Jacobian rank {solution.rank})",
                )
            lam *= 0.5
            finishing = False
            retries += 1
            q_new, progress = joints_at(a, lam), series_at(sigma, lam)
        if not finishing:
            self._last_arc, self._last_lam = abs(progress), abs(lam)
        if not self.fixed_leading or self.lead is None:
            self.lead = lead
        predicted = (
            float(sum(c * abs(lam) ** (m + 1) for m, c in enumerate(c_pos))),
            float(sum(c * abs(lam) ** (m + 1) for m, c in enumerate(c_ang))),
        )
        return PoseStep(
            q_new, point_new, rotation_new, near_new, angle_new, float(lam), lead, max_ratio, predicted, retries,
            finishing, a[:, 1:], sigma[1:], solution.rank < pchain.n_joints,
        )  # fmt: skip


def _log3(rotation: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    return np.asarray(pin.log3(so3.project(rotation)), dtype=float)


def _clip_near(path: PosePath, point: np.ndarray, near: ClosestPoint) -> ClosestPoint:
    """The closest point within the pose path's arc lengths (the position path may be longer)."""
    lo, hi = path.s_range
    if lo <= near.s <= hi:
        return near

    s = min(max(near.s, lo), hi)
    at = path.position(s)
    return ClosestPoint(s, at, float(np.linalg.norm(point - at)))


def _start_angle(tracker: PoseTracker, near: ClosestPoint, rotation: np.ndarray) -> float:
    """The geodesic angle to the path's orientation at the start's closest point: by the law's
    compiled series where the compiled step runs, else the numpy law's."""
    arguments = (*tracker.kernel_forms, float(near.s), rotation) if tracker.kernel_forms is not None else None
    if arguments is not None and warm.ready(_step_kernels.desired_angle, arguments):
        status, angle = _step_kernels.desired_angle(*arguments)
        if status == _step_kernels.SOLVED:
            return angle
    return so3.angle_between(tracker.path.rotation(near.s), rotation)


def track_pose(
    pchain: PoseChain,
    q_start: ArrayLike,
    pose_path: PosePath,
    order: int,
    *,
    error_limit: float = 1e-3,
    angle_limit: float = 1e-2,
    step: float | None = None,
    length: float | None = None,
    max_step: float = DEFAULT_MAX_STEP,
    leading: str | int | None = None,
    fixed_leading: bool = False,
    direction: int = 1,
    s_start: float | None = None,
    max_steps: int = 100_000,
    rejoin_length: float | None = None,
    progress: Callable[[float, float], object] | None = None,
    compiled: bool = True,
) -> PoseTrackResult:
    """Track ``pose_path`` from pose ``q_start`` with order-``order`` pose speed ratios, every pose
    within ``error_limit`` [m] of the position path and ``angle_limit`` [rad] of the orientation
    there (a :class:`PosePath`; a ConstantOrientation() without rotation takes the start pose's).

    The other parameters and the stop reasons are :func:`tracker.track`'s; what was computed is
    always returned, with the reason in ``stop_reason``. ``compiled=False`` makes every step by
    the numpy route (:meth:`PoseTracker.reference_step`: the same decisions, ~20× slower)."""
    if isinstance(pose_path, PosePath):
        start_rotation = pchain.placement(q_start)[1] if isinstance(pchain, PoseChain) else None
        if start_rotation is not None:
            pose_path = pose_path.with_start_orientation(start_rotation)
    tracker = PoseTracker(
        pchain,
        pose_path,
        order,
        error_limit,
        angle_limit,
        step=step,
        max_step=max_step,
        leading=leading,
        fixed_leading=fixed_leading,
        direction=direction,
        rejoin_length=rejoin_length,
        compiled=compiled,
    )
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise InvalidParameterError(f"max_steps must be a whole number >= 1, got {max_steps!r}", "max_steps", max_steps)
    q = np.array(pchain.check_q(q_start, "q_start", within_limits=True), dtype=float)
    lo, hi = pose_path.s_range
    if s_start is not None:
        s_start = check_s(s_start, "s_start")
        if not lo <= s_start <= hi:
            raise InvalidParameterError(f"s_start must be in {pose_path.s_range} [m], got {s_start!r}", "s_start")
    point, rotation = pchain.placement(q)
    near = _clip_near(pose_path, point, pose_path.closest(point, s_guess=s_start))
    if near.distance > tracker.error_limit:
        raise PointNotOnPathError(
            f"the start pose puts the frame {near.distance:.3g} m from the path (error_limit "
            f"{tracker.error_limit:g} m); start on the path",
            near.distance,
        )
    angle = _start_angle(tracker, near, rotation)
    if angle > tracker.angle_limit:
        raise OrientationNotOnPathError(
            f"the start pose turns the frame {angle:.3g} rad from the path's orientation at s = {near.s:.6g} m "
            f"(angle_limit {tracker.angle_limit:g} rad); start with the path's orientation",
            angle,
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

    qs, points, rotations, ss, errors, angles = [q], [point], [rotation], [s0], [near.distance], [angle]
    leads, lambdas, ratio_rows, rate_rows, max_ratios = [], [], [], [], []
    warnings: list[str] = []
    advances: deque = deque(maxlen=64)
    longest, retries = 0.0, 0
    stop, message = StopReason.MAX_STEPS, f"{max_steps} steps made"
    try:
        for _ in range(max_steps):
            made = tracker.step(q, point, rotation, near, angle, end)
            if isinstance(made, Stop):
                stop, message = made.reason, made.message
                break
            if made.singular:
                note = "singular pose: equations solved in the least-squares sense"
                if not warnings or not warnings[-1].endswith(note):
                    warnings.append(f"s = {near.s:.6g} m: {note}")
            advance = abs(made.near.s - near.s)
            advances.append(advance)
            longest = max(longest, advance)
            q, point, rotation, near, angle = made.q, made.point, made.rotation, made.near, made.angle
            qs.append(q)
            points.append(point)
            rotations.append(rotation)
            ss.append(near.s)
            errors.append(near.distance)
            angles.append(angle)
            leads.append(made.lead)
            lambdas.append(made.lam)
            ratio_rows.append(made.ratios)
            rate_rows.append(made.rates)
            max_ratios.append(made.max_ratio)
            retries += made.retries
            if progress is not None:
                progress(min(abs(near.s - s0), total), total)
            if made.finishing or (near.s - end) * tracker.direction >= -1e-12:
                stop, message = StopReason.END_OF_PATH, ""
                break
            if advance < STALL_SHARE * longest and _stalled(advances):
                stop, message = StopReason.UNREACHABLE, f"the frame stopped advancing at s = {near.s:.6g} m ({EDGE})"
                break
    except KeyboardInterrupt:
        stop, message = StopReason.INTERRUPTED, "stopped by the user"
    if stop == StopReason.ERROR_LIMIT:
        warnings.append(message)
    n = pchain.n_joints
    fact = factorials(tracker.order + 1)[1:]
    return PoseTrackResult(
        joint_names=pchain.joint_names,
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
        chain=pchain.chain,
        path=pose_path,
        rotations=np.array(rotations),
        angle_errors=np.array(angles),
        angle_limit=tracker.angle_limit,
    )
