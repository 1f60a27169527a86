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

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..checks import MAX_ORDER
from ..compiling import warm
from ..exceptions import (
    InvalidParameterError,
    JointSelectionError,
    LeadingJointDwellError,
    PathNotTrackableError,
    PointNotOnPathError,
)
from ..kinematics import _kernels as kinematic_kernels
from ..kinematics.chain import Chain, check_order
from ..kinematics.jets import factorials
from ..paths import Path
from ..paths._packed import packed
from ..paths.base import check_path, check_s
from . import _ratios_kernel, _solve_kernels
from .leading import (
    DEAD_COLUMN_RTOL,
    NEAR_SINGULAR_RTOL,
    REGULAR_RTOL,
    SINGULAR_RTOL,
    SWITCH_SHARE,
    choose_leading,
    jacobian_rank,
    joint_rates,
    keep_or_switch,
    lead_scores,
    singular_value_ratio,
    truncated_pinv,
)

DWELL_RTOL = 1e-9  # σ_min/σ_max of the coordination matrix below this is a dwell
NEAR_DWELL_CONDITION = 1e6  # a regular pose's coordination matrix above this condition number: a warning
RESIDUAL_RTOL = _solve_kernels.RESIDUAL_RTOL  # an equation holds below this residual (relative; compiled too)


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

    def joint_positions(self, lam: ArrayLike) -> np.ndarray:
        """q(λ) = q0 + Σ_i ratios[:, i-1] λ^i / i!, for an array of λ [rad or m of the leading
        joint]; shape (len(λ), n) (or (n,) for a scalar λ)."""
        return self.q0 + self._powers(lam) @ self.ratios.T

    def arc_length(self, lam: ArrayLike) -> np.ndarray:
        """s(λ) = s0 + Σ_i s^{(i)} λ^i / i!."""
        return self.s + self._powers(lam) @ self.arc_length_rates

    def _powers(self, lam: ArrayLike) -> np.ndarray:
        lam = np.asarray(lam, dtype=float)
        return lam[..., None] ** np.arange(1, self.order + 1) / factorials(self.order + 1)[1:]

    def is_exact(self, tol: float = 1e-9) -> bool:
        """True when every coordination equation holds to ``tol`` [m] (non-singular, on-path)."""
        return bool(self.residual <= tol)

    def table(self) -> str:
        """A text table: one row per joint, one column per order."""
        labels = [name + (" (lead)" if name == self.leading else "") for name in self.joint_names]
        width = max(14, *(len(label) for label in labels))  # long joint names widen the column
        head = f"{'joint':>{width}} " + " ".join(f"{f'd^{i}/dλ^{i}':>11}" for i in range(1, self.order + 1))
        rows = [head]
        for label, row in zip(labels, self.ratios, strict=False):
            rows.append(f"{label:>{width}} " + " ".join(f"{v:11.4f}" for v in row))
        rows.append(f"{'s':>{width}} " + " ".join(f"{v:11.4f}" for v in self.arc_length_rates))
        return "\n".join(rows)


def coordination_matrix(jac: np.ndarray, tangent: np.ndarray, lead: int) -> np.ndarray:
    """[J_others, -T] (..., 3, n): the matrix of every order's linear system for leading joint ``lead``."""
    others = [j for j in range(jac.shape[-1]) if j != lead]
    return np.concatenate([jac[..., others], -tangent[..., None]], axis=-1)


def _least_squares_inverse(mat: np.ndarray, column_scale: np.ndarray) -> np.ndarray:
    """Minimum-norm least-squares inverses (..., k, 3) of (..., 3, k) matrices in scaled unknowns:
    with M̃ = M D', x = D' M̃⁺ b; singular values below SINGULAR_RTOL·σ_max are dropped, the
    Jacobian's own rank tolerance (a singular pose's vanishing direction is not inverted)."""
    return column_scale[..., :, None] * truncated_pinv(mat * column_scale[..., None, :])


