"""Compiled kernels (numba) of the forward kinematics: P, its Jacobian and its Taylor jet along a
joint series, from the multilinear form of :mod:`tracker.kinematics.forward.forward`.

They are the one implementation of these recurrences: loops, because numpy's per-call overhead
dominates for 3-joint chains (a few hundred numbers per order). The tests compare them with
independent routes — Pinocchio's forward kinematics, Jacobian and Hessian, finite differences,
the Cauchy integral of the closed-form kinematics — and with themselves run as plain Python
(NUMBA_DISABLE_JIT=1).

The jet of P costs O(p) per coefficient for each of the 3^n partial products (a Cauchy
product), so O(3^n p²) for a whole series of order p.

Layout per pose: a (n, K+1) joint coefficients; cs (n, K+1, 2) cos/sin series; u (n, 3, K+1)
basis series; w (n, 3**n, K+1) partial products, w[j] using its first 3**(j+1) rows; p (3, K+1).
"""

from __future__ import annotations

import numpy as np

from ..compiling.jit import njit


@njit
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


@njit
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


@njit
def basis_change(prismatic, a, cs, j, y, m, lead):
    """What coefficient m of joint j's basis series u_j[y] gains when a_{j,m} goes from 0 to
    a[j, m] (the leading joint's coefficient is not solved: no change). It is the term k = m of
    the recurrences: δs_m = a_m c_0, δc_m = −a_m s_0; a prismatic joint's δu_1 = a_m, δu_2 = 0;
    u_j[0] is the constant 1."""
    if y == 0 or j == lead:
        return 0.0
    delta = a[j, m]
    if prismatic[j]:
        return delta if y == 1 else 0.0
    return -(delta * cs[j, 0, 1]) if y == 1 else delta * cs[j, 0, 0]


@njit
def _complete(tensor, prismatic, a, cs, u, w, p, m, n, lead):
    """Coefficient m ≥ 1 of the series that later coefficients read, once a[:, m] is solved,
    from :func:`_coefficient`'s with a_{j,m} = 0 for every joint j but ``lead``: the terms that
    a_{j,m} enters, added. In the cos/sin recurrences that is the term k = m
    (:func:`basis_change`); in a partial product w_j[m] = Σ_i w_{j-1}[i] u_j[m-i], the terms
    i = 0 and i = m: δw_j = w_{j-1}[0] δu_j + δw_{j-1} u_j[0]. O(3^n) in place of
    _coefficient's O(3^n m).

    Only w_0 … w_{n-2} are completed: w_{n-1}[m] and P_m = C · w_{n-1}[m] are read at order m
    only, before the solve. Written out for a chain's 2 or 3 joints (δw_0 = δu_0, then δw_1
    from it); a longer chain has its coefficient made again whole by _coefficient."""
    if n > 3:
        _coefficient(tensor, prismatic, a, cs, u, w, p, m, n)
        return
    if n == 3:
        for x in range(3):
            dx = basis_change(prismatic, a, cs, 0, x, m, lead)
            for y in range(3):
                dy = basis_change(prismatic, a, cs, 1, y, m, lead)
                w[1, 3 * x + y, m] += w[0, x, 0] * dy + dx * u[1, y, 0]
    complete_basis(prismatic, a, cs, u, w, m, n, lead)


@njit
def complete_basis(prismatic, a, cs, u, w, m, n, lead):
    """The joints' cos/sin and basis series at coefficient m, and w_0 = u_0, completed by
    :func:`basis_change` once a[:, m] is solved (:func:`_complete`)."""
    for j in range(n):
        if prismatic[j]:
            u[j, 1, m] = a[j, m]
        else:
            cs[j, m, 0] += basis_change(prismatic, a, cs, j, 1, m, lead)
            cs[j, m, 1] += basis_change(prismatic, a, cs, j, 2, m, lead)
            u[j, 1, m] = cs[j, m, 0]
            u[j, 2, m] = cs[j, m, 1]
    for b in range(3):
        w[0, b, m] = u[0, b, m]


