"""Inverse and forward dynamics of a serial chain of revolute and prismatic joints, compiled, for
the controller's cycle (:mod:`tracker.control._controller_kernel`): Pinocchio's RNEA and ABA give the
same numbers (the tests hold them to each other), but a call from Python costs more than the
arithmetic of three bodies.

The model (:func:`chain_model`) is Pinocchio's, read once: per joint i (root to tip) its
placement in its parent's frame (R_i, p_i), its axis a_i in its own frame (revolute: motion
subspace S = (0, a); prismatic: S = (a, 0), in (linear, angular) order), and its body's inertia
(mass m, centre of mass c, rotational inertia I_c about it, in the joint's frame).

Recursive Newton–Euler (Featherstone; Pinocchio's conventions), with the base accelerating at
−g so that gravity enters as an inertial force:

.. math::  v_i = X_i^{-1} v_{i-1} + S_i \\dot q_i, \\quad
           a_i = X_i^{-1} a_{i-1} + S_i \\ddot q_i + v_i \\times S_i \\dot q_i, \\quad
           f_i = \\mathcal I_i a_i + v_i \\times^* \\mathcal I_i v_i,

then from the tip τ_i = S_iᵀ f_i and f_{i−1} += X_i f_i. Forward dynamics is
q̈ = M⁻¹ (τ − RNEA(q, q̇, 0)) with M's columns RNEA(q, 0, e_j) without gravity (n + 1 passes:
cheaper than the articulated-body recursion for n ≤ 3, and exactly its result).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiling.jit import njit


def chain_model(model):
    """The arrays of :func:`rnea` for a Pinocchio model of a serial chain of 1-dof revolute or
    prismatic joints (``model`` with joints 1..n, each the child of the one before), or None
    where the model is not of that kind (then Pinocchio's own calls serve)."""
    import pinocchio as pin

    n = model.njoints - 1
    if n < 1 or list(model.parents)[1:] != list(range(n)) or model.nv != n:
        return None
    if np.any(np.asarray(model.armature) != 0.0):
        return None
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    rot, pos, axes, prismatic = np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, dtype=np.bool_)
    mass, lever, inertia = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3, 3))
    for i in range(n):
        joint = model.joints[i + 1]
        if joint.nv != 1:
            return None
        motion = np.asarray(data.joints[i + 1].S, dtype=float).ravel()
        linear, angular = motion[:3], motion[3:]
        if np.linalg.norm(angular) > 0.5 and np.linalg.norm(linear) < 1e-12:  # revolute (continuous too)
            axes[i] = angular
        elif np.linalg.norm(linear) > 0.5 and np.linalg.norm(angular) < 1e-12:
            axes[i], prismatic[i] = linear, True
        else:  # a helical or other joint
            return None
        placement = model.jointPlacements[i + 1]
        rot[i], pos[i] = placement.rotation, placement.translation
        body = model.inertias[i + 1]
        mass[i], lever[i], inertia[i] = body.mass, body.lever, body.inertia
    return rot, pos, axes, prismatic, mass, lever, inertia, np.asarray(model.gravity.linear, dtype=float).copy()


def flat_model(model) -> np.ndarray | None:
    """:func:`chain_model` in one array (fewer arguments to a compiled call), or None."""
    arrays = chain_model(model)
    return None if arrays is None else np.concatenate([np.ravel(a).astype(float) for a in arrays])


@njit
def unflatten_model(flat, n):
    """The arrays of :func:`chain_model` from :func:`flat_model`'s (views, no copy)."""
    rot = flat[0 : 9 * n].reshape(n, 3, 3)
    pos = flat[9 * n : 12 * n].reshape(n, 3)
    axes = flat[12 * n : 15 * n].reshape(n, 3)
    slides = flat[15 * n : 16 * n]  # prismatic: 1.0
    mass = flat[16 * n : 17 * n]
    lever = flat[17 * n : 20 * n].reshape(n, 3)
    inertia = flat[20 * n : 29 * n].reshape(n, 3, 3)
    return rot, pos, axes, slides, mass, lever, inertia, flat[29 * n : 29 * n + 3]


@njit
def _transposed(rf, a, b, c):
    """Rᵀ (a, b, c)."""
    return (
        rf[0, 0] * a + rf[1, 0] * b + rf[2, 0] * c,
        rf[0, 1] * a + rf[1, 1] * b + rf[2, 1] * c,
        rf[0, 2] * a + rf[1, 2] * b + rf[2, 2] * c,
    )


