"""The leading joint and the rank of the Jacobian, in length-scaled joint units.

A revolute column of J is in m/rad, a prismatic one in m/m; to compare them, a prismatic
coordinate is measured in units of the chain's length scale L (:attr:`Chain.length_scale`):
the scaled Jacobian is :math:`\\tilde J = J D` with D = diag(1 for revolute, L for prismatic).

**Rank.** From the singular values of :math:`\\tilde J` itself: a singular value below
``SINGULAR_RTOL`` × σ_max does not count. A vanishing column (P on a joint's axis) is a
vanishing singular value, so it is seen (a normalized volume, which divides by the column
lengths, cannot see it). A cheap certificate avoids the SVD in the usual case: for a 3×3
matrix σ_3 ≥ |det| / σ_1² and σ_1 ≤ ‖J‖_F, so |det| > rtol ‖J‖_F³ proves full rank
(3×2: σ_2 = |c_1 × c_2| / σ_1).

**Leading joint.** Leading with joint j, every order's system has the coordination matrix
:math:`M_j = [\\tilde J_{\\text{others}}, -T]`; its determinant (in scaled units) is the joint's
score. Where J is regular, Cramer's rule gives |det M_j| = |q̇_j| |det J̃| with
:math:`\\dot q = \\tilde J^{-1} T` the joint rates that move P along T, so the best joint is the
one that moves fastest, and leading with it makes every first-order ratio q̇_i/q̇_j at most 1.
Where J is singular the same score still finds a joint whose system is regular when there is
one: the equations are then solved exactly although J has lost rank — the tangent is tracked
with the path variable at a dwell, as the paper foresees. A joint whose column (nearly)
vanishes (P on its axis) never leads: it would "track" by not moving P at all. Where no
system is regular the least-squares rates :math:`\\tilde J^{+} T` decide.
Along a path the current leader is kept while its score is at least ``SWITCH_SHARE`` of the
best one's, which bounds every first-order ratio by 1/SWITCH_SHARE at a regular pose: a switch
happens before the ratios grow, not after.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import _solve_kernels

SINGULAR_RTOL = 1e-8  # σ_min/σ_max of the scaled Jacobian below this is a singular pose
NEAR_SINGULAR_RTOL = 1e-5  # ... below this (certified) a regular pose is reported as near-singular
DEAD_COLUMN_RTOL = 1e-6  # a scaled column shorter than this share of ‖J̃‖_F never leads
REGULAR_RTOL = 1e-9  # a coordination determinant below this (relative) is no score
SWITCH_SHARE = 0.5  # keep the leading joint while its rate is at least this share of the best


def scaled(jac: np.ndarray, scale: np.ndarray | None) -> np.ndarray:
    """J D, with D = diag(scale): (..., 3, n)."""
    return jac if scale is None else jac * scale


def _batch(jac: np.ndarray, scale: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(B, 3, n) contiguous Jacobians and the (n,) scale, for the kernels."""
    jac = np.asarray(jac, dtype=float)
    n = jac.shape[-1]
    flat = np.ascontiguousarray(jac.reshape(-1, 3, n))
    return flat, np.ones(n) if scale is None else np.ascontiguousarray(scale, dtype=float)