@njit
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


@njit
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


@njit
def _jacobian(tensor, prismatic, q, out, u, du):
    """∂P/∂q (3, n) at pose q (n,) into ``out``: the multilinear form with joint j's basis
    replaced by its derivative in column j."""
    n = q.shape[0]
    out[:, :] = 0.0
    for j in range(n):
        c, s = np.cos(q[j]), np.sin(q[j])
        u[j, 0] = 1.0
        du[j, 0] = 0.0
        if prismatic[j]:
            u[j, 1], u[j, 2], du[j, 1], du[j, 2] = q[j], 0.0, 1.0, 0.0
        else:
            u[j, 1], u[j, 2], du[j, 1], du[j, 2] = c, s, -s, c
    if n == 3:
        for col in range(3):
            out[0, col], out[1, col], out[2, col] = _contract3(
                tensor, du if col == 0 else u, du if col == 1 else u, du if col == 2 else u
            )
        return
    for col in range(n):
        for x in range(3**n):
            prod = 1.0
            rem = x
            for j in range(n - 1, -1, -1):  # digits of x, joint 0 most significant
                digit = rem % 3
                rem //= 3
                prod *= du[j, digit] if j == col else u[j, digit]
            for r in range(3):
                out[r, col] += tensor[r, x] * prod


@njit
def jacobian_batch(tensor, prismatic, q):
    """∂P/∂q (B, 3, n) at poses q (B, n)."""
    batch, n = q.shape
    out = np.zeros((batch, 3, n))
    u = np.zeros((n, 3))
    du = np.zeros((n, 3))
    for b in range(batch):
        _jacobian(tensor, prismatic, q[b], out[b], u, du)
    return out


@njit
def _contract3(tensor, u0, u1, u2):
    """C · (u0[0] ⊗ u1[1] ⊗ u2[2]) for a 3-joint form, as three numbers: row j of u_j is joint
    j's basis. Summed in registers from +0.0, term by term, as a zeroed array would be (an
    array made for it at each call costs more than the sums)."""
    out0 = out1 = out2 = 0.0
    for a in range(3):
        wa = u0[0, a]
        if wa == 0.0:
            continue
        for b in range(3):
            wb = wa * u1[1, b]
            if wb == 0.0:
                continue
            x = 9 * a + 3 * b
            for c in range(3):
                w = wb * u2[2, c]
                out0 += tensor[0, x + c] * w
                out1 += tensor[1, x + c] * w
                out2 += tensor[2, x + c] * w
    return out0, out1, out2


@njit
def position(tensor, prismatic, q, u, out):
    """P (3,) at pose q (n,) into ``out``: the multilinear form contracted with each joint's
    basis u (n, 3, scratch)."""
    n = q.shape[0]
    for j in range(n):
        u[j, 0] = 1.0
        u[j, 1] = q[j] if prismatic[j] else np.cos(q[j])
        u[j, 2] = 0.0 if prismatic[j] else np.sin(q[j])
    out[:] = 0.0
    if n == 3:  # the usual chain: the products by nested loops (x = 9a + 3b + c), no digit arithmetic
        out[0], out[1], out[2] = _contract3(tensor, u, u, u)
        return
    for x in range(3**n):
        prod = 1.0
        rem = x
        for j in range(n - 1, -1, -1):
            prod *= u[j, rem % 3]
            rem //= 3
        for r in range(3):
            out[r] += tensor[r, x] * prod


@njit
def position_batch(tensor, prismatic, q):
    """P (B, 3) at poses q (B, n)."""
    batch, n = q.shape
    out = np.zeros((batch, 3))
    u = np.zeros((n, 3))
    for b in range(batch):
        position(tensor, prismatic, q[b], u, out[b])
    return out


@njit
def position_one(tensor, prismatic, q):
    """P (3,) at one pose q (n,): position_batch's arithmetic, without the batch's reshapes."""
    out = np.zeros(3)
    position(tensor, prismatic, q, np.zeros((q.shape[0], 3)), out)
    return out