@njit
def _inertia_times(m, c0, c1, c2, ic, v0, v1, v2, w0, w1, w2):
    """The spatial inertia (mass m, centre of mass c, rotational inertia I_c) times the motion
    (v, ω): (h, k) = (m (v − c × ω), I_c ω + c × h)."""
    h0 = m * (v0 - (c1 * w2 - c2 * w1))
    h1 = m * (v1 - (c2 * w0 - c0 * w2))
    h2 = m * (v2 - (c0 * w1 - c1 * w0))
    k0 = ic[0, 0] * w0 + ic[0, 1] * w1 + ic[0, 2] * w2 + (c1 * h2 - c2 * h1)
    k1 = ic[1, 0] * w0 + ic[1, 1] * w1 + ic[1, 2] * w2 + (c2 * h0 - c0 * h2)
    k2 = ic[2, 0] * w0 + ic[2, 1] * w1 + ic[2, 2] * w2 + (c0 * h1 - c1 * h0)
    return h0, h1, h2, k0, k1, k2


@njit
def rnea(rot, pos, axes, prismatic, mass, lever, inertia, gravity, q, qd, qdd, with_gravity, tau, work):
    """τ = M(q) q̈ + C(q, q̇) q̇ + g(q) into ``tau`` (n,) (module docstring); ``with_gravity``
    False leaves g out. ``work`` (n, 12, 3) scratch: per joint its frame in its parent's (rows
    0–2 the rotation, 3 the origin) and its force (4, 5), with rows 6–11 free."""
    n = q.shape[0]
    # the parent's velocity (v, w) and acceleration (av, aw), as scalars: no allocation per joint
    v0 = v1 = v2 = w0 = w1 = w2 = aw0 = aw1 = aw2 = 0.0
    av0, av1, av2 = (-gravity[0], -gravity[1], -gravity[2]) if with_gravity else (0.0, 0.0, 0.0)
    for i in range(n):
        x, y, z = axes[i, 0], axes[i, 1], axes[i, 2]
        rf, t = work[i, 0:3], work[i, 3]
        rp = rot[i]
        if prismatic[i]:  # (R_p, p_p + R_p a q)
            for r in range(3):
                t[r] = pos[i, r] + (rp[r, 0] * x + rp[r, 1] * y + rp[r, 2] * z) * q[i]
                for col in range(3):
                    rf[r, col] = rp[r, col]
        else:  # (R_p R_j, p_p), R_j = I + sin θ [a]× + (1 − cos θ) [a]×² (Rodrigues)
            c, s = math.cos(q[i]), math.sin(q[i])
            k = 1.0 - c
            j00, j01, j02 = c + k * x * x, k * x * y - s * z, k * x * z + s * y
            j10, j11, j12 = k * x * y + s * z, c + k * y * y, k * y * z - s * x
            j20, j21, j22 = k * x * z - s * y, k * y * z + s * x, c + k * z * z
            for r in range(3):
                t[r] = pos[i, r]
                rf[r, 0] = rp[r, 0] * j00 + rp[r, 1] * j10 + rp[r, 2] * j20
                rf[r, 1] = rp[r, 0] * j01 + rp[r, 1] * j11 + rp[r, 2] * j21
                rf[r, 2] = rp[r, 0] * j02 + rp[r, 1] * j12 + rp[r, 2] * j22
        # the parent's motion in this frame: ω' = Rᵀω, v' = Rᵀ(v − t × ω); the same for the acceleration
        d0, d1, d2 = v0 - (t[1] * w2 - t[2] * w1), v1 - (t[2] * w0 - t[0] * w2), v2 - (t[0] * w1 - t[1] * w0)
        e0, e1, e2 = av0 - (t[1] * aw2 - t[2] * aw1), av1 - (t[2] * aw0 - t[0] * aw2), av2 - (t[0] * aw1 - t[1] * aw0)
        nw0, nw1, nw2 = _transposed(rf, w0, w1, w2)
        nv0, nv1, nv2 = _transposed(rf, d0, d1, d2)
        naw0, naw1, naw2 = _transposed(rf, aw0, aw1, aw2)
        nav0, nav1, nav2 = _transposed(rf, e0, e1, e2)
        g, gg = qd[i], qdd[i]
        if prismatic[i]:  # + S q̇; + S q̈ + v × S q̇ = (ω × a q̇, 0)
            nv0, nv1, nv2 = nv0 + x * g, nv1 + y * g, nv2 + z * g
            nav0 += x * gg + (nw1 * z - nw2 * y) * g
            nav1 += y * gg + (nw2 * x - nw0 * z) * g
            nav2 += z * gg + (nw0 * y - nw1 * x) * g
        else:  # + S q̇; + S q̈ + v × S q̇ = (v × a q̇, ω × a q̇)
            nw0, nw1, nw2 = nw0 + x * g, nw1 + y * g, nw2 + z * g
            nav0 += (nv1 * z - nv2 * y) * g
            nav1 += (nv2 * x - nv0 * z) * g
            nav2 += (nv0 * y - nv1 * x) * g
            naw0 += x * gg + (nw1 * z - nw2 * y) * g
            naw1 += y * gg + (nw2 * x - nw0 * z) * g
            naw2 += z * gg + (nw0 * y - nw1 * x) * g
        v0, v1, v2, w0, w1, w2 = nv0, nv1, nv2, nw0, nw1, nw2
        av0, av1, av2, aw0, aw1, aw2 = nav0, nav1, nav2, naw0, naw1, naw2
        # f = I a + v ×* I v, with I (v, ω) = (m (v − c × ω), I_c ω + c × (m (v − c × ω)))
        m, c0, c1, c2, ic = mass[i], lever[i, 0], lever[i, 1], lever[i, 2], inertia[i]
        h0, h1, h2, k0, k1, k2 = _inertia_times(m, c0, c1, c2, ic, v0, v1, v2, w0, w1, w2)
        f0, f1, f2, n0, n1, n2 = _inertia_times(m, c0, c1, c2, ic, av0, av1, av2, aw0, aw1, aw2)
        # v ×* h = (ω × h, ω × k + v × h)
        work[i, 4, 0] = f0 + (w1 * h2 - w2 * h1)
        work[i, 4, 1] = f1 + (w2 * h0 - w0 * h2)
        work[i, 4, 2] = f2 + (w0 * h1 - w1 * h0)
        work[i, 5, 0] = n0 + (w1 * k2 - w2 * k1) + (v1 * h2 - v2 * h1)
        work[i, 5, 1] = n1 + (w2 * k0 - w0 * k2) + (v2 * h0 - v0 * h2)
        work[i, 5, 2] = n2 + (w0 * k1 - w1 * k0) + (v0 * h1 - v1 * h0)
    for i in range(n - 1, -1, -1):
        fl, fa = work[i, 4], work[i, 5]
        x, y, z = axes[i, 0], axes[i, 1], axes[i, 2]
        tau[i] = x * fl[0] + y * fl[1] + z * fl[2] if prismatic[i] else x * fa[0] + y * fa[1] + z * fa[2]
        if i > 0:  # to the parent: f' = R f, n' = R n + t × f'
            rf, t = work[i, 0:3], work[i, 3]
            g0 = rf[0, 0] * fl[0] + rf[0, 1] * fl[1] + rf[0, 2] * fl[2]
            g1 = rf[1, 0] * fl[0] + rf[1, 1] * fl[1] + rf[1, 2] * fl[2]
            g2 = rf[2, 0] * fl[0] + rf[2, 1] * fl[1] + rf[2, 2] * fl[2]
            work[i - 1, 4, 0] += g0
            work[i - 1, 4, 1] += g1
            work[i - 1, 4, 2] += g2
            work[i - 1, 5, 0] += rf[0, 0] * fa[0] + rf[0, 1] * fa[1] + rf[0, 2] * fa[2] + (t[1] * g2 - t[2] * g1)
            work[i - 1, 5, 1] += rf[1, 0] * fa[0] + rf[1, 1] * fa[1] + rf[1, 2] * fa[2] + (t[2] * g0 - t[0] * g2)
            work[i - 1, 5, 2] += rf[2, 0] * fa[0] + rf[2, 1] * fa[1] + rf[2, 2] * fa[2] + (t[0] * g1 - t[1] * g0)


