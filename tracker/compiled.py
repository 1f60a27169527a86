"""Compiled kernels (numba) for the hot path: the Taylor jet of P along a joint series and the
order-by-order speed-ratio solve, for one pose or a batch.

They are the one implementation of these recurrences: loops, because numpy's per-call
overhead dominates for 3-joint chains (a few hundred numbers per order). The tests compare
them with independent routes — Pinocchio's forward kinematics, Jacobian and Hessian, finite
differences, the Cauchy integral of the closed-form kinematics, the paper's closed forms — and
with themselves run as plain Python (NUMBA_DISABLE_JIT=1). Linear algebra (the SVDs of
singular poses) stays in numpy, batched, outside the kernels.

The jet of P costs O(p) per coefficient for each of the 3^n partial products (a Cauchy
product), so O(3^n p²) for a whole series of order p.

Layout per pose: a (n, K+1) joint coefficients; cs (n, K+1, 2) cos/sin series; u (n, 3, K+1)
basis series; w (n, 3**n, K+1) partial products, w[j] using its first 3**(j+1) rows; p (3, K+1).
"""

from __future__ import annotations

import os

import numba
import numpy as np


def cold_cache() -> bool:
    """True when numba has not cached the kernels yet (a fresh install: the first call compiles
    them, 10-15 s on a 2-core machine); False once cached, or when they run as plain Python."""
    kernels = (prepare_batch, solve_batch, jacobian_batch, position_batch)  # what every command runs
    try:
        return any(not os.path.exists(k._cache._cache_file._index_path) for k in kernels)
    except AttributeError:  # NUMBA_DISABLE_JIT, or a numba without this cache layout: nothing to say
        return False


def _njit(fn):
    """Compiled with numba (cached on disk); run as plain Python under NUMBA_DISABLE_JIT=1, for
    debugging: the same code either way."""
    return numba.njit(cache=True, fastmath=False)(fn)


@_njit
def _products(tensor, u, w, p, m, n):
    """w[j][m] = Σ_i w[j-1][i] ⊗ u_j[m-i], then P_m = C · w[n-1][m]."""
    for b in range(3):
        w[0, b, m] = u[0, b, m]
    size = 3
    for j in range(1, n):
        for x in range(size):
            for y in range(3):
                acc = 0.0
                for i in range(m + 1):
                    acc += w[j - 1, x, i] * u[j, y, m - i]
                w[j, x * 3 + y, m] = acc
        size *= 3
    for r in range(3):
        acc = 0.0
        for x in range(size):
            acc += tensor[r, x] * w[n - 1, x, m]
        p[r, m] = acc


@_njit
def _coefficient(tensor, prismatic, a, cs, u, w, p, m, n):
    """Coefficient m ≥ 1 of every series from a[:, :m+1]: (cos, sin) by m c_m = -Σ k a_k s_{m-k},
    m s_m = Σ k a_k c_{m-k}, then the partial products."""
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
    _products(tensor, u, w, p, m, n)


@_njit
def _start(tensor, prismatic, q0, a, cs, u, w, p, n):
    a[:, :] = 0.0
    cs[:, :, :] = 0.0
    u[:, :, :] = 0.0
    for j in range(n):
        a[j, 0] = q0[j]
        cs[j, 0, 0] = np.cos(q0[j])
        cs[j, 0, 1] = np.sin(q0[j])
        u[j, 0, 0] = 1.0
        u[j, 1, 0] = q0[j] if prismatic[j] else cs[j, 0, 0]
        u[j, 2, 0] = 0.0 if prismatic[j] else cs[j, 0, 1]
    _products(tensor, u, w, p, 0, n)


@_njit
def position_series(tensor, prismatic, series):
    """Normalized jets of P, (B, 3, K+1), along joint series (B, n, K+1)."""
    batch, n, size = series.shape
    out = np.zeros((batch, 3, size))
    cs = np.zeros((n, size, 2))
    u = np.zeros((n, 3, size))
    w = np.zeros((n, 3**n, size))
    for b in range(batch):
        a = series[b].copy()
        _start(tensor, prismatic, a[:, 0], np.zeros((n, size)), cs, u, w, out[b], n)
        for m in range(1, size):
            _coefficient(tensor, prismatic, a, cs, u, w, out[b], m, n)
    return out


