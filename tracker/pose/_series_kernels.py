"""Compiled kernels (numba) of the rotation series a pose step needs: the series arithmetic of
:mod:`tracker.kinematics.jets`, Exp of a vector series and about a fixed axis (:mod:`tracker.pose.so3`),
Pinocchio's log3, and the orientation laws of :mod:`tracker.pose.orientation` written as one
array (a *law form*) so that a compiled step can evaluate R_d(s + h) without Python.

They are the numpy routes' arithmetic, loop by loop, in the same order of summation where it
matters: the tests hold them equal to those routes to rounding (and those routes are checked
against closed forms, finite differences on SO(3) and Pinocchio).

A law form is ``[kind, ...]``:

* CONSTANT — R_0 (9, row-major);
* TURNING — R_0 (9), the rate ω (3) [rad/m], s_0 [m];
* FRENET — the offset rotation (9): the position path's form gives the frame;
* KEYS — N, the knots (N), the key rotations (9 N), the cubics θ_i (12 (N − 1): 4 powers × 3).

Series are normalized (coefficient k = derivative k / k!), last axis the order, as in
:mod:`tracker.kinematics.jets`; rotation series are (3, 3, K+1).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiling.jit import njit
from ..paths._kernels import analytic_derivatives
from .so3 import _A, _B, TERMS

CONSTANT, TURNING, FRENET, KEYS = 1.0, 2.0, 3.0, 4.0
#: status of :func:`law_series`: done; the law cannot be evaluated here (the Python route says why)
LAW_OK, LAW_REFUSED = 0, 1
MIN_CURVATURE = 1e-9  # [1/m] as tracker.pose.orientation.MIN_CURVATURE
_FACT_2N = np.array([float(math.factorial(2 * n)) for n in range(TERMS)])
_LOG3_PREC = np.finfo(float).eps ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion precision<2>
_EPS = float(np.finfo(float).eps)
_COMB = np.array([[float(math.comb(p, m)) for m in range(4)] for p in range(4)])


# -- series arithmetic (tracker.kinematics.jets) -------------------------------------------------------------
@njit
def mul(a, b, out):
    """out = a·b (Cauchy product, c_m = Σ_{i ≤ m} a_i b_{m−i}) over out's length."""
    for m in range(out.shape[0]):
        acc = 0.0
        for i in range(m + 1):
            acc += a[i] * b[m - i]
        out[m] = acc


@njit
def div(a, b, out):
    """out = a / b: b_0 c_k = a_k − Σ_{j=1..k} b_j c_{k−j}."""
    for k in range(out.shape[0]):
        acc = 0.0
        for j in range(1, k + 1):
            acc += b[j] * out[k - j]
        out[k] = (a[k] - acc) / b[0]


@njit
def sqrt(a, out):
    """out = a^(1/2), a_0 > 0: y_k = Σ_{j=1..k} ((r+1) j − k) a_j y_{k−j} / (k a_0), r = ½."""
    out[0] = a[0] ** 0.5
    for k in range(1, out.shape[0]):
        acc = 0.0
        for j in range(1, k + 1):
            acc += (1.5 * j - k) * a[j] * out[k - j]
        out[k] = acc / (k * a[0])


@njit
def sincos(a, s, c):
    """s = sin a, c = cos a: k s_k = Σ j a_j c_{k−j}, k c_k = −Σ j a_j s_{k−j}."""
    s[0] = math.sin(a[0])
    c[0] = math.cos(a[0])
    for k in range(1, a.shape[0]):
        acc_s = 0.0
        acc_c = 0.0
        for j in range(1, k + 1):
            acc_s += j * a[j] * c[k - j]
            acc_c += j * a[j] * s[k - j]
        s[k] = acc_s / k
        c[k] = -acc_c / k


@njit
def matmul(a, b, out):
    """out (3, 3, K+1) = a·b of rotation series: c_m = Σ_{l ≤ m} a_l b_{m−l} (so3.matmul)."""
    size = out.shape[2]
    for i in range(3):
        for k in range(3):
            for m in range(size):
                acc = 0.0
                for t in range(m + 1):
                    for j in range(3):
                        acc += a[i, j, t] * b[j, k, m - t]
                out[i, k, m] = acc


