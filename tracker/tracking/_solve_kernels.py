"""Compiled kernels (numba) of the speed-ratio solve: the rank certificate of the Jacobian, the
leading joint's scores and the one keep-or-switch rule, the coordination matrix and its
pseudo-inverse, and the order-by-order solve, for one pose or a batch.

At order m the known part of P's coefficient (the jet of :mod:`tracker.kinematics.forward._kernels`
with a_m = 0) is matched to the path's Taylor coefficient: one linear solve per order, x = M⁺
(R̃_m − P̃_m). Linear algebra of singular poses (their SVDs) stays in numpy, batched, outside
the kernels. The tests compare these kernels with the paper's closed forms, the time-based
formula and the error law, and with themselves run as plain Python (NUMBA_DISABLE_JIT=1).
"""

from __future__ import annotations

import numpy as np

from ..compiling.jit import njit
from ..kinematics._kernels import _coefficient, _complete, _jacobian, _start


@njit
def _solve(tensor, prismatic, q0, taylor, lead, pinv, mat, order, a, sigma, residuals, cs, u, w, p, powers, rhs, x):
    """The order-by-order solve of one pose into a (n, K+1), σ (K+1,) and residuals (K,):
    at each order the known part of P_m (with a_m = 0), the right-hand side R̃_m − P̃_m,
    x = M⁺ rhs, then the terms of coefficient m that the true a_m enters (_complete)."""
    n = q0.shape[0]
    size = order + 1
    _start(tensor, prismatic, q0, a, cs, u, w, p, n)
    powers[:, :] = 0.0
    sigma[:] = 0.0
    a[lead, 1] = 1.0
    for m in range(1, size):
        _coefficient(tensor, prismatic, a, cs, u, w, p, m, n)
        for j in range(2, m + 1):  # [σ^j]_m = Σ_k σ_k [σ^(j-1)]_(m-k)
            acc = 0.0
            for k in range(1, m - j + 2):
                acc += sigma[k] * powers[j - 1, m - k]
            powers[j, m] = acc
        for r in range(3):
            acc = 0.0
            for j in range(2, m + 1):
                acc += taylor[j, r] * powers[j, m]
            rhs[r] = acc - p[r, m]
        for i in range(n):
            acc = 0.0
            for r in range(3):
                acc += pinv[i, r] * rhs[r]
            x[i] = acc
        res = 0.0
        for r in range(3):
            acc = -rhs[r]
            for i in range(n):
                acc += mat[r, i] * x[i]
            res += acc * acc
        residuals[m - 1] = np.sqrt(res)
        col = 0
        for j in range(n):
            if j != lead:
                a[j, m] = x[col]
                col += 1
        sigma[m] = x[n - 1]
        powers[1, m] = x[n - 1]
        _complete(tensor, prismatic, a, cs, u, w, p, m, n, lead)


@njit
def _workspace(n, size):
    """Scratch arrays of one solve: cs, u, w, p, powers, rhs, x (module docstring's layout)."""
    return (
        np.zeros((n, size, 2)),
        np.zeros((n, 3, size)),
        np.zeros((n, 3**n, size)),
        np.zeros((3, size)),
        np.zeros((size, size)),
        np.zeros(3),
        np.zeros(n),
    )


@njit
def solve_batch(tensor, prismatic, q0, taylor, lead, pinv, mat, order):
    """The order-by-order solve (coordination.solve_coefficients) for B poses.

    q0 (B, n); taylor (B, K+1, 3) path coefficients ρ_k = R^(k)/k!; lead (B,); pinv (B, n, 3)
    and mat (B, 3, n) the coordination matrix [J_others, -T] and its pseudo-inverse.
    Returns a (B, n, K+1), σ (B, K+1) and residuals (B, K).
    """
    batch, n = q0.shape
    size = order + 1
    a_out = np.zeros((batch, n, size))
    sigma_out = np.zeros((batch, size))
    residuals = np.zeros((batch, order))
    cs, u, w, p, powers, rhs, x = _workspace(n, size)
    for b in range(batch):
        _solve(
            tensor, prismatic, q0[b], taylor[b], lead[b], pinv[b], mat[b], order,
            a_out[b], sigma_out[b], residuals[b], cs, u, w, p, powers, rhs, x,
        )  # fmt: skip
    return a_out, sigma_out, residuals


