"""A path-following controller for pose paths: six joints, the frame's position *and* orientation
re-solved from the measured pose every cycle, inside the robot's limits by contract.

:class:`PoseController` is :class:`tracker.control.controller.Controller` one level up. It keeps that
controller's contract code — the measurement's checks, fusion and glitch rejection (part 1), the
speed law's checks, the safe progress ṡ_max with braking before joint limits, the feedback with
its integral action and hold compensation, the settings fixed once made — and replaces what is
about points (parts 3 and 4) with the pose solve of :mod:`tracker.pose.ratios`:

3. **the reference pose** q_r with P(q_r) = R(s_c) and R(q_r) = R_d(s_c): the pose speed-ratio
   step along the corrective pose path from the (predicted) measured pose (P_m, R_m), closest
   point s_n, e_0 = P_m − R(s_n), θ_0 = log(R_d(s_n)ᵀ R_m), Δ = s_c − s_n:

   .. math::  C(\\tau) = R(s_n + \\tau\\Delta) + (1 - \\tau)\\, e_0, \\qquad
              R_c(\\tau) = R_d(s_n + \\tau\\Delta)\\, \\operatorname{Exp}\\big((1 - \\tau)\\,\\theta_0\\big),

   C(0) = P_m, R_c(0) = R_m; C(1) = R(s_c), R_c(1) = R_d(s_c). The order-p ratios in the
   parameter u = κτ (κ = |[C′(0); L ω_c(0)]|, L the chain's length scale) give q(λ) and τ(λ);
   q_r = q(λ*) with τ(λ*) = 1. The landing is measured in both position and angle; a step that
   misses by more than STEP_ACCEPT of either limit is shortened (the progress lags), one that
   leaves the joints' limits is bisected back to them (``holding``);
4. **the path's rates** at q_r, from the order-2 pose ratios of the path itself at s_c
   (q(λ), s(λ) = σ₁λ + σ₂λ², normalized coefficients a₁, a₂):

   .. math::  q' = a_1/\\sigma_1, \\quad q'' = 2\\,(a_2 - q'\\sigma_2)/\\sigma_1^2, \\quad
              \\dot q_r = q'\\dot s, \\quad \\ddot q_r = q''\\dot s^2 + q'\\ddot s

   (at a regular pose q' = J⁻¹V with V = [T; ω]; at a singular one the least-squares solve).

The contract (part 6) is the point controller's, with the angle added: every command is finite,
inside the URDF's position limits, |q̇_d| ≤ v_max, |q_d − q_m| ≤ v_max dt; its status says
whether P(q_d) is within ``error_limit`` [m] of R(s_c) and R(q_d) within ``angle_limit`` [rad]
of R_d(s_c) — measured on every command — and whether the straight joint motion from the last
on-path command to this one stays within both too (its midpoint measured: the chord's deviation
from the path is largest there to first order). A measured frame farther than ``recovery_limit``
or ``angle_recovery_limit`` is a :class:`PointNotOnPathError` / :class:`OrientationNotOnPathError`.

A step back onto the path longer than v_max dt allows is first shortened as a whole,
q_m + α(q_r − q_m) (:meth:`PoseController._shrink`), then bounded: near a singular pose a step
clipped joint by joint turns away from J⁻¹e and can throw the frame off the path.

**Cost.** No compiled cycle: each one is two compiled pose solves (the step at order p and the
rates at order 2), 4–6 compiled placements, 2–3 closest points and the numpy glue — about 0.9 ms
on UR5 (a 2-core machine, idle), about twice pink's FrameTask step measured in the same loop
(``scripts/simulate.py --pose-only`` prints both). A step that must be shortened or bisected to a
joint limit costs one more solve per try.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_finite, check_positive
from ..control import _controller_kernel as kernel
from ..control._controller_kernel import BANDWIDTH_SHARE, MAX_SPLITS, STEP_ACCEPT, STEP_TOLERANCE
from ..control.controller import (
    LIMIT_BISECTIONS,
    MAX_SHORTEN,
    MIN_DT,
    Command,
    CommandStatus,
    Controller,
    _measured_vector,
    _number,
    step_share,
)
from ..exceptions import (
    InvalidParameterError,
    InvalidPathError,
    OrientationNotOnPathError,
    PointNotOnPathError,
    TrackerError,
)
from ..paths import ClosestPoint
from ..timing.speed import SpeedLaw
from . import _step_kernels, so3
from .chain import PoseChain
from .orientation import PosePath
from .ratios import path_coefficients, solve_compiled
from .track import check_pose_task

ANGLE_STEP_TOLERANCE = 1e-9  # [rad] a step landing farther than this from R_d(s_c) is made in halves

__all__ = ["PoseCommand", "PoseController"]


class PoseCommand(Command):
    """A :class:`tracker.control.controller.Command` of a pose path, with ``angle`` the measured frame's
    geodesic angle from R_d at its closest point [rad], ``landed`` and ``landed_angle`` the
    commanded pose's distance [m] and angle [rad] from (R(s), R_d(s)), and ``chord``/``chord_angle``
    those of the midpoint of the joint motion from the last on-path command (0 on the first)."""

    def __init__(
        self,
        *args: Any,
        angle: float = 0.0,
        landed: float = 0.0,
        landed_angle: float = 0.0,
        chord: float = 0.0,
        chord_angle: float = 0.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        object.__setattr__(self, "angle", float(angle))
        object.__setattr__(self, "landed", float(landed))
        object.__setattr__(self, "landed_angle", float(landed_angle))
        object.__setattr__(self, "chord", float(chord))
        object.__setattr__(self, "chord_angle", float(chord_angle))


class PoseController(Controller):
    """The pose step as a feedback law, safe by contract (module docstring). The arguments are
    :class:`tracker.control.controller.Controller`'s, with a :class:`PoseChain` of 6 joints, a
    :class:`PosePath` (a ConstantOrientation() without rotation is refused: give the rotation),
    ``angle_limit`` [rad] beside ``error_limit`` [m] and ``angle_recovery_limit`` [rad]
    (default: 10 angle limits, at least 0.05 rad)."""

    path: PosePath  # type: ignore[assignment]  # the point controller's Path, here a pose path

    _SETTINGS = Controller._SETTINGS | {"pchain", "angle_limit", "angle_recovery_limit"}

    def __init__(
        self,
        pchain: PoseChain,
        pose_path: PosePath,
        order: int,
        error_limit: float,
        angle_limit: float,
        speed_law: SpeedLaw | Callable,
        *,
        angle_recovery_limit: float | None = None,
        **settings: Any,
    ) -> None:
        check_pose_task(pchain, pose_path)
        if getattr(pose_path.orientation, "rotation0", 0) is None:
            raise InvalidPathError(
                "the pose path's ConstantOrientation() has no rotation: give it one "
                "(PosePath(path, ConstantOrientation(R)), or pose_path.with_start_orientation(R))"
            )
        self.pchain = pchain
        self.angle_limit = check_positive(angle_limit, "angle_limit", "rad")
        if angle_recovery_limit is None:
            angle_recovery_limit = max(10.0 * self.angle_limit, 0.05)
        self.angle_recovery_limit = check_positive(angle_recovery_limit, "angle_recovery_limit", "rad")
        if self.angle_recovery_limit < self.angle_limit:
            raise InvalidParameterError(
                f"angle_recovery_limit must be at least angle_limit = {self.angle_limit:g} rad, got "
                f"{angle_recovery_limit!r}",
                "angle_recovery_limit",
                angle_recovery_limit,
            )
        self._last_on_path = None  # the last on-path command's q (the chord check)
        self._landing: tuple | None = None  # (q, s, distance, angle) of the last step's landing, measured
        # a PosePath where the point controller takes a Path: the methods it calls on it (closest,
        # position, derivatives, s_range) are a Path's; one task type for both is issue 20's item 6
        super().__init__(pchain.chain, pose_path, order, error_limit, speed_law, **settings)  # type: ignore[arg-type]

    def reset(self) -> None:
        super().reset()
        self._last_on_path = None

    def _warm_up(self) -> None:
        """Load the compiled pose kernels here rather than in the loop's first cycles."""
        lower, upper = self._limits()
        bounded = np.isfinite(lower) & np.isfinite(upper)  # (continuous joints: no limits)
        q = np.where(bounded, 0.5 * (np.where(bounded, lower, 0.0) + np.where(bounded, upper, 0.0)), 0.0)
        point, rotation = self._placement(q)
        lo, hi = self.path.s_range
        near = self._near(point, None)
        self._angle(near.s, rotation)
        with contextlib.suppress(TrackerError, np.linalg.LinAlgError):  # a pose the solve refuses: loaded later
            self._path_rates(q, min(max(near.s, lo), hi))

    @property
    def wiring(self) -> str:
        return (
            f"tracker PoseController(order {self.order}): at the instant t of the measured q and q̇, q_d on "
            "(R(s_c), R_d(s_c)) by the pose step from q_m, qd_d = the path's rates at q_d, qdd_d = those rates "
            "held-torque-corrected + w^2 (q_d - q_m) + 2 zeta w (qd_d - qd_m) + integral "
            f"(w = {self.bandwidth or BANDWIDTH_SHARE}{'' if self.bandwidth else '/dt'} rad/s); held within the "
            "URDF's position and velocity limits"
        )

    # -- pieces --------------------------------------------------------------------------
    def _placement(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pc = self.pchain
        return _step_kernels.placement(pc.links, pc.tip, pc.prismatic, np.ascontiguousarray(q, dtype=float))

    def _near(self, point: np.ndarray, guess: float | None) -> ClosestPoint:
        """The closest point of the position path, within the pose path's arc lengths."""
        lo, hi = self.path.s_range
        near = self.path.closest(point, s_guess=None if guess is None else min(max(guess, lo), hi))
        if lo <= near.s <= hi:
            return near
        s = min(max(near.s, lo), hi)
        at = self.path.position(s)
        return ClosestPoint(s, at, float(np.linalg.norm(point - at)))

    def _angle(self, s: float, rotation: np.ndarray) -> float:
        """|log3(R_d(s)ᵀ R)| [rad], by the law's compiled series where it has one."""
        forms = self.path.kernel_forms
        if forms is not None:
            status, angle = _step_kernels.desired_angle(*forms, float(s), np.ascontiguousarray(rotation))
            if status == _step_kernels.SOLVED:
                return float(angle)
        return so3.angle_between(self.path.rotation(s), rotation)

    def _off(self, q: np.ndarray, s: float) -> tuple[float, float]:
        """(distance [m], angle [rad]) of the pose at q from (R(s), R_d(s))."""
        point, rotation = self._placement(q)
        return float(np.linalg.norm(point - self.path.position(s))), self._angle(s, rotation)

    def _off_path(self, q: np.ndarray, guess: float) -> tuple[float, float]:
        """(distance, angle) of the pose at q from the path at its closest point."""
        point, rotation = self._placement(q)
        near = self._near(point, guess)
        return near.distance, self._angle(near.s, rotation)

    def step_coefficients(self, point: np.ndarray, rotation: np.ndarray, near: ClosestPoint, s: float) -> tuple:
        """Normalized coefficients (p+1, 3) and (p+1, 3, 3) of (C, R_c) in u = κτ (module
        docstring, part 3), and κ; κ = 0 where the pose is at the target already."""
        p, d = self.order, s - near.s
        powers = d ** np.arange(p + 1)
        taylor, desired = path_coefficients(self.path, near.s, p)  # normalized, in s
        taylor = taylor * powers[:, None]  # normalized, in τ
        taylor[0] = point
        taylor[1] -= point - near.point
        desired = desired * powers[:, None, None]
        start = desired[0].T @ rotation  # Exp(θ_0)
        theta = so3_log(start)
        size = float(np.linalg.norm(theta))
        rot = desired
        if size > 0.0:  # Exp((1 − τ) θ_0) = Exp(θ_0) Exp(−τ θ_0), the second about a fixed axis
            k = so3.skew(theta / size)
            sin, one_minus_cos = np.zeros(p + 1), np.zeros(p + 1)
            term = 1.0
            for m in range(1, p + 1):  # (−|θ_0| τ)^m / m!: odd terms of sin, even ones of 1 − cos
                term *= -size / m
                if m % 2:
                    sin[m] = term if m % 4 == 1 else -term
                else:
                    one_minus_cos[m] = term if m % 4 == 2 else -term
            turn = np.multiply.outer(sin, k) + np.multiply.outer(one_minus_cos, k @ k)
            turn[0] += np.eye(3)
            right = start @ turn  # Exp(θ_0) Exp(−τθ_0), (p+1, 3, 3)
            rot = np.zeros_like(desired)
            for m in range(p + 1):  # the Cauchy product R_d(s_n + τΔ) · right
                rot[m:] += desired[m] @ right[: p + 1 - m]
        omega = so3.vee(rot[1] @ rot[0].T)
        kappa = math.sqrt(float(taylor[1] @ taylor[1]) + (self.chain.length_scale**2) * float(omega @ omega))
        if kappa <= 1e-30:
            return None, None, 0.0
        scale = kappa ** -np.arange(p + 1.0)
        taylor = taylor * scale[:, None]
        rot_taylor = rot * scale[:, None, None]
        rot_taylor[0] = rotation
        return np.ascontiguousarray(taylor), np.ascontiguousarray(rot_taylor), kappa

    def pose_step(
        self, q: np.ndarray, s: float, near: ClosestPoint | None = None, splits: int = MAX_SPLITS
    ) -> tuple[np.ndarray, float, float, float]:
        """The pose at (R(s), R_d(s)) by the step along (C, R_c) from q, and (λ*, miss, angle miss);
        a step that misses by more than STEP_TOLERANCE / ANGLE_STEP_TOLERANCE is made in halves."""
        p = self.order
        q_new, lam = q, 0.0
        point, rotation = self._placement(q)
        near = self._near(point, self._s) if near is None else near
        target = self.path.position(s)
        miss, angle_miss = float(np.linalg.norm(point - target)), self._angle(s, rotation)
        for _ in range(splits + 1):
            taylor, rot_taylor, kappa = self.step_coefficients(point, rotation, near, s)
            if taylor is None:
                return q, lam, miss, angle_miss
            fixed = self.lead if self.fixed_leading and self.lead is not None else -1
            solution = solve_compiled(
                self.pchain, q, taylor, rot_taylor, p, fixed, -1 if self.lead is None else self.lead
            )
            if not math.isfinite(solution.condition) and solution.rank == self.chain.n_joints:
                solution = solve_compiled(self.pchain, q, taylor, rot_taylor, p)  # the lead dwells: the best joint
                if not math.isfinite(solution.condition):
                    return q_new, lam, math.inf, math.inf
            if not self.fixed_leading or self.lead is None:
                self.lead = solution.lead
            tau = solution.sigma / kappa
            tau[0] = 0.0
            lam = float(kernel.invert(tau, 1.0))
            q_new = solution.a @ (lam ** np.arange(p + 1))
            if not np.all(np.isfinite(q_new)):
                return q, 0.0, math.inf, math.inf
            miss, angle_miss = self._off(q_new, s)
            self._landing = (q_new, s, miss, angle_miss)  # the command's own check reuses it
            if miss <= STEP_TOLERANCE and angle_miss <= ANGLE_STEP_TOLERANCE:
                return q_new, lam, miss, angle_miss
            half = kernel.invert(tau, 0.5)
            q = solution.a @ (half ** np.arange(p + 1))
            point, rotation = self._placement(q)
            if not (np.all(np.isfinite(point)) and np.all(np.isfinite(rotation))):
                return q_new, lam, miss, angle_miss
            near = self._near(point, near.s)
        return q_new, lam, miss, angle_miss

    def _path_rates(self, q: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[override]
        """(q', q'') [in s] of the pose path at q, R(s) (module docstring, part 4); zeros where no
        joint can lead along it (a dwell)."""
        taylor, rot_taylor = path_coefficients(self.path, s, 2)
        rot_taylor = rot_taylor.copy()
        _, rot_taylor[0] = self._placement(q)  # the solve's row 0 is the frame's own rotation
        solution = solve_compiled(self.pchain, q, taylor, rot_taylor, 2, -1, -1 if self.lead is None else self.lead)
        s1, s2 = float(solution.sigma[1]), float(solution.sigma[2])
        if not (math.isfinite(solution.condition) or solution.rank < self.chain.n_joints) or abs(s1) <= 1e-9:
            return np.zeros_like(q), np.zeros_like(q)
        first = solution.a[:, 1] / s1
        second = 2.0 * (solution.a[:, 2] - first * s2) / s1**2
        if not (np.all(np.isfinite(first)) and np.all(np.isfinite(second))):
            return np.zeros_like(q), np.zeros_like(q)
        return first, second

    def _reference(  # type: ignore[override]  # the pose step's own reference (its caller is this class's)
        self,
        q: np.ndarray,
        near: ClosestPoint,
        s_c: float,
        q_m: np.ndarray,
        bound: np.ndarray,
        q_raw: np.ndarray | None,
    ) -> tuple:
        """Part 3: (q_r, λ*, s_c, shortened, at_limit) — the progress halved (up to MAX_SHORTEN
        times, then none) until the step lands within STEP_ACCEPT of both limits and within
        ``bound`` of the measured pose; where the landing pose passes a joint limit, the progress
        bisected back to it. q_r None where no step lands."""
        accept, accept_angle = STEP_ACCEPT * self.error_limit, STEP_ACCEPT * self.angle_limit
        lower, upper = self.chain.lower_limits, self.chain.upper_limits
        shortened = False
        for attempt in range(MAX_SHORTEN + 2):
            q_r, lam, miss, angle_miss = self.pose_step(q, s_c, near)
            landed = miss <= accept and angle_miss <= accept_angle and bool(np.all(np.isfinite(q_r)))
            within = np.all(np.abs(q_r - q_m) <= bound) and (q_raw is None or np.all(np.abs(q_r - q_raw) <= bound))
            if landed and (attempt == MAX_SHORTEN + 1 or within):
                break
            s_c = near.s if attempt >= MAX_SHORTEN - 1 else near.s + 0.5 * (s_c - near.s)
            shortened = True
        else:
            return None, 0.0, s_c, True, False
        if np.all((q_r >= lower) & (q_r <= upper)):
            return q_r, lam, s_c, shortened, False
        lo_share, hi_share, best = 0.0, 1.0, None  # a joint limit ahead: the largest share inside
        for _ in range(LIMIT_BISECTIONS):
            share = 0.5 * (lo_share + hi_share)
            s_try = near.s + share * (s_c - near.s)
            q_try, l_try, miss, angle_miss = self.pose_step(q, s_try, near)
            if miss <= accept and angle_miss <= accept_angle and np.all((q_try >= lower) & (q_try <= upper)):
                lo_share, best = share, (q_try, l_try, s_try)
            else:
                hi_share = share
        if best is None:
            return np.clip(q_m, lower, upper), 0.0, near.s, shortened, True
        return best[0], best[1], best[2], shortened, True

    # -- one cycle -------------------------------------------------------------------------
    def command(self, q_measured: ArrayLike, t: float, dt: float, qd_measured: ArrayLike | None = None) -> PoseCommand:
        """The command (q_d, q̇_d, q̈_d) for the instant t from the joints measured then (module
        docstring; the arguments are :meth:`tracker.control.controller.Controller.command`'s)."""
        chain, path = self.chain, self.path
        q_m = _measured_vector(chain, q_measured, "q_measured")
        t = check_finite(_number(t, "t", "s"), "t", "s")
        dt = check_positive(_number(dt, "dt", "s"), "dt", "s")
        if not MIN_DT <= dt <= kernel.MAX_DT:
            raise InvalidParameterError(
                f"dt must be from {MIN_DT:g} to {kernel.MAX_DT:g} s (a control cycle), got {dt!r}", "dt", dt
            )
        qd_m = None if qd_measured is None else _measured_vector(chain, qd_measured, "qd_measured")
        s_law, sd_law, sdd_law = self._law(t).tolist()
        v_max = self.velocity_limits
        elapsed = dt if self._t is None or not t > self._t else t - self._t
        q_raw = q_m.copy()
        q_m, qd_m, rejected = self._measure(q_m.copy(), qd_m, elapsed)
        # the measured frame: is it still near the path?
        point, rotation = self._placement(q_m)
        near = self._near(point, self._s)
        angle = self._angle(near.s, rotation)
        if near.distance > self.recovery_limit:
            raise PointNotOnPathError(
                f"the measured pose puts the frame {near.distance:.3g} m from the path (recovery_limit "
                f"{self.recovery_limit:g} m) at s = {near.s:.6g} m: the robot has lost the path",
                near.distance,
            )
        if angle > self.angle_recovery_limit:
            raise OrientationNotOnPathError(
                f"the measured pose turns the frame {angle:.3g} rad from the path's orientation (angle_recovery_limit "
                f"{self.angle_recovery_limit:g} rad) at s = {near.s:.6g} m: the robot has lost the path",
                angle,
            )
        self._s = near.s
        # part 2: the progress (the point controller's rules)
        lo, hi = path.s_range
        goal = min(max(s_law, lo), hi)
        d = self.direction
        if self._progress is None:
            first, second = self._path_rates(q_m, near.s)
            self._sd_max = self._safe_speed(q_m, d * first, second)
        reach = self._sd_max * elapsed
        if self._limit_s is not None and d * (goal - self._limit_s) > 0:
            goal, at_limit_ahead = self._limit_s, True
        else:
            self._limit_s, at_limit_ahead = None, False
        past_end = goal != s_law
        lagging = abs(goal - near.s) > reach
        held = past_end and not lagging
        s_c = near.s + math.copysign(reach, goal - near.s) if lagging else goal
        # part 3: the reference pose, from the predicted start of the step
        start = q_m if qd_m is None else np.clip(q_m + np.clip(qd_m, -v_max, v_max) * dt, *self._limits())
        start_near = near if qd_m is None else self._near(self._placement(start)[0], near.s)
        q_r, lam, s_c, shortened, at_limit = self._reference(
            start, start_near, s_c, q_m, v_max * dt, None if rejected else q_raw
        )
        lagging = lagging or shortened
        at_limit = at_limit or (at_limit_ahead and abs(s_c - goal) <= reach)
        if at_limit:
            self._limit_s = s_c
        held = held or at_limit
        reason = ""
        if q_r is None:
            q_r, s_c, held = q_m.copy(), near.s, True
            reason = "the step from the measured pose does not converge; holding"
        # part 4: the path's rates at q_r (in s; along travel for the safe speed)
        first, second = self._path_rates(q_r, s_c)
        sd_max = self._safe_speed(q_r, d * first, second)
        self._sd_max = sd_max
        if held or lagging:
            toward = d * (goal - s_c)
            sd_travel = 0.0 if held else math.copysign(min(sd_max, abs(toward) / dt), toward)
            sdd_travel = 0.0
        else:
            sd_travel, sdd_travel = d * sd_law, d * sdd_law
            if abs(sd_travel) > sd_max:
                sd_travel, sdd_travel, lagging = math.copysign(sd_max, sd_travel), 0.0, True
        sd, sdd = d * sd_travel, d * sdd_travel  # in s
        qd_r = first * sd
        qdd_r = second * sd**2 + first * sdd
        # parts 5 and 6: the point controller's feedback and bounds, on a step shortened as a whole
        q_r, shrunk = self._shrink(q_r, q_m, None if rejected else q_raw, self.velocity_limits * dt)
        qd_d, qdd_d, omega, offset = self._feedback(q_r, q_m, qd_r, qdd_r, qd_m, dt, elapsed, held or lagging)
        q_d, qd_d, qdd_d, bounded, saturated, reason = self._bound(q_r, q_m, q_raw, rejected, qd_d, qdd_d, dt, reason)
        if shrunk:
            bounded, reason = True, reason or "the step to the path was shortened to the velocity limits"
        if not (bounded or saturated or rejected) and omega > 0 and self.integral > 0:
            self._z = self._z + self.integral * omega**3 * offset * min(elapsed, dt)
        if self._t is not None:
            self._run_time += elapsed
        self._progress, self._t = s_c, t
        lag = d * (s_law - s_c)
        status, reason = self._status(rejected, bounded, held, lagging, at_limit, near, angle, elapsed, lag, reason)
        landing = self.__dict__.get("_landing")
        if landing is not None and landing[1] == s_c and np.array_equal(landing[0], q_d):
            landed, landed_angle = landing[2], landing[3]  # measured where the step landed
        else:
            landed, landed_angle = self._off(q_d, s_c)
        self._landing = None
        chord = chord_angle = 0.0
        if status.on_path:  # the claim is measured: the command and the motion to it
            if not (landed <= self.error_limit and landed_angle <= self.angle_limit):
                status = CommandStatus.RECOVERING
                reason = (
                    f"the command puts the frame {landed:.3g} m and {landed_angle:.3g} rad from the path at "
                    f"s = {s_c:.6g} m (limits {self.error_limit:g} m, {self.angle_limit:g} rad)"
                    + (f": {reason}" if reason else "")
                )
            elif self._last_on_path is not None:
                chord, chord_angle = self._off_path(0.5 * (self._last_on_path + q_d), s_c)
                if not (chord <= self.error_limit and chord_angle <= self.angle_limit):
                    status = CommandStatus.RECOVERING
                    reason = (
                        f"the joint motion from the last command leaves the path by {chord:.3g} m and "
                        f"{chord_angle:.3g} rad between the two (limits {self.error_limit:g} m, "
                        f"{self.angle_limit:g} rad)"
                    )
        self._last_on_path = q_d.copy() if status.on_path else None
        if saturated and status.on_path:
            reason = (reason + "; " if reason else "") + "the velocity was held to the velocity limits"
        return PoseCommand(
            q_d, qd_d, qdd_d, float(s_c), status, float(lag), float(near.distance), near, float(lam), None, None,
            reason, qd_r, qdd_r, angle=angle, landed=landed, landed_angle=landed_angle, chord=chord,
            chord_angle=chord_angle,
        )  # fmt: skip

    def _limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.chain.lower_limits, self.chain.upper_limits

    @staticmethod
    def _shrink(
        q_r: np.ndarray, q_m: np.ndarray, q_raw: np.ndarray | None, bound: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """(q_m + α (q_r − q_m), α < 1): the step scaled as a whole, α by
        :func:`tracker.control.controller.step_share` (within ``bound`` of q_m and of the raw sample)."""
        step = q_r - q_m
        alpha = step_share(step, bound, None if q_raw is None else q_m - q_raw)
        if alpha >= 1.0:
            return q_r, False
        return q_m + alpha * step, True

    def _status(
        self,
        rejected: bool,
        bounded: bool,
        held: bool,
        lagging: bool,
        at_limit: bool,
        near: ClosestPoint,
        angle: float,
        elapsed: float,
        lag: float,
        reason: str,
    ) -> tuple:
        if rejected:
            return (
                CommandStatus.REJECTED,
                f"the measured pose jumped by more than the robot can move in {elapsed:g} s; the last one stood in",
            )
        if bounded or near.distance > self.error_limit or angle > self.angle_limit:
            return CommandStatus.RECOVERING, reason or (
                f"the measured frame is {near.distance:.3g} m and {angle:.3g} rad from the path (limits "
                f"{self.error_limit:g} m, {self.angle_limit:g} rad)"
            )
        if held:
            return CommandStatus.HOLDING, reason or ("a joint limit is ahead" if at_limit else "at an end of the path")
        if lagging:
            return CommandStatus.LAGGING, f"the joints cannot follow the speed law: {lag:.3g} m behind it"
        return CommandStatus.ON_PATH, reason


def so3_log(rotation: np.ndarray) -> np.ndarray:
    """log(R) (3,) of a rotation (Pinocchio's log3)."""
    import pinocchio as pin

    return np.asarray(pin.log3(np.ascontiguousarray(rotation)), dtype=float)
