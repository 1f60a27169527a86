"""Compiled kernels (numba) of six-joint pose tasks: the jets of the frame's position *and*
rotation along a joint series, its 6×n Jacobian, and the order-by-order pose solve.

They extend the multilinear jets of :mod:`tracker.kinematics._kernels` rather than repeat them: the
frame's rotation matrix is multilinear in the same joint bases u(q) = (1, cos q, sin q) as its
origin (each column R e_k is the transform applied to the direction e_k), so it is a second
tensor ``rot`` (3 columns k, 3 rows i, 3^n) contracted with the *same* partial products w that
:func:`tracker.kinematics._kernels._coefficient` builds for P. One coefficient of the pose costs what one
coefficient of P costs, plus 9·3^n products.

Layout per pose: as in :mod:`tracker.kinematics._kernels` (a, cs, u, w, p), and ``r`` (3, 3, K+1): the
normalized rotation series, r[i, k, m] = [R_{ik}]_m.
"""

from __future__ import annotations

import numpy as np

from ..compiling.jit import njit
from ..kinematics import _kernels as kinematic_kernels


@njit
def _contract(rot, w, r, m, n):
    """r[i, k, m] = Σ_x rot[k, i, x] w[n-1, x, m]."""
    size = 3**n
    for k in range(3):
        for i in range(3):
            acc = 0.0
            for x in range(size):
                acc += rot[k, i, x] * w[n - 1, x, m]
            r[i, k, m] = acc


@njit
def pose_series(tensor, rot, prismatic, series):
    """Normalized jets of P (B, 3, K+1) and of R (B, 3, 3, K+1) along joint series (B, n, K+1)."""
    batch, n, size = series.shape
    out_p = np.zeros((batch, 3, size))
    out_r = np.zeros((batch, 3, 3, size))
    cs = np.zeros((n, size, 2))
    u = np.zeros((n, 3, size))
    w = np.zeros((n, 3**n, size))
    for b in range(batch):
        a = series[b].copy()
        kinematic_kernels._start(tensor, prismatic, a[:, 0], np.zeros((n, size)), cs, u, w, out_p[b], n)
        _contract(rot, w, out_r[b], 0, n)
        for m in range(1, size):
            kinematic_kernels._coefficient(tensor, prismatic, a, cs, u, w, out_p[b], m, n)
            _contract(rot, w, out_r[b], m, n)
    return out_p, out_r


@njit
def pose_jacobian(tensor, rot, prismatic, q):
    """At pose q (n,): the frame's origin P (3,), rotation R (3, 3) and world-aligned Jacobian
    (6, n), rows [∂P/∂q; ω]. The angular column j is ω_j = ½ Σ_k R e_k × ∂(R e_k)/∂q_j (for
    Ṙ = [ω]× R, Σ_k r_k × (ω × r_k) = 3ω − ω = 2ω)."""
    n = q.shape[0]
    jac = np.zeros((6, n))
    point = np.zeros(3)
    rotation = np.zeros((3, 3))
    u = np.zeros((n, 3))
    du = np.zeros((n, 3))
    part = np.zeros((3, n))
    col = np.zeros(3)
    kinematic_kernels._jacobian(tensor, prismatic, q, part, u, du)
    jac[:3, :] = part
    kinematic_kernels.position(tensor, prismatic, q, u, point)
    for k in range(3):
        kinematic_kernels.position(rot[k], prismatic, q, u, col)
        rotation[:, k] = col
        kinematic_kernels._jacobian(rot[k], prismatic, q, part, u, du)
        for j in range(n):
            jac[3, j] += 0.5 * (col[1] * part[2, j] - col[2] * part[1, j])
            jac[4, j] += 0.5 * (col[2] * part[0, j] - col[0] * part[2, j])
            jac[5, j] += 0.5 * (col[0] * part[1, j] - col[1] * part[0, j])
    return point, rotation, jac