@njit
def forward_dynamics(rot, pos, axes, prismatic, mass, lever, inertia, gravity, q, qd, tau, out):
    """q̈ = M(q)⁻¹ (τ − RNEA(q, q̇, 0)) into ``out``; False where M is not positive definite (a
    body without mass) or a value is not a number."""
    n = q.shape[0]
    work = np.empty((n, 12, 3))
    bias = np.zeros(n)
    still = np.zeros(n)
    rnea(rot, pos, axes, prismatic, mass, lever, inertia, gravity, q, qd, still, True, bias, work)
    inertia_matrix = np.zeros((n, n))
    unit = np.zeros(n)
    column = np.zeros(n)
    for j in range(n):
        unit[:] = 0.0
        unit[j] = 1.0
        rnea(rot, pos, axes, prismatic, mass, lever, inertia, gravity, q, still, unit, False, column, work)
        inertia_matrix[:, j] = column
    # Cholesky of the symmetric M, then the two triangular solves
    low = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            acc = 0.5 * (inertia_matrix[i, j] + inertia_matrix[j, i])
            for k in range(j):
                acc -= low[i, k] * low[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                low[i, i] = math.sqrt(acc)
            else:
                low[i, j] = acc / low[j, j]
    y = np.zeros(n)
    for i in range(n):
        acc = tau[i] - bias[i]
        for k in range(i):
            acc -= low[i, k] * y[k]
        y[i] = acc / low[i, i]
    finite = True
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc -= low[k, i] * out[k]
        out[i] = acc / low[i, i]
        finite = finite and math.isfinite(out[i])
    return finite
