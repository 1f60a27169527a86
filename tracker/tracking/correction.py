"""The correction law: the local path that takes the tracked point back onto the desired path.

At every step the tracker follows, from the point P actually reached, the corrective path

.. math::  C(\\sigma) = R(s_c + d\\,\\sigma) + e^{-\\sigma/\\ell}\\, e_0 ,

where s_c is the closest point of the desired path R to P, e_0 = P − R(s_c) the offset
(e_0 ⊥ R'(s_c)), d = ±1 the direction of travel and ℓ the decay length. C(0) = P exactly, so
the speed ratios are solved on C's own geometry at P (:func:`corrective_coefficients`, in R's
arc length σ), and C
approaches R exponentially: its tangent differs from R's by at most |e_0|/ℓ and its curvature
by about |e_0|/ℓ², both small when ℓ is many offsets long (the tracker takes ℓ ≥ 20 |e_0|).

Why the offset stays bounded: a step of arc length Δ along C leaves P within the step's own
error ε (the neglected term of the series, O(λ^(p+1))) of C, so the offset obeys

.. math::  |e_{k+1}| \\le \\rho_k |e_k| + \\varepsilon_k, \\qquad \\rho_k = e^{-\\Delta_k/\\ell_k} < 1 .

With ℓ = 2Δ (the tracker's default) ρ = e^{-1/2} ≈ 0.61 and the offset settles at most at
ε / (1 − ρ) ≈ 2.5 ε: drift cannot build up, however long the path. The step control
(:mod:`tracker.tracking.stepping`) picks ε so that this stays well under the error limit, and the
tracker measures the distance after every step anyway.
"""

from __future__ import annotations

import numpy as np

from ..compiling.jit import njit


@njit
def corrective_coefficients(
    derivatives: np.ndarray, offset: np.ndarray, decay_length: float, direction: float
) -> np.ndarray:
    """Normalized coefficients ρ_j = C^{(j)}(0)/j! (order+1, d) in σ at σ = 0 of
    C(σ) = R(s + dσ) + exp(−σ/ℓ)·offset, from R's arc-length derivatives at s (rows 0..order):
    C^{(j)}(0) = d^j R^{(j)}(s) + offset (−1/ℓ)^j. A zero offset gives R itself, in the
    direction of travel d = ±1.

    σ is R's arc length, not C's (|C'| = √(1 + |e|²/ℓ²) off the path): the speed ratios are
    solved in this parameter (:func:`tracker.tracking.coordination.solve` takes any regular parameter),
    so their arc-length rates are rates of R's own arc length and no series reversion is needed."""
    rows = derivatives.shape[0]
    out = derivatives.copy()
    sign, decay, factorial = 1.0, 1.0, 1.0
    for j in range(rows):
        if j > 0:
            sign *= direction
            decay *= -1.0 / decay_length
            factorial *= j
        for r in range(derivatives.shape[1]):  # the task's dimension (3: a point)
            out[j, r] = (sign * derivatives[j, r] + offset[r] * decay) / factorial
    return out
