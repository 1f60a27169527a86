"""Speed ratios of any order: the coordination equations, one linear solve per order.

With λ the leading joint, the other joints follow μ(λ) = Σ_i μ^{(i)} λ^i / i! (the speed
ratios μ^{(i)} = n^{(i)}, k^{(i)} of the paper's eq. 2). Order-p coordination asks the
generated path P(q(λ)) to match the desired path R(s) to order p, i.e. for some arc-length
function s(λ) = s_0 + Σ_i s^{(i)} λ^i / i!,

.. math::  P(q(\\lambda)) - R(s(\\lambda)) = O(\\lambda^{p+1}).

Compare the λ^p coefficients (normalized, x_p = x^{(p)}/p!). Both sides are linear in the
newest unknowns — P_p = P̃_p + J a_p (Faà di Bruno: the p-th joint coefficient enters only
through the Jacobian J, the paper's Appendix A) and R_p = R̃_p + T σ_p (only the first
derivative R' = T meets σ_p) — so order p is the linear system

.. math::  [\\,J_{\\text{others}} \\;\\; -T\\,] \\begin{bmatrix} a_p \\\\ \\sigma_p \\end{bmatrix}
           = \\tilde R_p - \\tilde P_p ,

with the *same* matrix at every order (factored once). Taking the cross product with T
eliminates σ_p and gives back the paper's eqs. (5), (8), (9), (10); keeping σ_p as an unknown
makes the system square (3×3, spatial) and hands over the arc-length rates s^{(i)} for free.
The matrix is singular exactly when T lies in the span of the other joints' columns — the
leading joint is at a dwell — or when J itself loses rank (a singular pose). For a 2-joint
chain the system is 3×2 and consistent when the path lies on the surface the point can
reach (a planar chain with a path in its plane); it is solved by least squares and its
residual is checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .chain import Chain, check_order
from .exceptions import (
    JointSelectionError,
    LeadingJointDwellError,
    PathNotTrackableError,
    PointNotOnPathError,
)
from .jets import factorials
from . import compiled
from .kinematics import ChainJet
from .paths import Path

SINGULAR_RTOL = 1e-9  # σ_min/σ_max of J below this is a singular pose
DWELL_RTOL = 1e-9  # σ_min/σ_max of the coordination matrix below this is a dwell
RESIDUAL_RTOL = 1e-9  # a coordination equation holds when its residual is below this (relative)


@dataclass(frozen=True)
class SpeedRatios:
    """The speed ratios of one pose.

    ``ratios[j, i-1]`` = d^i q_j / dλ^i at the zero position (the leading joint's row is
    [1, 0, …]); ``arc_length_rates[i-1]`` = d^i s / dλ^i. ``residuals[i-1]`` is the residual
    of the order-i coordination equation [m]; ``condition`` the condition number of their
    matrix; ``rank`` the rank of the chain's Jacobian. At a singular pose the equations are
    solved in the least-squares, minimum-norm sense and ``warning`` says what is still matched.
    """

    joint_names: list[str]
    leading: str
    q0: np.ndarray
    s: float
    ratios: np.ndarray
    arc_length_rates: np.ndarray
    residuals: np.ndarray = field(repr=False)
    condition: float = 1.0
    rank: int = 3
    warning: str | None = None

    @property
    def order(self) -> int:
        return int(self.ratios.shape[1])

    @property
    def residual(self) -> float:
        """The largest residual of the coordination equations [m]."""
        return float(np.max(self.residuals))

    @property
    def singular(self) -> bool:
        return self.rank < len(self.joint_names)

    @property
    def leading_index(self) -> int:
        return self.joint_names.index(self.leading)

    @cached_property
    def matched_order(self) -> int:
        """Highest p such that the coordination equations of orders 1..p all hold."""
        scale = max(1.0, np.abs(self.ratios).max(), np.abs(self.arc_length_rates).max())
        failing = np.flatnonzero(self.residuals > RESIDUAL_RTOL * scale)
        return int(failing[0]) if failing.size else self.order

    @property
    def geometric_order(self) -> int:
        """Order of contact of the generated path with the desired one, in arc length.

        The distance is O(λ^(m+1)) with m = matched_order; if the path variable dwells
        (s' = … = s^(d-1) = 0, first non-zero rate at order d), s ~ λ^d, so the distance is
        O(s^((m+1)/d)) and the geometry is matched to order ⌊(m+1)/d⌋ - 1 (0: position only).
        """
        rates = np.abs(self.arc_length_rates[: max(self.matched_order, 1)])
        nonzero = np.flatnonzero(rates > 1e-9 * max(1.0, float(rates.max(initial=0.0))))
        if nonzero.size == 0:
            return 0
        dwell = int(nonzero[0]) + 1
        return max((self.matched_order + 1) // dwell - 1, 0)

    def ratio(self, joint: str, order: int) -> float:
        """d^order q_joint / dλ^order."""
        return float(self.ratios[self.joint_names.index(joint), order - 1])

    def joint_positions(self, lam) -> np.ndarray:
        """q(λ) = q0 + Σ_i ratios[:, i-1] λ^i / i!, for an array of λ [rad or m of the leading
        joint]; shape (len(λ), n) (or (n,) for a scalar λ)."""
        return self.q0 + self._powers(lam) @ self.ratios.T

    def arc_length(self, lam) -> np.ndarray:
        """s(λ) = s0 + Σ_i s^{(i)} λ^i / i!."""
        return self.s + self._powers(lam) @ self.arc_length_rates

    def _powers(self, lam) -> np.ndarray:
        lam = np.asarray(lam, dtype=float)
        return lam[..., None] ** np.arange(1, self.order + 1) / factorials(self.order + 1)[1:]

    def is_exact(self, tol: float = 1e-9) -> bool:
        """True when every coordination equation holds to ``tol`` [m] (non-singular, on-path)."""
        return bool(self.residual <= tol)

    def table(self) -> str:
        """A text table: one row per joint, one column per order."""
        head = f"{'joint':>14} " + " ".join(f"{'d^%d/dλ^%d' % (i, i):>11}" for i in range(1, self.order + 1))
        rows = [head]
        for name, row in zip(self.joint_names, self.ratios):
            mark = " (lead)" if name == self.leading else ""
            rows.append(f"{name + mark:>14} " + " ".join(f"{v:11.4f}" for v in row))
        rows.append(f"{'s':>14} " + " ".join(f"{v:11.4f}" for v in self.arc_length_rates))
        return "\n".join(rows)


def _coordination_matrix(jac: np.ndarray, tangent: np.ndarray, lead: int) -> np.ndarray:
    others = [j for j in range(jac.shape[-1]) if j != lead]
    return np.concatenate([jac[..., others], -tangent[..., None]], axis=-1)


def normalized_volume(m: np.ndarray) -> np.ndarray:
    """|det| of a (..., 3, k) matrix's columns over the product of their lengths (k = 2: the
    area of the parallelogram), in [0, 1]: 1 for orthogonal columns, 0 when they are dependent.
    A cheap stand-in for σ_min/σ_max (both vanish together, at the same rate)."""
    norms = np.linalg.norm(m, axis=-2)
    if m.shape[-1] == 3:
        vol = np.abs(np.einsum("...i,...i->...", m[..., 0], np.cross(m[..., 1], m[..., 2])))
    else:
        vol = np.linalg.norm(np.cross(m[..., 0], m[..., 1]), axis=-1)
    return vol / np.maximum(np.prod(norms, axis=-1), 1e-300)


def _pseudo_inverse(mat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pseudo-inverses (..., k, 3) of (..., 3, k) matrices (k = 2 or 3) and their Frobenius
    condition numbers ‖M‖‖M⁺‖. Regular matrices by the adjugate (k = 3) or the normal
    equations (k = 2); the others by an SVD truncated below DWELL_RTOL·σ_max (least squares,
    minimum norm)."""
    k = mat.shape[-1]
    regular = normalized_volume(mat) > DWELL_RTOL
    pinv = np.zeros(mat.shape[:-2] + (k, 3))
    if k == 3:
        c1, c2, c3 = mat[..., 0], mat[..., 1], mat[..., 2]
        adj = np.stack([np.cross(c2, c3), np.cross(c3, c1), np.cross(c1, c2)], axis=-2)
        det = np.einsum("...i,...i->...", c1, adj[..., 0, :])
        with np.errstate(divide="ignore", invalid="ignore"):
            pinv = np.where(regular[..., None, None], adj / det[..., None, None], 0.0)
    else:
        gram = np.swapaxes(mat, -1, -2) @ mat
        det = gram[..., 0, 0] * gram[..., 1, 1] - gram[..., 0, 1] ** 2
        inv = np.stack([np.stack([gram[..., 1, 1], -gram[..., 0, 1]], -1),
                        np.stack([-gram[..., 0, 1], gram[..., 0, 0]], -1)], -2)
        with np.errstate(divide="ignore", invalid="ignore"):
            pinv = np.where(regular[..., None, None], (inv / det[..., None, None]) @ np.swapaxes(mat, -1, -2), 0.0)
    if not np.all(regular):
        bad = ~regular
        u, sv, vt = np.linalg.svd(mat[bad], full_matrices=False)
        inv_sv = np.where(sv > sv[..., :1] * DWELL_RTOL, 1.0 / np.maximum(sv, 1e-300), 0.0)
        pinv[bad] = np.swapaxes(vt, -1, -2) @ (inv_sv[..., None] * np.swapaxes(u, -1, -2))
    condition = np.linalg.norm(mat, axis=(-2, -1)) * np.linalg.norm(pinv, axis=(-2, -1))
    return pinv, np.where(regular, condition, np.inf)


