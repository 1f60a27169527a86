"""An online step: the geometric step re-solved from the *measured* pose every control cycle.

A control loop measures the joints q_m at time t and must command the pose, velocity and
acceleration for t + dt. :class:`Controller` does it with the pieces of the tracker
(:func:`tracker.coordination.solve`, the leading joint of :mod:`tracker.leading`), and
never integrates its own past commands:

1. **where P is** — P_m = P(q_m), its closest point s_c on the desired path R (a few Newton
   steps from the last one) and the offset e_0 = P_m − R(s_c);
2. **the step** — the speed law gives s* = s(t + dt), ṡ, s̈; the step follows the corrective
   path that leaves P_m and rejoins R exactly where the point should be at t + dt,

   .. math::  C(\\tau) = R(s_c + \\tau\\Delta) + (1 - \\tau)\\, e_0, \\qquad \\Delta = s^* - s_c,
              \\quad \\tau \\in [0, 1],

   C(0) = P_m, C(1) = R(s*); C'(0) = Δ R'(s_c) − e_0, C^{(k)}(0) = Δ^k R^{(k)}(s_c) (k ≥ 2). The
   speed ratios of order p at q_m on C give q(λ) and τ(λ); the command is q_d = q(λ*) with
   τ(λ*) = 1 (Newton on the series). P(q_d) is on R up to the series' own error, which is of
   order (|Δ| + |e_0|)^(p+1): a following error or sensor noise in q_m is *corrected* in that
   one step — it never enters the next command, and nothing is integrated;
3. **the rates** — from the speed ratios of R itself at q_d (order 2, arc length σ in the
   direction of travel d, σ(λ) = σ'λ + σ''λ²/2), by the chain rule:

   .. math::  \\dot\\lambda = \\frac{d\\,\\dot s}{\\sigma'}, \\quad
              \\ddot\\lambda = \\frac{d\\,\\ddot s - \\sigma''\\dot\\lambda^2}{\\sigma'}, \\quad
              \\dot q = q'\\dot\\lambda, \\quad \\ddot q = q''\\dot\\lambda^2 + q'\\ddot\\lambda .

   They are the path's own rates at the commanded pose, free of the correction: feeding forward
   the corrective path's velocity and curvature instead (the Tracker's exponential rejoin
   C(σ) = R(s_c + σ) + e^{-σ/ℓ} e_0, re-planned every cycle) asks for an acceleration *away* from
   the path, ∝ e_0 ṡ²/ℓ², that the PD cannot outweigh: measured in MuJoCo on the 3R's circle
   (0.25 m/s, K_p = 400, K_d = 40, ℓ = ṡ · 5 ms) that loop left the path by 1 cm within 0.42 s.
   At a regular pose the order-2 ratios in arc length are written out (q' = J⁻¹R',
   q'' = J⁻¹(R'' − H(q', q'))); near a singular pose (certified σ_min/σ_max < RATE_RTOL) they
   come from the speed-ratio solve wherever its matrix [J_others, −T] is well conditioned — the
   paper's case, a tangent the Jacobian cannot produce: the matrix is regular although J is
   not — and otherwise (a reachable tangent, e.g. an elbow passing straight) q'' uses a
   truncated inverse (:meth:`Controller.regular_rates`).

At a singular pose both solves are the least-squares ones of :mod:`tracker.coordination`: where the
tangent has a component the Jacobian cannot produce, the path variable dwells (τ' = 0,
τ ≈ τ''λ²/2) and λ* is found on the square-root branch. A step is measured where it lands
and made in halves when it misses (the series' radius of convergence shrinks near a singular
pose). Given the measured joint rates, the step starts from q_m + q̇_m dt, which keeps the
branch the robot moves on through a singular pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .chain import Chain
from .checks import check_finite, check_order, check_positive
from .coordination import SpeedRatios, solve, speed_ratios_of
from .exceptions import InvalidParameterError, PointNotOnPathError
from .jets import Jet, factorials
from .kinematics import position_series as compiled_position_series
from .leading import certified_ratio
from .paths import ClosestPoint, Path
from .track import Tracker

RATE_RTOL = 1e-3  # certified σ_min/σ_max of J̃ at the commanded pose below this: near a singular pose (rates)
COORDINATION_CONDITION_MAX = 1e2  # ... where the speed-ratio matrix is better conditioned than this, it gives them
STEP_TOLERANCE = 1e-9  # [m] a step landing farther than this from R(s(t + dt)) is made in halves
MAX_SPLITS = 8
NEWTON_STEPS = 8  # λ* iterations (quadratic convergence from a good guess)

__all__ = ["Command", "Controller", "RampedSpeed", "SpeedLaw", "as_speed_law"]


# -- speed laws ----------------------------------------------------------------------------
class SpeedLaw:
    """A clock for the path: ``rates(t)`` → [s, ṡ, s̈] at time t [m, m/s, m/s²]."""

    def rates(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, t: float) -> float:
        return float(self.rates(t)[0])


class RampedSpeed(SpeedLaw):
    """From rest to ``speed`` [m/s] over ``ramp_time`` [s], then constant:

    .. math::  \\dot s(t) = v\\,\\tfrac12\\big(1 - \\cos(\\pi t/T_0)\\big) \\ (t < T_0), \\qquad
               s(t) = s_0 + \\tfrac v2\\big(t - \\tfrac{T_0}{\\pi}\\sin(\\pi t/T_0)\\big),

    then s(t) = s_0 + v (t − T_0/2): C¹ in ṡ, so the command starts without a jerk in force. Times
    before 0 are at rest at s_0. A constant speed from t = 0 would ask for an infinite acceleration."""

    def __init__(self, speed: float, ramp_time: float = 1.0, s0: float = 0.0):
        try:
            self.speed, self.ramp_time, self.s0 = float(speed), float(ramp_time), float(s0)
        except (TypeError, ValueError) as e:
            raise InvalidParameterError(
                f"speed [m/s], ramp_time [s] and s0 [m] must be numbers, got {speed!r}, {ramp_time!r}, {s0!r}"
            ) from e
        if not (np.isfinite(self.speed) and np.isfinite(self.s0)):
            raise InvalidParameterError(f"speed and s0 must be finite, got {speed!r}, {s0!r}")
        if not (np.isfinite(self.ramp_time) and self.ramp_time > 0):
            raise InvalidParameterError(f"ramp_time must be a finite time > 0 [s], got {ramp_time!r}")

    def rates(self, t: float) -> np.ndarray:
        v, t0 = self.speed, self.ramp_time
        if t <= 0:
            return np.array([self.s0, 0.0, 0.0])
        if t < t0:
            w = np.pi / t0
            return np.array(
                [
                    self.s0 + 0.5 * v * (t - np.sin(w * t) / w),
                    0.5 * v * (1 - np.cos(w * t)),
                    0.5 * v * w * np.sin(w * t),
                ]
            )
        return np.array([self.s0 + v * (t - 0.5 * t0), v, 0.0])


class _JetSpeedLaw(SpeedLaw):
    def __init__(self, function: Callable):
        self.function = function

    def rates(self, t: float) -> np.ndarray:
        value = self.function(Jet.variable(float(t), 2))
        if isinstance(value, Jet):
            return value.c * factorials(3)
        return np.array([float(value), 0.0, 0.0])


def as_speed_law(law) -> SpeedLaw:
    """A :class:`SpeedLaw` as is, or a function s(t) written with Python arithmetic and numpy
    functions (as :func:`tracker.timing.constant_speed`), differentiated on a Taylor jet."""
    if isinstance(law, SpeedLaw):
        return law
    if callable(law):
        return _JetSpeedLaw(law)
    raise InvalidParameterError(
        f"speed_law must be a SpeedLaw (e.g. RampedSpeed(0.25)) or a function s(t) [m], got {law!r}"
    )


# -- the controller --------------------------------------------------------------------------
@dataclass(frozen=True)
class Command:
    """One cycle's command for time t + dt: joint positions ``q`` [rad], velocities ``qd``
    [rad/s] and accelerations ``qdd`` [rad/s²]; ``s`` the arc length aimed at [m], ``near`` the
    closest point of the measured P, ``lam`` the leading joint's step λ*, ``ratios`` the step's
    series (solved at the measured pose on the corrective path) and ``rates`` the path's own
    order-2 series at the commanded pose where the Jacobian is singular (None where it is
    regular: the rates are then written out, :meth:`Controller.regular_rates`)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    s: float
    near: ClosestPoint
    lam: float
    ratios: SpeedRatios
    rates: SpeedRatios | None

    def __iter__(self):  # q, qd, qdd = controller.command(...)
        return iter((self.q, self.qd, self.qdd))