def certified_ratio(jac: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray | float:
    """|det(J D)| / ‖J D‖_F^n (n = 3; |c_1 × c_2| / ‖·‖_F² for n = 2), (...,) (a float for one): a lower bound of
    σ_min/σ_max (module docstring), zero exactly when the scaled Jacobian is singular."""
    flat, d = _batch(jac, scale)
    out = _solve_kernels.certified_ratios(flat, d)
    return out.reshape(np.shape(jac)[:-2]) if np.ndim(jac) > 2 else float(out[0])


def singular_value_ratio(jac: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """σ_min/σ_max of the scaled Jacobian(s), by SVD."""
    sv = np.linalg.svd(scaled(np.asarray(jac, dtype=float), scale), compute_uv=False)
    return sv[..., -1] / np.maximum(sv[..., 0], 1e-300)


def jacobian_rank(jac: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray | int:
    """Rank of (..., 3, n) Jacobians (n = 2 or 3) in scaled units (an int for one): singular values above
    SINGULAR_RTOL·σ_max (see the module docstring for the certificate that skips the SVD)."""
    jac = np.asarray(jac, dtype=float)
    n = jac.shape[-1]
    certain = certified_ratio(jac, scale) > SINGULAR_RTOL
    if np.all(certain):
        return np.full(jac.shape[:-2], n) if jac.ndim > 2 else n
    js = scaled(jac, scale)
    sv = np.linalg.svd(js, compute_uv=False)
    rank = np.sum(sv > sv[..., :1] * SINGULAR_RTOL, axis=-1)
    out = np.where(certain, n, rank)
    return out if js.ndim > 2 else int(out)


def truncated_pinv(m: np.ndarray, rtol: float = SINGULAR_RTOL) -> np.ndarray:
    """The minimum-norm least-squares inverse (..., k, r) of (..., r, k) matrices M, its singular
    values below ``rtol``·σ_max dropped: M⁺ = V Σ⁺ Uᵀ — the one truncated inverse of every route
    (a singular pose's vanishing direction is not inverted)."""
    u, sv, vt = np.linalg.svd(m, full_matrices=False)
    inv = np.where(sv > sv[..., :1] * rtol, 1.0 / np.maximum(sv, 1e-300), 0.0)
    return np.swapaxes(vt, -1, -2) @ (inv[..., None] * np.swapaxes(u, -1, -2))


def joint_rates(
    jac: np.ndarray, tangent: np.ndarray, scale: np.ndarray | None = None, rank: np.ndarray | int | None = None
) -> np.ndarray:
    """The scaled joint rates q̇ = (J D)⁺ T that move P along T, (..., n): exact where the
    Jacobian has full rank, least squares (minimum norm, truncated at SINGULAR_RTOL) where not."""
    js = scaled(np.asarray(jac, dtype=float), scale)
    t = np.asarray(tangent, dtype=float)
    n = js.shape[-1]
    if rank is None:
        rank = jacobian_rank(js)
    full = np.asarray(rank) == n
    if n == js.shape[-2] and np.all(full):  # a square Jacobian of full rank: its inverse
        return np.linalg.solve(js, t[..., None])[..., 0]
    return np.einsum("...ir,...r->...i", truncated_pinv(js), t)


def lead_scores(jac: np.ndarray, tangent: np.ndarray, scale: np.ndarray | None = None) -> np.ndarray:
    """|det [J̃_others, -T]| for each choice of leading joint (..., n), 0 for a joint whose scaled
    column is below DEAD_COLUMN_RTOL of ‖J̃‖_F (module docstring)."""
    return _scores(jac, tangent, scale)[0]


def _scores(jac: np.ndarray, tangent: ArrayLike, scale: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    flat, d = _batch(jac, scale)
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(tangent, dtype=float), (*np.shape(jac)[:-2], 3)))
    scores, best, decided = _solve_kernels.lead_scores(flat, t.reshape(-1, 3), d, DEAD_COLUMN_RTOL, REGULAR_RTOL)
    shape = np.shape(jac)[:-2]
    return scores.reshape((*shape, -1)), best.reshape(shape), decided.reshape(shape)


def choose_leading(
    jac: np.ndarray, tangent: np.ndarray, scale: np.ndarray | None = None, rank: np.ndarray | int | None = None
) -> np.ndarray | int:
    """Index of the best leading joint (...,) (an int for one): the largest score, or, where no coordination
    matrix is regular, the largest least-squares rate (never a dead column)."""
    _, best, decided = _scores(jac, tangent, scale)
    if np.all(decided):
        return best if best.ndim else int(best)
    js = scaled(np.asarray(jac, dtype=float), scale)
    norms = np.linalg.norm(js, axis=-2)
    frob = np.sqrt(np.sum(norms**2, axis=-1, keepdims=True))
    live = norms > DEAD_COLUMN_RTOL * frob
    # a dead column never leads, also where every rate is zero (T off the Jacobian's range)
    rates = np.where(live, np.abs(joint_rates(js, tangent, None, rank)), -1.0)
    out = np.where(decided, best, np.argmax(rates, axis=-1))
    return out if out.ndim else int(out)


def keep_or_switch(scores: np.ndarray, current: int | None, best: int) -> int:
    """The leading joint for the next step: the current one while its score is at least
    SWITCH_SHARE of the best one's (every first-order ratio then ≤ 1/SWITCH_SHARE), else ``best``
    (:func:`tracker.tracking._solve_kernels.keep_or_switch`, the rule every compiled route calls)."""
    current = -1 if current is None else int(current)
    return int(_solve_kernels.keep_or_switch(np.asarray(scores, dtype=float), current, int(best), SWITCH_SHARE))
