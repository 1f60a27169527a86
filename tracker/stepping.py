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


def error_coefficients(
    jac: np.ndarray, tangent: np.ndarray, next_joint_coefficient: np.ndarray, residuals: np.ndarray
) -> np.ndarray:
    """c_1..c_{p+1} [m per unit λ^m] of ε(λ) = Σ c_m |λ|^m (module docstring).

    ``next_joint_coefficient`` is a_{p+1} (n,), the normalized order-(p+1) joint coefficient
    (the leading joint's is 0); ``residuals`` (p+1,) the normalized residuals of orders 1..p+1."""
    c = np.array(residuals, dtype=float)
    mismatch = jac @ next_joint_coefficient
    normal = mismatch - (mismatch @ tangent) * tangent
    c[-1] += float(np.linalg.norm(normal))
    return c


def predicted_error(coefficients: np.ndarray, lam: float) -> float:
    """ε(λ) = Σ_m c_m |λ|^m [m]."""
    x = abs(lam)
    return float(sum(c * x ** (m + 1) for m, c in enumerate(coefficients)))


def largest_step(coefficients: np.ndarray, budget: float, cap: float) -> float:
    """The largest |λ| ≤ ``cap`` with ε(λ) ≤ ``budget`` (ε is increasing in |λ|: Newton from the
    right, where each term alone reaches the budget, converges from above)."""
    terms = [(m + 1, c) for m, c in enumerate(coefficients) if c > 0]
    if not terms or predicted_error(coefficients, cap) <= budget:
        return cap
    x = min(min((budget / c) ** (1.0 / m) for m, c in terms), cap)
    for _ in range(30):
        value = sum(c * x**m for m, c in terms) - budget
        slope = sum(m * c * x ** (m - 1) for m, c in terms)
        step = value / slope
        x -= step
        if abs(step) <= 1e-9 * x:
            break
    return max(float(x), 0.0)


def lambda_within(fits, lam: float, iterations: int = 50) -> float:
    """The largest λ' between 0 and ``lam`` (same sign) with ``fits(λ')`` true, by bisection,
    given fits(0) is true and fits(lam) is false."""
    lo, hi = 0.0, lam
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return lo


def lambda_to_reach(progress_of, target: float, lam: float, iterations: int = 60) -> float:
    """The λ between 0 and ``lam`` where the increasing function progress_of(λ) reaches ``target``."""
    lo, hi = 0.0, lam
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if progress_of(mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