@njit
def solve_order(pinv, mat, rhs, rows, lead, m, x, a, sigma, powers, residuals):
    """Order m's unknowns x = M⁺ rhs (n: the chain's joints), scattered into the joint coefficients
    a (the leading joint's left out), the path parameter's σ_m and its first power; the residual
    |M x − rhs| of each group of three rows (position, orientation) into residuals[:, m − 1]."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for c in range(rows):
            acc += pinv[i, c] * rhs[c]
        x[i] = acc
    for group in range(rows // 3):
        res = 0.0
        for c in range(3 * group, 3 * group + 3):
            acc = -rhs[c]
            for i in range(n):
                acc += mat[c, i] * x[i]
            res += acc * acc
        residuals[group, m - 1] = np.sqrt(res)
    col = 0
    for j in range(n):
        if j != lead:
            a[j, m] = x[col]
            col += 1
    sigma[m] = x[n - 1]
    powers[1, m] = x[n - 1]


@njit
def solve_task(tensor, rot, prismatic, q0, taylor, rot_taylor, lead, pinv, mat, order, rows):
    """The order-by-order solve of one pose task (``rows`` = 6: position and orientation; 3: the
    point alone). ``taylor`` (K+1, 3) are the normalized coefficients of the followed position
    path, ``rot_taylor`` (K+1, 3, 3) of its rotation (row 0 the frame's own R_0), in the path
    parameter σ; ``mat`` (rows, n) the matrix [J_others, −V], ``pinv`` (n, rows) its (pseudo-)inverse.

    At order m, with a_m = 0 the known coefficients P̃_m, R̃_m of the frame and, with σ_m = 0,
    C̃_m = Σ_{j≥2} ρ_j [σ^j]_m, Q̃_m = Σ_{j≥2} Q_j [σ^j]_m of the path; then (tracker.pose.ratios)

        [J_others, −V] [a_m; σ_m] = [C̃_m − P̃_m; vee((Q̃_m − R̃_m) R_0ᵀ)],

    solved by x = pinv rhs. Returns a (n, K+1), σ (K+1,) and the residuals (2, K) of the position
    rows [m] and the orientation rows [rad] of each order."""
    n = q0.shape[0]
    size = order + 1
    cs = np.zeros((n, size, 2))
    u = np.zeros((n, 3, size))
    w = np.zeros((n, 3**n, size))
    p = np.zeros((3, size))
    r = np.zeros((3, 3, size))
    powers = np.zeros((size, size))
    rhs = np.zeros(rows)
    x = np.zeros(n)
    a = np.zeros((n, size))
    sigma = np.zeros(size)
    residuals = np.zeros((2, order))
    diff = np.zeros((3, 3))
    kinematic_kernels._start(tensor, prismatic, q0, a, cs, u, w, p, n)
    _contract(rot, w, r, 0, n)
    a[lead, 1] = 1.0
    for m in range(1, size):
        kinematic_kernels._coefficient(tensor, prismatic, a, cs, u, w, p, m, n)
        for j in range(2, m + 1):  # [σ^j]_m = Σ_k σ_k [σ^(j-1)]_(m-k)
            acc = 0.0
            for k in range(1, m - j + 2):
                acc += sigma[k] * powers[j - 1, m - k]
            powers[j, m] = acc
        for c in range(3):
            acc = 0.0
            for j in range(2, m + 1):
                acc += taylor[j, c] * powers[j, m]
            rhs[c] = acc - p[c, m]
        if rows == 6:
            _contract(rot, w, r, m, n)
            for i in range(3):
                for k in range(3):
                    acc = 0.0
                    for j in range(2, m + 1):
                        acc += rot_taylor[j, i, k] * powers[j, m]
                    diff[i, k] = acc - r[i, k, m]
            # vee of the skew part of D R_0ᵀ, D = Q̃_m − R̃_m
            for c in range(3):
                i1, i2 = (c + 2) % 3, (c + 1) % 3  # vee: (M21 − M12, M02 − M20, M10 − M01) / 2
                d12 = 0.0
                d21 = 0.0
                for k in range(3):
                    d12 += diff[i1, k] * r[i2, k, 0]
                    d21 += diff[i2, k] * r[i1, k, 0]
                rhs[3 + c] = 0.5 * (d12 - d21)
        solve_order(pinv, mat, rhs, rows, lead, m, x, a, sigma, powers, residuals)
        kinematic_kernels._coefficient(tensor, prismatic, a, cs, u, w, p, m, n)
    return a, sigma, residuals
