"""The correction law: a local path that rejoins the desired path smoothly.

When the tracked point P is off the desired path R by more than the error limit, at the
closest point s_c with offset e_0 = P − R(s_c) (e_0 ⊥ R'(s_c)), a correction of length L
starts. The planned offset profile is w(u) e_0 with u = |s − s_c|/L the progress along R and
the blend :math:`w(u) = 1 - (10u^3 - 15u^4 + 6u^5)`: w(0) = 1, w(1) = 0, and w', w'' vanish
at both ends, so the corrective path starts with the desired tangent direction and
curvature (shifted by e_0) and rejoins R at s_c + L with R's tangent and curvature.

At every step of the correction, at progress u_k with actual offset e_k, the tracker follows
the corrective path that continues the planned profile from where it is, scaled to the
offset actually present:

.. math::  C_k(\\sigma) = R(s_k + d\\sigma) + \\frac{w(u_k + \\sigma/L)}{w(u_k)}\\, e_k .

C_k(0) = P exactly, so the speed ratios are solved on C_k's own geometry at P
(:func:`correction_derivatives`).

Why it converges: one step along C_k leaves P within the one-step error ε = O(Δλ^(p+1)) of
C_k, so e_{k+1} = e_k w(u_{k+1})/w(u_k) + ε_k. Unrolled,
e_K = w(u_K) (e_0 + Σ_k ε_k / w(u_{k+1})): each step's error is scaled down by the rest of
the blend, so drift does not accumulate along the correction as it does along R. The
correction ends two steps Δ before the rejoin point: beyond that the blend's Taylor
coefficients grow like (Δ / remaining length)^j and the series would stop converging.
With L ≥ 20Δ (the default: L = max(20|e_0|, 20Δ)) the planned offset left there is
w(0.9)|e_0| < 1% of e_0, plus the scaled-down drift. So a correction succeeds whenever the
drift of a few steps is well below the limit (the step is small enough for the order). The
blend's slope is at most 1.875|e_0|/L ≤ 0.1, so the corrective path's curvature stays close
to R's.
"""

from __future__ import annotations

import numpy as np

from .jets import factorials
from .paths import Path, arc_length_derivatives

# w(u) = 1 - 10u^3 + 15u^4 - 6u^5, ascending coefficients
BLEND = np.polynomial.Polynomial([1.0, 0.0, 0.0, -10.0, 15.0, -6.0])


def blend(u: float) -> float:
    """w(u), held at 0 past u = 1."""
    return float(BLEND(min(max(u, 0.0), 1.0)))


def correction_derivatives(desired: Path, s: float, offset, length: float, phase: float, order: int,
                           direction: int = 1) -> np.ndarray:
    """Arc-length derivatives (order+1, 3) at σ = 0 of
    C(σ) = R(s + dσ) + w(phase + σ/L)/w(phase) · offset (see the module docstring)."""
    offset = np.asarray(offset, dtype=float)
    d = 1.0 if direction >= 0 else -1.0
    size = order + 2
    derivs = desired.derivatives(s, order + 1)  # (order+2, 3) in s
    x = (derivs * (d ** np.arange(size) / factorials(size))[:, None]).T  # (3, order+2) in σ
    w0 = blend(phase)
    if w0 > 1e-12:
        shifted = BLEND(np.polynomial.Polynomial([phase, 1.0 / length]))  # w(phase + σ/L) in σ
        coef = np.zeros(size)
        c = shifted.coef[:size]
        coef[: len(c)] = c / w0
        x = x + offset[:, None] * coef[None, :]
    else:
        x[:, 0] += offset
    return arc_length_derivatives(x, order)