class Controller:
    """The geometric step as a feedback law (module docstring).

    ``order`` p of the step's speed ratios; ``error_limit`` [m]: a measured P farther than this
    from the path raises :class:`PointNotOnPathError` (the robot has lost the path — no step
    is made from there). ``speed_law``: a :class:`SpeedLaw` or a function s(t) [m] (see
    :func:`as_speed_law`), increasing for ``direction=1``, decreasing for ``direction=-1``.
    ``leading``/``fixed_leading`` as for :class:`tracker.track.Tracker`; ``s_start`` a guess of
    the first closest point [m].
    """

    def __init__(
        self,
        chain: Chain,
        path: Path,
        order: int,
        error_limit: float,
        speed_law,
        *,
        leading: str | None = None,
        fixed_leading: bool = False,
        direction: int = 1,
        s_start: float | None = None,
    ):
        self.order = check_order(order)
        self.tracker = Tracker(
            chain, path, self.order, error_limit, leading=leading, fixed_leading=fixed_leading, direction=direction
        )
        self.chain, self.path = chain, path
        self.error_limit = self.tracker.error_limit
        self.direction = self.tracker.direction
        self.speed_law = as_speed_law(speed_law)
        if s_start is not None:
            try:
                s_start = float(s_start)
            except (TypeError, ValueError) as e:
                raise InvalidParameterError(f"s_start must be an arc length [m], got {s_start!r}") from e
            if not np.isfinite(s_start):
                raise InvalidParameterError(f"s_start must be a finite arc length [m], got {s_start!r}")
        self._s = s_start
        self._fact = factorials(max(self.order, 2) + 1)

    @property
    def wiring(self) -> str:
        """How this policy is connected in a loop (reported beside its figures)."""
        return (
            f"tracker Controller(order {self.order}) each cycle from the measured q (and q̇, as a predictor "
            "q + q̇ dt of the start of the step, when given): q_d = the step's series at s(t+dt) on the path "
            "rejoining R there; qd_d, qdd_d from R's order-2 ratios at q_d (chain rule)"
        )

    # -- pieces --------------------------------------------------------------------------
    def closest(self, point: np.ndarray) -> ClosestPoint:
        """The closest point of the path to ``point``, warm-started from the last one (the path's
        own Newton from a guess; the first time, its search)."""
        return self.path.closest(point, s_guess=self._s)

    def step_derivatives(self, near: ClosestPoint, point: np.ndarray, advance: float) -> np.ndarray:
        """C^{(k)}(0), k = 0..p (rows), of the step's path C(τ) = R(s_c + τΔ) + (1 − τ) e_0."""
        p = self.order
        derivs = self.path.derivatives(near.s, p) * advance ** np.arange(p + 1)[:, None]
        derivs[0] = point
        derivs[1] -= point - near.point
        return derivs

    def solve(self, q: np.ndarray, derivs: np.ndarray, order: int) -> tuple[SpeedRatios, float]:
        """Speed ratios of ``order`` at q for a curve with derivatives ``derivs`` (rows 0..order)
        in any regular parameter τ (:func:`tracker.coordination.solve`, with the Tracker's
        leading joint kept or switched). The solve is given a unit first derivative, i.e. the
        parameter u = |C'(0)| τ: returns (ratios, scale) with τ(λ) = u(λ) / scale."""
        chain, tracker = self.chain, self.tracker
        scale = float(np.sqrt(derivs[1] @ derivs[1]))
        taylor = derivs[: order + 1] / (scale ** np.arange(order + 1) * self._fact[: order + 1])[:, None]
        fixed = tracker.lead if tracker.fixed_leading and tracker.lead is not None else -1
        solution = solve(chain, q, taylor, order, fixed, -1 if tracker.lead is None else tracker.lead)
        if solution.rank == chain.n_joints and not math.isfinite(solution.condition):  # the lead dwells
            solution = solve(chain, q, taylor, order)  # take the best joint
        if not tracker.fixed_leading or tracker.lead is None:
            tracker.lead = solution.lead
        return speed_ratios_of(chain, q, solution), scale

    def step(self, q: np.ndarray, point: np.ndarray, near: ClosestPoint, s: float, target: np.ndarray) -> tuple:
        """The pose whose P is ``target`` = R(s), by the step along C from q (module docstring, step 2), and
        that step's (ratios, λ*). The landing point is measured: where it misses R(s) by more than
        STEP_TOLERANCE (a step across a nearly singular pose, where the series' radius of
        convergence shrinks to the distance from it), the step is made in halves — to C(1/2),
        then from there — as the Tracker shrinks a step it measured over the limit."""
        p, fact = self.order, self._fact[1 : self.order + 1]
        ratios, lam = None, 0.0
        for _ in range(MAX_SPLITS + 1):
            derivs = self.step_derivatives(near, point, s - near.s)
            if derivs[1] @ derivs[1] <= 1e-30:  # at the point aimed at: no step
                return q, ratios, lam
            ratios, scale = self.solve(q, derivs, p)
            tau = [0.0] + [float(v) for v in ratios.arc_length_rates / fact / scale]
            lam = _invert(tau, 1.0)
            q_new = q + ratios.ratios @ (lam ** np.arange(1, p + 1) / fact)
            landed = self.chain.kinematics.positions(q_new)
            if float(np.linalg.norm(landed - target)) <= STEP_TOLERANCE:
                return q_new, ratios, lam
            half = _invert(tau, 0.5)
            q = q + ratios.ratios @ (half ** np.arange(1, p + 1) / fact)
            point = self.chain.kinematics.positions(q)
            near = self.closest(point)
        return q_new, ratios, lam

    # -- one cycle -------------------------------------------------------------------------
    def command(self, q_measured, t: float, dt: float, qd_measured=None) -> Command:
        """The command (q_d, q̇_d, q̈_d) for time t + dt from the joints ``q_measured`` at t.

        Given the measured joint velocities ``qd_measured``, the step starts from the pose they
        predict for t + dt, q_m + q̇_m dt: the same command at a regular pose (the step lands
        on R(s(t + dt)) from either), but near a singular pose it keeps the branch the robot is
        moving on — a 3R's elbow passing straight goes through instead of being turned back."""
        chain, path, _p = self.chain, self.path, self.order
        q = chain.check_q(q_measured, "q_measured")
        t, dt = check_finite(t, "t", "s"), check_positive(dt, "dt", "s")
        point = chain.kinematics.positions(q)
        near = self.closest(point)
        if near.distance > self.error_limit:
            raise PointNotOnPathError(
                f"the measured pose puts P {near.distance:.3g} m from the path (error_limit {self.error_limit:g} m) "
                f"at s = {near.s:.6g} m: the robot has lost the path",
                near.distance,
            )
        self._s = near.s
        if qd_measured is not None:
            q = q + chain.check_q(qd_measured, "qd_measured") * float(dt)
            point = chain.kinematics.positions(q)
            near = self.closest(point)
        s, sd, sdd = (float(v) for v in self.speed_law.rates(float(t) + float(dt)))
        lo, hi = path.s_range
        if not lo <= s <= hi:  # past an end of a bounded path: hold the end
            s, sd, sdd = min(max(s, lo), hi), 0.0, 0.0
        d = self.direction
        travel = path.derivatives(s, 2) * np.array([1.0, d, 1.0])[:, None]  # R at s(t + dt), along travel
        q_cmd, ratios, lam = self.step(q, point, near, s, travel[0])
        # the rates: R's own order-2 speed ratios at q_d, in arc length along the direction of travel
        jac = chain.kinematics.jacobian(q_cmd)
        rates = None
        if chain.n_joints == 3 and certified_ratio(jac, chain.joint_scale) > RATE_RTOL:
            qd, qdd = self.regular_rates(q_cmd, jac, travel, d * sd, d * sdd)
        else:  # at or near a singular pose: the speed-ratio solve, where its matrix is regular
            rates, _ = self.solve(q_cmd, travel, 2)
            if rates.singular or rates.condition < COORDINATION_CONDITION_MAX:
                qd, qdd = _chain_rule(rates, sd * d, sdd * d)
            else:
                qd, qdd = self.regular_rates(q_cmd, jac, travel, d * sd, d * sdd, truncate=True)
        return Command(q_cmd, qd, qdd, s, near, float(lam), ratios, rates)

    def regular_rates(
        self, q: np.ndarray, jac: np.ndarray, travel: np.ndarray, sd: float, sdd: float, truncate: bool = False
    ) -> tuple:
        """q̇, q̈ at a regular pose from the order-2 speed ratios written out in arc length:
        q' = J⁻¹R' and q'' = J⁻¹(R'' − H(q', q')) (H(v, v) = 2 × the λ² coefficient of P(q + vλ)),
        then q̇ = q' ṡ and q̈ = q'' ṡ² + q' s̈.

        ``truncate``: close to a singular pose where the tangent is one the Jacobian can produce
        (a 3R's elbow passing straight), q'' = J⁻¹(…) is a 0/0 limit that J⁻¹ turns into noise
        (q̈ ~ 1e6 rad/s² a cycle from the straight pose, measured); there q'' uses the pseudo-inverse
        truncated at RATE_RTOL, dropping the vanishing direction for the few cycles where it is
        ill-conditioned. The position command is not affected."""
        inverse = np.linalg.inv(jac)
        first = inverse @ travel[1]
        series = np.zeros((1, self.chain.n_joints, 3))
        series[0, :, 0], series[0, :, 1] = q, first
        hessian_term = 2.0 * compiled_position_series(self.chain.kinematics, series)[0, :, 2]
        if truncate:
            scale = self.chain.joint_scale
            u, sv, vt = np.linalg.svd(jac * scale)
            inv_sv = np.where(sv > RATE_RTOL * sv[0], 1.0 / sv, 0.0)
            inverse = scale[:, None] * (vt.T @ (inv_sv[:, None] * u.T))
        second = inverse @ (travel[2] - hessian_term)
        return first * sd, second * sd**2 + first * sdd


