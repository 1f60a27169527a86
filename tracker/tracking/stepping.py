"""Step control from the error law: how far the leading joint may move in one step.

With order-p ratios the generated point leaves the followed path like |λ|^(p+1) (the error
law). The first neglected term is known from the same solve one order further: the order-(p+1)
equation reads P̃_{p+1} + J a_{p+1} = R̃_{p+1} + T σ_{p+1} (normalized coefficients), and the
order-p series has a_{p+1} = σ_{p+1} = 0, so its λ^(p+1) mismatch is J a_{p+1} − T σ_{p+1}. Only
the part normal to T moves P off the curve (a shift along T is a shift of the closest point),
so the distance after a step λ is predicted by

.. math::  \\varepsilon(\\lambda) = \\sum_{m \\le p} r_m |\\lambda|^m
           + \\big(|(I - T T^\\top) J a_{p+1}| + r_{p+1}\\big) |\\lambda|^{p+1},

with r_m the residuals of the equations (zero at a regular pose; at a singular pose the orders
the least-squares solution cannot match). :func:`largest_step` takes the largest |λ| whose
predicted error stays within a budget; the tracker then measures the real distance and
shrinks the step when it is over, as an embedded Runge–Kutta pair does.
"""

from __future__ import annotations

import numpy as np

from ..compiling.jit import njit
from ..kinematics._kernels import position

GROWTH = 2.0  # a step at most this many times the previous one
PLANNED, NO_FORWARD, AT_LIMIT = 0, 1, 2  # plan's status


@njit
def error_coefficients(
    jac: np.ndarray, tangent: np.ndarray, next_joint_coefficient: np.ndarray, residuals: np.ndarray
) -> np.ndarray:
    """c_1..c_{p+1} [m per unit λ^m] of ε(λ) = Σ c_m |λ|^m (module docstring).

    ``next_joint_coefficient`` is a_{p+1} (n,), the normalized order-(p+1) joint coefficient
    (the leading joint's is 0); ``residuals`` (p+1,) the normalized residuals of orders 1..p+1."""
    c = residuals.astype(np.float64).copy()
    rows = jac.shape[0]  # the task's dimension: jac (d, n), tangent (d,)
    mismatch = np.zeros(rows)  # J a_{p+1}
    for r in range(rows):
        for j in range(jac.shape[1]):
            mismatch[r] += jac[r, j] * next_joint_coefficient[j]
    along = 0.0
    for r in range(rows):
        along += mismatch[r] * tangent[r]
    normal = 0.0
    for r in range(rows):
        normal += (mismatch[r] - along * tangent[r]) ** 2
    c[-1] += np.sqrt(normal)
    return c


@njit
def predicted_error(coefficients: np.ndarray, lam: float) -> float:
    """ε(λ) = Σ_m c_m |λ|^m [m]."""
    x = abs(lam)
    out = 0.0
    for m in range(coefficients.shape[0] - 1, -1, -1):  # Horner in |λ|
        out = (out + coefficients[m]) * x
    return out


@njit
def largest_step(coefficients: np.ndarray, budget: float, cap: float) -> float:
    """The largest |λ| ≤ ``cap`` with ε(λ) ≤ ``budget`` (ε is increasing in |λ|: Newton from the
    right, where each term alone reaches the budget, converges from above)."""
    if predicted_error(coefficients, cap) <= budget:
        return cap
    x = cap
    for m in range(coefficients.shape[0]):
        if coefficients[m] > 0:
            x = min(x, (budget / coefficients[m]) ** (1.0 / (m + 1)))
    for _ in range(30):  # ε(x) − budget and ε'(x) by Horner (no powers: a power costs ~20 multiplies)
        value = slope = 0.0
        for m in range(coefficients.shape[0] - 1, -1, -1):
            c = coefficients[m] if coefficients[m] > 0 else 0.0  # a coefficient not > 0 (0, NaN) adds nothing
            value = value * x + c
            slope = slope * x + (m + 1) * c
        if slope <= 0.0:  # no coefficient > 0: ε ≡ 0 on the terms that count, every step fits
            return cap
        value = value * x - budget
        step = value / slope
        x -= step
        if abs(step) <= 1e-9 * x:
            break
    return max(x, 0.0)


@njit
def series_at(coefficients: np.ndarray, lam: float) -> float:
    """Σ_m c_m λ^m of a normalized series c (K+1,), by Horner."""
    out = 0.0
    for m in range(coefficients.shape[0] - 1, -1, -1):
        out = out * lam + coefficients[m]
    return out