def solve_coefficients(
    chain: Chain,
    q0: np.ndarray,
    path_taylor: np.ndarray,
    lead: np.ndarray,
    order: int,
    jac: np.ndarray | None = None,
    rank: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The order-by-order solve for a batch of poses (shape (N, n) q0, (N, order+1, 3) path
    coefficients ρ_k = R^{(k)}(s0)/k!, (N,) leading-joint indices, -1 for "the best one"; the
    Jacobian (N, 3, n) and its rank (N,) if already known).

    Each order is solved with the pseudo-inverse of the coordination matrix [J_others, -T]:
    its inverse where it is regular (certified in scaled units, :mod:`tracker.tracking._solve_kernels`), the
    least-squares, minimum-norm one (scaled unknowns, SVD truncated below DWELL_RTOL·σ_max)
    where it is not (singular poses). Returns normalized joint coefficients a (N, n, order+1),
    arc-length coefficients σ (N, order+1), residuals (N, order), the Frobenius condition
    numbers (N,) of the matrix (inf where it is singular) and the leading joints (N,).
    """
    if jac is None:
        jac = chain.kinematics.jacobian(q0)
    scale = chain.joint_scale
    tangent = np.ascontiguousarray(path_taylor[:, 1])
    lead = np.array(lead, dtype=np.int64)
    undecided = lead < 0
    if np.any(undecided):
        sub_rank = None if rank is None else np.asarray(rank)[undecided]
        lead[undecided] = choose_leading(jac[undecided], tangent[undecided], scale, sub_rank)
    mat, pinv, regular, condition = _solve_kernels.prepare_batch(jac, tangent, lead, scale, DWELL_RTOL)
    if not np.all(regular):  # singular poses: least squares, minimum norm, by SVD
        others = np.array([np.append(np.delete(scale, j), 1.0) for j in lead[~regular]])
        pinv[~regular] = _least_squares_inverse(mat[~regular], others)
    a, sigma, residuals = _solve_kernels.solve_batch(
        chain.kinematics.tensor, chain.kinematics.prismatic, q0, path_taylor, lead, pinv, mat, order
    )
    return a, sigma, residuals, condition, lead


class Solution(NamedTuple):
    """The raw solve of one pose (:func:`solve`): the Jacobian ``jac`` (3, n) and its ``rank``,
    the leading joint ``lead``, normalized joint coefficients ``a`` (n, K+1), arc-length (or
    path-parameter) coefficients ``sigma`` (K+1,), normalized ``residuals`` (K,) and the
    ``condition`` number of the coordination matrix (inf where it is singular)."""

    jac: np.ndarray
    rank: int
    tangent: np.ndarray  # the unit tangent T
    lead: int
    a: np.ndarray
    sigma: np.ndarray
    residuals: np.ndarray
    condition: float
    certified: float  # the rank certificate of jac (tracker.tracking.leading.certified_ratio)


_RTOLS = (SINGULAR_RTOL, DEAD_COLUMN_RTOL, REGULAR_RTOL, DWELL_RTOL)


def solve(chain: Chain, q0: np.ndarray, taylor: np.ndarray, order: int, fixed: int = -1, current: int = -1) -> Solution:
    """Speed-ratio coefficients of orders 1..order at pose q0 for path coefficients ``taylor``
    (order+1, 3; ρ_k = C^{(k)}/k! in any regular parameter of the curve).

    The leading joint is ``fixed`` if ≥ 0; else the best one (:mod:`tracker.tracking.leading`), or the
    ``current`` one while it scores at least SWITCH_SHARE of the best. The regular case — full
    rank certified, a decided leading joint, a regular coordination matrix — is one compiled
    call (:func:`tracker.tracking._solve_kernels.solve_pose`); any other pose takes the general route: rank
    by SVD, the least-squares leading joint, the minimum-norm solve (:func:`solve_coefficients`)."""
    status, jac, certified, tangent, lead, a, sigma, residuals, condition = _solve_kernels.solve_pose(
        chain.kinematics.tensor, chain.kinematics.prismatic, chain.joint_scale, q0, taylor, fixed, current,
        SWITCH_SHARE, order, _RTOLS,
    )  # fmt: skip
    if status == _solve_kernels.SOLVED:
        return Solution(jac, chain.n_joints, tangent, int(lead), a, sigma, residuals, condition, certified)
    scale = chain.joint_scale
    rank = chain.n_joints if status != _solve_kernels.RANK_UNCERTAIN else int(jacobian_rank(jac, scale))
    if fixed < 0:
        best = int(choose_leading(jac, tangent, scale, rank))
        fixed = keep_or_switch(lead_scores(jac, tangent, scale), None if current < 0 else current, best)
    a, sigma, residuals, condition, leads = solve_coefficients(
        chain, q0[None], taylor[None], np.array([fixed]), order, jac[None], np.array([rank])
    )
    return Solution(jac, rank, tangent, int(leads[0]), a[0], sigma[0], residuals[0], float(condition[0]), certified)


def solve_local(
    chain: Chain,
    q0: np.ndarray,
    derivatives: np.ndarray,
    order: int,
    leading: str | int | None = None,
    s: float = 0.0,
    *,
    arc_length: bool = True,
) -> SpeedRatios:
    """Speed ratios at pose q0 for a path whose derivatives at P are ``derivatives`` (rows
    1..order: R', R'', …; row 0 is not used). ``leading`` is a joint name, an index, or None
    (the best joint, :mod:`tracker.tracking.leading`). No distance check: the tracker uses this to
    follow the local geometry from a point slightly off the path.

    ``arc_length``: the derivatives are in arc length (|R'| = 1, the tangent row is normalized
    against rounding). With False they are in any regular parameter σ of the curve, and the
    ``arc_length_rates`` are then the rates d^iσ/dλ^i: the equations P(q(λ)) = R(σ(λ)) hold in
    any parameter, the unknown σ(λ) absorbs it (the tracker's corrective paths use R's own arc
    length this way, with no series reversion)."""
    lead = -1 if leading is None else chain.joint_index(leading)
    derivatives = np.asarray(derivatives, dtype=np.float64)
    taylor = _solve_kernels.taylor_coefficients(derivatives, order, arc_length)  # a unit tangent in arc length
    return speed_ratios_of(chain, q0, solve(chain, q0, taylor, order, lead), s)


def speed_ratios_of(
    chain: Chain,
    q0: np.ndarray,
    solution: Solution,
    s: float = 0.0,
    order: int | None = None,
    on_surface: bool = True,
) -> SpeedRatios:
    """The :class:`SpeedRatios` of orders 1..``order`` (default: all) of a :class:`Solution`, with
    what it says about the pose: a LeadingJointDwellError where the leading joint cannot move P
    along the tangent at a regular pose, a warning near or at a singular pose, a
    PathNotTrackableError where a 2-joint chain's path leaves the surface it can reach.

    ``on_surface=False``: the caller measures where the ratios land and judges the step by that
    (the controller): a 2-joint chain's least-squares ratios are returned whatever their residual.
    A controller's step from a measured point e₀ off the path, C(τ) = R(s + τΔ) + (1 − τ) e₀, has
    C'(0) = Δ R' − e₀: the rounding of e₀ (~1e-16 m out of a planar chain's plane) over an advance
    Δ of 1e-8 m (the first cycle of a ramp) leaves the plane by 1e-8, relative, and fails the
    residual test of a path that is in it."""
    n, rank, jac, lead = chain.n_joints, solution.rank, solution.jac, solution.lead
    if order is None:
        order = solution.residuals.shape[0]
    if rank == n and not math.isfinite(solution.condition):
        rates = joint_rates(jac, solution.tangent, chain.joint_scale, rank)
        free = [chain.joint_names[j] for j in range(n) if j != lead and abs(rates[j]) > 1e-9 * np.max(np.abs(rates))]
        raise LeadingJointDwellError(
            f"leading joint {chain.joint_names[lead]!r} is at a dwell for this tangent (its rate is zero); "
            f"lead with one of {free}, or pass leading=None to choose",
            chain.joint_names[lead],
            free,
        )
    fact = factorials(order + 1)[1:]
    names = chain.joint_names
    result = SpeedRatios(
        joint_names=names,
        leading=names[lead],
        q0=np.array(q0, dtype=float),  # a copy: the caller's array may be edited in place afterwards
        s=float(s),
        ratios=solution.a[:, 1 : order + 1] * fact,
        arc_length_rates=solution.sigma[1 : order + 1] * fact,
        residuals=solution.residuals[:order] * fact,
        condition=solution.condition,
        rank=rank,
    )
    if rank == n and solution.certified < NEAR_SINGULAR_RTOL:
        ratio = float(singular_value_ratio(jac, chain.joint_scale))
        if ratio < NEAR_SINGULAR_RTOL:
            result = replace(
                result,
                warning=(
                    f"near a singular pose: σ_min/σ_max of the Jacobian is {ratio:.2g}; the ratios solve the "
                    f"equations exactly but are large (up to {np.abs(result.ratios).max():.3g})"
                ),
            )
    if rank == n and result.warning is None and solution.condition > NEAR_DWELL_CONDITION:
        result = replace(
            result,
            warning=(
                f"the leading joint {names[lead]!r} is near a dwell for this tangent (condition number "
                f"{solution.condition:.3g} of the coordination matrix): the ratios are large (up to "
                f"{np.abs(result.ratios).max():.3g}); lead with another joint, or pass leading=None to choose"
            ),
        )
    if rank == n == 3:  # three regular equations in three unknowns: nothing to check
        return result
    if rank < n:
        dwell = "the path variable dwells (ds/dλ = 0), so " if abs(result.arc_length_rates[0]) <= 1e-9 else ""
        return replace(
            result,
            warning=(
                f"singular pose: the Jacobian has rank {rank} < {n}; the coordination equations were solved in the "
                f"least-squares, minimum-norm sense. They hold to order {result.matched_order}; {dwell}the geometry of "
                f"the path is matched to order {result.geometric_order} (0: position only, 1: tangent, 2: curvature, …)"
            ),
        )
    if on_surface and result.matched_order < order:
        first = result.matched_order + 1
        raise PathNotTrackableError(
            f"a {n}-joint chain moves P on a surface; the path leaves it at order {first} (residual "
            f"{result.residuals[first - 1]:.3g} m). Give a path on the chain's surface (a planar chain: in its plane)"
        )
    return result


def speed_ratios(
    chain: Chain,
    q0: ArrayLike,
    path: Path,
    order: int,
    leading: str | int | None = None,
    s: float | None = None,
    tol: float = 1e-6,
) -> SpeedRatios:
    """Speed ratios of orders 1..order at pose ``q0`` for the desired ``path``.

    ``leading`` names (or indexes) the leading joint (default: the one farthest from a dwell). ``s`` is
    the path's arc length at P (default: the closest point; P must lie within ``tol`` [m]
    of the path). At a singular pose the result carries a ``warning`` (see SpeedRatios).

    Raises :class:`PointNotOnPathError`, :class:`LeadingJointDwellError`,
    :class:`PathNotTrackableError` (a 2-joint chain whose path leaves the surface it can
    reach) and the input errors of :meth:`Chain.check_q`.

    A regular pose on a path kind with compiled geometry (Line, Circle, Helix, FrenetPath,
    SplinePath, a tabled ParametricPath) is one compiled call after the checks
    (:func:`tracker.tracking._ratios_kernel.speed_ratios_path`); anything else takes the general route
    (:func:`_speed_ratios_general`), which is also what says why a pose is refused.
    """
    if not (type(order) is int and 1 <= order <= MAX_ORDER):  # the usual case passes check_order at once
        order = check_order(order)
    if type(q0) is np.ndarray and q0.dtype is _FLOAT64 and q0.shape == chain._shape:
        flags = q0.flags  # finite and inside the limits: checked in the compiled call (BAD_Q below)
        if not (flags.c_contiguous and flags.writeable):
            q0 = chain.check_q(q0, "q0", within_limits=True)
    else:
        q0 = chain.check_q(q0, "q0", within_limits=True)
    path = check_path(path)
    if not (type(tol) is float and 0.0 < tol < math.inf):  # the usual case, a positive float, at once
        try:
            tol = float(tol)
        except (TypeError, ValueError) as e:
            raise InvalidParameterError(f"tol must be a distance > 0 [m], got {tol!r}", "tol", tol) from e
        if not (np.isfinite(tol) and tol > 0):
            raise InvalidParameterError(f"tol must be a finite distance > 0 [m], got {tol!r}", "tol", tol)
    if leading is None:
        lead = -1
    else:
        try:
            lead = chain.joint_index(leading)
        except JointSelectionError:
            lead = -2  # no joint: refused by the general route, after the distance check (as before)
    blob = packed(path)
    if blob is None or (path.max_order is not None and order > path.max_order):
        return _speed_ratios_general(chain, q0, path, order, leading, s, tol, lead)
    s_in = math.nan if s is None else check_s(s, "s")
    out = np.empty((chain._shape[0] + 2, order))  # filled by the kernel: cheaper than an array it returns
    arguments = (chain.kernel_form, _CONSTANTS, blob, q0, s_in, order, lead, out)
    # every argument's type fixed by the checks above (float64 C arrays, a float, ints): the kernel's
    # compiled entry, without numba's look at each type (warm.entry)
    kernel = warm.entry(_ratios_kernel.speed_ratios_path, arguments)
    if kernel is None:  # compiling in the background
        return _speed_ratios_general(chain, q0, path, order, leading, s, tol, lead)
    status, s_at, distance, lead_used, condition = kernel(*arguments)
    if status == 0 and distance <= tol:  # _ratios_kernel.REGULAR, the usual case, first
        return _regular_ratios(chain, q0, s_at, lead_used, out, condition)
    if status == _ratios_kernel.BAD_Q:
        q0 = chain.check_q(q0, "q0", within_limits=True)  # says what is wrong
    return _speed_ratios_general(chain, q0, path, order, leading, s, tol, lead)


def _speed_ratios_general(
    chain: Chain,
    q0: np.ndarray,
    path: Path,
    order: int,
    leading: str | int | None,
    s: float | None,
    tol: float,
    lead: int,
) -> SpeedRatios:
    """:func:`speed_ratios` after its checks, by the Python route: the closest point and the
    derivatives by the path's methods, one compiled solve, and :func:`solve_local` wherever the
    pose is not regular (its warnings and errors)."""
    kin = chain.kinematics
    point = kinematic_kernels.position_one(kin.tensor, kin.prismatic, q0)
    s = path.closest(point).s if s is None else check_s(s, "s")
    derivatives = path.derivatives(float(s), order)
    status, distance, certified, lead_used, condition, out = _solve_kernels.speed_ratios_pose(
        kin.tensor, kin.prismatic, chain.joint_scale, q0, derivatives, point, lead, order, _POSE_TOLS,
        factorials(order + 1),
    )  # fmt: skip
    if distance > tol:
        raise PointNotOnPathError(
            f"the tracked point {np.round(point, 6).tolist()} is {distance:.3g} m from the path at s = {s:.6g} "
            f"(tolerance {tol:g} m); start from a pose on the path",
            distance,
        )
    regular = status == _solve_kernels.SOLVED and certified >= NEAR_SINGULAR_RTOL and condition <= NEAR_DWELL_CONDITION
    if regular and lead >= -1:  # nothing to say (the equations hold: UNMATCHED is not SOLVED): speed_ratios_of's
        return _regular_ratios(chain, q0, float(s), int(lead_used), out, condition)
    return solve_local(chain, q0, derivatives, order, leading, float(s))


_POSE_TOLS = np.array([*_RTOLS, SWITCH_SHARE])  # _solve_kernels.speed_ratios_pose's tolerances
# _ratios_kernel.speed_ratios_path's constants: those tolerances, the warnings' thresholds, then
# 0!, 1!, … (as jets.factorials gives them)
_CONSTANTS = np.concatenate([_POSE_TOLS, [NEAR_SINGULAR_RTOL, NEAR_DWELL_CONDITION, 0.0], factorials(MAX_ORDER + 3)])


def _regular_ratios(
    chain: Chain, q0: np.ndarray, s: float, lead: int, out: np.ndarray, condition: float
) -> SpeedRatios:
    """The SpeedRatios of a regular 3-joint pose with no warning from a kernel's ``out`` (n + 2,
    order: the ratios, the arc-length rates, the residuals), made without the frozen dataclass's
    field-by-field __init__ (the same fields, values and types as speed_ratios_of's)."""
    result = _new(SpeedRatios)
    names = list(chain._names)  # a new list: the result's own (as chain.joint_names gives)
    n = len(names)
    result.__dict__.update(
        joint_names=names,
        leading=names[lead],
        q0=q0.copy(),  # a copy: the caller's array may be edited in place afterwards
        s=s,
        ratios=out[:n],
        arc_length_rates=out[n],
        residuals=out[n + 1],
        condition=condition,
        rank=n,
        warning=None,
    )
    return result


_new = object.__new__
_FLOAT64 = np.dtype(np.float64)  # numpy's one native float64 dtype (an array's is it, or another byte order)
