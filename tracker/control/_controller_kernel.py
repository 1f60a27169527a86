"""The controller's usual cycle in one compiled call (:meth:`tracker.control.controller.Controller.command`).

A cycle at a regular pose on an analytic path (Line, Circle, Helix), with nothing unusual about
it, is :func:`cycle`: parts 1–6 of the controller's module docstring with the same arithmetic —
the measurement checked and fused, the closest points, the progress, the speed-ratio step of
order p from the predicted start (:func:`tracker.tracking._solve_kernels.solve_pose`), its landing measured,
the path's rates from the order-2 ratios written out (:func:`regular_rates`), the feedback and
the contract's bounds. Only the hold compensation's two Pinocchio calls (RNEA, ABA) stay outside,
between this call and the :class:`~tracker.control.controller.Command`.

Anything else — a measurement rejected or outside the limits, the path lost, an end of the path
or a joint limit reached, a step that misses (made in halves, shortened) or leaves the velocity
bound, a pose near a singular one (the warning, the truncated rates), a solve that is not the
regular case — returns a code other than DONE before any state changes, and the cycle is made
again by the general route in Python, which gives the same numbers where both apply (the tests
hold them to each other on random runs).

Everything is returned in one array (one boxing), laid out by the offsets below: a header of
scalars, then blocks of n joint values, the closest point, the step's ratios (n × p, row-major),
arc-length rates and residuals (p each).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiling.jit import njit
from ..kinematics._kernels import _jacobian, position, position_series
from ..paths._kernels import analytic_closest, analytic_derivatives
from ..tracking._solve_kernels import SOLVED, _certified_volume, left_inverse, solve_pose
from ._dynamics_kernel import forward_dynamics, rnea, unflatten_model

# the controller's constants (tracker.control.controller uses these: one definition)
RANGE_RTOL = 1e-9  # J q' = R' holds to this, relative (a 2-joint chain: R' on the surface P reaches)
RATE_RTOL = 1e-3  # certified σ_min/σ_max of J̃ at the reference pose below this: near a singular pose (rates)
STEP_TOLERANCE = 1e-9  # [m] a step landing farther than this from R(s_c) is made in halves
STEP_ACCEPT = 0.25  # share of error_limit a landing may miss R(s_c) by; farther, the progress is shortened
NEWTON_STEPS = 8  # λ* iterations (quadratic convergence from a good guess)
SPEED_MARGIN = 0.9  # share of the velocity (and acceleration) limits the progress may use
GLITCH_FACTOR = 4.0  # a measured joint moving more than this × v_max Δt since the last cycle is a glitch
GLITCH_FLOOR = 1e-6  # [rad] ... plus this (rounding, a resting robot)
MAX_REJECTED = 5  # rejections in a row after which a measurement is taken as real
MAX_DT = 1e3  # [s] the longest cycle a command is made for
MAX_SPLITS = 8  # halvings of a step that misses R(s_c) by more than STEP_TOLERANCE
BANDWIDTH_SHARE = 0.3  # ω dt of the default feedback bandwidth (ω = 300 rad/s at 1 kHz)
BRAKING_TIME = 0.1  # [s] without acceleration limits, a joint is slowed as if v_max took this to stop

# codes: DONE, or why the general route makes the cycle
(DONE, FIRST, OUTSIDE, GLITCH, LOST, AT_END, NO_STEP, NOT_REGULAR, NEAR_SINGULAR, MISSED, HELD_BACK, AT_LIMIT, RATES,
 NOT_FINITE) = range(14)  # fmt: skip

# cfg
C_ORDER, C_ERROR, C_RECOVERY, C_DIRECTION, C_FIXED, C_BANDWIDTH, C_DAMPING, C_INTEGRAL, C_FILTER, C_ACCEL = range(10)
C_NEAR_SINGULAR, C_SWITCH, C_RTOL0 = 10, 11, 12  # C_RTOL0..+3: tracker.tracking.coordination's four tolerances
C_DYNAMICS = 16  # the hold compensation is made in the cycle
C_NEAR_DWELL = 17  # tracker.tracking.coordination.NEAR_DWELL_CONDITION
CFG_SIZE = 18

# header of the output
(
    H_CODE,
    H_S,
    H_LAG,
    H_NEAR_S,
    H_DISTANCE,
    H_LAM,
    H_LAGGING,
    H_BOUNDED,
    H_SATURATED,
    H_OMEGA,
    H_LANDED,
    H_SD_MAX,
    H_SAMPLES,
    H_LEAD,
    H_HAS_QD,
    H_CONDITION,
    H_HOLD_OK,
) = range(17)
HEADER = 17
# blocks of n, in this order after the header
B_Q, B_QD, B_QDD, B_QD_R, B_QDD_R, B_Q_R, B_FEEDBACK, B_Z, B_Q_M, B_QD_M, B_START, B_Q_H, B_QD_H, B_QDD_H = range(14)
BLOCKS = 14
# the controller's state (tracker.control.controller.Controller._state): scalars, then blocks of n
(
    S_MEASURED,  # a measurement was accepted (1) or not (0)
    S_HAS_LAST_QD,  # ... with a velocity
    S_SAMPLES,  # measurements fused so far
    S_REJECTED,  # rejections in a row
    S_WARM,  # the last closest point [m] (NaN: none)
    S_SD_MAX,  # the fastest safe progress at the last reference pose [m/s]
    S_LEAD,  # the leading joint (−1: none)
    S_RUN_TIME,  # [s] since the first command
    S_HAS_QDD,  # the last reference acceleration is held
    S_PROGRESS,  # s_c of the last command [m] (NaN: none)
    S_T,  # its time [s] (NaN: none)
    S_MISSED,  # the last cycle's step missed R(s_c)
    S_LIMIT,  # the arc length where a joint limit stops the progress [m] (NaN: none)
) = range(13)
SCALARS = 13
V_LAST_Q, V_LAST_QD, V_Z, V_QDD = range(4)  # blocks of n after the scalars
VECTORS = 4


@njit
def invert(series, target):
    """λ with τ(λ) = target for τ(λ) = Σ_i series[i] λ^i (series[0] = 0): Newton from the
    nearest root of the quadratic part τ_1 λ + τ_2 λ² = target, which is the right branch both
    where τ_1 dominates (λ ≈ target/τ_1) and at a dwell (τ_1 ≈ 0: λ ≈ √(target/τ_2)); where the
    quadratic part cannot reach the target, its turning point."""
    s1 = series[1]
    s2 = series[2] if series.shape[0] > 2 else 0.0
    disc = s1 * s1 + 4.0 * s2 * target
    if disc < 0.0:  # beyond the turning point: the nearest reachable value
        return -s1 / (2.0 * s2)
    root = disc**0.5
    denominator = s1 + root if s1 >= 0 else s1 - root  # the stable form of the smaller root
    if denominator == 0.0:
        return 0.0
    lam = 2.0 * target / denominator
    top = series.shape[0] - 1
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
    return lam


@njit
def safe_speed(v_max, a_max, has_accel, first, second, q, lower, upper):
    """ṡ_max [m/s]: the fastest progress whose joint rates q' ṡ (and q'' ṡ², with acceleration
    limits) keep SPEED_MARGIN of the limits, and that can still brake before a joint limit: a joint
    at q moving toward its limit (the sign of q'), m from it, moves at most √(2 a m), with a the
    acceleration limit (SPEED_MARGIN of it) or, without one, v_max / BRAKING_TIME. 0 where that is
    not a number."""
    speed = math.inf
    for j in range(first.shape[0]):
        if math.isnan(first[j]) or (has_accel and math.isnan(second[j])):
            return 0.0
        if first[j] != 0.0:
            speed = min(speed, SPEED_MARGIN * v_max[j] / abs(first[j]))
            margin = upper[j] - q[j] if first[j] > 0.0 else q[j] - lower[j]
            if math.isfinite(margin):
                braking = SPEED_MARGIN * a_max[j] if has_accel else v_max[j] / BRAKING_TIME
                speed = min(speed, math.sqrt(2.0 * braking * max(margin, 0.0)) / abs(first[j]))
        if has_accel and second[j] != 0.0:
            speed = min(speed, math.sqrt(SPEED_MARGIN * a_max[j] / abs(second[j])))
    return speed


@njit
def regular_rates(tensor, prismatic, q, jac, travel, first, second):
    """q' = J⁺R' and q'' = J⁺(R'' − H(q', q')) into ``first``, ``second`` at a regular pose
    (H(v, v) = 2 × the λ² coefficient of P(q + vλ); J⁺ = J⁻¹ for three joints, the least-squares
    inverse for two, :func:`tracker.tracking._solve_kernels.left_inverse`); ``travel`` rows R, R',
    R'' in arc length along the direction of travel. False where J⁺ or the rates are not finite,
    or where J q' = R' or J q'' = R'' − H does not hold to RANGE_RTOL (two joints: a path off the
    surface P can reach)."""
    n = q.shape[0]
    inverse = np.empty((n, 3))
    det = left_inverse(jac, n, inverse)
    if not (det != 0.0 and math.isfinite(det)):
        return False
    _apply(inverse, travel[1], first)
    series = np.zeros((1, n, 3))
    series[0, :, 0] = q
    series[0, :, 1] = first
    jet = position_series(tensor, prismatic, series)
    rhs = np.empty(3)
    for r in range(3):
        rhs[r] = travel[2, r] - 2.0 * jet[0, r, 2]
    _apply(inverse, rhs, second)
    return _reaches(jac, first, travel[1]) and _reaches(jac, second, rhs)


@njit
def _apply(inverse, v, out):
    """out = inverse @ v for inverse (n, 3)."""
    for i in range(inverse.shape[0]):
        out[i] = inverse[i, 0] * v[0] + inverse[i, 1] * v[1] + inverse[i, 2] * v[2]


@njit
def _reaches(jac, x, v):
    """Whether x is finite and |J x − v| ≤ RANGE_RTOL · max(1, |v|)."""
    miss = 0.0
    size = 0.0
    for r in range(3):
        acc = -v[r]
        for j in range(x.shape[0]):
            acc += jac[r, j] * x[j]
        miss += acc * acc
        size += v[r] * v[r]
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return False
    return math.sqrt(miss) <= RANGE_RTOL * max(1.0, math.sqrt(size))


@njit
def cycle(tensor, prismatic, joints, form, cfg, model, state, q_raw, qd_raw, has_qd, t, dt, law):
    """One cycle of the controller at the usual case (module docstring); ``joints`` rows: joint
    scale, lower and upper limits, velocity and acceleration limits; ``law`` = (s, ṡ, s̈) at t;
    ``state`` the controller's (S_* and V_* above), updated in place when the cycle is DONE and
    left as it was otherwise. With cfg[C_DYNAMICS], the hold compensation is made here from the
    chain's ``model`` (:func:`tracker.control._dynamics_kernel.flat_model`); else H_HOLD_OK says whether
    Pinocchio should make it from the B_*_H blocks. Returns the output array (its first entry
    the code)."""
    n = q_raw.shape[0]
    p = int(cfg[C_ORDER])
    vectors = state[SCALARS : SCALARS + VECTORS * n].reshape(VECTORS, n)
    last_q, last_qd, z, qdd_prev = vectors[V_LAST_Q], vectors[V_LAST_QD], vectors[V_Z], vectors[V_QDD]
    has_last_qd, samples, rejected = state[S_HAS_LAST_QD] > 0.0, state[S_SAMPLES], state[S_REJECTED]
    s_warm, sd_max, lead, run_time = state[S_WARM], state[S_SD_MAX], state[S_LEAD], state[S_RUN_TIME]
    has_qdd_prev = state[S_HAS_QDD] > 0.0
    if math.isnan(state[S_PROGRESS]) or not math.isnan(state[S_LIMIT]) or state[S_MISSED] > 0.0:
        out = np.zeros(1)  # the first cycle, a joint limit ahead, the edge of the reach: the general route
        out[H_CODE] = FIRST
        return out
    elapsed = dt if not t > state[S_T] else t - state[S_T]
    out = np.zeros(HEADER + BLOCKS * n + 3 + n * p + 2 * p)
    blk = out[HEADER : HEADER + BLOCKS * n].reshape(BLOCKS, n)
    near_point = out[HEADER + BLOCKS * n : HEADER + BLOCKS * n + 3]
    base = HEADER + BLOCKS * n + 3
    scale, lower, upper, v_max, a_max = joints[0], joints[1], joints[2], joints[3], joints[4]
    has_accel = cfg[C_ACCEL] > 0.0
    error_limit, d = cfg[C_ERROR], cfg[C_DIRECTION]
    lo, hi = form[1], form[2]
    u = np.zeros((n, 3))

    # part 1: the measurement
    for j in range(n):
        past = v_max[j] * min(elapsed, MAX_DT) * (1.0 - 1e-9)
        if q_raw[j] < lower[j] - past or q_raw[j] > upper[j] + past:
            out[H_CODE] = OUTSIDE
            return out
    if has_qd:
        for j in range(n):
            if not abs(qd_raw[j]) <= GLITCH_FACTOR * v_max[j]:
                has_qd = False
    glitch = False
    for j in range(n):
        predicted = last_q[j] + last_qd[j] * elapsed if has_last_qd else last_q[j]
        if abs(q_raw[j] - predicted) > GLITCH_FACTOR * v_max[j] * elapsed + GLITCH_FLOOR:
            glitch = True
    if glitch and rejected < MAX_REJECTED:
        out[H_CODE] = GLITCH
        return out
    q_m, qd_m = blk[B_Q_M], blk[B_QD_M]
    q_m[:] = q_raw
    if has_qd:
        qd_m[:] = qd_raw
        if has_last_qd and cfg[C_FILTER] > 0:
            samples += 1.0
            alpha = min(math.exp(-elapsed / cfg[C_FILTER]), samples / (samples + 1.0))
            for j in range(n):
                q_m[j] = alpha * (last_q[j] + 0.5 * (last_qd[j] + qd_raw[j]) * elapsed) + (1.0 - alpha) * q_raw[j]
    point = np.zeros(3)
    position(tensor, prismatic, q_m, u, point)
    near_s, distance = analytic_closest(form, point, s_warm, near_point)
    if not distance <= cfg[C_RECOVERY]:
        out[H_CODE] = LOST
        return out

    # part 2: the progress
    s_law, sd_law, sdd_law = law[0], law[1], law[2]
    goal = min(max(s_law, lo), hi)
    if goal != s_law:  # past an end of the path
        out[H_CODE] = AT_END
        return out
    reach = sd_max * elapsed
    lagging = abs(goal - near_s) > reach
    s_c = near_s + math.copysign(reach, goal - near_s) if lagging else goal

    # part 3: the reference pose, by the step from the predicted start
    start = blk[B_START]
    start_point = np.zeros(3)
    start_near = np.zeros(3)
    if has_qd:
        for j in range(n):
            start[j] = q_m[j] + min(max(qd_m[j], -v_max[j]), v_max[j]) * dt
        position(tensor, prismatic, start, u, start_point)
        start_s, _ = analytic_closest(form, start_point, near_s, start_near)
    else:
        start[:] = q_m
        start_point[:] = point
        start_near[:] = near_point
        start_s = near_s
    fact = np.ones(p + 1)
    for k in range(1, p + 1):
        fact[k] = fact[k - 1] * k
    fixed_leading = cfg[C_FIXED] > 0.0
    rtols = (cfg[C_RTOL0], cfg[C_RTOL0 + 1], cfg[C_RTOL0 + 2], cfg[C_RTOL0 + 3])
    target = np.zeros((1, 3))
    analytic_derivatives(form, s_c, 0, target)
    derivs, taylor, tau = np.zeros((p + 1, 3)), np.empty((p + 1, 3)), np.zeros(p + 1)
    landing = np.zeros(3)
    q_r = blk[B_Q_R]
    lam, miss, condition = 0.0, math.inf, math.inf
    for split in range(MAX_SPLITS + 1):  # made in halves where it misses (Controller.step)
        analytic_derivatives(form, start_s, p, derivs)
        advance = s_c - start_s
        factor = 1.0
        for k in range(1, p + 1):
            factor *= advance
            for r in range(3):
                derivs[k, r] *= factor
        for r in range(3):
            derivs[1, r] -= start_point[r] - start_near[r]
            derivs[0, r] = start_point[r]
        length = math.sqrt(derivs[1, 0] ** 2 + derivs[1, 1] ** 2 + derivs[1, 2] ** 2)
        if not length**2 > 1e-30:  # at the point aimed at, or not a number
            out[H_CODE] = NO_STEP
            return out
        power = 1.0
        for k in range(p + 1):
            for r in range(3):
                taylor[k, r] = derivs[k, r] / (power * fact[k])
            power *= length
        fixed = int(lead) if fixed_leading and lead >= 0 else -1
        status, _jac, certified, _tangent, new_lead, a, sigma, residuals, condition = solve_pose(
            tensor, prismatic, scale, start, taylor, fixed, int(lead), cfg[C_SWITCH], p, rtols
        )
        if status != SOLVED or not math.isfinite(condition):
            out[H_CODE] = NOT_REGULAR
            return out
        if certified < cfg[C_NEAR_SINGULAR] or condition > cfg[C_NEAR_DWELL]:  # warned: the general route words it
            out[H_CODE] = NEAR_SINGULAR
            return out
        if not fixed_leading or lead < 0:
            lead = new_lead
        for k in range(1, p + 1):
            tau[k] = sigma[k] * fact[k] / fact[k] / length
            out[base + n * p + k - 1] = sigma[k] * fact[k]
            out[base + n * p + p + k - 1] = residuals[k - 1] * fact[k]
            for j in range(n):
                out[base + j * p + k - 1] = a[j, k] * fact[k]
        lam = invert(tau, 1.0)
        q_r[:] = start
        for k in range(1, p + 1):
            weight = lam**k / fact[k]
            for j in range(n):
                q_r[j] += out[base + j * p + k - 1] * weight
        position(tensor, prismatic, q_r, u, landing)
        miss = math.sqrt(
            (landing[0] - target[0, 0]) ** 2 + (landing[1] - target[0, 1]) ** 2 + (landing[2] - target[0, 2]) ** 2
        )
        if not math.isfinite(miss):
            out[H_CODE] = MISSED
            return out
        if miss <= STEP_TOLERANCE or split == MAX_SPLITS:
            break
        half = invert(tau, 0.5)  # to C(1/2), and on from there
        for k in range(1, p + 1):
            weight = half**k / fact[k]
            for j in range(n):
                start[j] += out[base + j * p + k - 1] * weight
        position(tensor, prismatic, start, u, start_point)
        if not (math.isfinite(start_point[0]) and math.isfinite(start_point[1]) and math.isfinite(start_point[2])):
            out[H_CODE] = MISSED
            return out
        start_s, _ = analytic_closest(form, start_point, near_s, start_near)
    if not miss <= STEP_ACCEPT * error_limit:  # shortened: the general route
        out[H_CODE] = MISSED
        return out
    for j in range(n):
        if not (abs(q_r[j] - q_m[j]) <= v_max[j] * dt and abs(q_r[j] - q_raw[j]) <= v_max[j] * dt):
            out[H_CODE] = HELD_BACK
            return out
        if not lower[j] <= q_r[j] <= upper[j]:
            out[H_CODE] = AT_LIMIT
            return out

    # part 4: the path's rates at q_r
    travel = np.zeros((3, 3))
    analytic_derivatives(form, s_c, 2, travel)
    for r in range(3):
        travel[1, r] *= d
    jac = np.zeros((3, n))
    _jacobian(tensor, prismatic, q_r, jac, u, np.zeros((n, 3)))
    if not _certified_volume(jac, n, scale) > RATE_RTOL:
        out[H_CODE] = RATES
        return out
    first, second = np.zeros(n), np.zeros(n)
    if not regular_rates(tensor, prismatic, q_r, jac, travel, first, second):
        out[H_CODE] = RATES
        return out
    sd_max = safe_speed(v_max, a_max, has_accel, first, second, q_r, lower, upper)
    if lagging:
        toward = d * (goal - s_c)
        sd_travel, sdd_travel = math.copysign(min(sd_max, abs(toward) / dt), toward), 0.0
    else:
        sd_travel, sdd_travel = d * sd_law, d * sdd_law
        if abs(sd_travel) > sd_max:
            sd_travel, sdd_travel, lagging = math.copysign(sd_max, sd_travel), 0.0, True
    qd_r, qdd_r = blk[B_QD_R], blk[B_QDD_R]
    for j in range(n):
        qd_r[j] = first[j] * sd_travel
        qdd_r[j] = second[j] * sd_travel**2 + first[j] * sdd_travel

    # part 5: feedback, and where the hold compensation evaluates the reference
    omega = 0.0
    if has_qd:
        omega = BANDWIDTH_SHARE / dt if cfg[C_BANDWIDTH] < 0.0 else cfg[C_BANDWIDTH]
    if cfg[C_FILTER] > 0:
        omega *= min(1.0, (max(run_time, dt) / cfg[C_FILTER]) ** 0.25)
    feedback, qd_d, qdd_d = blk[B_FEEDBACK], blk[B_QD], blk[B_QDD]
    zeta = cfg[C_DAMPING]
    for j in range(n):
        feedback[j] = z[j]
        if omega > 0:
            feedback[j] = z[j] + omega**2 * (q_r[j] - q_m[j]) + 2.0 * zeta * omega * (qd_r[j] - qd_m[j])
        qd_d[j] = qd_r[j]
        qdd_d[j] = qdd_r[j] + feedback[j]
    h = 0.5 * dt
    hold_ok = True
    for j in range(n):
        jerk = 0.0 if not has_qdd_prev or lagging else (qdd_r[j] - qdd_prev[j]) / elapsed
        blk[B_Q_H, j] = q_r[j] + qd_r[j] * h + qdd_r[j] * (0.5 * h * h)
        blk[B_QD_H, j] = qd_r[j] + qdd_r[j] * h
        blk[B_QDD_H, j] = qdd_r[j] + jerk * h
        hold_ok = hold_ok and math.isfinite(blk[B_Q_H, j]) and math.isfinite(jerk)
    if cfg[C_DYNAMICS] > 0.0 and hold_ok:  # the hold compensation: M(q_r)⁻¹ [RNEA(q_h, q̇_h, q̈_h) − RNEA(q_r, q̇_r, 0)]
        rot, pos, axes, slides, mass, lever, inertia, gravity = unflatten_model(model, n)
        needed, held = np.zeros(n), np.zeros(n)
        rnea(
            rot,
            pos,
            axes,
            slides,
            mass,
            lever,
            inertia,
            gravity,
            blk[B_Q_H],
            blk[B_QD_H],
            blk[B_QDD_H],
            True,
            needed,
            np.empty((n, 12, 3)),
        )
        if forward_dynamics(rot, pos, axes, slides, mass, lever, inertia, gravity, q_r, qd_r, needed, held):
            for j in range(n):
                qdd_d[j] = held[j] + feedback[j]
        hold_ok = False  # made: nothing left for Pinocchio

    # part 6: the contract
    q_d = blk[B_Q]
    bounded = saturated = False
    share = 1.0  # the step scaled as a whole (tracker.control.controller.step_share)
    for j in range(n):
        step = q_r[j] - q_m[j]
        if step != 0.0:
            size = abs(step)
            bound = v_max[j] * dt
            offset = q_m[j] - q_raw[j]
            edge = bound - offset if step > 0 else bound + offset
            share = min(share, bound / size, max(edge, 0.0) / size)
    for j in range(n):
        bound = v_max[j] * dt
        value = q_m[j] + min(max(share * (q_r[j] - q_m[j]), -bound), bound)
        value = min(max(value, q_raw[j] - bound), q_raw[j] + bound)
        q_d[j] = min(max(value, lower[j]), upper[j])
        if abs(q_d[j] - q_r[j]) > 1e-12 * (1.0 + abs(q_r[j])):
            bounded = True
        if abs(qd_d[j]) > v_max[j]:
            saturated = True
            qd_d[j] = min(max(qd_d[j], -v_max[j]), v_max[j])
    z_new = blk[B_Z]
    z_new[:] = z
    if not (bounded or saturated) and omega > 0 and cfg[C_INTEGRAL] > 0:
        for j in range(n):
            z_new[j] = z[j] + cfg[C_INTEGRAL] * omega**3 * (q_r[j] - q_m[j]) * min(elapsed, dt)
    for j in range(n):
        if not (math.isfinite(qdd_d[j]) and math.isfinite(z_new[j])):
            out[H_CODE] = NOT_FINITE
            return out
    landed = math.inf
    if not bounded and distance <= error_limit:  # an on-path claim: measured where P(q_d) lands
        position(tensor, prismatic, q_d, u, landing)
        landed = math.sqrt(
            (landing[0] - target[0, 0]) ** 2 + (landing[1] - target[0, 1]) ** 2 + (landing[2] - target[0, 2]) ** 2
        )

    out[H_CODE] = DONE
    out[H_S], out[H_LAG], out[H_NEAR_S], out[H_DISTANCE], out[H_LAM] = s_c, d * (s_law - s_c), near_s, distance, lam
    out[H_LAGGING], out[H_BOUNDED], out[H_SATURATED] = lagging, bounded, saturated
    out[H_OMEGA], out[H_LANDED], out[H_SD_MAX], out[H_SAMPLES] = omega, landed, sd_max, samples
    out[H_LEAD], out[H_HAS_QD], out[H_CONDITION], out[H_HOLD_OK] = lead, has_qd, condition, hold_ok
    # the state, as the general route leaves it
    state[S_MEASURED], state[S_HAS_LAST_QD], state[S_SAMPLES], state[S_REJECTED] = 1.0, has_qd, samples, 0.0
    state[S_WARM], state[S_SD_MAX], state[S_LEAD], state[S_RUN_TIME] = near_s, sd_max, lead, run_time + elapsed
    state[S_HAS_QDD], state[S_PROGRESS], state[S_T] = 1.0, s_c, t
    for j in range(n):
        last_q[j], last_qd[j], z[j], qdd_prev[j] = q_m[j], qd_m[j], z_new[j], qdd_r[j]
    return out