@_njit
def solve_batch(tensor, prismatic, q0, taylor, lead, pinv, mat, order):
    """The order-by-order solve (ratios.solve_coefficients) for B poses: at each order the known
    part of P_m (with a_m = 0), the right-hand side R̃_m − P̃_m, x = M⁺ rhs, then coefficient m again.

    q0 (B, n); taylor (B, K+1, 3) path coefficients ρ_k = R^(k)/k!; lead (B,); pinv (B, n, 3)
    and mat (B, 3, n) the coordination matrix [J_others, -T] and its pseudo-inverse.
    Returns a (B, n, K+1), σ (B, K+1) and residuals (B, K).
    """
    batch, n = q0.shape
    size = order + 1
    a_out = np.zeros((batch, n, size))
    sigma_out = np.zeros((batch, size))
    residuals = np.zeros((batch, order))
    cs = np.zeros((n, size, 2))
    u = np.zeros((n, 3, size))
    w = np.zeros((n, 3**n, size))
    p = np.zeros((3, size))
    powers = np.zeros((size, size))
    rhs = np.zeros(3)
    x = np.zeros(n)
    for b in range(batch):
        a = a_out[b]
        sigma = sigma_out[b]
        _start(tensor, prismatic, q0[b], a, cs, u, w, p, n)
        powers[:, :] = 0.0
        a[lead[b], 1] = 1.0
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
                    acc += taylor[b, j, r] * powers[j, m]
                rhs[r] = acc - p[r, m]
            for i in range(n):
                acc = 0.0
                for r in range(3):
                    acc += pinv[b, i, r] * rhs[r]
                x[i] = acc
            res = 0.0
            for r in range(3):
                acc = -rhs[r]
                for i in range(n):
                    acc += mat[b, r, i] * x[i]
                res += acc * acc
            residuals[b, m - 1] = np.sqrt(res)
            col = 0
            for j in range(n):
                if j != lead[b]:
                    a[j, m] = x[col]
                    col += 1
            sigma[m] = x[n - 1]
            powers[1, m] = x[n - 1]
            _coefficient(tensor, prismatic, a, cs, u, w, p, m, n)  # again, with the true a_m
    return a_out, sigma_out, residuals


@_njit
def jacobian_batch(tensor, prismatic, q):
    """∂P/∂q (B, 3, n) at poses q (B, n): the multilinear form with joint j's basis replaced by
    its derivative in column j."""
    batch, n = q.shape
    out = np.zeros((batch, 3, n))
    u = np.zeros((n, 3))
    du = np.zeros((n, 3))
    for b in range(batch):
        for j in range(n):
            c, s = np.cos(q[b, j]), np.sin(q[b, j])
            u[j, 0] = 1.0
            if prismatic[j]:
                u[j, 1], u[j, 2], du[j, 1], du[j, 2] = q[b, j], 0.0, 1.0, 0.0
            else:
                u[j, 1], u[j, 2], du[j, 1], du[j, 2] = c, s, -s, c
        for col in range(n):
            for x in range(3**n):
                prod = 1.0
                rem = x
                for j in range(n - 1, -1, -1):  # digits of x, joint 0 most significant
                    digit = rem % 3
                    rem //= 3
                    prod *= du[j, digit] if j == col else u[j, digit]
                for r in range(3):
                    out[b, r, col] += tensor[r, x] * prod
    return out


@_njit
def _certified_volume(m, k, scale):
    """|det| (k = 3) or |c_1 × c_2| (k = 2) of the 3×k matrix m with its columns scaled by
    ``scale``, over ‖·‖_F^k: a lower bound of σ_min/σ_max up to a constant (σ_min ≥ |det|/σ_1^(k-1),
    σ_1 ≤ ‖·‖_F), so a vanishing column counts as singular (see tracker.leading)."""
    c = np.empty((3, k))
    frob = 0.0
    for i in range(k):
        for r in range(3):
            c[r, i] = m[r, i] * scale[i]
            frob += c[r, i] ** 2
    frob = np.sqrt(frob)
    x = c[1, 0] * c[2, 1] - c[2, 0] * c[1, 1]
    y = c[2, 0] * c[0, 1] - c[0, 0] * c[2, 1]
    z = c[0, 0] * c[1, 1] - c[1, 0] * c[0, 1]
    if k == 2:
        return np.sqrt(x * x + y * y + z * z) / max(frob * frob, 1e-300)
    return abs(x * c[0, 2] + y * c[1, 2] + z * c[2, 2]) / max(frob * frob * frob, 1e-300)


@_njit
def certified_ratios(jac, scale):
    """|det(J D)| / ‖J D‖_F^n (n = 3; |c_1 × c_2| / ‖·‖_F² for n = 2) of B Jacobians (B, 3, n)
    with columns scaled by ``scale`` (n,): a lower bound of σ_min/σ_max (tracker.leading)."""
    batch, _, n = jac.shape
    out = np.zeros(batch)
    for b in range(batch):
        out[b] = _certified_volume(jac[b], n, scale)
    return out


