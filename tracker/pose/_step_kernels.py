"""Compiled kernels (numba) of one pose step: the frame's pose jets by products of the joints'
transform series, the 6×6 setup and the order-by-order solve, the closest point with a guess
and the whole of :meth:`tracker.pose.PoseTracker.step` in its usual case.

**Pose jets by transform series.** The frame's placement is the product
H(q) = B_1(q_1) ⋯ B_n(q_n) M_f with B_j(q) = M_j G_{j,0} + u_1(q) M_j G_{j,1} + u_2(q) M_j G_{j,2}
(:mod:`tracker.kinematics.forward`: u = (cos q, sin q), or (q, 0) for a prismatic joint). Along a joint
series each B_j is a series of 4×4 matrices and so are the partial products W_j = W_{j−1} B_j:

.. math::  [W_j]_m = \\sum_{i \\le m} [W_{j-1}]_i\\,[B_j]_{m-i},

O(n p) 3×4 products for coefficient m, where the multilinear form of :mod:`tracker.pose._kernels`
contracts 3^n partial products (729 for six joints). It is the same polynomial, expanded
differently: the two agree to rounding (the tests hold them to 1e-12), and the tensor route stays
the reference (:class:`tracker.pose.PoseChain`'s placement, Jacobian and jets are tested against
Pinocchio). Only the top three rows are kept: the bottom row of [B_j]_0 is (0, 0, 0, 1), that of
every later coefficient zero.

**Jacobian** (world-aligned, rows [∂P/∂q; ω]): from the frames W_j at q, column j is
(z_j × (P − o_j); z_j) for a revolute joint, (z_j; 0) for a prismatic one, z_j = R_{W_j} a_j the
joint's axis in the world and o_j its origin.

**The step** is :meth:`PoseTracker.step`'s, decision by decision (the followed pose path, the
6×6 setup with the leading joint's choice, the solve of order p + 1, the error law, the budget, the
sign, the end and the joint limits, the measurement and its halvings), for a pose path whose
position is a Line or a Helix (``path.kernel_form``) and whose orientation has a law form
(:mod:`._series_kernels`). Whatever is rarer — a singular pose, a dwell, no score deciding the
leading joint, a joint limit, no step forward, a fixed step over a limit, retries exhausted —
returns FALLBACK, and the numpy route (the reference) makes that step from the same state, with its
words for the stop.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiling.jit import njit
from ..paths._kernels import analytic_closest, analytic_derivatives
from ..tracking._solve_kernels import keep_or_switch, taylor_coefficients
from ..tracking.coordination import DWELL_RTOL
from ..tracking.correction import corrective_coefficients
from ..tracking.leading import DEAD_COLUMN_RTOL, NEAR_SINGULAR_RTOL, REGULAR_RTOL, SINGULAR_RTOL, SWITCH_SHARE
from ..tracking.stepping import GROWTH, _inside, joints_at, largest_step, series_at
from ..tracking.track import DECAY_STEPS, MAX_RETRIES, MIN_DECAY_OFFSETS, SAFETY, TARGET
from ._kernels import solve_order
from ._series_kernels import LAW_OK, angle_between, exp_axis_series, law_series, log3, matmul

SOLVED, FALLBACK = 0, 1


# -- pose jets by transform series ------------------------------------------------------------------
@njit
def _affine(x, y, y_is_constant, out):
    """out (3, 4) = top rows of X Y for top rows x, y (3, 4); Y's bottom row is (0, 0, 0, 1) when
    ``y_is_constant`` (coefficient 0), else zero. Accumulates into out."""
    for r in range(3):
        for c in range(4):
            acc = x[r, 0] * y[0, c] + x[r, 1] * y[1, c] + x[r, 2] * y[2, c]
            if c == 3 and y_is_constant:
                acc += x[r, 3]
            out[r, c] += acc


@njit
def _coefficient(links, tip, prismatic, a, cs, u, bm, wm, f, m):
    """Coefficient m of the cos/sin series, the joint bases, the link series B_j, the partial
    products W_j and the frame's placement F = W_n M_f, from a[:, :m+1] (compiled._coefficient's
    recurrences for cos and sin)."""
    n = a.shape[0]
    for j in range(n):
        if m == 0:
            cs[j, 0, 0] = math.cos(a[j, 0])
            cs[j, 0, 1] = math.sin(a[j, 0])
            u[j, 0, 0] = 1.0
            u[j, 1, 0] = a[j, 0] if prismatic[j] else cs[j, 0, 0]
            u[j, 2, 0] = 0.0 if prismatic[j] else cs[j, 0, 1]
        else:
            acc_sin = 0.0
            acc_cos = 0.0
            for k in range(1, m + 1):
                ka = k * a[j, k]
                acc_sin += ka * cs[j, m - k, 0]
                acc_cos += ka * cs[j, m - k, 1]
            cs[j, m, 1] = acc_sin / m
            cs[j, m, 0] = -acc_cos / m
            u[j, 0, m] = 0.0
            if prismatic[j]:
                u[j, 1, m] = a[j, m]
                u[j, 2, m] = 0.0
            else:
                u[j, 1, m] = cs[j, m, 0]
                u[j, 2, m] = cs[j, m, 1]
        for r in range(3):
            for c in range(4):
                bm[j, m, r, c] = (
                    u[j, 0, m] * links[j, 0, r, c] + u[j, 1, m] * links[j, 1, r, c] + u[j, 2, m] * links[j, 2, r, c]
                )
    wm[0, m] = bm[0, m]
    for j in range(1, n):
        wm[j, m] = 0.0
        for i in range(m + 1):
            _affine(wm[j - 1, i], bm[j, m - i], m - i == 0, wm[j, m])
    f[m] = 0.0
    _affine(wm[n - 1, m], tip, True, f[m])


@njit
def _workspace(n, size):
    return (
        np.zeros((n, size, 2)),
        np.zeros((n, 3, size)),
        np.zeros((n, size, 3, 4)),
        np.zeros((n, size, 3, 4)),
        np.zeros((size, 3, 4)),
    )


@njit
def chain_series(links, tip, prismatic, series):
    """Normalized jets of P (B, 3, K+1) and R (B, 3, 3, K+1) along joint series (B, n, K+1)
    (the tensor route: tracker.pose._kernels.pose_series)."""
    batch, n, size = series.shape
    out_p = np.zeros((batch, 3, size))
    out_r = np.zeros((batch, 3, 3, size))
    cs, u, bm, wm, f = _workspace(n, size)
    for b in range(batch):
        a = series[b].copy()
        for m in range(size):
            _coefficient(links, tip, prismatic, a, cs, u, bm, wm, f, m)
            for r in range(3):
                out_p[b, r, m] = f[m, r, 3]
                for k in range(3):
                    out_r[b, r, k, m] = f[m, r, k]
    return out_p, out_r


@njit
def placement(links, tip, prismatic, q):
    """(P (3,), R (3, 3)) of the frame at q (n,)."""
    n = q.shape[0]
    cs, u, bm, wm, f = _workspace(n, 1)
    a = q.reshape(n, 1).copy()
    _coefficient(links, tip, prismatic, a, cs, u, bm, wm, f, 0)
    return f[0, :, 3].copy(), f[0, :, :3].copy()


@njit
def _jacobian_from(wm, axes, prismatic, point, jac):
    """The world-aligned Jacobian (6, n) from the frames W_j (wm[j, 0]) at q (module docstring)."""
    n = axes.shape[0]
    for j in range(n):
        frame = wm[j, 0]
        z = np.zeros(3)
        for r in range(3):
            z[r] = frame[r, 0] * axes[j, 0] + frame[r, 1] * axes[j, 1] + frame[r, 2] * axes[j, 2]
        if prismatic[j]:
            for r in range(3):
                jac[r, j] = z[r]
                jac[3 + r, j] = 0.0
        else:
            d0, d1, d2 = point[0] - frame[0, 3], point[1] - frame[1, 3], point[2] - frame[2, 3]
            jac[0, j] = z[1] * d2 - z[2] * d1
            jac[1, j] = z[2] * d0 - z[0] * d2
            jac[2, j] = z[0] * d1 - z[1] * d0
            for r in range(3):
                jac[3 + r, j] = z[r]


@njit
def pose_jacobian(links, tip, axes, prismatic, q):
    """At q (n,): P (3,), R (3, 3) and the world-aligned Jacobian (6, n)."""
    n = q.shape[0]
    cs, u, bm, wm, f = _workspace(n, 1)
    a = q.reshape(n, 1).copy()
    _coefficient(links, tip, prismatic, a, cs, u, bm, wm, f, 0)
    jac = np.zeros((6, n))
    point = f[0, :, 3].copy()
    _jacobian_from(wm, axes, prismatic, point, jac)
    return point, f[0, :, :3].copy(), jac


# -- the 6×6 setup and the order-by-order solve (tracker.pose.ratios.solve) -------------------------
@njit
def _frobenius(m):
    acc = 0.0
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            acc += m[i, j] * m[i, j]
    return math.sqrt(acc)


@njit
def _column_norm(m, j):
    acc = 0.0
    for i in range(m.shape[0]):
        acc += m[i, j] * m[i, j]
    return math.sqrt(acc)


@njit
def solve(
    links,
    tip,
    axes,
    prismatic,
    row_scale,
    joint_scale,
    length_scale,
    q0,
    taylor,
    rot_taylor,
    order,
    fixed,
    current,
    rows,
):
    """:func:`tracker.pose.ratios.solve` in one call: the Jacobian, the certified ratio (its SVD
    near a singular pose), the leading joint (scores, keep or switch), [J_others, −V] and its
    inverse, then orders 1..order (solve_task's equations, the jets by transform series).

    Returns (status, jac (rows, n), rank, ratio, velocity (rows,), lead, a (n, K+1), σ (K+1,),
    residuals (2, K), condition); FALLBACK (the rest unset) at a singular pose, where no score
    decides the leading joint, or at a dwell: the numpy route decides those."""
    n = q0.shape[0]
    size = order + 1
    cs, u, bm, wm, f = _workspace(n, size)
    a = np.zeros((n, size))
    a[:, 0] = q0
    _coefficient(links, tip, prismatic, a, cs, u, bm, wm, f, 0)
    jac6 = np.zeros((6, n))
    point = f[0, :, 3].copy()
    _jacobian_from(wm, axes, prismatic, point, jac6)
    jac = jac6[:rows].copy()
    velocity = np.zeros(rows)
    for c in range(3):
        velocity[c] = taylor[1, c]
    if rows == 6:  # ω = vee(Q_1 Q_0ᵀ)
        m1 = rot_taylor[1] @ rot_taylor[0].T
        velocity[3] = 0.5 * (m1[2, 1] - m1[1, 2])
        velocity[4] = 0.5 * (m1[0, 2] - m1[2, 0])
        velocity[5] = 0.5 * (m1[1, 0] - m1[0, 1])
    w = np.zeros(rows)
    for c in range(rows):
        w[c] = row_scale[c] if rows == 6 else 1.0 / length_scale
    js = np.zeros((rows, n))
    vs = np.zeros(rows)
    for c in range(rows):
        vs[c] = velocity[c] * w[c] * length_scale
        for j in range(n):
            js[c, j] = jac[c, j] * w[c] * joint_scale[j]
    empty = (np.zeros((rows, n)), np.zeros(rows), np.zeros((n, size)), np.zeros(size), np.zeros((2, order)))
    if rows != n:
        return FALLBACK, empty[0], 0, 0.0, empty[1], -1, empty[2], empty[3], empty[4], 0.0
    frob = _frobenius(js)
    certified = abs(np.linalg.det(js)) / max(frob**n, 1e-300)
    if not certified > NEAR_SINGULAR_RTOL:
        sv = np.linalg.svd(js)[1]
        rank = 0
        for value in sv:
            if value > sv[0] * SINGULAR_RTOL:
                rank += 1
        if rank < n:
            return FALLBACK, empty[0], 0, 0.0, empty[1], -1, empty[2], empty[3], empty[4], 0.0
        ratio = sv[n - 1] / max(sv[0], 1e-300)
    else:
        ratio = certified
    if fixed >= 0:
        lead = fixed
    else:  # scores |det M̃_j| (ratios.scores), then keep_or_switch
        scores = np.zeros(n)
        stack = np.zeros((n, n))
        best = 0
        for j in range(n):
            stack[:, :] = js
            stack[:, j] = vs
            scores[j] = abs(np.linalg.det(stack))
            if _column_norm(js, j) <= DEAD_COLUMN_RTOL * frob:
                scores[j] = 0.0
            if scores[j] > scores[best]:
                best = j
        vnorm = 0.0
        for c in range(rows):
            vnorm += vs[c] * vs[c]
        if not scores[best] > REGULAR_RTOL * frob ** (n - 1) * math.sqrt(vnorm):
            return FALLBACK, empty[0], 0, 0.0, empty[1], -1, empty[2], empty[3], empty[4], 0.0
        lead = keep_or_switch(scores, current, best, SWITCH_SHARE)
    mat = np.zeros((rows, n))
    scaled = np.zeros((rows, n))
    column = np.zeros(n)
    col = 0
    for j in range(n):
        if j != lead:
            for c in range(rows):
                mat[c, col] = jac[c, j]
                scaled[c, col] = js[c, j]
            column[col] = joint_scale[j]
            col += 1
    for c in range(rows):
        mat[c, n - 1] = -velocity[c]
        scaled[c, n - 1] = -vs[c]
    column[n - 1] = length_scale
    sv = np.linalg.svd(scaled)[1]
    if not sv[n - 1] > DWELL_RTOL * sv[0]:
        return FALLBACK, empty[0], 0, 0.0, empty[1], -1, empty[2], empty[3], empty[4], 0.0
    condition = sv[0] / sv[n - 1]
    inverse = np.linalg.inv(scaled)
    pinv = np.zeros((n, rows))
    for i in range(n):
        for c in range(rows):
            pinv[i, c] = column[i] * inverse[i, c] * w[c]
    sigma = np.zeros(size)
    residuals = np.zeros((2, order))
    powers = np.zeros((size, size))
    rhs = np.zeros(rows)
    x = np.zeros(n)
    diff = np.zeros((3, 3))
    a[lead, 1] = 1.0
    for m in range(1, size):
        _coefficient(links, tip, prismatic, a, cs, u, bm, wm, f, m)
        for j in range(2, m + 1):  # [σ^j]_m = Σ_k σ_k [σ^(j-1)]_(m-k)
            acc = 0.0
            for k in range(1, m - j + 2):
                acc += sigma[k] * powers[j - 1, m - k]
            powers[j, m] = acc
        for c in range(3):
            acc = 0.0
            for j in range(2, m + 1):
                acc += taylor[j, c] * powers[j, m]
            rhs[c] = acc - f[m, c, 3]
        if rows == 6:
            for i in range(3):
                for k in range(3):
                    acc = 0.0
                    for j in range(2, m + 1):
                        acc += rot_taylor[j, i, k] * powers[j, m]
                    diff[i, k] = acc - f[m, i, k]
            for c in range(3):  # vee of the skew part of D R_0ᵀ
                i1, i2 = (c + 2) % 3, (c + 1) % 3
                d12 = 0.0
                d21 = 0.0
                for k in range(3):
                    d12 += diff[i1, k] * f[0, i2, k]
                    d21 += diff[i2, k] * f[0, i1, k]
                rhs[3 + c] = 0.5 * (d12 - d21)
        solve_order(pinv, mat, rhs, rows, lead, m, x, a, sigma, powers, residuals)
        _coefficient(links, tip, prismatic, a, cs, u, bm, wm, f, m)
    return SOLVED, jac, n, ratio, velocity, lead, a, sigma, residuals, condition


# -- one step of PoseTracker (its usual case) -------------------------------------------------------
@njit
def _decay_length(rejoin_length, last_arc, distance, angle, length_scale):
    if not math.isnan(rejoin_length):
        return rejoin_length
    arc = 0.0 if math.isnan(last_arc) else last_arc
    return max(DECAY_STEPS * arc, MIN_DECAY_OFFSETS * max(distance, angle * length_scale))


@njit
def _budget(limit, error, distance, angle, rejoin_length, last_arc, length_scale):
    rho = 1.0
    if not math.isnan(last_arc) and last_arc != 0.0 and error > 0:
        decay = _decay_length(rejoin_length, last_arc, distance, angle, length_scale)
        rho = math.exp(-last_arc / max(decay, 1e-300))
    return max(min(SAFETY * limit, TARGET * limit - rho * error), 0.02 * limit)


@njit
def followed(path_form, law, near_s, near_point, point, rotation, angle, near_distance, order, direction,
             error_limit, angle_limit, rejoin_length, last_arc, length_scale):  # fmt: skip
    """(status, taylor (order+2, 3), rot_taylor (order+2, 3, 3)): PoseTracker.followed_coefficients."""
    size = order + 2
    derivatives = np.zeros((size, 3))
    analytic_derivatives(path_form, near_s, size - 1, derivatives)
    desired = np.zeros((3, 3, size))
    rot_taylor = np.zeros((size, 3, 3))
    if law_series(law, path_form, near_s, size - 1, desired) != LAW_OK:
        return FALLBACK, derivatives, rot_taylor
    sign = 1.0
    for m in range(size):
        for i in range(3):
            for k in range(3):
                desired[i, k, m] *= sign
        sign *= direction
    first = math.isnan(last_arc) and math.isnan(rejoin_length)
    tiny = near_distance <= 1e-12 * error_limit and angle <= 1e-12 * angle_limit
    offset = np.zeros(3)
    if first or tiny:
        taylor = corrective_coefficients(derivatives, offset, 1.0, direction)
        rot = desired
    else:
        for r in range(3):
            offset[r] = point[r] - near_point[r]
        decay = _decay_length(rejoin_length, last_arc, near_distance, angle, length_scale)
        taylor = corrective_coefficients(derivatives, offset, decay, direction)
        theta = np.zeros(3)
        log3(np.ascontiguousarray(desired[:, :, 0].T) @ rotation, theta)
        size_theta = math.sqrt(theta[0] ** 2 + theta[1] ** 2 + theta[2] ** 2)
        if size_theta > 0.0:
            alpha = np.zeros(size)
            factor = 1.0  # |θ_0| (−1/ℓ)^k / k!
            for k in range(size):
                if k > 0:
                    factor *= (-1.0 / decay) / k
                alpha[k] = size_theta * factor
            turn = np.zeros((3, 3, size))
            exp_axis_series(theta / size_theta, alpha, turn)
            rot = np.zeros((3, 3, size))
            matmul(desired, turn, rot)
        else:
            rot = desired
    for m in range(size):
        for i in range(3):
            for k in range(3):
                rot_taylor[m, i, k] = rot[i, k, m]
    return SOLVED, taylor, rot_taylor


@njit
def desired_angle(path_form, law, s, rotation):
    """(status, |log3(R_d(s)ᵀ R)|) [rad]."""
    desired = np.zeros((3, 3, 1))
    if law_series(law, path_form, s, 0, desired) != LAW_OK:
        return FALLBACK, 0.0
    return SOLVED, angle_between(desired[:, :, 0].copy(), rotation)


@njit
def measure(links, tip, prismatic, path_form, law, s_lo, s_hi, q, guess_s):
    """PoseTracker._measure: (status, P, R, closest s, its point, distance, angle)."""
    point, rotation = placement(links, tip, prismatic, q)
    near_point = np.zeros(3)
    s, distance = analytic_closest(path_form, point, min(max(guess_s, s_lo), s_hi), near_point)
    if not s_lo <= s <= s_hi:  # _clip_near
        s = min(max(s, s_lo), s_hi)
        rows = np.zeros((1, 3))
        analytic_derivatives(path_form, s, 0, rows)
        near_point[:] = rows[0]
        distance = math.sqrt((point[0] - rows[0, 0]) ** 2 + (point[1] - rows[0, 1]) ** 2 + (point[2] - rows[0, 2]) ** 2)
    status, angle = desired_angle(path_form, law, s, rotation)
    return status, point, rotation, s, near_point, distance, angle


@njit
def step(links, tip, axes, prismatic, lower, upper, joint_scale, row_scale, length_scale, path_form, law, s_lo,
         s_hi, q, point, rotation, near_s, near_point, near_distance, angle, end, order, direction, error_limit,
         angle_limit, step_size, max_step, rejoin_length, last_arc, last_lam, lead, fixed_leading):  # fmt: skip
    """PoseTracker.step from pose q (module docstring). ``step_size`` ≤ 0: adaptive; NaN for
    ``rejoin_length``, ``last_arc``, ``last_lam`` means None, −1 for ``lead``.

    Returns (status, q', P', R', the closest point's position (3,), floats [s', distance', angle',
    λ, largest ratio, predicted position error, predicted angle error, s(λ)], ints [lead, retries,
    finishing], a (n, p) and σ (p,) normalized coefficients 1..p of the series used)."""
    n = q.shape[0]
    p = order
    floats = np.zeros(8)
    ints = np.zeros(3, dtype=np.int64)
    nothing = (q.copy(), point.copy(), rotation.copy(), near_point.copy(), floats, ints, np.zeros((n, p)), np.zeros(p))
    status, taylor, rot_taylor = followed(path_form, law, near_s, near_point, point, rotation, angle, near_distance,
                                          p, direction, error_limit, angle_limit, rejoin_length, last_arc,
                                          length_scale)  # fmt: skip
    if status != SOLVED:
        return (FALLBACK, *nothing)
    fixed = lead if fixed_leading and lead >= 0 else -1
    status, jac, _, _, velocity, new_lead, a_next, sigma_next, res, _ = solve(
        links, tip, axes, prismatic, row_scale, joint_scale, length_scale, q, taylor, rot_taylor, p + 1, fixed, lead, 6
    )
    if status != SOLVED:
        return (FALLBACK, *nothing)
    mismatch = np.zeros(6)
    for c in range(6):
        for j in range(n):
            mismatch[c] += jac[c, j] * a_next[j, p + 1]
    along = mismatch[0] * velocity[0] + mismatch[1] * velocity[1] + mismatch[2] * velocity[2]
    c_pos = res[0].copy()
    c_ang = res[1].copy()
    normal = 0.0
    turn = 0.0
    for c in range(3):
        normal += (mismatch[c] - along * velocity[c]) ** 2
        turn += (mismatch[3 + c] - velocity[3 + c] * along) ** 2
    c_pos[p] += math.sqrt(normal)
    c_ang[p] += math.sqrt(turn)
    cap = math.inf
    for j in range(n):
        cap = min(cap, joint_scale[j] / max(abs(a_next[j, 1]), 1e-300))
    cap *= max_step
    if step_size > 0:
        magnitude = step_size
    else:
        if not math.isnan(last_lam) and last_lam != 0.0:
            cap = min(cap, GROWTH * last_lam)
        magnitude = min(
            largest_step(c_pos, _budget(error_limit, near_distance, near_distance, angle, rejoin_length, last_arc,
                                        length_scale), cap),
            largest_step(c_ang, _budget(angle_limit, angle, near_distance, angle, rejoin_length, last_arc,
                                        length_scale), cap),
        )  # fmt: skip
    magnitude = max(magnitude, 1e-300)
    # stepping.plan with that step: the sign, the end of the path, the joint limits
    a = a_next[:, : p + 1].copy()
    sigma = sigma_next[: p + 1].copy()
    ratio = 0.0
    for j in range(n):
        ratio = max(ratio, abs(a[j, 1]) * joint_scale[new_lead] / joint_scale[j])
    if abs(sigma[1]) > 1e-9:
        sign = 1.0 if sigma[1] > 0 else -1.0
    elif p >= 2 and sigma[2] > 1e-9:
        sign = 1.0
    else:
        return (FALLBACK, *nothing)
    lam = sign * magnitude
    finishing = False
    to_end = abs(end - near_s)
    if series_at(sigma, lam) >= to_end:
        lo, hi = 0.0, lam
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if series_at(sigma, mid) < to_end:
                lo = mid
            else:
                hi = mid
        lam = 0.5 * (lo + hi)
        finishing = True
    if not _inside(a, lower, upper, lam):
        lo, hi = 0.0, lam
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if _inside(a, lower, upper, mid):
                lo = mid
            else:
                hi = mid
        if abs(lo) < 1e-2 * abs(lam):
            return (FALLBACK, *nothing)
        lam, finishing = lo, False
    q_new = joints_at(a, lam)
    progress = series_at(sigma, lam)
    retries = 0
    while True:
        status, point_new, rotation_new, s_new, near_new, distance_new, angle_new = measure(
            links, tip, prismatic, path_form, law, s_lo, s_hi, q_new, near_s + direction * progress
        )
        if status != SOLVED:
            return (FALLBACK, *nothing)
        advanced = direction * (s_new - near_s) > 0
        if distance_new <= error_limit and angle_new <= angle_limit and advanced:
            break
        if step_size > 0 or retries >= MAX_RETRIES:
            return (FALLBACK, *nothing)
        lam *= 0.5
        finishing = False
        retries += 1
        q_new, progress = joints_at(a, lam), series_at(sigma, lam)
    pred_pos = 0.0
    pred_ang = 0.0
    for m in range(p + 1):
        pred_pos += c_pos[m] * abs(lam) ** (m + 1)
        pred_ang += c_ang[m] * abs(lam) ** (m + 1)
    floats[0], floats[1], floats[2], floats[3] = s_new, distance_new, angle_new, lam
    floats[4], floats[5], floats[6], floats[7] = ratio, pred_pos, pred_ang, progress
    ints[0], ints[1], ints[2] = new_lead, retries, 1 if finishing else 0
    return SOLVED, q_new, point_new, rotation_new, near_new, floats, ints, a[:, 1:].copy(), sigma[1:].copy()


@njit
def ratios_at(links, tip, axes, prismatic, row_scale, joint_scale, length_scale, path_form, law, s, q0, order, fixed):
    """:func:`tracker.pose.pose_speed_ratios` after its checks, at arc length s (NaN: the closest
    point's, searched without a guess), in one call: the path's coefficients (a unit tangent; the
    law's series), the frame's distance [m] and angle [rad] from the path's pose at s, and
    :func:`solve`. Returns solve's tuple, then s, the distance and the angle; FALLBACK where s is
    outside the law's arc lengths or the law declines (the numpy route then decides everything)."""
    point, rotation = placement(links, tip, prismatic, q0)
    if math.isnan(s):
        s, _ = analytic_closest(path_form, point, math.nan, np.zeros(3))
    derivatives = np.zeros((order + 1, 3))
    analytic_derivatives(path_form, s, order, derivatives)
    taylor = taylor_coefficients(derivatives, order, True)
    series = np.zeros((3, 3, order + 1))
    status = law_series(law, path_form, s, order, series)
    rot_taylor = np.zeros((order + 1, 3, 3))
    for m in range(order + 1):
        for i in range(3):
            for k in range(3):
                rot_taylor[m, i, k] = series[i, k, m]
    gap = 0.0
    for r in range(3):
        gap += (derivatives[0, r] - point[r]) ** 2
    distance = math.sqrt(gap)
    angle = angle_between(rot_taylor[0].copy(), rotation)
    if status != LAW_OK:
        n = q0.shape[0]
        return (FALLBACK, np.zeros((6, n)), 0, 0.0, np.zeros(6), -1, np.zeros((n, order + 1)), np.zeros(order + 1),
                np.zeros((2, order)), 0.0, s, distance, angle)  # fmt: skip
    out = solve(links, tip, axes, prismatic, row_scale, joint_scale, length_scale, q0, taylor, rot_taylor, order,
                fixed, -1, 6)  # fmt: skip
    return (*out, s, distance, angle)