@njit
def _scaled(m, k, scale, c):
    """c = the first k columns of the 3×k matrix m times ``scale``; returns ‖c‖_F."""
    frob = 0.0
    for i in range(k):
        for r in range(3):
            c[r, i] = m[r, i] * scale[i]
            frob += c[r, i] ** 2
    return np.sqrt(frob)


@njit
def _wedge(b0, b1, b2, grade, x0, x1, x2):
    """The blade b ∧ x in R³ and its grade. A blade of grade g ≤ 3 is held in three numbers by
    its Hodge dual: a vector (g = 1), the vector b with b·y = det[…, y] (g = 2: the cross product
    of its two factors), a number in b0 (g = 3: the determinant), so that its norm, the volume
    its factors span, is the length of the three numbers whatever g (grade 0: b is ignored).
    The task's three rows are what this knows; the joint count is only the number of factors."""
    if grade == 0:
        return x0, x1, x2, 1
    if grade == 1:
        return b1 * x2 - b2 * x1, b2 * x0 - b0 * x2, b0 * x1 - b1 * x0, 2
    return b0 * x0 + b1 * x1 + b2 * x2, 0.0, 0.0, grade + 1


@njit
def _certified_volume(m, k, scale):
    """‖c_1 ∧ … ∧ c_k‖ (|det| for k = 3, |c_1 × c_2| for k = 2) of the 3×k matrix m with its
    columns scaled by ``scale``, over ‖·‖_F^k: a lower bound of σ_min/σ_max up to a constant
    (σ_min ≥ vol/σ_1^(k-1), σ_1 ≤ ‖·‖_F), so a vanishing column counts as singular (see
    tracker.tracking.leading)."""
    return _volume(m, k, scale)


@njit
def _volume(m, k, scale):
    """:func:`_certified_volume`: the columns scaled twice over (‖·‖_F, then the wedge), in
    registers and not in a scratch array, the same products."""
    frob = 0.0
    for i in range(k):
        for r in range(3):
            frob += (m[r, i] * scale[i]) ** 2
    frob = np.sqrt(frob)
    b0 = b1 = b2 = 0.0
    grade = 0
    power = 1.0
    for i in range(k):
        b0, b1, b2, grade = _wedge(b0, b1, b2, grade, m[0, i] * scale[i], m[1, i] * scale[i], m[2, i] * scale[i])
        power *= frob
    return np.sqrt(b0 * b0 + b1 * b1 + b2 * b2) / max(power, 1e-300)


@njit
def certified_ratios(jac, scale):
    """|det(J D)| / ‖J D‖_F^n (n = 3; |c_1 × c_2| / ‖·‖_F² for n = 2) of B Jacobians (B, 3, n)
    with columns scaled by ``scale`` (n,): a lower bound of σ_min/σ_max (tracker.tracking.leading)."""
    batch, _, n = jac.shape
    out = np.zeros(batch)
    for b in range(batch):
        out[b] = _certified_volume(jac[b], n, scale)
    return out


@njit
def keep_or_switch(scores, current, best, share):
    """The leading joint for the next step — the one rule, for every route: ``current`` (≥ 0)
    while its score is at least ``share`` of the ``best`` one's (every first-order ratio then
    ≤ 1/share), else ``best`` (also where a score is NaN: no comparison keeps a lead)."""
    if current >= 0 and current != best and scores[current] >= share * scores[best]:
        return current
    return best