@_njit
def lead_scores(jac, tangent, scale, dead_rtol, regular_rtol):
    """For B Jacobians (B, 3, n) and unit tangents (B, 3): the score |det [J̃_others, -T]| of each
    leading joint (B, n), 0 for a scaled column shorter than dead_rtol·‖J̃‖_F; the best joint (B,);
    and whether any score counts (above regular_rtol·‖J̃‖_F^(n-1)) (B,) (tracker.leading)."""
    batch, _, n = jac.shape
    scores = np.zeros((batch, n))
    best = np.zeros(batch, dtype=np.int64)
    decided = np.zeros(batch, dtype=np.bool_)
    c = np.empty((3, n))
    for b in range(batch):
        frob = 0.0
        for j in range(n):
            for r in range(3):
                c[r, j] = jac[b, r, j] * scale[j]
                frob += c[r, j] ** 2
        frob = np.sqrt(frob)
        t0, t1, t2 = tangent[b, 0], tangent[b, 1], tangent[b, 2]
        for j in range(n):
            norm = np.sqrt(c[0, j] ** 2 + c[1, j] ** 2 + c[2, j] ** 2)
            if norm <= dead_rtol * frob:
                continue
            if n == 3:
                i, k = (j + 1) % 3, (j + 2) % 3
                x = c[1, i] * c[2, k] - c[2, i] * c[1, k]
                y = c[2, i] * c[0, k] - c[0, i] * c[2, k]
                z = c[0, i] * c[1, k] - c[1, i] * c[0, k]
                scores[b, j] = abs(x * t0 + y * t1 + z * t2)
            else:
                o = 1 - j
                x = c[1, o] * t2 - c[2, o] * t1
                y = c[2, o] * t0 - c[0, o] * t2
                z = c[0, o] * t1 - c[1, o] * t0
                scores[b, j] = np.sqrt(x * x + y * y + z * z)
        top = 0
        for j in range(1, n):
            if scores[b, j] > scores[b, top]:
                top = j
        best[b] = top
        decided[b] = scores[b, top] > regular_rtol * frob ** (n - 1)
    return scores, best, decided


@_njit
def _fill_coordination(jac, tangent, lead, out):
    n = jac.shape[1]
    col = 0
    for j in range(n):
        if j != lead:
            for r in range(3):
                out[r, col] = jac[r, j]
            col += 1
    for r in range(3):
        out[r, n - 1] = -tangent[r]


@_njit
def prepare_batch(jac, tangent, lead, scale, dwell_rtol):
    """Coordination matrices [J_others, -T] (B, 3, n) for the leading joints ``lead`` (B,), their
    inverses (B, n, 3) where regular (adjugate for n = 3, normal equations for n = 2; zeros and
    regular = False where the certified volume in scaled units, ``scale`` (n,) per joint, is at
    most ``dwell_rtol``: the caller finishes those by SVD) and the Frobenius condition numbers."""
    batch, _, n = jac.shape
    mats = np.zeros((batch, 3, n))
    pinv = np.zeros((batch, n, 3))
    regular = np.zeros(batch, dtype=np.bool_)
    condition = np.full(batch, np.inf)
    column_scale = np.ones(n)
    for b in range(batch):
        _fill_coordination(jac[b], tangent[b], lead[b], mats[b])
        col = 0
        for j in range(n):
            if j != lead[b]:
                column_scale[col] = scale[j]
                col += 1
        column_scale[n - 1] = 1.0
        mb = mats[b]
        if _certified_volume(mb, n, column_scale) <= dwell_rtol:
            continue
        regular[b] = True
        if n == 3:
            # rows of the inverse: (c2 × c3, c3 × c1, c1 × c2) / det
            for row, (i1, i2) in enumerate(((1, 2), (2, 0), (0, 1))):
                pinv[b, row, 0] = mb[1, i1] * mb[2, i2] - mb[2, i1] * mb[1, i2]
                pinv[b, row, 1] = mb[2, i1] * mb[0, i2] - mb[0, i1] * mb[2, i2]
                pinv[b, row, 2] = mb[0, i1] * mb[1, i2] - mb[1, i1] * mb[0, i2]
            det = mb[0, 0] * pinv[b, 0, 0] + mb[1, 0] * pinv[b, 0, 1] + mb[2, 0] * pinv[b, 0, 2]
            for i in range(3):
                for r in range(3):
                    pinv[b, i, r] /= det
        else:
            g00 = mb[0, 0] ** 2 + mb[1, 0] ** 2 + mb[2, 0] ** 2
            g11 = mb[0, 1] ** 2 + mb[1, 1] ** 2 + mb[2, 1] ** 2
            g01 = mb[0, 0] * mb[0, 1] + mb[1, 0] * mb[1, 1] + mb[2, 0] * mb[2, 1]
            det = g00 * g11 - g01 * g01
            for r in range(3):
                pinv[b, 0, r] = (g11 * mb[r, 0] - g01 * mb[r, 1]) / det
                pinv[b, 1, r] = (g00 * mb[r, 1] - g01 * mb[r, 0]) / det
        norm_m = 0.0
        norm_p = 0.0
        for i in range(n):
            for r in range(3):
                norm_m += mb[r, i] ** 2
                norm_p += pinv[b, i, r] ** 2
        condition[b] = np.sqrt(norm_m * norm_p)
    return mats, pinv, regular, condition


@_njit
def position_batch(tensor, prismatic, q):
    """P (B, 3) at poses q (B, n): the multilinear form contracted with each joint's basis."""
    batch, n = q.shape
    out = np.zeros((batch, 3))
    u = np.zeros((n, 3))
    for b in range(batch):
        for j in range(n):
            u[j, 0] = 1.0
            u[j, 1] = q[b, j] if prismatic[j] else np.cos(q[b, j])
            u[j, 2] = 0.0 if prismatic[j] else np.sin(q[b, j])
        for x in range(3**n):
            prod = 1.0
            rem = x
            for j in range(n - 1, -1, -1):
                prod *= u[j, rem % 3]
                rem //= 3
            for r in range(3):
                out[b, r] += tensor[r, x] * prod
    return out