# -- Exp of a vector series and about a fixed axis (so3.exp_series, so3.exp_axis_series) ---------
@njit
def _terms(x0):
    big = max(abs(x0), 1.0)
    for n in range(6, TERMS):
        if big**n / _FACT_2N[n] < 1e-22:
            return n
    return TERMS


@njit
def _horner(coefficients, count, x, out, scratch):
    out[:] = 0.0
    for t in range(count - 1, -1, -1):
        mul(out, x, scratch)
        out[:] = scratch
        out[0] += coefficients[t]


@njit
def exp_series(v, out):
    """out (3, 3, K+1) = Exp(v(h)) of a vector series v (3, K+1): I + a(x)[v]× + b(x)(v vᵀ − x I),
    x = |v|² (so3.exp_series)."""
    size = v.shape[1]
    x = np.zeros(size)
    term = np.zeros(size)
    for i in range(3):
        mul(v[i], v[i], term)
        x += term
    count = _terms(x[0])
    a = np.zeros(size)
    b = np.zeros(size)
    scratch = np.zeros(size)
    _horner(_A, count, x, a, scratch)
    _horner(_B, count, x, b, scratch)
    out[:, :, :] = 0.0
    bx = np.zeros(size)
    mul(b, x, bx)
    vv = np.zeros(size)
    for i in range(3):
        out[i, i, 0] += 1.0
        for m in range(size):
            out[i, i, m] -= bx[m]
        for j in range(3):
            mul(v[i], v[j], vv)
            mul(b, vv, term)
            for m in range(size):
                out[i, j, m] += term[m]
    sign = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 1.0, 0.0]])
    index = np.array([[0, 2, 1], [2, 0, 0], [1, 0, 0]])  # [v]×[i, j] = sign[i, j] v[index[i, j]]
    for i in range(3):
        for j in range(3):
            if i != j:
                mul(a, v[index[i, j]], term)
                for m in range(size):
                    out[i, j, m] += sign[i, j] * term[m]


@njit
def exp_axis_series(axis, angle, out):
    """out (3, 3, K+1) = Exp(α(h) u) = I + sin α [u]× + (1 − cos α)[u]×² for a unit axis u (3,)
    and an angle series α (K+1,) (so3.exp_axis_series)."""
    size = angle.shape[0]
    s = np.zeros(size)
    c = np.zeros(size)
    sincos(angle, s, c)
    k = np.zeros((3, 3))
    k[0, 1], k[0, 2], k[1, 0], k[1, 2], k[2, 0], k[2, 1] = -axis[2], axis[1], axis[2], -axis[0], -axis[1], axis[0]
    kk = k @ k
    for i in range(3):
        for j in range(3):
            for m in range(size):
                one_minus_cos = (1.0 if m == 0 else 0.0) - c[m]
                out[i, j, m] = (1.0 if (i == j and m == 0) else 0.0) + k[i, j] * s[m] + kk[i, j] * one_minus_cos


# -- log3, as Pinocchio computes it (pinocchio/spatial/log.hxx) ------------------------------------
@njit
def _theta_axis(i0, val, r, axis):
    i1, i2 = (i0 + 1) % 3, (i0 + 2) % 3
    s = math.sqrt(val + _EPS + _EPS * _EPS) * (1.0 if r[i2, i1] >= r[i1, i2] else -1.0)
    axis[i0] = s / 2.0
    axis[i1] = 1.0 / (2.0 * s) * (r[i1, i0] + r[i0, i1])
    axis[i2] = 1.0 / (2.0 * s) * (r[i2, i0] + r[i0, i2])
    w = 1.0 / (2.0 * s) * (r[i2, i1] - r[i1, i2])
    norm = math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    angle = 2.0 * math.atan2(norm, w)
    for k in range(3):
        axis[k] /= norm
    return angle