@njit
def _lead_scores(jac, tangent, scale, dead_rtol, regular_rtol, scores, c):
    """One pose's scores |det [J̃_others, -T]| (n,) into ``scores`` (0 for a scaled column shorter
    than dead_rtol·‖J̃‖_F); returns the best joint and whether its score counts (above
    regular_rtol·‖J̃‖_F^(n-1))."""
    n = jac.shape[1]
    frob = _scaled(jac, n, scale, c)
    t0, t1, t2 = tangent[0], tangent[1], tangent[2]
    for j in range(n):
        scores[j] = 0.0
        norm = np.sqrt(c[0, j] ** 2 + c[1, j] ** 2 + c[2, j] ** 2)
        if norm <= dead_rtol * frob:
            continue
        b0 = b1 = b2 = 0.0  # |det [J̃_others, -T]| = ‖c_(j+1) ∧ … ∧ c_(j+n-1) ∧ T‖ (cyclic order)
        grade = 0
        for i in range(1, n):
            o = (j + i) % n
            b0, b1, b2, grade = _wedge(b0, b1, b2, grade, c[0, o], c[1, o], c[2, o])
        b0, b1, b2, grade = _wedge(b0, b1, b2, grade, t0, t1, t2)
        scores[j] = np.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    top = 0
    for j in range(1, n):
        if scores[j] > scores[top]:
            top = j
    return top, scores[top] > regular_rtol * frob ** (n - 1)


@njit
def lead_scores(jac, tangent, scale, dead_rtol, regular_rtol):
    """For B Jacobians (B, 3, n) and unit tangents (B, 3): the score of each leading joint (B, n),
    the best joint (B,) and whether any score counts (B,) (tracker.tracking.leading)."""
    batch, _, n = jac.shape
    scores = np.zeros((batch, n))
    best = np.zeros(batch, dtype=np.int64)
    decided = np.zeros(batch, dtype=np.bool_)
    c = np.empty((3, n))
    for b in range(batch):
        best[b], decided[b] = _lead_scores(jac[b], tangent[b], scale, dead_rtol, regular_rtol, scores[b], c)
    return scores, best, decided


@njit
def left_inverse(mat, n, out):
    """M⁺ (n, 3) of the 3×n matrix M (n = 2 or 3) of full column rank into ``out``: the first n rows
    of the inverse of M completed to a 3×3 matrix [c1 c2 c3] by the wedge of its columns (n = 2:
    c3 = c1 × c2, orthogonal to them, so that those rows are the least-squares inverse
    (MᵀM)⁻¹Mᵀ; n = 3: M⁻¹). The inverse's rows are (c2 × c3, c3 × c1, c1 × c2) / det.
    Returns det (0 or not finite: M is not of full rank, ``out`` then not finite)."""
    x0, x1, x2 = mat[0, 0], mat[1, 0], mat[2, 0]
    y0, y1, y2 = mat[0, 1], mat[1, 1], mat[2, 1]
    if n == 3:
        z0, z1, z2 = mat[0, 2], mat[1, 2], mat[2, 2]
    else:  # n = 2: c1 ∧ c2 (n = 1 is no chain)
        z0, z1, z2, _ = _wedge(x0, x1, x2, 1, y0, y1, y2)
    out[0, 0], out[0, 1], out[0, 2], _ = _wedge(y0, y1, y2, 1, z0, z1, z2)
    out[1, 0], out[1, 1], out[1, 2], _ = _wedge(z0, z1, z2, 1, x0, x1, x2)
    if n == 3:
        out[2, 0], out[2, 1], out[2, 2], _ = _wedge(x0, x1, x2, 1, y0, y1, y2)
    det = x0 * out[0, 0] + x1 * out[0, 1] + x2 * out[0, 2]
    for i in range(n):
        for r in range(3):
            out[i, r] /= det
    return det


@njit
def _prepare(jac, tangent, lead, scale, dwell_rtol, mat, pinv, column_scale):
    """The coordination matrix [J_others, -T] (3, n) of one pose for leading joint ``lead`` into
    ``mat`` and, where it is regular, its pseudo-inverse (n, 3) into ``pinv`` (the inverse for
    n = 3, the least-squares one for n = 2, by the same operations). Returns (regular, Frobenius
    condition number): not regular (pinv zero, condition inf) where the certified volume in scaled
    units (``scale`` (n,) per joint) is at most ``dwell_rtol``."""
    n = jac.shape[1]
    col = 0
    for j in range(n):
        if j != lead:
            for r in range(3):
                mat[r, col] = jac[r, j]
            column_scale[col] = scale[j]
            col += 1
    for r in range(3):
        mat[r, n - 1] = -tangent[r]
    column_scale[n - 1] = 1.0
    pinv[:, :] = 0.0
    if _volume(mat, n, column_scale) <= dwell_rtol:
        return False, np.inf
    left_inverse(mat, n, pinv)
    norm_m = 0.0
    norm_p = 0.0
    for i in range(n):
        for r in range(3):
            norm_m += mat[r, i] ** 2
            norm_p += pinv[i, r] ** 2
    return True, np.sqrt(norm_m * norm_p)


