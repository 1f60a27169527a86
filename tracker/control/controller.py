"""A path-following controller: the geometric step re-solved from the *measured* pose every cycle,
inside the robot's limits by contract.

A control loop measures the joints q_m at the instant t a torque is applied and holds that
torque over the cycle [t, t + dt], here (:mod:`tracker.control.simulation`)

.. math::  \\tau = \\mathrm{RNEA}(q_d, \\dot q_d, \\ddot q_d) + K_p (q_d - q_m) + K_d (\\dot q_d - \\dot q_m).

:meth:`Controller.command` returns the triple (q_d, q̇_d, q̈_d) for that instant, in six parts:

1. **the measurement** — q_m must be finite, of the chain's size and inside the joints' limits
   (:class:`MeasurementError` otherwise). A sample that jumps from the last one by more than the
   robot can move, GLITCH_FACTOR · v_max Δt (Δt the time since the last cycle), is rejected: the
   last accepted sample, moved by its velocity, stands in (status ``measurement rejected``);
   after MAX_REJECTED rejections in a row the sample is taken as real (the robot was moved);
2. **the progress** — the controller's own arc length s_c(t). It is the speed law's s(t) while
   the joints can follow it, and otherwise moves toward s(t) at the fastest safe rate
   ṡ_max = SPEED_MARGIN · min_i v_i / |q'_i| (q' = dq/ds at the reference pose; with
   acceleration limits also √(SPEED_MARGIN · a_i / |q''_i|)), and slow enough that a joint
   heading for its limit, m_i from it, can still brake: |q'_i| ṡ ≤ √(2 a_i m_i) (a_i the
   acceleration limit, or v_i / BRAKING_TIME without one); it reports the lag s(t) − s_c(t)
   (status ``lagging``; its reason names a joint braking for its limit where that is the bound).
   Past an end of the path, or where a joint would pass its limit, it stops (status
   ``holding``), and where no step from the measured pose lands it holds the measured sample;
3. **the reference pose** q_r, with P(q_r) = R(s_c): the speed-ratio step from the measured pose
   along the path that leaves P_m and rejoins R at s_c (the corrective path C(τ) below, solved at
   q_m, with q_m + q̇_m Δt as its start where the velocity is measured, which keeps the branch
   through a singular pose). Where it lands is measured; a step that misses R(s_c) by more
   than STEP_ACCEPT · error_limit is shortened (the progress lags), so the reference is always
   on the path;
4. **the path's rates** at q_r — the order-2 speed ratios of R in arc length, q' and q'', give
   q̇_r = q' ṡ and q̈_r = q'' ṡ² + q' s̈ (the chain rule, step 3 of the earlier design below);
5. **feedback** — on the offset of the measured pose from the reference, in acceleration units,
   so that the loop's inverse dynamics scales it by the inertia of each joint (a computed-torque
   outer loop of bandwidth ω, damping ratio ζ, and an integral action z, the estimate of the
   acceleration the model misses: a heavier link, a push):

   .. math::  q_d = q_r, \\qquad \\dot q_d = \\dot q_r, \\qquad
              \\ddot q_d = \\ddot q_r^{\\,h} + \\omega^2 (q_r - q_m) + 2\\zeta\\omega(\\dot q_r - \\dot q_m) + z,
              \\qquad \\dot z = k_i \\omega^3 (q_r - q_m),

   where q̈_r^h is q̈_r corrected for the torque being held over the cycle
   (:class:`HoldCompensation`). The loop's PD acts on top. ω defaults to BANDWIDTH_SHARE / dt
   (300 rad/s at 1 kHz: stiffer than the PD by M ω² / K_p, about 200× on the 3R, and stable
   with the cycle, ω dt = 0.3); the feedback needs the measured velocity (``qd_measured``) and is
   off without it. With it, the measured pose is first fused with the pose the measured velocities
   carry the last estimate to (weight 1 − α of the new sample, α = e^{−Δt/T_f}, ``filter_time`` T_f;
   the first samples averaged), and ω is ramped up as (t/T_f)^{1/4} over the first T_f of the
   run while that estimate settles (its noise falls as 1/√(samples), the feedback's as ω²).
   Noise in q_m enters the command once, through ω² (1 − α), never through a difference
   quotient of measurements;
6. **the contract** — the step q_d − q_m is held within ±v_max dt (around the pose that stood in
   for a rejected sample; scaled as a whole, so that it keeps its direction), q_d inside the joints' limits,
   q̇_d within ±v_max and q̈_d within ±a_max (when given); every value is finite. A command that
   had to be held to a bound says so (status ``recovering``), and z is frozen meanwhile.

Every :class:`Command` carries its :class:`CommandStatus`, its lag [m] and the measured P's
distance from the path: ``on path``, ``lagging`` and ``holding`` commands put P(q_d) on the path
within ``error_limit``; ``recovering`` and ``measurement rejected`` ones say that it does not.

The step (part 3): with s_n the closest point of P_m = P(q_m), e_0 = P_m − R(s_n) and Δ = s_c − s_n,

.. math::  C(\\tau) = R(s_n + \\tau\\Delta) + (1 - \\tau)\\, e_0, \\quad \\tau \\in [0, 1],

C(0) = P_m, C(1) = R(s_c); C'(0) = Δ R'(s_n) − e_0, C^{(k)}(0) = Δ^k R^{(k)}(s_n) (k ≥ 2). The
speed ratios of order p at q_m on C give q(λ) and τ(λ); q_r = q(λ*) with τ(λ*) = 1 (Newton on
the series), made in halves where it misses (the series' radius of convergence shrinks near a
singular pose). The rates (part 4), from R's own order-2 ratios at q_r (arc length σ in the
direction of travel d, σ(λ) = σ'λ + σ''λ²/2):

.. math::  \\dot\\lambda = \\frac{d\\,\\dot s}{\\sigma'}, \\quad
           \\ddot\\lambda = \\frac{d\\,\\ddot s - \\sigma''\\dot\\lambda^2}{\\sigma'}, \\quad
           \\dot q = q'\\dot\\lambda, \\quad \\ddot q = q''\\dot\\lambda^2 + q'\\ddot\\lambda .

At a regular pose they are written out (q' = J⁻¹R', q'' = J⁻¹(R'' − H(q', q'))); near a singular
pose (certified σ_min/σ_max < RATE_RTOL) they come from the speed-ratio solve wherever its matrix
[J_others, −T] is well conditioned (the paper's case: a tangent the Jacobian cannot produce), and
otherwise (an elbow passing straight) q'' uses a truncated inverse (:meth:`Controller.regular_rates`).
The rates are the path's own: feeding forward the corrective path's curvature instead asks for an
acceleration *away* from the path, ∝ e_0 ṡ²/ℓ² (measured: 1 cm off within 0.42 s in MuJoCo).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import Enum
from typing import Any, Generic, TypeVar, overload

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_finite, check_order, check_positive, unchecked
from ..compiling import warm
from ..exceptions import (
    InvalidConfigurationError,
    InvalidOrderError,
    InvalidParameterError,
    LeadingJointDwellError,
    MeasurementError,
    PointNotOnPathError,
    SpeedLawError,
    TrackerError,
)
from ..kinematics.chain import Chain
from ..kinematics.forward import position_series as compiled_position_series
from ..kinematics.jets import factorials
from ..paths import Circle, ClosestPoint, Helix, Line, Path
from ..timing.speed import RampedSpeed, SpeedLaw, as_speed_law
from ..tracking.coordination import _RTOLS, NEAR_DWELL_CONDITION, SpeedRatios, solve, speed_ratios_of
from ..tracking.leading import NEAR_SINGULAR_RTOL, SWITCH_SHARE, certified_ratio, truncated_pinv
from . import _controller_kernel as kernel
from ._controller_kernel import (
    BANDWIDTH_SHARE,
    BRAKING_TIME,
    GLITCH_FACTOR,
    GLITCH_FLOOR,
    MAX_DT,
    MAX_REJECTED,
    MAX_SPLITS,
    RANGE_RTOL,
    RATE_RTOL,
    SPEED_MARGIN,
    STEP_ACCEPT,
    STEP_TOLERANCE,
)
from ._dynamics_kernel import flat_model

MIN_DT = 1e-9  # [s] the shortest cycle a command is made for (ω = 0.3/dt stays below 1e9 rad/s)
MAX_BANDWIDTH = 1e9  # [rad/s] of the feedback (ω³ of the integral action stays finite)
COORDINATION_CONDITION_MAX = 1e2  # ... where the speed-ratio matrix is better conditioned than this, it gives them
MAX_SHORTEN = 8  # halvings of the progress of a cycle whose step does not land
LIMIT_BISECTIONS = 20  # bisections of the progress toward a joint limit
DEFAULT_DAMPING_RATIO = 1.0  # ζ of the feedback
DEFAULT_FILTER_TIME = 0.05  # [s] T_f of the fusion of the measured pose with the measured velocity
DEFAULT_INTEGRAL = 0.05  # k_i: the integral action's rate, k_i ω³ [1/s³] (stable for k_i < 2ζ)

__all__ = ["Command", "CommandStatus", "Controller", "RampedSpeed", "SpeedLaw", "as_speed_law"]


# -- the controller's state, in one array shared with the compiled cycle -----------------------
_T = TypeVar("_T", bound=float)
_V = TypeVar("_V", bound="float | None")  # what a _Scalar reads as (int and bool are floats to mypy)
_W = TypeVar("_W", bound="np.ndarray | None")  # what a _Vector reads as


class _Scalar(Generic[_V]):
    """A state variable held at ``state[index]``: a float, or None where ``none`` (NaN or −1)
    marks it; ``cast`` gives its Python type (the general route reads and writes it as before)."""

    # what it reads as: a float, cast's type, either or None where ``none`` is given
    @overload
    def __init__(self: _Scalar[float], index: int) -> None: ...
    @overload
    def __init__(self: _Scalar[float | None], index: int, *, none: float) -> None: ...
    @overload
    def __init__(self: _Scalar[_T], index: int, cast: Callable[[float], _T]) -> None: ...
    @overload
    def __init__(self: _Scalar[_T | None], index: int, cast: Callable[[float], _T], none: float) -> None: ...
    def __init__(self, index: int, cast: Callable[[float], object] = float, none: float | None = None) -> None:
        self.index, self.cast, self.none = index, cast, none

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> _Scalar[_V]: ...
    @overload
    def __get__(self, obj: Controller, objtype: type | None = None) -> _V: ...
    def __get__(self, obj: Controller | None, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        value = float(obj._state[self.index])
        if self.none is not None and (value == self.none or (value != value and self.none != self.none)):
            return None
        return self.cast(value)

    # a str for lead only: a joint's name, which Controller.__setattr__ turns into its index first
    def __set__(self, obj: Controller, value: _V | str) -> None:
        obj._state[self.index] = self.none if value is None else value


class _Vector(Generic[_W]):
    """A joint vector held in block ``block`` of the state (a copy when read), optional where
    ``flag`` (a scalar's index) says whether it is held."""

    @overload
    def __init__(self: _Vector[np.ndarray], block: int) -> None: ...
    @overload
    def __init__(self: _Vector[np.ndarray | None], block: int, flag: int) -> None: ...
    def __init__(self, block: int, flag: int | None = None) -> None:
        self.block, self.flag = block, flag

    def _slice(self, obj: Controller) -> slice:
        n = obj.chain.n_joints
        start = kernel.SCALARS + self.block * n
        return slice(start, start + n)

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> _Vector[_W]: ...
    @overload
    def __get__(self, obj: Controller, objtype: type | None = None) -> _W: ...
    def __get__(self, obj: Controller | None, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        if self.flag is not None and not obj._state[self.flag]:
            return None
        return obj._state[self._slice(obj)].copy()

    def __set__(self, obj: Controller, value: ArrayLike | None) -> None:  # None: zeros (and not held)
        if self.flag is not None:
            obj._state[self.flag] = value is not None
        obj._state[self._slice(obj)] = 0.0 if value is None else value


class _Measured:
    """The last accepted measurement (q, q̇ or None), or None, in the state."""

    @overload
    def __get__(self, obj: None, objtype: type | None = None) -> _Measured: ...
    @overload
    def __get__(self, obj: Controller, objtype: type | None = None) -> tuple[np.ndarray, np.ndarray | None] | None: ...
    def __get__(self, obj: Controller | None, objtype: type | None = None) -> Any:
        if obj is None:
            return self
        state = obj._state
        if not state[kernel.S_MEASURED]:
            return None
        q = _Vector(kernel.V_LAST_Q).__get__(obj)
        return q, _Vector(kernel.V_LAST_QD, kernel.S_HAS_LAST_QD).__get__(obj)

    def __set__(self, obj: Controller, value: tuple[ArrayLike, ArrayLike | None] | None) -> None:
        obj._state[kernel.S_MEASURED] = value is not None
        q, qd = (None, None) if value is None else value
        _Vector(kernel.V_LAST_Q).__set__(obj, q)
        _Vector(kernel.V_LAST_QD, kernel.S_HAS_LAST_QD).__set__(obj, qd)


# -- the controller --------------------------------------------------------------------------
class CommandStatus(str, Enum):
    """What a :class:`Command` keeps of the path (a ``str``, so it prints and compares as its words)."""

    ON_PATH = "on path"  # P(q_d) on the path within error_limit, at the speed law's s(t)
    LAGGING = "lagging"  # on the path, behind (or ahead of) the speed law: the joints cannot follow it
    HOLDING = "holding"  # on the path, not advancing: at an end of the path or at a joint limit
    RECOVERING = "recovering"  # the measured P is off the path, or the step was held to its bound: P(q_d) may be too
    REJECTED = "measurement rejected"  # the measured pose jumped; the last one, moved by its rate, stood in

    def __str__(self) -> str:
        return self.value

    @property
    def on_path(self) -> bool:
        """True where the command puts P on the path within the error limit."""
        return self in (CommandStatus.ON_PATH, CommandStatus.LAGGING, CommandStatus.HOLDING)


@dataclass(frozen=True)
class Command:
    """One cycle's command for the instant t it is applied: joint positions ``q`` [rad],
    velocities ``qd`` [rad/s] and accelerations ``qdd`` [rad/s²]; ``s`` the controller's arc length
    s_c(t) [m] (P(q) = R(s) unless ``status`` says otherwise), ``status`` (:class:`CommandStatus`)
    and ``reason`` (its words), ``lag`` = s(t) − s_c(t) along the direction of travel [m],
    ``distance`` of the measured P from the path [m], ``near`` its closest point, ``lam`` the
    leading joint's step λ*, ``ratios`` the step's series and ``rates`` the path's own order-2
    series at q where the Jacobian is singular (None where it is regular); ``qd_path`` and
    ``qdd_path`` the path's own joint rates at q (part 4), before the feedback of part 5."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    s: float
    status: CommandStatus
    lag: float
    distance: float
    near: ClosestPoint
    lam: float
    ratios: SpeedRatios | None
    rates: SpeedRatios | None
    reason: str = ""
    qd_path: np.ndarray | None = None
    qdd_path: np.ndarray | None = None

    def __iter__(self) -> Iterator[np.ndarray]:  # q, qd, qdd = controller.command(...)
        return iter((self.q, self.qd, self.qdd))


class _CompiledCommand(Command):
    """A :class:`Command` of the compiled cycle, whose ``near`` and ``ratios`` are made when first
    read (a control loop reads q, qd and qdd; making both every cycle cost ~3 µs of its ~30)."""

    @property
    def near(self) -> ClosestPoint:
        made = self.__dict__
        if "_near" not in made:
            s, point, distance = made["_parts"][:3]
            made["_near"] = unchecked(ClosestPoint, s=s, point=point, distance=distance)
        return made["_near"]

    @near.setter
    def near(self, value: ClosestPoint) -> None:  # (dataclasses.replace makes one through Command's __init__)
        self.__dict__["_near"] = value

    @property
    def ratios(self) -> SpeedRatios | None:  # (None once replaced by dataclasses.replace(..., ratios=None))
        made = self.__dict__
        if "_ratios" not in made:
            _, _, _, names, lead, start, ratios, rates, residuals, condition, order = made["_parts"]
            made["_ratios"] = unchecked(
                SpeedRatios, joint_names=list(names), leading=names[lead], q0=start, s=0.0,
                ratios=ratios.reshape(len(names), order), arc_length_rates=rates, residuals=residuals,
                condition=condition, rank=len(names), warning=None,
            )  # fmt: skip
        return made["_ratios"]

    @ratios.setter
    def ratios(self, value: SpeedRatios | None) -> None:
        self.__dict__["_ratios"] = value


class Controller:
    """The geometric step as a feedback law, safe by contract (module docstring).

    ``order`` p of the step's speed ratios; ``error_limit`` [m]: the tolerance of "on the path".
    ``speed_law``: a :class:`SpeedLaw` or a function s(t) [m] (see :func:`as_speed_law`),
    increasing for ``direction=1``, decreasing for ``direction=-1``. ``leading``/``fixed_leading``
    as for :class:`tracker.tracking.track.Tracker`; ``s_start`` a guess of the first closest point [m].

    ``velocity_limits`` [rad/s] (default: the URDF's; one number or one per joint) bound q̇_d and
    the step q_d − q_m per cycle; ``acceleration_limits`` [rad/s²] (default: none) bound q̈_d and
    slow the progress where the path's curvature in joint space asks for more.
    ``bandwidth`` ω [rad/s] (default BANDWIDTH_SHARE / dt), ``damping_ratio`` ζ and ``integral``
    k_i shape the feedback (part 5; ``bandwidth=0`` turns it off); ``hold_compensation`` the
    correction for the torque held over the cycle (needs the URDF's inertias: off without them);
    ``recovery_limit`` [m] (default: 10 error limits, at least 2 % of the chain's length scale):
    a measured P farther than this from the path raises :class:`PointNotOnPathError` — the robot
    has lost the path — and between ``error_limit`` and it the command recovers, bounded.

    These settings are fixed once the controller is made (assigning one is an
    :class:`InvalidParameterError`), and so is what it read of the chain's model (the inertias of
    the hold compensation): for others, make a new controller. ``copy.copy`` gives a controller
    in the same state that runs on its own.
    """

    # the state (:mod:`tracker.control._controller_kernel`'s S_* and V_*), one array the compiled cycle updates
    _progress = _Scalar(kernel.S_PROGRESS, none=math.nan)  # s_c of the last command [m]
    _t = _Scalar(kernel.S_T, none=math.nan)  # its time [s]
    _sd_max = _Scalar(kernel.S_SD_MAX)  # the fastest safe progress at its reference pose [m/s]
    _measured = _Measured()  # the last accepted measurement (q, q̇ or None)
    _rejected = _Scalar(kernel.S_REJECTED, int)  # rejections in a row
    _samples = _Scalar(kernel.S_SAMPLES, int)  # measurements fused so far
    _run_time = _Scalar(kernel.S_RUN_TIME)  # [s] since the first command
    _z = _Vector(kernel.V_Z)  # the integral action [rad/s²]
    _limit_s = _Scalar(kernel.S_LIMIT, none=math.nan)  # where a joint limit stops the progress [m]
    _missed = _Scalar(kernel.S_MISSED, bool)  # the last cycle's step missed R(s_c) (the path leaving the reach)
    _qdd_r = _Vector(kernel.V_QDD, kernel.S_HAS_QDD)  # the last reference acceleration (its jerk)
    _s = _Scalar(kernel.S_WARM, none=math.nan)  # the last closest point (warm start) [m]
    lead = _Scalar(kernel.S_LEAD, int, none=-1.0)  # the leading joint's index (None: not chosen yet)

    def __init__(
        self,
        chain: Chain,
        path: Path,
        order: int,
        error_limit: float,
        speed_law: SpeedLaw | Callable,
        *,
        leading: str | int | None = None,
        fixed_leading: bool = False,
        direction: int = 1,
        s_start: float | None = None,
        velocity_limits: ArrayLike | None = None,
        acceleration_limits: ArrayLike | None = None,
        bandwidth: float | None = None,
        damping_ratio: float = DEFAULT_DAMPING_RATIO,
        integral: float = DEFAULT_INTEGRAL,
        filter_time: float | None = DEFAULT_FILTER_TIME,
        hold_compensation: bool = True,
        recovery_limit: float | None = None,
    ) -> None:
        self.chain, self.path = chain, path
        self._state = np.zeros(kernel.SCALARS + kernel.VECTORS * chain.n_joints)
        self.order = check_order(order)
        smoothness = getattr(path, "smoothness", None)
        if smoothness is not None and self.order > smoothness:
            raise InvalidOrderError(
                f"the path is C^{smoothness} (a degree-{smoothness + 1} spline): control with order <= {smoothness}"
            )
        self.error_limit = check_positive(error_limit, "error_limit", "m")
        if isinstance(direction, bool) or direction not in (1, -1):
            raise InvalidParameterError(
                f"direction must be 1 (s increasing) or -1 (s decreasing), got {direction!r}", "direction", direction
            )
        self.direction = int(direction)
        self.lead = None if leading is None else chain.joint_index(leading)
        self.fixed_leading = bool(fixed_leading)
        self.speed_law = as_speed_law(speed_law)
        self.velocity_limits = _joint_limits(chain, velocity_limits, "velocity_limits", "rad/s", _urdf_velocities)
        self.acceleration_limits = (
            None
            if acceleration_limits is None
            else _joint_limits(chain, acceleration_limits, "acceleration_limits", "rad/s²", None)
        )
        self.bandwidth = None if bandwidth is None else _non_negative(bandwidth, "bandwidth", "rad/s")
        if self.bandwidth is not None and self.bandwidth > MAX_BANDWIDTH:
            raise InvalidParameterError(
                f"bandwidth must be at most {MAX_BANDWIDTH:g} rad/s, got {bandwidth!r}", "bandwidth", bandwidth
            )
        self.damping_ratio = check_positive(damping_ratio, "damping_ratio", "1")
        self.integral = _non_negative(integral, "integral", "1")
        self.filter_time = 0.0 if filter_time is None else _non_negative(filter_time, "filter_time", "s")
        if self.integral >= 2.0 * self.damping_ratio:
            raise InvalidParameterError(
                f"integral must be below 2 × damping_ratio = {2.0 * self.damping_ratio:g} (the feedback is unstable "
                f"beyond), got {integral!r}",
                "integral",
                integral,
            )
        self._dynamics = HoldCompensation(chain) if hold_compensation else None
        if self._dynamics is not None and not self._dynamics.available:
            self._dynamics = None
        if recovery_limit is None:
            recovery_limit = max(10.0 * self.error_limit, 0.02 * chain.length_scale)
        self.recovery_limit = check_positive(recovery_limit, "recovery_limit", "m")
        self._compiled: Any = self._compiled_setup()  # a tuple, or None (unpacked only where it is not)
        if self.recovery_limit < self.error_limit:
            raise InvalidParameterError(
                f"recovery_limit must be at least error_limit = {self.error_limit:g} m (a P within the error limit "
                f"is on the path), got {recovery_limit!r}",
                "recovery_limit",
                recovery_limit,
            )
        if s_start is not None:
            s_start = check_finite(s_start, "s_start", "m")
        self._s = s_start  # the last closest point (warm start)
        self._fact = factorials(max(self.order, 2) + 1)
        self.reset()
        self._warm_up()
        self._made = True

    def _warm_up(self) -> None:
        """Load every compiled kernel a command runs (on a fresh install, compile them: tens of
        seconds, once), here rather than in the loop's first cycles: the compiled cycle (called
        with no run yet, it returns at once; while :func:`tracker.compiling.warm.ready` says it is being
        compiled in the background, this controller takes the general route), and the general
        route's forward kinematics, closest point, step and path rates at the middle of the
        joints' limits (the first cycle and the first fallback of a run cost 50-140 ms while
        they loaded)."""
        chain = self.chain
        lower, upper = chain.lower_limits, chain.upper_limits
        bounded = np.isfinite(lower) & np.isfinite(upper)  # (a continuous joint's are ±inf: −inf + inf warned)
        q = np.where(bounded, 0.5 * (np.where(bounded, lower, 0.0) + np.where(bounded, upper, 0.0)), 0.0)
        if self._compiled is not None:
            tensor, prismatic, joints, form, cfg, model = self._compiled[:6]
            arguments = (tensor, prismatic, joints, form, cfg, model, self._state, q, q, True, 0.0, 1e-3, np.zeros(3))
            if warm.ready(kernel.cycle, arguments):
                kernel.cycle(*arguments)
            else:  # compiling in the background: this controller's cycles take the general route
                self._compiled = None
        lead = self.lead
        try:  # the general route's pieces, on the path's point nearest that pose (the lead kept)
            point = chain.kinematics.positions(q)
            near = self.path.closest(point)
            lo, hi = self.path.s_range
            s_try = min(max(near.s + 1e-3 * chain.length_scale, lo), hi)
            self.step(q, point, near, s_try, self.path.position(s_try), splits=1)
            self._path_rates(q, self.path.derivatives(near.s, 2))
        except (TrackerError, np.linalg.LinAlgError):  # a pose the solve refuses: those load in the first cycle
            pass
        finally:
            self.lead = lead

    def _compiled_setup(self) -> tuple[Any, ...] | None:
        """What the compiled cycle (:mod:`tracker.control._controller_kernel`) needs, or None where it does
        not apply: a path that is not analytic (Line, Circle, Helix)."""
        chain = self.chain
        if type(self.path) not in (Line, Circle, Helix):
            return None
        accel = self.acceleration_limits
        joints = np.vstack(
            [chain.joint_scale, chain.lower_limits, chain.upper_limits, self.velocity_limits,
             self.velocity_limits if accel is None else accel]
        )  # fmt: skip
        cfg = np.zeros(kernel.CFG_SIZE)
        cfg[kernel.C_ORDER], cfg[kernel.C_ERROR] = self.order, self.error_limit
        cfg[kernel.C_RECOVERY] = self.recovery_limit
        cfg[kernel.C_DIRECTION], cfg[kernel.C_FIXED] = self.direction, self.fixed_leading
        cfg[kernel.C_BANDWIDTH] = -1.0 if self.bandwidth is None else self.bandwidth
        cfg[kernel.C_DAMPING], cfg[kernel.C_INTEGRAL] = self.damping_ratio, self.integral
        cfg[kernel.C_FILTER], cfg[kernel.C_ACCEL] = self.filter_time, accel is not None
        cfg[kernel.C_NEAR_SINGULAR], cfg[kernel.C_SWITCH] = NEAR_SINGULAR_RTOL, SWITCH_SHARE
        cfg[kernel.C_NEAR_DWELL] = NEAR_DWELL_CONDITION
        cfg[kernel.C_RTOL0 : kernel.C_RTOL0 + 4] = _RTOLS
        # Pinocchio's configuration is the joint vector itself unless a joint is continuous (cos, sin)
        direct = chain.model.nq == chain.n_joints
        model = None if self._dynamics is None else flat_model(chain.model)
        cfg[kernel.C_DYNAMICS] = model is not None
        n, p, at = chain.n_joints, self.order, kernel.HEADER
        base = at + kernel.BLOCKS * n

        def block(b: int) -> slice:
            return slice(at + b * n, at + (b + 1) * n)

        views = (
            block(kernel.B_Q),
            block(kernel.B_QD),
            block(kernel.B_QDD),
            block(kernel.B_QD_R),
            block(kernel.B_QDD_R),
            block(kernel.B_START),
            slice(base, base + 3),
            slice(base + 3, base + 3 + n * p),
            slice(base + 3 + n * p, base + 3 + n * p + p),
            slice(base + 3 + n * p + p, base + 3 + n * p + 2 * p),
        )  # fmt: skip: q_d, qd_d, qdd_d, qd_r, qdd_r, the step's start, the closest point, the step's series
        kinematics = chain.kinematics
        return (
            kinematics.tensor, kinematics.prismatic, joints, self.path.kernel_form, cfg,
            np.zeros(1) if model is None else model, direct, views, tuple(chain.joint_names),
        )  # fmt: skip

    #: what a controller is made with: fixed once made (the compiled cycle holds a copy of each)
    _SETTINGS = frozenset(
        ("chain", "path", "order", "error_limit", "speed_law", "direction", "fixed_leading", "velocity_limits",
         "acceleration_limits", "bandwidth", "damping_ratio", "integral", "filter_time", "recovery_limit")
    )  # fmt: skip

    def __setattr__(self, name: str, value: Any) -> None:
        if name in type(self)._SETTINGS and self.__dict__.get("_made", False):
            kind = type(self).__name__
            raise InvalidParameterError(
                f"{kind}.{name} is fixed when the controller is made (its compiled cycle holds a copy): make a "
                f"new {kind}(..., {name}=...) instead",
                name,
                value,
            )
        if name == "lead" and value is not None:  # a joint's name or index, checked
            value = self.chain.joint_index(value)
        object.__setattr__(self, name, value)

    def __copy__(self) -> Controller:
        """A controller in the same state that runs on its own (the state array is copied; the
        chain and path are shared, as they are not changed by a run)."""
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        other._state = self._state.copy()
        return other

    def reset(self) -> None:
        """Forget the run: the next command starts from its measured pose as the first did."""
        self._progress = self._t = self._limit_s = self._measured = self._qdd_r = None
        self._sd_max, self._rejected, self._samples, self._run_time = math.inf, 0, 0, 0.0
        self._z, self._missed = np.zeros(self.chain.n_joints), False

    @property
    def wiring(self) -> str:
        """How this policy is connected in a loop (reported beside its figures)."""
        return (
            f"tracker Controller(order {self.order}): at the instant t of the measured q and q̇, q_d on R(s_c(t)) "
            "by the step from q_m, qd_d = R's rates at q_d, qdd_d = R's rates held-torque-corrected + w^2 (q_d - q_m) "
            f"+ 2 zeta w (qd_d - qd_m) + integral (w = {self.bandwidth or BANDWIDTH_SHARE}"
            f"{'' if self.bandwidth else '/dt'} rad/s, zeta = {self.damping_ratio:g}, k_i = {self.integral:g}); "
            "held within the URDF's position and velocity limits"
        )

    # -- pieces --------------------------------------------------------------------------
    @property
    def _beyond(self) -> str:
        """Why a step may not land, in words for this chain."""
        if self.chain.n_joints < 3:
            return f"the path may leave the reach, or the surface a {self.chain.n_joints}-joint chain moves P on"
        return "the path may leave the reach"

    def closest(self, point: np.ndarray) -> ClosestPoint:
        """The closest point of the path to ``point``, warm-started from the last one (the path's
        own Newton from a guess; the first time, its search)."""
        return self.path.closest(point, s_guess=self._s)

    def step_derivatives(self, near: ClosestPoint, point: np.ndarray, advance: float) -> np.ndarray:
        """C^{(k)}(0), k = 0..p (rows), of the step's path C(τ) = R(s_n + τΔ) + (1 − τ) e_0."""
        p = self.order
        derivs = self.path.derivatives(near.s, p) * advance ** np.arange(p + 1)[:, None]
        derivs[0] = point
        derivs[1] -= point - near.point
        return derivs

    def solve(self, q: np.ndarray, derivs: np.ndarray, order: int) -> tuple[SpeedRatios, float]:
        """Speed ratios of ``order`` at q for a curve with derivatives ``derivs`` (rows 0..order)
        in any regular parameter τ (:func:`tracker.tracking.coordination.solve`, the leading joint kept or
        switched). The solve is given a unit first derivative, i.e. the parameter u = |C'(0)| τ:
        returns (ratios, scale) with τ(λ) = u(λ) / scale."""
        chain = self.chain
        scale = float(np.sqrt(derivs[1] @ derivs[1]))
        taylor = derivs[: order + 1] / (scale ** np.arange(order + 1) * self._fact[: order + 1])[:, None]
        fixed = self.lead if self.fixed_leading and self.lead is not None else -1
        solution = solve(chain, q, taylor, order, fixed, -1 if self.lead is None else self.lead)
        if solution.rank == chain.n_joints and not math.isfinite(solution.condition):  # the lead dwells
            solution = solve(chain, q, taylor, order)  # take the best joint
        if not self.fixed_leading or self.lead is None:
            self.lead = solution.lead
        return speed_ratios_of(chain, q, solution, on_surface=False), scale

    def step(
        self,
        q: np.ndarray,
        point: np.ndarray,
        near: ClosestPoint,
        s: float,
        target: np.ndarray,
        splits: int = MAX_SPLITS,
    ) -> tuple[np.ndarray, SpeedRatios | None, float, float]:
        """The pose whose P is ``target`` = R(s), by the step along C from q (module docstring), and
        (ratios, λ*, miss): ``miss`` [m] is the measured distance of the landing point from the
        target. Where it misses by more than STEP_TOLERANCE (a step across a nearly singular pose,
        where the series' radius of convergence shrinks to the distance from it), the step is made
        in halves — to C(1/2), then from there — as the Tracker shrinks a step it measured over
        the limit."""
        p, fact = self.order, self._fact[1 : self.order + 1]
        ratios, lam, q_new, miss = None, 0.0, q, float(np.linalg.norm(point - target))
        for _ in range(splits + 1):
            derivs = self.step_derivatives(near, point, s - near.s)
            if derivs[1] @ derivs[1] <= 1e-30:  # at the point aimed at: no step
                return q, ratios, lam, float(np.linalg.norm(point - target))
            try:
                ratios, scale = self.solve(q, derivs, p)
            except LeadingJointDwellError:  # no joint can lead along this step: it does not land
                return q_new, ratios, lam, math.inf
            tau = np.concatenate(([0.0], ratios.arc_length_rates / fact / scale))
            lam = float(kernel.invert(tau, 1.0))
            q_new = q + ratios.ratios @ (lam ** np.arange(1, p + 1) / fact)
            miss = float(np.linalg.norm(self.chain.kinematics.positions(q_new) - target))
            if not math.isfinite(miss):
                return q, ratios, 0.0, math.inf
            if miss <= STEP_TOLERANCE:
                return q_new, ratios, lam, miss
            half = kernel.invert(tau, 0.5)
            q = q + ratios.ratios @ (half ** np.arange(1, p + 1) / fact)
            point = self.chain.kinematics.positions(q)
            if not np.all(np.isfinite(point)):
                return q_new, ratios, lam, miss
            near = self.closest(point)
        return q_new, ratios, lam, miss

    # -- one cycle -------------------------------------------------------------------------
    def command(self, q_measured: ArrayLike, t: float, dt: float, qd_measured: ArrayLike | None = None) -> Command:
        """The command (q_d, q̇_d, q̈_d) for the instant t, from the joints ``q_measured`` measured
        then (and their velocities ``qd_measured``, when given: the velocities at t, as a servo
        drive reports them — a backward difference (q(t) − q(t − dt))/dt lags by half a cycle and
        moves the fused pose by q̈ dt²/2); ``dt`` [s] is the cycle's period.
        The six parts are in the module docstring; the result says what it keeps of the path."""
        chain, path = self.chain, self.path
        q_m = _measured_vector(chain, q_measured, "q_measured")
        if not (type(t) is float and math.isfinite(t)):
            t = check_finite(_number(t, "t", "s"), "t", "s")
        if not (type(dt) is float and MIN_DT <= dt <= MAX_DT):
            dt = check_positive(_number(dt, "dt", "s"), "dt", "s")
            if not MIN_DT <= dt <= MAX_DT:
                raise InvalidParameterError(
                    f"dt must be from {MIN_DT:g} to {MAX_DT:g} s (a control cycle), got {dt!r}", "dt", dt
                )
        qd_m = None if qd_measured is None else _measured_vector(chain, qd_measured, "qd_measured")
        law = self._law(t)  # once a cycle, whichever route makes it
        if self._compiled is not None:  # the usual cycle, compiled (it reads q_m, never writes it)
            command = self._compiled_cycle(q_m, qd_m, t, dt, law)
            if command is not None:
                return command
        q_m, v_max = q_m.copy(), self.velocity_limits
        elapsed = dt if self._t is None or not t > self._t else t - self._t
        q_raw = q_m
        q_m, qd_m, rejected = self._measure(q_m, qd_m, elapsed)
        point = chain.kinematics.positions(q_m)
        near = self.closest(point)
        if near.distance > self.recovery_limit:
            raise PointNotOnPathError(
                f"the measured pose puts P {near.distance:.3g} m from the path (recovery_limit "
                f"{self.recovery_limit:g} m, error_limit {self.error_limit:g} m) at s = {near.s:.6g} m: the robot "
                "has lost the path",
                near.distance,
            )
        # part 2: the progress
        s_law, sd_law, sdd_law = law.tolist()
        period = getattr(path, "period", None)
        if period is not None and self._progress is None and abs(near.s - s_law) > 0.5 * period:
            # the first cycle on a closed path: the measured point's arc length on the law's lap, not
            # another lap's (s_start one lap off sent the robot once around the circle to the law's
            # s); later cycles follow the warm start, so that a robot lagging by laps says so
            near = ClosestPoint(near.s + period * round((s_law - near.s) / period), near.point, near.distance)
        self._s = near.s
        lo, hi = path.s_range
        goal = min(max(s_law, lo), hi)
        d = self.direction
        if self._progress is None:  # the first cycle: the safe speed at the measured pose
            travel_m = path.derivatives(near.s, 2) * np.array([1.0, d, 1.0])[:, None]
            self._sd_max = self._safe_speed(q_m, *self._path_rates(q_m, travel_m)[:2])
        previous = near.s  # the progress is counted from where the robot is, never ahead of it
        reach = self._sd_max * elapsed
        if self._limit_s is not None and d * (goal - self._limit_s) > 0:  # a joint limit found ahead
            goal, at_limit_ahead = self._limit_s, True
        else:
            self._limit_s, at_limit_ahead = None, False
        past_end = min(max(s_law, lo), hi) != s_law  # the law is past an end of the path
        lagging = abs(goal - previous) > reach
        held = past_end and not lagging
        s_c = previous + math.copysign(reach, goal - previous) if lagging else goal
        # part 3: the reference pose, from the predicted start of the step
        start = q_m if qd_m is None else q_m + np.clip(qd_m, -v_max, v_max) * dt
        start_point = point if qd_m is None else chain.kinematics.positions(start)
        start_near = near if qd_m is None else self.closest(start_point)
        fallback = self._progress if self._missed and self._progress is not None else None
        if fallback is not None and d * (fallback - start_near.s) < 0:
            fallback = start_near.s
        q_r, ratios, lam, s_c, shortened, at_limit, missed = self._reference(
            start, start_point, start_near, s_c, q_m, v_max * dt, fallback, None if rejected else q_raw
        )
        self._missed = missed
        lagging = lagging or shortened
        at_limit = at_limit or (at_limit_ahead and abs(s_c - goal) <= reach)
        if at_limit:
            self._limit_s = s_c
        held = held or at_limit
        reason = ""
        if q_r is None:  # no step lands: hold where the robot is (the sample, not the fused pose, which the
            # measured velocity carries on: held there, an ideal servo coasted 2-7 mm off the path)
            q_r, s_c, held = np.clip(q_m if rejected else q_raw, chain.lower_limits, chain.upper_limits), near.s, True
            reason = f"no step from the measured pose lands on the path ({self._beyond}); holding"
        # part 4: the path's rates at q_r, in arc length along the direction of travel
        travel = path.derivatives(s_c, 2) * np.array([1.0, d, 1.0])[:, None]
        first, second, rates, null = self._path_rates(q_r, travel)
        sd_max = self._safe_speed(q_r, first, second)
        self._sd_max = sd_max
        if held or lagging:
            toward = d * (goal - s_c)  # the direction of the remaining progress, along travel
            sd_travel = 0.0 if held else math.copysign(min(sd_max, abs(toward) / dt), toward)
            sdd_travel = 0.0
        else:
            sd_travel, sdd_travel = d * sd_law, d * sdd_law
            if abs(sd_travel) > sd_max:
                sd_travel, sdd_travel, lagging = math.copysign(sd_max, sd_travel), 0.0, True
        qd_r = first * sd_travel
        qdd_r = second * sd_travel**2 + first * sdd_travel
        if null is not None and qd_m is not None:
            # an elbow passing straight: the truncated rates drop the direction the Jacobian loses,
            # along which the robot moves through the singular pose on one branch or the other; the
            # measured velocity says which, and how fast
            scale = self.chain.joint_scale
            qd_r = qd_r + scale * (null @ (null.T @ (qd_m / scale)))
        # part 5: feedback
        qd_d, qdd_d, omega, offset = self._feedback(q_r, q_m, qd_r, qdd_r, qd_m, dt, elapsed, held or lagging)
        # part 6: the contract
        q_d, qd_d, qdd_d, bounded, saturated, reason = self._bound(q_r, q_m, q_raw, rejected, qd_d, qdd_d, dt, reason)
        if not (bounded or saturated or rejected) and omega > 0 and self.integral > 0:
            self._z = self._z + self.integral * omega**3 * offset * min(elapsed, dt)
        if self._t is not None:
            self._run_time += elapsed
        self._progress, self._t = s_c, t
        lag = d * (s_law - s_c)
        if rejected:
            status = CommandStatus.REJECTED
            reason = f"the measured pose jumped by more than the robot can move in {elapsed:g} s; the last one stood in"
        elif bounded or near.distance > self.error_limit:
            status = CommandStatus.RECOVERING
            reason = (
                reason or f"the measured P is {near.distance:.3g} m from the path (error_limit {self.error_limit:g} m)"
            )
        elif held:
            status = CommandStatus.HOLDING
            reason = reason or ("a joint limit is ahead" if at_limit else "at an end of the path")
        elif lagging:
            status = CommandStatus.LAGGING
            reason = (
                f"the step does not land beyond s = {s_c:.6g} m ({self._beyond}): {lag:.3g} m behind the speed law"
                if missed
                else self._lag_reason(q_r, lag, s_c, first, second)
            )
        else:
            status = CommandStatus.ON_PATH
        if status.on_path:  # the claim is measured, whatever route the command took
            landed = float(np.linalg.norm(chain.kinematics.positions(q_d) - path.position(s_c)))
            if not landed <= self.error_limit:
                status = CommandStatus.RECOVERING
                reason = (
                    f"the command puts P {landed:.3g} m from R(s = {s_c:.6g} m) (error_limit {self.error_limit:g} m)"
                    + (f": {reason}" if reason else "")
                )
        if saturated and status.on_path:
            reason = (reason + "; " if reason else "") + "the velocity was held to the velocity limits"
        return Command(
            q_d,
            qd_d,
            qdd_d,
            float(s_c),
            status,
            float(lag),
            float(near.distance),
            near,
            float(lam),
            ratios,
            rates,
            reason,
            qd_r,
            qdd_r,
        )

    def _feedback(
        self,
        q_r: np.ndarray,
        q_m: np.ndarray,
        qd_r: np.ndarray,
        qdd_r: np.ndarray,
        qd_m: np.ndarray | None,
        dt: float,
        elapsed: float,
        unsteady: bool,
    ) -> tuple:
        """Part 5: (q̇_d, q̈_d, ω, q_r − q_m) — the path's rates at q_r, the hold-compensated
        acceleration (no jerk term where ``unsteady``: held or lagging) plus the feedback
        ω²(q_r − q_m) + 2ζω(q̇_r − q̇_m) + z, ω ramped over the first filter_time."""
        offset = q_r - q_m
        qd_d = qd_r.copy()
        omega = (BANDWIDTH_SHARE / dt if self.bandwidth is None else self.bandwidth) if qd_m is not None else 0.0
        if self.filter_time > 0:  # while the fused pose still carries a sample's noise, a softer feedback
            omega *= min(1.0, (max(self._run_time, dt) / self.filter_time) ** 0.25)
        feedback = self._z  # [rad/s²]: through RNEA, M(q) × this
        if omega > 0:
            feedback = feedback + omega**2 * offset + 2.0 * self.damping_ratio * omega * (qd_r - qd_m)
        qdd_d = qdd_r + feedback
        if self._dynamics is not None:
            jerk = np.zeros_like(qdd_r) if self._qdd_r is None or unsteady else (qdd_r - self._qdd_r) / elapsed
            qdd_d = self._dynamics.acceleration(q_r, qd_r, qdd_r, jerk, qd_d, 0.5 * dt) + feedback
        self._qdd_r = qdd_r
        return qd_d, qdd_d, omega, offset

    def _bound(
        self,
        q_r: np.ndarray,
        q_m: np.ndarray,
        q_raw: np.ndarray,
        rejected: bool,
        qd_d: np.ndarray,
        qdd_d: np.ndarray,
        dt: float,
        reason: str,
    ) -> tuple:
        """Part 6: (q_d, q̇_d, q̈_d, bounded, saturated, reason) — the step within ±v_max dt of the
        measured pose (and of the raw sample), q_d inside the joints' limits, |q̇_d| ≤ v_max,
        |q̈_d| ≤ a_max; every value finite. A step over the bound is scaled as a whole
        (:func:`step_share`), not clipped joint by joint."""
        v_max, chain = self.velocity_limits, self.chain
        bounded = False
        step, bound = q_r - q_m, v_max * dt
        share = step_share(step, bound, None if rejected else q_m - q_raw)
        q_d = q_m + np.clip(share * step, -bound, bound)  # (the clip: share · |step| may round past the bound)
        if not rejected:  # the bound holds around the raw sample too (q_m is its fusion with the velocity)
            q_d = np.clip(q_d, q_raw - v_max * dt, q_raw + v_max * dt)
        q_d = np.clip(q_d, chain.lower_limits, chain.upper_limits)
        if np.any(np.abs(q_d - q_r) > 1e-12 * (1.0 + np.abs(q_r))):
            bounded, reason = True, reason or "the step to the path was held to the velocity limits"
        saturated = bool(np.any(np.abs(qd_d) > v_max))  # P(q_d) is still on the path: noted, not a status
        if saturated:
            qd_d = np.clip(qd_d, -v_max, v_max)
        if self.acceleration_limits is not None:
            qdd_d = np.clip(qdd_d, -self.acceleration_limits, self.acceleration_limits)
        if not (np.all(np.isfinite(qd_d)) and np.all(np.isfinite(qdd_d))):  # cannot happen by the clips above
            qd_d, qdd_d, bounded = np.zeros_like(q_d), np.zeros_like(q_d), True
            reason = reason or "non-finite rates at the reference pose: holding still"
        return q_d, qd_d, qdd_d, bounded, saturated, reason

    def _compiled_cycle(
        self, q_raw: np.ndarray, qd_raw: np.ndarray | None, t: float, dt: float, law: np.ndarray
    ) -> Command | None:
        """The cycle by :func:`tracker.control._controller_kernel.cycle` (and the hold compensation's two
        Pinocchio calls where the compiled dynamics does not cover the model), the state updated as
        the general route does; None (nothing changed) where the cycle is not the usual case."""
        tensor, prismatic, joints, form, cfg, model, direct, views, names = self._compiled
        out = kernel.cycle(
            tensor, prismatic, joints, form, cfg, model, self._state, q_raw, q_raw if qd_raw is None else qd_raw,
            qd_raw is not None, t, dt, law,
        )  # fmt: skip
        if out[0] != 0.0:  # kernel.DONE
            return None
        _, s_c, lag, near_s, distance, lam, lagging, bounded, saturated, _, landed, _, _, lead, _, condition, \
            hold_ok = out[: kernel.HEADER].tolist()  # fmt: skip
        q_d, qd_d, qdd_d, qd_r, qdd_r, start, point, ratios, rates, residuals = (out[v] for v in views)
        if hold_ok and self._dynamics is not None:  # by Pinocchio: a model the compiled dynamics does not cover
            n = self.chain.n_joints
            q_r, feedback, q_h, qd_h, qdd_h = out[kernel.HEADER : kernel.HEADER + kernel.BLOCKS * n].reshape(
                kernel.BLOCKS, n
            )[[kernel.B_Q_R, kernel.B_FEEDBACK, kernel.B_Q_H, kernel.B_QD_H, kernel.B_QDD_H]]
            import pinocchio as pin

            dyn_model, data = self._dynamics.model, self._dynamics.data
            if not direct:
                q_h, q_r = self.chain.to_pinocchio(q_h), self.chain.to_pinocchio(q_r)
            hold = pin.aba(dyn_model, data, q_r, qd_r, pin.rnea(dyn_model, data, q_h, qd_h, qdd_h))
            qdd_d = (hold if math.isfinite(sum(hold.tolist())) else qdd_r) + feedback
        if self.acceleration_limits is not None:
            qdd_d = np.clip(qdd_d, -self.acceleration_limits, self.acceleration_limits)
        status, reason, error_limit = CommandStatus.ON_PATH, "", self.error_limit
        if bounded:
            status, reason = CommandStatus.RECOVERING, "the step to the path was held to the velocity limits"
        elif distance > error_limit:
            status = CommandStatus.RECOVERING
            reason = f"the measured P is {distance:.3g} m from the path (error_limit {error_limit:g} m)"
        elif lagging:
            q_r = out[kernel.HEADER + kernel.B_Q_R * len(names) : kernel.HEADER + (kernel.B_Q_R + 1) * len(names)]
            status, reason = CommandStatus.LAGGING, self._lag_reason(q_r, lag, s_c)
        if status is not CommandStatus.RECOVERING:  # on the path: measured where P(q_d) lands
            if not landed <= error_limit:
                status = CommandStatus.RECOVERING
                reason = (
                    f"the command puts P {landed:.3g} m from R(s = {s_c:.6g} m) (error_limit {error_limit:g} m)"
                    + (f": {reason}" if reason else "")
                )
            elif saturated:
                reason = (reason + "; " if reason else "") + "the velocity was held to the velocity limits"
        return unchecked(
            _CompiledCommand, q=q_d, qd=qd_d, qdd=qdd_d, s=s_c, status=status, lag=lag, distance=distance,
            lam=lam, rates=None, reason=reason, qd_path=qd_r, qdd_path=qdd_r,
            _parts=(near_s, point, distance, names, int(lead), start, ratios, rates, residuals, condition, self.order),
        )  # fmt: skip

    def _lag_reason(
        self,
        q_r: np.ndarray,
        lag: float,
        s_c: float,
        first: np.ndarray | None = None,
        second: np.ndarray | None = None,
    ) -> str:
        """Why the progress lags the speed law: a joint braking for its limit where that is what
        bounds ṡ_max (part 2's √(2 b m)/|q'_i| the smallest of its terms; without it, a robot started
        at a limit the path needs it to pass read 'the joints cannot follow the speed law' for
        good), else the joints' speed. The path's rates ``first``, ``second`` at q_r (q', q'') are
        made here when not given, only where a joint is close enough to a limit for its braking to
        bind."""
        chain, v_max, accel = self.chain, self.velocity_limits, self.acceleration_limits
        braking = v_max / BRAKING_TIME if accel is None else SPEED_MARGIN * accel
        reach = (SPEED_MARGIN * v_max) ** 2 / (2.0 * braking)  # closer than this, braking can bind
        upper, lower = chain.upper_limits - q_r, q_r - chain.lower_limits
        if np.any((upper < reach) | (lower < reach)):
            if first is None or second is None:
                travel = self.path.derivatives(s_c, 2) * np.array([1.0, self.direction, 1.0])[:, None]
                first, second, _, _ = self._path_rates(q_r, travel)
            size = np.abs(first)
            with np.errstate(divide="ignore", invalid="ignore"):
                speed = np.where(size > 0, SPEED_MARGIN * v_max / size, np.inf)
                margin = np.where(first > 0, upper, lower)
                brake = np.where(size > 0, np.sqrt(2.0 * braking * np.maximum(margin, 0.0)) / size, np.inf)
                if accel is not None:
                    speed = np.minimum(
                        speed, np.where(second != 0, np.sqrt(SPEED_MARGIN * accel / np.abs(second)), np.inf)
                    )
            j = int(np.argmin(brake))
            if np.isfinite(brake[j]) and brake[j] <= np.min(speed):
                side = "upper" if first[j] > 0 else "lower"
                limit = chain.upper_limits[j] if first[j] > 0 else chain.lower_limits[j]
                where = "at" if margin[j] <= 1e-9 else f"{margin[j]:.3g} rad from"
                return (
                    f"joint {chain.joint_names[j]!r} is {where} its {side} limit ({limit:.6g} rad) and the path "
                    f"needs it to go on, so the progress brakes: {lag:.3g} m behind the speed law"
                )
        return f"the joints cannot follow the speed law: {lag:.3g} m behind it"

    def _measure(self, q_m: np.ndarray, qd_m: np.ndarray | None, elapsed: float) -> tuple:
        """Part 1: (q, q̇, rejected) — the measurement checked against the limits and the last one."""
        chain, v_max = self.chain, self.velocity_limits
        slack = GLITCH_FACTOR * v_max * elapsed
        # past a limit by more than a cycle's motion, no command can be both inside the limits and
        # within v_max dt of the measured pose
        past = v_max * min(elapsed, MAX_DT) * (1.0 - 1e-9)
        outside = (q_m < chain.lower_limits - past) | (q_m > chain.upper_limits + past)
        if np.any(outside):
            j = int(np.flatnonzero(outside)[0])
            raise MeasurementError(
                f"the measured joint {chain.joint_names[j]!r} at {float(q_m[j])!r} rad is outside its limits "
                f"[{float(chain.lower_limits[j])!r}, {float(chain.upper_limits[j])!r}] by more than it can move in a "
                "cycle: a "
                "sensor fault, or the robot is past its limit"
            )
        if qd_m is not None and not np.all(np.abs(qd_m) <= GLITCH_FACTOR * v_max):
            qd_m = None  # a velocity the robot cannot have: not used to predict
        if self._measured is not None:
            last_q, last_qd = self._measured
            predicted = last_q if last_qd is None else last_q + last_qd * elapsed
            if np.any(np.abs(q_m - predicted) > slack + GLITCH_FLOOR) and self._rejected < MAX_REJECTED:
                self._rejected += 1
                q = np.clip(predicted, chain.lower_limits, chain.upper_limits)
                self._measured = (q, last_qd)
                return q, last_qd, True
            if qd_m is not None and last_qd is not None and self.filter_time > 0:
                # the measured pose fused with the pose the measured velocities carried the last
                # estimate to: the noise of q_m passes with weight 1 − α
                self._samples += 1  # the first samples are averaged (a growing memory), then forgotten at T_f
                alpha = min(math.exp(-elapsed / self.filter_time), self._samples / (self._samples + 1.0))
                q_m = alpha * (last_q + 0.5 * (last_qd + qd_m) * elapsed) + (1.0 - alpha) * q_m
        self._rejected = 0
        self._measured = (q_m, None if qd_m is None else qd_m.copy())  # the caller may reuse its buffer
        return q_m, qd_m, False

    def _law(self, t: float) -> np.ndarray:
        """[s, ṡ, s̈] of the speed law at t, each finite, or a :class:`SpeedLawError`."""
        try:
            raw = self.speed_law.rates(t)
            if type(raw) is np.ndarray and raw.dtype == np.float64 and raw.shape == (3,):
                flags = raw.flags
                if flags.c_contiguous and flags.writeable and math.isfinite(sum(raw.tolist())):
                    return raw  # the usual case, checked at once (the layout the compiled cycle is compiled for)
            if np.iscomplexobj(raw):
                raise SpeedLawError(f"the speed law must give real (s, ṡ, s̈), got {raw!r:.120} at t = {t:g} s")
            rates = np.array(raw, dtype=float)  # a copy: C-contiguous and writeable, whatever the law gave
        except TrackerError:
            raise
        except Exception as e:  # a user's law: its own error, named
            raise SpeedLawError(f"the speed law failed at t = {t:g} s: {type(e).__name__}: {e}") from e
        if rates.shape != (3,) or not np.all(np.isfinite(rates)):
            raise SpeedLawError(
                f"the speed law must give a finite (s, ṡ, s̈) [m, m/s, m/s²] at every time, got "
                f"{np.asarray(rates).tolist()!r:.120} at t = {t:g} s"
            )
        return rates

    def _reference(
        self,
        q: np.ndarray,
        point: np.ndarray,
        near: ClosestPoint,
        s_c: float,
        q_m: np.ndarray,
        bound: np.ndarray,
        fallback: float | None = None,
        q_raw: np.ndarray | None = None,
    ) -> tuple:
        """Part 3: (q_r, ratios, λ*, s_c, shortened, at_limit, missed). The progress of the step toward
        R(s_c) is shortened (halved, up to MAX_SHORTEN times, then none) until it lands within
        STEP_ACCEPT · error_limit and within ``bound`` of the measured pose q_m (the correction of
        an offset from the path spends the cycle's joint motion first); ``missed``: some try did not
        land. With ``fallback`` (the last cycle's progress, when that cycle's step missed: the path
        leaving the reach), only s_c, then the fallback, then no progress are tried, so that a robot
        held at the edge of its reach costs a few solves a cycle, not tens. Where the landing pose
        passes a joint limit, the progress stops at the limit (bisection on the progress)."""
        accept = STEP_ACCEPT * self.error_limit
        shortened = missed = False
        tries = [s_c, fallback, near.s] if fallback is not None else None
        for attempt in range(MAX_SHORTEN + 2 if tries is None else 3):
            target = self.path.position(s_c)
            probing = tries is not None and attempt == 0  # beyond where the last cycle missed: one solve
            q_r, ratios, lam, miss = self.step(q, point, near, s_c, target, 0 if probing else MAX_SPLITS)
            landed = miss <= accept and np.all(np.isfinite(q_r))
            missed = missed or not landed
            last = attempt == (MAX_SHORTEN + 1 if tries is None else 2)
            within = np.all(np.abs(q_r - q_m) <= bound) and (q_raw is None or np.all(np.abs(q_r - q_raw) <= bound))
            if landed and (last or within):
                break
            if tries is not None:
                s_c = tries[attempt + 1] if attempt < 2 else s_c
            else:
                s_c = near.s if attempt >= MAX_SHORTEN - 1 else near.s + 0.5 * (s_c - near.s)
            shortened = True
        else:
            return None, None, 0.0, s_c, True, False, True
        inside = (q_r >= self.chain.lower_limits) & (q_r <= self.chain.upper_limits)
        if np.all(inside):
            return q_r, ratios, lam, s_c, shortened, False, missed
        # a joint limit ahead: the largest share of the progress whose landing pose is inside
        lo_share, hi_share, best = 0.0, 1.0, None
        for _ in range(LIMIT_BISECTIONS):
            share = 0.5 * (lo_share + hi_share)
            s_try = near.s + share * (s_c - near.s)
            q_try, r_try, l_try, miss = self.step(q, point, near, s_try, self.path.position(s_try))
            ok = miss <= accept and np.all((q_try >= self.chain.lower_limits) & (q_try <= self.chain.upper_limits))
            if ok:
                lo_share, best = share, (q_try, r_try, l_try, s_try)
            else:
                hi_share = share
        if best is None:  # already at the limit: stay where the measured pose is on the path
            q_hold = np.clip(q_m, self.chain.lower_limits, self.chain.upper_limits)
            return q_hold, ratios, 0.0, near.s, shortened, True, missed
        return best[0], best[1], best[2], best[3], shortened, True, missed

    def _path_rates(self, q: np.ndarray, travel: np.ndarray) -> tuple:
        """Part 4: (q', q'', rates, null) of R at q in arc length along the direction of travel;
        ``null`` (n, k), in the length-scaled joint coordinates, spans the directions a truncated
        inverse dropped (None where none was)."""
        chain = self.chain
        jac = chain.kinematics.jacobian(q)
        if certified_ratio(jac, chain.joint_scale) > RATE_RTOL:
            first, second = self.regular_rates(q, jac, travel, 1.0, 0.0)
            if np.all(np.isfinite(first) & np.isfinite(second)):
                return first, second, None, None
            # a 2-joint chain off the surface P reaches: R' or R'' − H out of J's range
        try:
            rates, _ = self.solve(q, travel, 2)  # at or near a singular pose: where its matrix is regular
        except LeadingJointDwellError:  # no joint can lead along R here: no rates to move by
            return np.zeros_like(q), np.zeros_like(q), None, None
        if rates.singular or rates.condition < COORDINATION_CONDITION_MAX:
            (q1, q2), (s1, s2) = rates.ratios.T, rates.arc_length_rates
            if abs(s1) > 1e-9:  # q' = q_λ/σ', q'' = (q_λλ − q' σ'')/σ'²
                return q1 / s1, (q2 - (q1 / s1) * s2) / s1**2, rates, None
            return np.zeros_like(q), np.zeros_like(q), rates, None  # a dwell: no progress along R by λ
        first, second = self.regular_rates(q, jac, travel, 1.0, 0.0, truncate=True)
        _, sv, vt = np.linalg.svd(jac * chain.joint_scale)
        return first, second, rates, vt[sv <= RATE_RTOL * sv[0]].T

    def _safe_speed(self, q: np.ndarray, first: np.ndarray, second: np.ndarray) -> float:
        """ṡ_max [m/s]: the fastest progress whose joint rates keep SPEED_MARGIN of the limits
        (:func:`tracker.control._controller_kernel.safe_speed`)."""
        accel = self.acceleration_limits
        limits = first if accel is None else accel  # (not read without acceleration limits)
        chain = self.chain
        return kernel.safe_speed(
            self.velocity_limits, limits, accel is not None, first, second, q, chain.lower_limits, chain.upper_limits
        )

    def regular_rates(
        self, q: np.ndarray, jac: np.ndarray, travel: np.ndarray, sd: float, sdd: float, truncate: bool = False
    ) -> tuple:
        """q̇, q̈ at a regular pose from the order-2 speed ratios written out in arc length:
        q' = J⁺R' and q'' = J⁺(R'' − H(q', q')) (H(v, v) = 2 × the λ² coefficient of P(q + vλ); J⁺
        is J⁻¹ for three joints, the least-squares inverse for two), then q̇ = q' ṡ and
        q̈ = q'' ṡ² + q' s̈ (with ṡ = 1, s̈ = 0: q' and q''). Where J q' = R' or J q'' = R'' − H does
        not hold to RANGE_RTOL (two joints: R off the surface P reaches) the rates are NaN.

        ``truncate``: close to a singular pose where the tangent is one the Jacobian can produce
        (a 3R's elbow passing straight), q'' = J⁻¹(…) is a 0/0 limit that J⁻¹ turns into noise
        (q̈ ~ 1e6 rad/s² a cycle from the straight pose, measured); there q'' uses the pseudo-inverse
        truncated at RATE_RTOL, dropping the vanishing direction for the few cycles where it is
        ill-conditioned, and is not checked against R (what it drops is what it misses). The position
        command is not affected."""
        scale = self.chain.joint_scale
        if truncate:
            inverse = scale[:, None] * truncated_pinv(jac * scale, RATE_RTOL)
        elif jac.shape[0] == jac.shape[1]:
            inverse = np.linalg.inv(jac)
        else:
            inverse = truncated_pinv(jac, 0.0)
        first = inverse @ travel[1]
        series = np.zeros((1, self.chain.n_joints, 3))
        series[0, :, 0], series[0, :, 1] = q, first
        hessian_term = 2.0 * compiled_position_series(self.chain.kinematics, series)[0, :, 2]
        rhs = travel[2] - hessian_term
        second = inverse @ rhs
        if not truncate and not (_reaches(jac, first, travel[1]) and _reaches(jac, second, rhs)):
            first, second = np.full_like(first, np.nan), np.full_like(second, np.nan)
        return first * sd, second * sd**2 + first * sdd


def _reaches(jac: np.ndarray, x: np.ndarray, v: np.ndarray) -> bool:
    """|J x − v| ≤ RANGE_RTOL · max(1, |v|) (:func:`tracker.control._controller_kernel._reaches`)."""
    return bool(np.linalg.norm(jac @ x - v) <= RANGE_RTOL * max(1.0, float(np.linalg.norm(v))))


class HoldCompensation:
    """The acceleration whose inverse dynamics, at the commanded pose and velocity, is the torque
    the reference needs in the middle of the cycle the torque is held over:

    .. math::  \\ddot q_d = M(q_r)^{-1} \big[\\mathrm{RNEA}(q_h, \\dot q_h, \\ddot q_h)
               - \\mathrm{RNEA}(q_r, \\dot q_d, 0)\big], \\quad
               q_h = q_r + \\dot q_r h + \\ddot q_r h^2/2, \\ \\dot q_h = \\dot q_r + \\ddot q_r h, \
               \\ddot q_h = \\ddot q_r + \\dddot q_r h,

    with h = dt/2. A torque held over [t, t + dt] at its value for t lags the reference by
    (dt/2) τ̇ on average (the gravity torque changing as the arm moves: measured 6e-6 m off the 3R's
    circle with K_p = 400, 4e-9 m with this compensation). It needs the URDF's inertias
    (Pinocchio's RNEA and CRBA of the chain's model); without them it is off."""

    def __init__(self, chain: Chain):
        self.chain = chain
        self.model = chain.model
        self.data = chain.model.createData()
        masses = [self.model.inertias[i].mass for i in range(1, self.model.njoints)]
        self.available = bool(masses) and all(m > 0 for m in masses)

    def acceleration(
        self,
        q_r: np.ndarray,
        qd_r: np.ndarray,
        qdd_r: np.ndarray,
        jerk: np.ndarray,
        qd_d: np.ndarray,
        h: float,
    ) -> np.ndarray:
        import pinocchio as pin  # (not held: a controller must copy and pickle)

        model, data, chain = self.model, self.data, self.chain
        q_h = q_r + qd_r * h + qdd_r * (0.5 * h * h)
        if not (np.all(np.isfinite(q_h)) and np.all(np.isfinite(jerk))):
            return qdd_r
        needed = pin.rnea(model, data, chain.to_pinocchio(q_h), qd_r + qdd_r * h, qdd_r + jerk * h)
        # the acceleration whose inverse dynamics at (q_r, q̇_d) is that torque: forward dynamics (ABA)
        out = pin.aba(model, data, chain.to_pinocchio(q_r), qd_d, needed)
        return out if np.all(np.isfinite(out)) else qdd_r


def step_share(step: np.ndarray, bound: np.ndarray, offset: np.ndarray | None = None) -> float:
    """α ≤ 1, the largest share of the step Δq = q_r − q_m with |α Δq_j| ≤ bound_j for every joint
    and, given ``offset`` = q_m − q_raw, |q_m + α Δq − q_raw| ≤ bound too (0 where the raw sample
    is already farther than that). The step is scaled as a whole, not clipped joint by joint:
    clipping turns it away from J⁻¹e, and a correction toward the path made mostly by one joint
    then moves P along the path instead (measured: a planar 2R's elbow correction lost the path
    from a 5 mm offset; the 3R with 0.5 rad/s limits from 0.75 of its recovery limit; UR5 with the
    wrist 1 mrad from aligned in 9 cycles), whereas scaled, its first-order effect is α e."""
    alpha = 1.0
    for j in np.flatnonzero(step):
        size = abs(float(step[j]))
        room = float(bound[j]) / size
        if offset is not None:
            edge = float(bound[j]) - float(offset[j]) if step[j] > 0 else float(bound[j]) + float(offset[j])
            room = min(room, max(edge, 0.0) / size)
        alpha = min(alpha, room)
    return alpha


def _measured_vector(chain: Chain, value: ArrayLike, name: str) -> np.ndarray:
    """A measured joint vector (or velocity) checked as a joint vector; anything that cannot even be
    read as numbers (an object whose float() raises, say) is a :class:`MeasurementError` too."""
    try:
        return chain.check_q(value, name)
    except InvalidConfigurationError as e:  # (check_q's words already name q_measured)
        if isinstance(e, MeasurementError):
            raise
        raise MeasurementError(str(e) if name == "q_measured" else f"{name}: {e}") from e
    except TrackerError:
        raise
    except Exception as e:
        raise MeasurementError(f"{name} must be {chain.n_joints} numbers, got {value!r:.80} ({e})") from e


def _urdf_velocities(chain: Chain) -> np.ndarray:
    model = chain.model
    return np.array([float(model.velocityLimit[model.joints[i + 1].idx_v]) for i in range(chain.n_joints)])


def _joint_limits(
    chain: Chain, value: ArrayLike | None, name: str, unit: str, default: Callable[[Chain], ArrayLike] | None
) -> np.ndarray:
    """One limit > 0 per joint (n,), from one number, n numbers or (``value`` None) the URDF's."""
    n = chain.n_joints
    from_urdf = value is None
    if from_urdf:
        value = default(chain)  # type: ignore[misc]  # given wherever value may be None (velocity_limits)
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"{name} must be a number > 0 [{unit}] or {n} of them, got {value!r:.80}") from e
    bad = ~(np.isfinite(arr) & (arr > 0))
    if np.any(bad):
        j = int(np.flatnonzero(bad)[0])
        where = "the URDF gives" if from_urdf else "got"
        raise InvalidParameterError(
            f"{name} must be finite and > 0 [{unit}] for every joint: {where} {arr[j]!r} for "
            f"{chain.joint_names[j]!r}; pass {name}=[...] with one value per joint",
            name,
            value,
        )
    arr.setflags(write=False)
    return arr


def _number(value: float, name: str, unit: str) -> float:
    """``value`` unless it is text: "0.001" is not a time, even though float() reads it."""
    if isinstance(value, (str, bytes)):
        raise InvalidParameterError(f"{name} must be a number [{unit}], got the text {value!r:.40}", name, value)
    return value


def _non_negative(value: float, name: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"{name} must be a number >= 0 [{unit}], got {value!r}") from e
    if not (np.isfinite(v) and v >= 0):
        raise InvalidParameterError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    return v