@njit
def log3(rotation, out):
    """out (3,) = log(R) of a (near-)rotation R (3, 3), Pinocchio's log3: R renormalized, θ by acos
    (its expansions near 0 and π), then θ/sin θ · vee of R's skew part (near π, the axis from
    the largest diagonal entry). Returns θ."""
    r = np.empty((3, 3))
    n0 = math.sqrt(rotation[0, 0] ** 2 + rotation[1, 0] ** 2 + rotation[2, 0] ** 2)
    n1 = math.sqrt(rotation[0, 1] ** 2 + rotation[1, 1] ** 2 + rotation[2, 1] ** 2)
    for i in range(3):
        r[i, 0] = rotation[i, 0] / n0
        r[i, 1] = rotation[i, 1] / n1
    r[0, 2] = r[1, 0] * r[2, 1] - r[2, 0] * r[1, 1]  # col 2 = col 0 × col 1
    r[1, 2] = r[2, 0] * r[0, 1] - r[0, 0] * r[2, 1]
    r[2, 2] = r[0, 0] * r[1, 1] - r[1, 0] * r[0, 1]
    x = r[1, 1] * r[2, 2] - r[2, 1] * r[1, 2]  # col 0 = col 1 × col 2
    y = r[2, 1] * r[0, 2] - r[0, 1] * r[2, 2]
    z = r[0, 1] * r[1, 2] - r[1, 1] * r[0, 2]
    r[0, 0], r[1, 0], r[2, 0] = x, y, z
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    cos_value = (tr - 1.0) / 2.0
    prec = _LOG3_PREC
    if cos_value < -1.0 + prec:  # near π: the singular branch
        axis = np.zeros(3)
        val = np.empty(3)
        for i in range(3):
            val[i] = 2.0 * r[i, i] - tr + 1.0
        if val[0] >= val[1]:  # noqa: SIM108 (Pinocchio's nesting, kept readable)
            i0 = 0 if val[0] >= val[2] else 2
        else:
            i0 = 1 if val[1] >= val[2] else 2
        best = val[i0]
        theta = _theta_axis(i0, best, r, axis)
        for k in range(3):
            out[k] = theta * axis[k]
        return theta
    expansion = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
    if tr <= 3.0 - prec:  # noqa: SIM108 (Pinocchio's nesting, kept readable)
        theta = math.acos(cos_value) if tr >= -1.0 + prec else math.pi - expansion
    else:
        theta = expansion
    a0 = 0.5 * (r[2, 1] - r[1, 2])
    a1 = 0.5 * (r[0, 2] - r[2, 0])
    a2 = 0.5 * (r[1, 0] - r[0, 1])
    if theta >= prec:
        t = theta / math.sin(theta)
    else:
        sq = a0 * a0 + a1 * a1 + a2 * a2
        t = 1.0 + sq / 6.0 + sq * sq * 3.0 / 40.0
    out[0], out[1], out[2] = t * a0, t * a1, t * a2
    return theta


@njit
def angle_between(a, b):
    """|log3(aᵀ b)| [rad] (so3.angle_between)."""
    m = a.T @ b
    v = np.zeros(3)
    log3(m, v)
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


# -- orientation laws (tracker.pose.orientation) ---------------------------------------------------
@njit
def _right_times(series, rotation, out):
    """out[i, c, k] = Σ_j series[i, j, k] rotation[j, c]."""
    for i in range(3):
        for c in range(3):
            for k in range(series.shape[2]):
                acc = 0.0
                for j in range(3):
                    acc += series[i, j, k] * rotation[j, c]
                out[i, c, k] = acc