@njit
def joints_at(a: np.ndarray, lam: float) -> np.ndarray:
    """q(λ) = Σ_m a[:, m] λ^m (n,) of normalized joint series a (n, K+1)."""
    q = np.empty(a.shape[0])
    for j in range(a.shape[0]):
        q[j] = series_at(a[j], lam)
    return q


@njit
def _inside(a: np.ndarray, lower: np.ndarray, upper: np.ndarray, lam: float) -> bool:
    for j in range(a.shape[0]):  # noqa: SIM110 (numba compiles no all() of a generator)
        if not lower[j] <= series_at(a[j], lam) <= upper[j]:
            return False
    return True


@njit
def plan(
    a_next: np.ndarray,
    sigma_next: np.ndarray,
    residuals: np.ndarray,
    jac: np.ndarray,
    tangent: np.ndarray,
    lead: int,
    scale: np.ndarray,
    max_step: float,
    last_lam: float,
    budget: float,
    fixed_step: float,
    to_end: float,
    lower: np.ndarray,
    upper: np.ndarray,
    tensor: np.ndarray,
    prismatic: np.ndarray,
) -> tuple[int, float, bool, float, np.ndarray, np.ndarray, float, np.ndarray]:
    """The signed step λ of the leading joint ``lead`` from the order-(p+1) solve at the zero
    position: normalized joint coefficients ``a_next`` (n, p+2), path-parameter coefficients
    ``sigma_next`` (p+2,) and residuals (p+1,), with the Jacobian and unit tangent there. The
    motion uses the order-p series a = a_next[:, :p+1], σ = sigma_next[:p+1]; order p+1 gives
    the error coefficients c (:func:`error_coefficients`).

    λ moves forward along the path (the sign of s', or of s'' where s' dwells; NO_FORWARD
    where neither moves P forward); its size is ``fixed_step`` if > 0, else the largest within
    ``budget`` (:func:`largest_step`) under the cap: ``max_step`` on every joint's motion at
    first order (scaled units), and GROWTH × ``last_lam`` (if > 0). Then, if s(λ) ≥ ``to_end``,
    λ is shortened to end there (finishing); if q(λ) leaves [``lower``, ``upper``], to the
    largest λ inside (bisection), AT_LIMIT where that is under 1 % of the step.

    Returns (status, λ, finishing, the largest first-order ratio |dq_i/dλ| in scaled units, c,
    q(λ), s(λ) and P(q(λ)), the chain's point there (its multilinear form ``tensor``, ``prismatic``)."""
    p = sigma_next.shape[0] - 2
    a, sigma = a_next[:, : p + 1], sigma_next[: p + 1]
    coefficients = error_coefficients(jac, tangent, a_next[:, p + 1], residuals)
    n = a.shape[0]
    ratio = 0.0  # with q̃ = q / D: dq̃_i/dq̃_lead = (dq_i/dq_lead) D_lead / D_i
    for j in range(n):
        ratio = max(ratio, abs(a[j, 1]) * scale[lead] / scale[j])
    if abs(sigma[1]) > 1e-9:
        sign = 1.0 if sigma[1] > 0 else -1.0
    elif p >= 2 and sigma[2] > 1e-9:
        sign = 1.0  # the path variable dwells (s' = 0); P still moves forward at second order
    else:
        return NO_FORWARD, 0.0, False, ratio, coefficients, a[:, 0].copy(), 0.0, np.zeros(3)
    cap = np.inf
    for j in range(n):
        cap = min(cap, scale[j] / max(abs(a[j, 1]), 1e-300))
    cap *= max_step
    if fixed_step > 0:
        magnitude = fixed_step
    else:
        if last_lam > 0:
            cap = min(cap, GROWTH * last_lam)
        magnitude = largest_step(coefficients, budget, cap)
    lam = sign * magnitude
    finishing = False
    if series_at(sigma, lam) >= to_end:  # do not run past the end: bisect s(λ) = to_end
        lo, hi = 0.0, lam
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if series_at(sigma, mid) < to_end:
                lo = mid
            else:
                hi = mid
        lam = 0.5 * (lo + hi)
        finishing = True
    if not _inside(a, lower, upper, lam):  # the largest λ inside the limits, by bisection
        lo, hi = 0.0, lam
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if _inside(a, lower, upper, mid):
                lo = mid
            else:
                hi = mid
        if abs(lo) < 1e-2 * abs(lam):
            return AT_LIMIT, lam, False, ratio, coefficients, joints_at(a, lam), series_at(sigma, lam), np.zeros(3)
        lam, finishing = lo, False
    q = joints_at(a, lam)
    point = np.zeros(3)
    position(tensor, prismatic, q, np.zeros((n, 3)), point)
    return PLANNED, lam, finishing, ratio, coefficients, q, series_at(sigma, lam), point
