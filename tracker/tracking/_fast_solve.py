"""The order-by-order solve of :func:`tracker.tracking._solve_kernels._solve` with the partial products that
cannot matter left out: the same numbers, bit for bit, at a third of the multiply-adds.

The jet of P is C · (u_0 ⊗ u_1 ⊗ … ⊗ u_{n-1}) with each joint's basis series u_j = (1, cos q_j,
sin q_j) (a prismatic joint's (1, q_j, 0)). Of the 3^n partial products the multilinear form C of
a real chain reads few (the paper's 3R: 15 of its 81 entries are not zero, 15 of its 27
columns), and many of the rest are copies: the first basis series is the constant 1, a
prismatic joint's third is 0. So, once per chain (:func:`product_plan`), each partial product
is classed as not needed (C never reads it, or it is the zero series), a copy (one factor is the
constant 1: x · 1 = x exactly) or a full Cauchy product, and the contraction with C reads only
C's non-zero entries.

Why this is the same to the last bit: every sum of :func:`tracker.kinematics._kernels._products` starts at
+0.0 and adds its terms in order; a term left out here is an exact zero (a factor of 0, or C's
entry 0) of a finite product, and adding ±0 to a partial sum that is never −0 (it starts at +0,
and in round-to-nearest x + y is −0 only for x = y = −0) leaves it as it is. A copy differs at
most in the sign of a zero, which only ever meets products and sums again (the same argument).
What it needs is finite products: where a series grows past :func:`_limit` (an order that
overflows), the solve is made again by :func:`tracker.tracking._solve_kernels._solve` itself.

After each order's solve both complete the coefficient by the terms its new a_m enters
(:func:`tracker.kinematics._kernels._complete`, O(3^n) rather than the O(3^n m) of making it
again): here only on w_1's needed products, a copy adding the one term that is not an exact zero.
"""

from __future__ import annotations

import numba
import numpy as np

from ..compiling.jit import njit
from ..kinematics._kernels import _jacobian, basis_change, complete_basis
from ._solve_kernels import (
    DWELL,
    LEAD_UNDECIDED,
    RANK_UNCERTAIN,
    SOLVED,
    UNMATCHED,
    _certified_volume,
    _lead_scores,
    _prepare,
    _solve,
    equations_hold,
    keep_or_switch,
)
from ._solve_kernels import taylor_coefficients as _taylor_coefficients

SKIP, FULL, COPY_W, COPY_U = 0, 1, 2, 3  # how a partial product is made (product_plan)
_ZERO, _ONE, _GENERAL = 0, 1, 2  # what a series is
_inline = numba.njit(inline="always", fastmath=False)