def _chain_rule(rates: SpeedRatios, sd: float, sdd: float) -> tuple:
    """q̇, q̈ at λ = 0 of a series q(λ), σ(λ) for σ̇ = sd, σ̈ = sdd (module docstring, step 3); at a
    dwell (σ' = 0) σ ≈ σ''λ²/2 and σ ≈ σ̈t²/2 give λ̇ = √(σ̈/σ'')."""
    (q1, q2), (s1, s2) = rates.ratios.T, rates.arc_length_rates
    if abs(s1) > 1e-9:
        lam_d = sd / s1
        lam_dd = (sdd - s2 * lam_d**2) / s1
    else:
        lam_d = float(np.sqrt(max(sdd, 0.0) / s2)) if s2 > 0 else 0.0
        lam_dd = 0.0
    return q1 * lam_d, q2 * lam_d**2 + q1 * lam_dd


def _invert(series: list, target: float) -> float:
    """λ with τ(λ) = target for τ(λ) = Σ_i series[i] λ^i (series[0] = 0): Newton from the
    nearest root of the quadratic part τ_1 λ + τ_2 λ² = target, which is the right branch both
    where τ_1 dominates (λ ≈ target/τ_1) and at a dwell (τ_1 ≈ 0: λ ≈ √(target/τ_2)); where the
    quadratic part cannot reach the target, its turning point."""
    s1 = series[1]
    s2 = series[2] if len(series) > 2 else 0.0
    disc = s1 * s1 + 4.0 * s2 * target
    if disc < 0.0:  # beyond the turning point: the nearest reachable value
        return float(-s1 / (2.0 * s2))
    root = disc**0.5
    denominator = s1 + root if s1 >= 0 else s1 - root  # the stable form of the smaller root
    if denominator == 0.0:
        return 0.0
    lam = 2.0 * target / denominator
    top = len(series) - 1
    for _ in range(NEWTON_STEPS):
        value, slope = series[top], 0.0
        for i in range(top - 1, -1, -1):  # Horner for σ and σ' together
            slope = slope * lam + value
            value = value * lam + series[i]
        if slope == 0.0:
            break
        step = (value - target) / slope
        lam -= step
        if abs(step) <= 1e-15 * (1.0 + abs(lam)):
            break
    return float(lam)


def _non_negative(value, name: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(f"{name} must be a number >= 0 [{unit}], got {value!r}") from e
    if not (np.isfinite(v) and v >= 0):
        raise InvalidParameterError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    return v