@njit
def prepare_batch(jac, tangent, lead, scale, dwell_rtol):
    """Coordination matrices (B, 3, n) for the leading joints ``lead`` (B,), their inverses
    (B, n, 3) where regular (zeros and regular = False elsewhere: the caller finishes those by
    SVD) and the Frobenius condition numbers (B,) (:func:`_prepare`)."""
    batch, _, n = jac.shape
    mats = np.zeros((batch, 3, n))
    pinv = np.zeros((batch, n, 3))
    regular = np.zeros(batch, dtype=np.bool_)
    condition = np.full(batch, np.inf)
    column_scale = np.ones(n)
    for b in range(batch):
        regular[b], condition[b] = _prepare(
            jac[b], tangent[b], lead[b], scale, dwell_rtol, mats[b], pinv[b], column_scale
        )
    return mats, pinv, regular, condition


@njit
def taylor_coefficients(derivatives, order, unit_tangent):
    """ρ_k = R^(k)/k! (order+1, 3) from derivatives (rows 0..order at least); with
    ``unit_tangent`` row 1 is normalized (arc-length derivatives, against rounding)."""
    out = np.empty((order + 1, 3))
    factorial = 1.0
    for k in range(order + 1):
        if k > 0:
            factorial *= k
        for r in range(3):
            out[k, r] = derivatives[k, r] / factorial
    if unit_tangent and order >= 1:
        norm = np.sqrt(out[1, 0] ** 2 + out[1, 1] ** 2 + out[1, 2] ** 2)
        for r in range(3):
            out[1, r] /= norm
    return out


SOLVED, RANK_UNCERTAIN, LEAD_UNDECIDED, DWELL, UNMATCHED = 0, 1, 2, 3, 4  # solve_pose's status (UNMATCHED:
# speed_ratios_pose's, a solve whose equations do not hold)
RESIDUAL_RTOL = 1e-9  # a coordination equation holds when its residual is below this (relative)


@njit
def equations_hold(a, sigma, residuals, fact, order):
    """Whether the coordination equations of orders 1..order all hold (SpeedRatios.matched_order
    == order), from the normalized coefficients a (n, > order), σ and residuals (≥ order) and
    ``fact`` = [0!, 1!, …]: every residual at most RESIDUAL_RTOL·max(1, |ratios|, |rates|), in the
    same operations as the general route's test. With as many joints as the task has rows they
    hold wherever the solve is regular; with fewer (a 2-joint chain: 3 equations in 2 unknowns)
    they hold only where the path stays on the surface the chain reaches (a planar chain: its
    plane), and a path leaving it is the general route's to refuse (PathNotTrackableError)."""
    n = a.shape[0]
    scale = 1.0
    for i in range(1, order + 1):
        f = fact[i]
        for j in range(n):
            scale = max(scale, abs(a[j, i] * f))
        scale = max(scale, abs(sigma[i] * f))
    limit = RESIDUAL_RTOL * scale
    for i in range(order):  # noqa: SIM110 (a loop: compiled)
        if residuals[i] * fact[i + 1] > limit:
            return False
    return True