@njit
def _frenet_frame(path_form, s, order, out):
    """out (3, 3, order+1): the series of [T N B](s + h) (FrenetOrientation.frame_series);
    LAW_REFUSED where the curvature is under MIN_CURVATURE."""
    size = order + 1
    d = np.zeros((order + 3, 3))
    analytic_derivatives(path_form, s, order + 2, d)
    t = np.zeros((3, size))
    dt = np.zeros((3, size))
    fact = 1.0
    for k in range(size):
        if k > 0:
            fact *= k
        for c in range(3):
            t[c, k] = d[1 + k, c] / fact
            dt[c, k] = d[2 + k, c] / fact
    kappa2 = np.zeros(size)
    term = np.zeros(size)
    for i in range(3):
        mul(dt[i], dt[i], term)
        kappa2 += term
    if not kappa2[0] > MIN_CURVATURE**2:
        return LAW_REFUSED
    kappa = np.zeros(size)
    sqrt(kappa2, kappa)
    n = np.zeros((3, size))
    for i in range(3):
        div(dt[i], kappa, n[i])
    other = np.zeros(size)
    for i in range(3):
        mul(t[(i + 1) % 3], n[(i + 2) % 3], term)
        mul(t[(i + 2) % 3], n[(i + 1) % 3], other)
        for m in range(size):
            out[i, 0, m] = t[i, m]
            out[i, 1, m] = n[i, m]
            out[i, 2, m] = term[m] - other[m]
    return LAW_OK


@njit
def law_series(law, path_form, s, order, out):
    """out (3, 3, order+1): the normalized series of R_d(s + h) of the law form ``law`` (module
    docstring) on the position path ``path_form``; LAW_OK, or LAW_REFUSED where the Python route
    must decide (a straight piece under a Frenet law, s outside the keys)."""
    size = order + 1
    kind = law[0]
    if kind == CONSTANT:
        out[:, :, :] = 0.0
        for i in range(3):
            for j in range(3):
                out[i, j, 0] = law[1 + 3 * i + j]
        return LAW_OK
    if kind == TURNING:
        v = np.zeros((3, size))
        for c in range(3):
            v[c, 0] = (s - law[13]) * law[10 + c]
            if order >= 1:
                v[c, 1] = law[10 + c]
        e = np.zeros((3, 3, size))
        exp_series(v, e)
        _right_times(e, law[1:10].copy().reshape(3, 3), out)
        return LAW_OK
    if kind == FRENET:
        frame = np.zeros((3, 3, size))
        if _frenet_frame(path_form, s, order, frame) != LAW_OK:
            return LAW_REFUSED
        _right_times(frame, law[1:10].copy().reshape(3, 3), out)
        return LAW_OK
    # KEYS
    count = int(law[1])
    knots = law[2 : 2 + count]
    lo, hi = knots[0], knots[count - 1]
    slack = 1e-9 * (1.0 + abs(lo) + abs(hi))
    if not lo - slack <= s <= hi + slack:
        return LAW_REFUSED
    i = np.searchsorted(knots, s, side="right") - 1
    i = min(max(i, 0), count - 2)
    delta = s - knots[i]
    base = 2 + count + 9 * count + 12 * i
    shifted = np.zeros((3, size))
    for m in range(min(size, 4)):
        for c in range(3):
            acc = 0.0
            for p in range(m, 4):
                acc += _COMB[p, m] * law[base + 3 * p + c] * delta ** (p - m)
            shifted[c, m] = acc
    e = np.zeros((3, 3, size))
    exp_series(shifted, e)
    rot = 2 + count + 9 * i
    for a in range(3):
        for k in range(3):
            for m in range(size):
                acc = 0.0
                for j in range(3):
                    acc += law[rot + 3 * a + j] * e[j, k, m]
                out[a, k, m] = acc
    return LAW_OK


def law_form(law) -> np.ndarray | None:
    """The law form (module docstring) of an orientation law, or None where a compiled step cannot
    evaluate it (a law of another class, or a ConstantOrientation() still without its rotation)."""
    from .orientation import ConstantOrientation, FrenetOrientation, KeyOrientations, TurningOrientation

    kind = type(law)
    if kind is ConstantOrientation and law.rotation0 is not None:
        return np.concatenate([[CONSTANT], law.rotation0.ravel()])
    if kind is TurningOrientation:
        return np.concatenate([[TURNING], law.rotation0.ravel(), law.rate, [law.s0]])
    if kind is FrenetOrientation:
        return np.concatenate([[FRENET], law.offset.ravel()])
    if kind is KeyOrientations:
        count = len(law.knots)
        return np.concatenate([[KEYS, count], law.knots, law.rotations.ravel(), law.cubics.ravel()])
    return None
