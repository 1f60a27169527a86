"""Rotations as truncated Taylor series: the SO(3) arithmetic of pose paths and pose jets.

A *rotation series* is an array (3, 3, K+1) of normalized coefficients (last axis, as in
:mod:`tracker.kinematics.jets`): :math:`R(h) = \\sum_k R_k h^k`, ``R[..., k] * k!`` the k-th derivative.
This module owns the few operations pose paths and the pose solve need:

* products of matrix series (Cauchy products entry by entry, :func:`matmul`);
* the exponential of a *vector* series v(h) (its axis may turn), by Rodrigues' formula written
  with entire functions of x = |v|², so that no square root or division appears and v = 0 needs
  no special case:

  .. math::  \\operatorname{Exp}(v) = I + a(x)\\,[v]_\\times + b(x)\\,(v v^\\top - x I),\\qquad
             a(x) = \\sum_{k\\ge 0} \\frac{(-x)^k}{(2k+1)!},\\quad b(x) = \\sum_{k\\ge 0} \\frac{(-x)^k}{(2k+2)!}

  (a = sin θ/θ, b = (1 − cos θ)/θ², θ = |v|; [v]×² = v vᵀ − x I). The series a∘x, b∘x are
  summed by Horner's scheme on the series x(h) itself, with as many terms N as make the first
  neglected one, max(x_0, 1)^N/(2N)!, below 1e-22 (at most :data:`TERMS`: θ ≤ 2π);
* about a fixed axis u, Exp(α(h) u) = I + sin α [u]× + (1 − cos α)[u]×², with the series of
  sin α and cos α by their recurrences (:func:`tracker.kinematics.jets.sincos`): the correction's
  Exp(e^{-σ/ℓ} θ_0), O(K²);
* the angular rate ω = vee(R′ Rᵀ) (world frame) and the geodesic angle |log(Aᵀ B)|.
"""

from __future__ import annotations

from math import factorial

import numpy as np
import pinocchio as pin

from ..kinematics import jets

TERMS = 34  # terms of a(x), b(x) summed (module docstring)
_A = np.array([(-1.0) ** k / factorial(2 * k + 1) for k in range(TERMS)])
_B = np.array([(-1.0) ** k / factorial(2 * k + 2) for k in range(TERMS)])


def skew(v: np.ndarray) -> np.ndarray:
    """[v]× (..., 3, 3) of vectors (..., 3): [v]× w = v × w."""
    v = np.asarray(v, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def vee(m: np.ndarray) -> np.ndarray:
    """The vector of the skew part of (..., 3, 3) matrices: vee(½(M − Mᵀ)) (..., 3)."""
    m = np.asarray(m, dtype=float)
    return 0.5 * np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1)


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of matrix series a (i, j, K+1) and b (j, k, K+1): c_m = Σ_{l ≤ m} a_l b_{m−l}."""
    size = min(a.shape[-1], b.shape[-1])
    out = np.zeros((a.shape[0], b.shape[1], size))
    for m in range(size):
        out[..., m:] += np.einsum("ij,jkl->ikl", a[..., m], b[..., : size - m])
    return out


def constant(rotation: np.ndarray, size: int) -> np.ndarray:
    """The series (3, 3, size) of a constant matrix."""
    out = np.zeros((3, 3, size))
    out[..., 0] = rotation
    return out


def _horner(coefficients: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = np.zeros(x.shape)
    for c in coefficients[::-1]:
        out = jets.mul(out, x)
        out[0] += c
    return out


def _terms(x0: float) -> int:
    big = max(abs(x0), 1.0)
    for n in range(6, TERMS):
        if big**n / factorial(2 * n) < 1e-22:
            return n
    return TERMS


def exp_series(v: np.ndarray) -> np.ndarray:
    """Exp of a vector series v (3, K+1): the rotation series (3, 3, K+1) (module docstring)."""
    v = np.asarray(v, dtype=float)
    size = v.shape[-1]
    x = jets.mul(v[0], v[0]) + jets.mul(v[1], v[1]) + jets.mul(v[2], v[2])
    n = _terms(float(x[0]))
    a, b = _horner(_A[:n], x), _horner(_B[:n], x)
    out = np.zeros((3, 3, size))
    for i in range(3):
        out[i, i, 0] += 1.0
        out[i, i] -= jets.mul(b, x)
        for j in range(3):
            out[i, j] += jets.mul(b, jets.mul(v[i], v[j]))
    k = np.zeros((3, 3, size))
    k[0, 1], k[0, 2], k[1, 0], k[1, 2], k[2, 0], k[2, 1] = -v[2], v[1], v[2], -v[0], -v[1], v[0]
    return out + jets.mul(a, k)


def exp_axis_series(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Exp(α(h) u) (3, 3, K+1) for a unit ``axis`` u (3,) and an angle series α (K+1,) (module
    docstring)."""
    k = skew(np.asarray(axis, dtype=float))
    sin, cos = jets.sincos(np.asarray(angle, dtype=float))
    one_minus_cos = -cos
    one_minus_cos[0] += 1.0
    return (
        np.eye(3)[..., None] * (np.arange(sin.shape[-1]) == 0) + k[..., None] * sin + (k @ k)[..., None] * one_minus_cos
    )


def derivatives_from_series(series: np.ndarray) -> np.ndarray:
    """(K+1, 3, 3) derivatives R^(k) from a normalized series (3, 3, K+1)."""
    return np.moveaxis(series, -1, 0) * jets.factorials(series.shape[-1])[:, None, None]


def series_from_derivatives(derivatives: np.ndarray) -> np.ndarray:
    """The normalized series (3, 3, K+1) of derivatives (K+1, 3, 3)."""
    d = np.asarray(derivatives, dtype=float)
    return np.moveaxis(d / jets.factorials(d.shape[0])[:, None, None], 0, -1)


def angular_rate(derivatives: np.ndarray) -> np.ndarray:
    """ω = vee(R′ Rᵀ) (3,) from derivatives (K+1 ≥ 2, 3, 3): the world-frame angular rate."""
    return vee(derivatives[1] @ derivatives[0].T)


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """The geodesic angle |log(aᵀ b)| [rad] between two rotations (Pinocchio's log3)."""
    return float(np.linalg.norm(pin.log3(np.asarray(a, dtype=float).T @ np.asarray(b, dtype=float))))


def project(rotation: np.ndarray) -> np.ndarray:
    """The nearest rotation (SVD) to a 3×3 matrix, det +1."""
    u, _, vt = np.linalg.svd(np.asarray(rotation, dtype=float))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return u @ d @ vt