@njit
def solve_pose(tensor, prismatic, scale, q0, taylor, fixed, current, switch_share, order, rtols):
    """The whole solve of one pose in one call, for the regular case: the Jacobian, its rank
    certificate, the leading joint, the coordination matrix and the order-by-order solve.

    ``taylor`` (K+1, 3) are the path coefficients (row 1 the tangent, of any length);
    ``fixed`` ≥ 0 is the leading joint to use, else it is chosen from the scores: the
    ``current`` one (≥ 0) while its score is at least ``switch_share`` of the best's, else the
    best (tracker.tracking.leading.keep_or_switch). ``rtols`` = (singular, dead column, regular score,
    dwell) tolerances of tracker.tracking.leading / tracker.tracking.coordination.

    Returns (status, jac (3, n), certified ratio, unit tangent (3,), lead,
    a (n, K+1), σ (K+1,), residuals (K,), condition). status is SOLVED, or the first test that failed and leaves the
    rest to the general route: RANK_UNCERTAIN (the certificate does not prove full rank),
    LEAD_UNDECIDED (no score counts), DWELL (the leading joint's matrix is not regular).
    """
    n = q0.shape[0]
    size = order + 1
    jac = np.zeros((3, n))
    scores = np.zeros(n)
    a = np.zeros((n, size))
    sigma = np.zeros(size)
    residuals = np.zeros(order)
    u = np.zeros((n, 3))
    _jacobian(tensor, prismatic, q0, jac, u, np.zeros((n, 3)))
    certified = _certified_volume(jac, n, scale)
    norm = np.sqrt(taylor[1, 0] ** 2 + taylor[1, 1] ** 2 + taylor[1, 2] ** 2)
    tangent = taylor[1] / norm
    lead = fixed
    if certified <= rtols[0]:
        return RANK_UNCERTAIN, jac, certified, tangent, lead, a, sigma, residuals, np.inf
    best, decided = _lead_scores(jac, tangent, scale, rtols[1], rtols[2], scores, np.empty((3, n)))
    if lead < 0:
        if not decided:
            return LEAD_UNDECIDED, jac, certified, tangent, lead, a, sigma, residuals, np.inf
        lead = keep_or_switch(scores, current, best, switch_share)
    mat = np.zeros((3, n))
    pinv = np.zeros((n, 3))
    regular, condition = _prepare(jac, taylor[1], lead, scale, rtols[3], mat, pinv, np.ones(n))
    if not regular:
        return DWELL, jac, certified, tangent, lead, a, sigma, residuals, np.inf
    cs, u, w, p, powers, rhs, x = _workspace(n, size)
    _solve(tensor, prismatic, q0, taylor, lead, pinv, mat, order, a, sigma, residuals, cs, u, w, p, powers, rhs, x)
    return SOLVED, jac, certified, tangent, lead, a, sigma, residuals, condition


@njit
def speed_ratios_pose(tensor, prismatic, scale, q0, derivatives, point, fixed, order, tols, fact):
    """:func:`tracker.tracking.coordination.speed_ratios` after its checks, closest point and derivatives, in
    one call: the distance |R(s) − P|, the Taylor coefficients (unit tangent), :func:`solve_pose`
    (``tols`` = singular, dead column, regular score, dwell tolerances and the switch share) and the
    scaling by ``fact`` = [0!, …, order!] of what SpeedRatios holds. Returns (status, distance,
    certified ratio, lead, condition, out): ``out`` (n + 2, order) holds the ratios (rows 0..n-1),
    the arc-length rates (row n) and the residuals (row n+1); anything but SOLVED is left to the
    general route (UNMATCHED: a solve whose equations do not hold, :func:`equations_hold`)."""
    gap = 0.0
    for r in range(3):
        gap += (derivatives[0, r] - point[r]) ** 2
    taylor = taylor_coefficients(derivatives, order, True)
    status, _jac, certified, _tangent, lead, a, sigma, residuals, condition = solve_pose(
        tensor, prismatic, scale, q0, taylor, fixed, -1, tols[4], order, (tols[0], tols[1], tols[2], tols[3])
    )
    if status == SOLVED and not equations_hold(a, sigma, residuals, fact, order):
        status = UNMATCHED
    n = q0.shape[0]
    out = np.empty((n + 2, order))  # one array out (each array returned costs a boxing)
    for i in range(order):
        f = fact[i + 1]
        for j in range(n):
            out[j, i] = a[j, i + 1] * f
        out[n, i] = sigma[i + 1] * f
        out[n + 1, i] = residuals[i] * f
    return status, np.sqrt(gap), certified, lead, condition, out