def leading_scores(jac: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """For each choice of leading joint, the normalized volume of its coordination matrix,
    (..., n): 0 at a dwell of that joint. By Cramer's rule it is proportional to |q̇_j|·|J_j|
    (q̇ = J⁻¹T, the joint rates that move P along T): the share of P's motion the joint makes,
    whatever its units. Where every volume vanishes (T in the range of a singular Jacobian) the
    scores are |q̇_j|·|J_j| with the least-squares rates q̇ = J⁺T."""
    n = jac.shape[-1]
    mats = np.stack([_coordination_matrix(jac, tangent, j) for j in range(n)], axis=-3)  # (..., n, 3, n)
    scores = normalized_volume(mats)
    undecided = scores.max(axis=-1) <= DWELL_RTOL
    if np.any(undecided):
        rates = (np.linalg.pinv(jac[undecided]) @ tangent[undecided][..., None])[..., 0]
        scores[undecided] = np.abs(rates) * np.linalg.norm(jac[undecided], axis=-2)
    return scores


def choose_leading(jac: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """Index of the joint whose coordination matrix is best conditioned (farthest from a dwell)."""
    return np.argmax(leading_scores(jac, tangent), axis=-1)


def jacobian_rank(jac: np.ndarray) -> np.ndarray:
    """Rank of (..., 3, n) Jacobians: n unless the normalized volume is below SINGULAR_RTOL."""
    n = jac.shape[-1]
    if compiled.active():
        flat = np.ascontiguousarray(jac.reshape((-1,) + jac.shape[-2:]))
        full = (compiled.volumes(flat) > SINGULAR_RTOL).reshape(jac.shape[:-2])
    else:
        full = normalized_volume(jac) > SINGULAR_RTOL
    if full.ndim == 0 and full:
        return n
    if full.all():
        return np.full(jac.shape[:-2], n)
    sv = np.linalg.svd(jac, compute_uv=False)
    return np.where(full, n, np.sum(sv > sv[..., :1] * SINGULAR_RTOL, axis=-1))


def solve_coefficients(chain: Chain, q0: np.ndarray, path_taylor: np.ndarray, lead: np.ndarray, order: int,
                       jac: np.ndarray | None = None):
    """The order-by-order solve for a batch of poses (shape (N, n) q0, (N, order+1, 3) path
    coefficients ρ_k = R^{(k)}(s0)/k!, (N,) leading-joint indices, -1 for "the best one"; the
    Jacobian (N, 3, n) if already known).

    Each order is solved with the pseudo-inverse of the coordination matrix, truncated below
    DWELL_RTOL·σ_max: the exact solution where the matrix is regular, the least-squares,
    minimum-norm one where it is not (singular poses). Returns normalized joint coefficients
    a (N, n, order+1), arc-length coefficients σ (N, order+1), residuals (N, order), the
    Frobenius condition numbers (N,) of the matrix (inf where it is singular) and the leading
    joints (N,).
    """
    batch, n = q0.shape
    if jac is None:
        jac = chain.kinematics.jacobian(q0)
    tangent = path_taylor[:, 1]
    if compiled.active():
        lead = np.array(lead, dtype=np.int64)
        mat, pinv, lead, regular, condition = compiled.prepare_batch(jac, np.ascontiguousarray(tangent), lead,
                                                                     DWELL_RTOL)
        undecided = np.asarray(lead) < 0
        if np.any(undecided):  # no volume to choose by: least-squares rates (leading_scores)
            lead[undecided] = np.argmax(leading_scores(jac[undecided], tangent[undecided]), axis=-1)
            mat[undecided], pinv[undecided], _, regular[undecided], condition[undecided] = compiled.prepare_batch(
                jac[undecided], np.ascontiguousarray(tangent[undecided]), lead[undecided], DWELL_RTOL)
        if not np.all(regular):  # singular poses: least squares, minimum norm, by SVD
            pinv[~regular] = _pseudo_inverse(mat[~regular])[0]
        a, sigma, residuals = compiled.solve_batch(chain.kinematics.tensor, chain.kinematics.prismatic, q0,
                                                   path_taylor, lead, pinv, mat, order)
        return a, sigma, residuals, condition, lead
    if np.any(np.asarray(lead) < 0):
        lead = np.where(np.asarray(lead) < 0, choose_leading(jac, tangent), lead)
    rows = np.arange(batch)
    others = np.array([[j for j in range(n) if j != lead_j] for lead_j in lead])
    mat = np.concatenate([jac[rows[:, None], :, others].transpose(0, 2, 1), -tangent[..., None]], axis=-1)
    pinv, condition = _pseudo_inverse(mat)
    jet = ChainJet(chain.kinematics, q0, order)
    jet.a[rows, lead, 1] = 1.0
    sigma = np.zeros((batch, order + 1))
    powers = np.zeros((batch, order + 1, order + 1))  # powers[:, j, m] = [σ^j]_m
    residuals = np.zeros((batch, order))
    a_m = np.zeros((batch, n))
    for m in range(1, order + 1):
        p_known = jet.coefficient(m)
        if m >= 2:
            powers[:, 2 : m + 1, m] = (powers[:, 1:m, m - 1 : 0 : -1] @ sigma[:, 1:m, None])[..., 0]
            r_known = (powers[:, None, 2 : m + 1, m] @ path_taylor[:, 2 : m + 1])[:, 0]
            rhs = r_known - p_known
        else:
            rhs = -p_known
        x = (pinv @ rhs[..., None])[..., 0]
        residuals[:, m - 1] = np.linalg.norm((mat @ x[..., None])[..., 0] - rhs, axis=-1)
        a_m[rows[:, None], others] = x[:, :-1]
        jet.add_newest(m, a_m, jac)
        sigma[:, m] = x[:, -1]
        powers[:, 1, m] = x[:, -1]
    return jet.a, sigma, residuals, condition, lead


def solve_local(chain: Chain, q0: np.ndarray, derivatives: np.ndarray, order: int, leading: str | None = None,
                s: float = 0.0) -> SpeedRatios:
    """Speed ratios at pose q0 for a path whose arc-length derivatives at P are
    ``derivatives`` (rows 1..order: R', R'', …; row 0 is not used). No distance check: the
    tracker uses this to follow the local geometry from a point slightly off the path."""
    n = chain.n_joints
    jac = chain.kinematics.jacobian(q0)
    rank = int(jacobian_rank(jac))
    if leading is None:
        lead = -1
    else:
        if leading not in chain.joint_names:
            raise JointSelectionError(f"leading joint {leading!r} is not in the chain; joints: {chain.joint_names}")
        lead = chain.joint_names.index(leading)
    taylor = derivatives[: order + 1] / factorials(order + 1)[:, None]
    taylor[1] /= np.linalg.norm(taylor[1])  # the unit tangent
    a, sigma, residuals, condition, leads = solve_coefficients(chain, q0[None], taylor[None], np.array([lead]), order,
                                                               jac[None])
    lead = int(leads[0])
    tangent = taylor[1]
    if rank == n and not np.isfinite(condition[0]):
        rates = np.linalg.lstsq(jac, tangent, rcond=None)[0]
        free = [chain.joint_names[j] for j in range(n) if abs(rates[j]) > 1e-9 * np.max(np.abs(rates))]
        raise LeadingJointDwellError(
            f"leading joint {chain.joint_names[lead]!r} is at a dwell for this tangent (its rate is zero); "
            f"lead with one of {free}, or pass leading=None to choose")
    fact = factorials(order + 1)
    result = SpeedRatios(
        joint_names=chain.joint_names,
        leading=chain.joint_names[lead],
        q0=q0,
        s=float(s),
        ratios=a[0, :, 1:] * fact[1:],
        arc_length_rates=sigma[0, 1:] * fact[1:],
        residuals=residuals[0] * fact[1:],
        condition=float(condition[0]),
        rank=rank,
    )
    if rank == n == 3:  # three regular equations in three unknowns: nothing to check
        return result
    if rank < n:
        return replace(result, warning=(
            f"singular pose: the Jacobian has rank {rank} < {n}; the coordination equations were solved in the "
            f"least-squares, minimum-norm sense. They hold to order {result.matched_order}; the path variable "
            f"dwells where ds/dλ = 0 (here {result.arc_length_rates[0]:.3g}), and the geometry of the path is "
            f"matched to order {result.geometric_order} (1: tangent, 2: curvature, ...)"))
    if result.matched_order < order:
        first = result.matched_order + 1
        raise PathNotTrackableError(
            f"a {n}-joint chain moves P on a surface; the path leaves it at order {first} (residual "
            f"{result.residuals[first - 1]:.3g} m). Give a path on the chain's surface (a planar chain: in its plane)")
    return result


def speed_ratios(chain: Chain, q0, path: Path, order: int, leading: str | None = None,
                 s: float | None = None, tol: float = 1e-6) -> SpeedRatios:
    """Speed ratios of orders 1..order at pose ``q0`` for the desired ``path``.

    ``leading`` names the leading joint (default: the one farthest from a dwell). ``s`` is
    the path's arc length at P (default: the closest point; P must lie within ``tol`` [m]
    of the path). At a singular pose the result carries a ``warning`` (see SpeedRatios).

    Raises :class:`PointNotOnPathError`, :class:`LeadingJointDwellError`,
    :class:`PathNotTrackableError` (a 2-joint chain whose path leaves the surface it can
    reach) and the input errors of :meth:`Chain.check_q`.
    """
    order = check_order(order)
    q0 = chain.check_q(q0, "q0")
    point = chain.kinematics.position(q0)
    if s is None:
        s = path.closest(point).s
    derivatives = path.derivatives(float(s), order)
    distance = float(np.linalg.norm(derivatives[0] - point))
    if distance > tol:
        raise PointNotOnPathError(
            f"the tracked point {np.round(point, 6).tolist()} is {distance:.3g} m from the path at s = {s:.6g} "
            f"(tolerance {tol:g} m); start from a pose on the path", distance)
    return solve_local(chain, q0, derivatives, order, leading, float(s))