@njit
def product_plan(tensor, prismatic, n):
    """How each partial product w[j][e] (e = 3x + y: w[j-1][x] times u_j[y]) is made: ``mode``
    (n, 3^n) SKIP, FULL (the Cauchy product), COPY_W (u_j[y] is the constant 1: w[j-1][x]) or
    COPY_U (w[j-1][x] is the constant 1: u_j[y]); and for each row r of C the columns it reads,
    ``terms`` (3, 3^n), ``counts`` (3,): C[r, x] not zero and w[n-1][x] not the zero series; and
    the chain's :func:`_limit`."""
    width = 3**n
    kind = np.zeros((n, width), dtype=np.int64)  # _ZERO, _ONE or _GENERAL of each w[j][e]
    basis = np.zeros((n, 3), dtype=np.int64)
    for j in range(n):
        basis[j, 0] = _ONE
        basis[j, 1] = _GENERAL
        basis[j, 2] = _ZERO if prismatic[j] else _GENERAL
    mode = np.zeros((n, width), dtype=np.int64)
    for b in range(3):
        kind[0, b] = basis[0, b]
    size = 3
    for j in range(1, n):
        for x in range(size):
            for y in range(3):
                e = 3 * x + y
                kx, ky = kind[j - 1, x], basis[j, y]
                if kx == _ZERO or ky == _ZERO:
                    kind[j, e] = _ZERO
                elif kx == _ONE and ky == _ONE:
                    kind[j, e] = _ONE
                    mode[j, e] = COPY_W
                elif ky == _ONE:
                    kind[j, e] = _GENERAL
                    mode[j, e] = COPY_W
                elif kx == _ONE:
                    kind[j, e] = _GENERAL
                    mode[j, e] = COPY_U
                else:
                    kind[j, e] = _GENERAL
                    mode[j, e] = FULL
        size *= 3
    terms = np.zeros((3, width), dtype=np.int64)
    counts = np.zeros(3, dtype=np.int64)
    needed = np.zeros((n, width), dtype=np.bool_)
    for x in range(size):
        if kind[n - 1, x] == _ZERO:
            continue
        for r in range(3):
            if tensor[r, x] != 0.0:
                terms[r, counts[r]] = x
                counts[r] += 1
                needed[n - 1, x] = True
    for j in range(n - 1, 0, -1):  # what the needed products read, level by level
        for e in range(3 ** (j + 1)):
            if not needed[j, e]:
                mode[j, e] = SKIP
            elif mode[j, e] == FULL or mode[j, e] == COPY_W:
                needed[j - 1, e // 3] = True
    for b in range(3):
        mode[0, b] = COPY_U  # w[0] = u_0, copied as _products copies it
    return mode, terms, counts, _limit(n)


@njit
def _limit(n):
    """The largest |u| for which no partial product or sum of an order ≤ MAX_ORDER (40) can overflow."""
    return 10.0 ** (250.0 / max(n, 1))


@_inline
def _products(tensor, u, w, p, m, n, mode, terms, counts):
    """tracker.kinematics._kernels._products at coefficient m, by the plan (module docstring)."""
    for b in range(3):
        w[0, b, m] = u[0, b, m]
    size = 3
    for j in range(1, n):
        for x in range(size):
            for y in range(3):
                e = x * 3 + y
                how = mode[j, e]
                if how == SKIP:
                    continue
                if how == FULL:
                    acc = 0.0
                    for i in range(m + 1):
                        acc += w[j - 1, x, i] * u[j, y, m - i]
                    w[j, e, m] = acc
                elif how == COPY_W:
                    w[j, e, m] = w[j - 1, x, m]
                else:
                    w[j, e, m] = u[j, y, m]
        size *= 3
    for r in range(3):
        acc = 0.0
        for k in range(counts[r]):
            x = terms[r, k]
            acc += tensor[r, x] * w[n - 1, x, m]
        p[r, m] = acc


@_inline
def _coefficient(tensor, prismatic, a, cs, u, w, p, m, n, mode, terms, counts, limit):
    """tracker.kinematics._kernels._coefficient by the plan; False where a basis coefficient is past
    ``limit`` or not finite (the caller then solves by tracker.tracking._solve_kernels._solve)."""
    fine = True
    for j in range(n):
        acc_sin = 0.0
        acc_cos = 0.0
        for k in range(1, m + 1):
            ka = k * a[j, k]
            acc_sin += ka * cs[j, m - k, 0]
            acc_cos += ka * cs[j, m - k, 1]
        cs[j, m, 1] = acc_sin / m  # m s_m = Σ k a_k c_{m-k}
        cs[j, m, 0] = -acc_cos / m  # m c_m = -Σ k a_k s_{m-k}
        u[j, 0, m] = 0.0
        if prismatic[j]:
            u[j, 1, m] = a[j, m]
            u[j, 2, m] = 0.0
        else:
            u[j, 1, m] = cs[j, m, 0]
            u[j, 2, m] = cs[j, m, 1]
        if not (abs(u[j, 1, m]) <= limit and abs(u[j, 2, m]) <= limit):
            fine = False
    _products(tensor, u, w, p, m, n, mode, terms, counts)
    return fine


@_inline
def _start(tensor, prismatic, q0, basis, a, cs, u, w, p, n, size, mode, terms, counts, limit):
    """Coefficient 0 from the joints' bases ``basis`` (n, 3) at q0 (u[:, :, 0], as
    tracker.kinematics._kernels._jacobian leaves them: cos and sin are not worked out again), and
    a's coefficients 1 … size - 1 zeroed. Only a must start at zero: cs[:, m] and u[:, :, m] are
    written at order m before they are read."""
    fine = True
    for j in range(n):
        a[j, 0] = q0[j]
        for m in range(1, size):
            a[j, m] = 0.0
        for y in range(3):
            u[j, y, 0] = basis[j, y]
        if prismatic[j]:  # a prismatic joint's cos/sin series are never read
            cs[j, 0, 0], cs[j, 0, 1] = 1.0, 0.0
        else:
            cs[j, 0, 0], cs[j, 0, 1] = basis[j, 1], basis[j, 2]
        if not (abs(u[j, 1, 0]) <= limit and abs(u[j, 2, 0]) <= limit):
            fine = False
    _products(tensor, u, w, p, 0, n, mode, terms, counts)
    return fine


@njit
def solve(
    tensor, prismatic, q0, taylor, lead, pinv, mat, order, a, sigma, residuals, cs, u, w, p, powers, rhs, x, basis, plan
):
    """tracker.tracking._solve_kernels._solve with the products of ``plan`` (:func:`product_plan` of this
    chain) and the joints' bases at q0 ``basis`` (n, 3: the ``u`` that
    tracker.kinematics._kernels._jacobian fills): the same a, σ and residuals, bit for bit; made by
    tracker.tracking._solve_kernels._solve itself where a series grows past :func:`_limit`."""
    mode, terms, counts, limit = plan
    n = q0.shape[0]
    size = order + 1
    fine = _start(tensor, prismatic, q0, basis, a, cs, u, w, p, n, size, mode, terms, counts, limit)
    powers[:, :] = 0.0
    sigma[:] = 0.0
    a[lead, 1] = 1.0
    for m in range(1, size):
        fine &= _coefficient(tensor, prismatic, a, cs, u, w, p, m, n, mode, terms, counts, limit)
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
        # the coefficient completed by the terms a[:, m] enters (tracker.kinematics._kernels._complete), by the
        # plan: w_1's products that are not needed left out, its copies copied. Written out, not an inline
        # helper: numba's inlining copies a helper's ten array arguments at every call, 20 atomic reference
        # counts per order that no pass removed (0.35 µs of an order-9 solve, measured)
        if n > 3:  # a longer chain's coefficient is made again whole
            fine &= _coefficient(tensor, prismatic, a, cs, u, w, p, m, n, mode, terms, counts, limit)
            continue
        if n == 3:
            for x0 in range(3):
                dx = basis_change(prismatic, a, cs, 0, x0, m, lead)
                for y in range(3):
                    e = 3 * x0 + y
                    how = mode[1, e]
                    if how == FULL:
                        w[1, e, m] += w[0, x0, 0] * basis_change(prismatic, a, cs, 1, y, m, lead) + dx * u[1, y, 0]
                    elif how == COPY_W:
                        w[1, e, m] += dx
                    elif how == COPY_U:
                        w[1, e, m] += basis_change(prismatic, a, cs, 1, y, m, lead)
        complete_basis(prismatic, a, cs, u, w, m, n, lead)
        for j in range(n):
            if not (abs(u[j, 1, m]) <= limit and abs(u[j, 2, m]) <= limit):
                fine = False
    if not fine:  # a product may have overflowed where _products would have made a NaN: its own route
        _solve(tensor, prismatic, q0, taylor, lead, pinv, mat, order, a, sigma, residuals, cs, u, w, p, powers, rhs, x)


@njit
def solve_pose(tensor, prismatic, scale, q0, taylor, fixed, current, switch_share, order, rtols, plan):
    """tracker.tracking._solve_kernels.solve_pose (the same operations and returns) with :func:`solve`, its
    scratch arrays in one allocation each kind."""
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
    cs, ub, w, p = np.zeros((n, size, 2)), np.zeros((n, 3, size)), np.zeros((n, 3**n, size)), np.zeros((3, size))
    powers, rhs, x = np.zeros((size, size)), np.zeros(3), np.zeros(n)
    solve(
        tensor, prismatic, q0, taylor, lead, pinv, mat, order, a, sigma, residuals, cs, ub, w, p, powers, rhs, x, u,
        plan,
    )  # fmt: skip
    return SOLVED, jac, certified, tangent, lead, a, sigma, residuals, condition


@njit
def speed_ratios_pose(tensor, prismatic, scale, q0, derivatives, point, fixed, order, tols, fact, plan, out):
    """tracker.tracking._solve_kernels.speed_ratios_pose (the same operations) with :func:`solve_pose`,
    its ``out`` (n + 2, order) the caller's: returns (status, distance, certified ratio, lead,
    condition). A returned array costs its boxing into a numpy array (~0.6 µs), more than the
    caller's np.empty."""
    gap = 0.0
    for r in range(3):
        gap += (derivatives[0, r] - point[r]) ** 2
    taylor = _taylor_coefficients(derivatives, order, True)
    status, _jac, certified, _tangent, lead, a, sigma, residuals, condition = solve_pose(
        tensor, prismatic, scale, q0, taylor, fixed, -1, tols[4], order, (tols[0], tols[1], tols[2], tols[3]), plan
    )
    if status == SOLVED and not equations_hold(a, sigma, residuals, fact, order):
        status = UNMATCHED
    n = q0.shape[0]
    for i in range(order):
        f = fact[i + 1]
        for j in range(n):
            out[j, i] = a[j, i + 1] * f
        out[n, i] = sigma[i + 1] * f
        out[n + 1, i] = residuals[i] * f
    return status, np.sqrt(gap), certified, lead, condition
