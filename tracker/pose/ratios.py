"""Pose speed ratios of any order: the 6×6 coordination equations, one linear solve per order.

With λ the leading joint and the others following q(λ) = q0 + Σ_i q^{(i)} λ^i/i!, order-p
coordination asks the frame's pose to match the pose path's to order p for some arc-length
function s(λ): P(q(λ)) − C(s(λ)) = O(λ^{p+1}) and R(q(λ)) R_d(s(λ))ᵀ = I + O(λ^{p+1}).

**Position rows** are those of :mod:`tracker.tracking.coordination`: P_p = P̃_p + J_v a_p and
C_p = C̃_p + T σ_p (normalized coefficients; only the Jacobian meets the newest joint
coefficient a_p, only the tangent the newest σ_p).

**Orientation rows.** Let E(λ) = R(q(λ)) R_d(s(λ))ᵀ and suppose orders < p match, so that
R_i = Q_i for i < p (Q the path's rotation series in λ). The λ^p coefficient of E is then
E_p = Σ_{i+j=p} R_i Q_jᵀ = (R_p − Q_p) R_0ᵀ + [λ^p of Q Qᵀ = I] = (R_p − Q_p) R_0ᵀ, and
E Eᵀ = I forces E_p + E_pᵀ = 0: E_p is skew, a 3-vector. The newest unknowns enter as
R_p = R̃_p + [J_ω a_p]× R_0 (the angular Jacobian) and Q_p = Q̃_p + [ω]× R_0 σ_p, with
ω = vee(R_d′ R_dᵀ) the path's angular rate in s. So E_p = 0 reads

.. math::  J_\\omega a_p - \\omega\\,\\sigma_p = \\operatorname{vee}\\big((\\tilde Q_p - \\tilde R_p) R_0^\\top\\big),

and with the position rows, order p is the square system

.. math::  [\\,J_{\\text{others}} \\;\\; -V\\,] \\begin{bmatrix} a_p \\\\ \\sigma_p \\end{bmatrix}
           = \\begin{bmatrix} \\tilde C_p - \\tilde P_p \\\\ \\operatorname{vee}((\\tilde Q_p - \\tilde R_p) R_0^\\top)
             \\end{bmatrix}, \\qquad V = \\begin{bmatrix} T \\\\ \\omega \\end{bmatrix},

the same matrix at every order. With the position rows alone and 3 joints it *is*
:mod:`tracker.tracking.coordination`'s system (``task="point"``; the numbers agree to rounding).

**Scaling, rank and the leading joint** (:mod:`tracker.tracking.leading`, one level up): rows and unknowns
are made comparable by the chain's length scale L, J̃ = W J D with W = diag(1/L·I, I), the
σ column scaled by L (Ṽ = [T; L ω]). The rank of J̃ is counted by its singular values above
SINGULAR_RTOL·σ_max; the certificate |det J̃| / ‖J̃‖_F^n ≤ σ_min/σ_max skips the SVD where it
proves the pose far from singular. Joint j's score is |det M̃_j| = |det J̃| |x_j| (Cramer, J̃ x = Ṽ):
the best joint is the one that moves fastest, and the current one is kept while it scores at
least SWITCH_SHARE of the best. Where J̃ is singular (the wrist aligned, the elbow straight, the
wrist over the shoulder axis) a score may still be regular; where none is, the joint of largest
least-squares rate leads and the equations are solved in the least-squares, minimum-norm sense:
a joint whose rate vanishes (it dwells for this motion) never leads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..checks import check_order, check_positive
from ..exceptions import (
    InvalidParameterError,
    InvalidPathError,
    LeadingJointDwellError,
    OrientationNotOnPathError,
    PointNotOnPathError,
)
from ..kinematics.jets import factorials
from ..paths import Path
from ..paths.base import check_s
from ..tracking import _solve_kernels
from ..tracking.coordination import DWELL_RTOL, NEAR_DWELL_CONDITION, RESIDUAL_RTOL, SpeedRatios
from ..tracking.leading import (
    DEAD_COLUMN_RTOL,
    NEAR_SINGULAR_RTOL,
    REGULAR_RTOL,
    SINGULAR_RTOL,
    keep_or_switch,
    truncated_pinv,
)
from . import _kernels, _series_kernels, _step_kernels, so3
from .chain import PoseChain
from .orientation import PosePath

TASKS = {"pose": 6, "point": 3}


class PoseSolution(NamedTuple):
    """The raw solve of one pose (:func:`solve`): the Jacobian ``jac`` (rows, n), its ``rank`` and
    σ_min/σ_max ``singular_ratio`` (scaled), the path's ``velocity`` V (rows,) = [T; ω], the
    leading joint ``lead``, normalized joint coefficients ``a`` (n, K+1), arc-length coefficients
    ``sigma`` (K+1,), normalized ``residuals`` (2, K) (position [m], orientation [rad]) and the
    ``condition`` number of the scaled coordination matrix (inf where it is singular)."""

    jac: np.ndarray
    rank: int
    singular_ratio: float
    velocity: np.ndarray
    lead: int
    a: np.ndarray
    sigma: np.ndarray
    residuals: np.ndarray
    condition: float


def _scaled(
    pchain: PoseChain, jac: np.ndarray, velocity: np.ndarray, rows: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    w = pchain.row_scale[:rows] if rows == 6 else np.full(3, 1.0 / pchain.length_scale)
    d = pchain.joint_scale
    return w, d, jac * w[:, None] * d[None, :], velocity * w * pchain.length_scale


def scores(js: np.ndarray, vs: np.ndarray) -> tuple[np.ndarray, bool]:
    """|det M̃_j| for each leading joint j (M̃_j: J̃ with column j replaced by Ṽ, up to the order of
    columns), 0 for a column shorter than DEAD_COLUMN_RTOL·‖J̃‖_F; and whether the best counts
    (above REGULAR_RTOL·‖J̃‖_F^(n−1)·|Ṽ|)."""
    n = js.shape[1]
    stack = np.repeat(js[None], n, axis=0)
    stack[np.arange(n), :, np.arange(n)] = vs
    out = np.abs(np.linalg.det(stack))
    frob = float(np.linalg.norm(js))
    out[np.linalg.norm(js, axis=0) <= DEAD_COLUMN_RTOL * frob] = 0.0
    return out, bool(out.max() > REGULAR_RTOL * frob ** (n - 1) * float(np.linalg.norm(vs)))


def least_squares_rates(js: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """The scaled joint rates J̃⁺ Ṽ (minimum norm, truncated at SINGULAR_RTOL)."""
    return truncated_pinv(js) @ vs


def choose_lead(js: np.ndarray, vs: np.ndarray, current: int = -1) -> tuple[int, np.ndarray]:
    """The leading joint (module docstring) and the scores."""
    sc, decided = scores(js, vs)
    if decided:
        best = int(np.argmax(sc))
        return keep_or_switch(sc, None if current < 0 else current, best), sc
    frob = float(np.linalg.norm(js))
    live = np.linalg.norm(js, axis=0) > DEAD_COLUMN_RTOL * frob
    rates = np.where(live, np.abs(least_squares_rates(js, vs)), -1.0)
    return int(np.argmax(rates)), sc


def solve(
    pchain: PoseChain,
    q0: np.ndarray,
    taylor: np.ndarray,
    rot_taylor: np.ndarray,
    order: int,
    fixed: int = -1,
    current: int = -1,
    rows: int = 6,
) -> PoseSolution:
    """Pose speed-ratio coefficients of orders 1..order at q0 for the followed path's normalized
    coefficients ``taylor`` (order+1, 3) and ``rot_taylor`` (order+1, 3, 3) in a regular parameter
    σ; ``fixed`` ≥ 0 the leading joint, else the best one, or ``current`` while it scores at least
    SWITCH_SHARE of the best (module docstring)."""
    q0 = np.ascontiguousarray(q0, dtype=float)
    n = q0.shape[0]
    _, _, jac6 = _kernels.pose_jacobian(pchain.tensor, pchain.rot, pchain.prismatic, q0)
    omega = so3.vee(rot_taylor[1] @ rot_taylor[0].T) if rows == 6 else np.zeros(3)
    velocity = np.concatenate([taylor[1], omega])[:rows]
    jac = jac6[:rows]
    w, d, js, vs = _scaled(pchain, jac, velocity, rows)
    frob = float(np.linalg.norm(js))
    certified = abs(float(np.linalg.det(js))) / max(frob**n, 1e-300)
    if certified > NEAR_SINGULAR_RTOL:
        rank, ratio = n, certified  # a lower bound of σ_min/σ_max: far from singular
    else:
        sv = np.linalg.svd(js, compute_uv=False)
        rank, ratio = int(np.sum(sv > sv[0] * SINGULAR_RTOL)), float(sv[-1] / max(sv[0], 1e-300))
    lead = fixed if fixed >= 0 else choose_lead(js, vs, current)[0]
    others = [j for j in range(n) if j != lead]
    mat = np.concatenate([jac[:, others], -velocity[:, None]], axis=1)
    scaled_mat = np.concatenate([js[:, others], -vs[:, None]], axis=1)
    column = np.append(d[others], pchain.length_scale)
    sv = np.linalg.svd(scaled_mat, compute_uv=False)
    if sv[-1] > DWELL_RTOL * sv[0]:
        inverse = np.linalg.inv(scaled_mat)
        condition = float(sv[0] / sv[-1])
    else:
        inverse = truncated_pinv(scaled_mat)
        condition = math.inf
    pinv = np.ascontiguousarray(column[:, None] * inverse * w[None, :])
    a, sigma, residuals = _kernels.solve_task(
        pchain.tensor, pchain.rot, pchain.prismatic, q0, np.ascontiguousarray(taylor, dtype=float),
        np.ascontiguousarray(rot_taylor, dtype=float), lead, pinv, np.ascontiguousarray(mat), order, rows,
    )  # fmt: skip
    return PoseSolution(jac, rank, ratio, velocity, int(lead), a, sigma, residuals, condition)


def solve_compiled(
    pchain: PoseChain,
    q0: np.ndarray,
    taylor: np.ndarray,
    rot_taylor: np.ndarray,
    order: int,
    fixed: int = -1,
    current: int = -1,
    rows: int = 6,
) -> PoseSolution:
    """:func:`solve` by one compiled call (:func:`tracker.pose._step_kernels.solve`: the jets by
    transform series), and by :func:`solve` itself where that call leaves the decision to it (a
    singular pose, no score deciding the leading joint, a dwell)."""
    q0 = np.ascontiguousarray(q0, dtype=float)
    taylor = np.ascontiguousarray(taylor, dtype=float)
    rot_taylor = np.ascontiguousarray(rot_taylor, dtype=float)
    out = _step_kernels.solve(
        pchain.links, pchain.tip, pchain.axes, pchain.prismatic, pchain.row_scale, pchain.joint_scale,
        pchain.length_scale, q0, taylor, rot_taylor, order, fixed, current, rows,
    )  # fmt: skip
    if out[0] != _step_kernels.SOLVED:
        return solve(pchain, q0, taylor, rot_taylor, order, fixed, current, rows)
    _, jac, rank, ratio, velocity, lead, a, sigma, residuals, condition = out
    return PoseSolution(jac, int(rank), float(ratio), velocity, int(lead), a, sigma, residuals, float(condition))


@dataclass(frozen=True)
class PoseSpeedRatios(SpeedRatios):
    """The speed ratios of one pose of a pose task: :class:`tracker.SpeedRatios`' fields, with
    ``residuals`` the position rows' [m] and ``angle_residuals`` the orientation rows' [rad] of each
    order, and ``singular_ratio`` σ_min/σ_max of the length-scaled Jacobian (a lower bound where
    it is far from singular)."""

    angle_residuals: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    singular_ratio: float = 1.0

    @property
    def angle_residual(self) -> float:
        return float(np.max(self.angle_residuals, initial=0.0))

    @cached_property
    def matched_order(self) -> int:
        """Highest p such that the coordination equations of orders 1..p all hold (both groups)."""
        scale = max(1.0, np.abs(self.ratios).max(), np.abs(self.arc_length_rates).max())
        worst = np.maximum(self.residuals, self.angle_residuals) if self.angle_residuals.size else self.residuals
        failing = np.flatnonzero(worst > RESIDUAL_RTOL * scale)
        return int(failing[0]) if failing.size else self.order

    def is_exact(self, tol: float = 1e-9) -> bool:
        return bool(self.residual <= tol and self.angle_residual <= tol)


def ratios_of(
    pchain: PoseChain, q0: np.ndarray, solution: PoseSolution, s: float = 0.0, order: int | None = None
) -> PoseSpeedRatios:
    """The :class:`PoseSpeedRatios` of orders 1..``order`` of a :class:`PoseSolution`, with what it
    says of the pose: LeadingJointDwellError where a (fixed) leading joint dwells at a regular
    pose, a warning near or at a singular pose or near a dwell."""
    n, rank, lead = pchain.n_joints, solution.rank, solution.lead
    names = pchain.joint_names
    if order is None:
        order = solution.residuals.shape[1]
    if rank == n and not math.isfinite(solution.condition):
        _, _, js, vs = _scaled(pchain, solution.jac, solution.velocity, solution.jac.shape[0])
        rates = np.linalg.solve(js, vs)
        free = [names[j] for j in range(n) if j != lead and abs(rates[j]) > 1e-9 * np.max(np.abs(rates))]
        raise LeadingJointDwellError(
            f"leading joint {names[lead]!r} is at a dwell for this motion of the pose (its rate is zero); lead with "
            f"one of {free}, or pass leading=None to choose",
            names[lead],
            free,
        )
    fact = factorials(order + 1)[1:]
    result = PoseSpeedRatios(
        joint_names=names,
        leading=names[lead],
        q0=np.array(q0, dtype=float),
        s=float(s),
        ratios=solution.a[:, 1 : order + 1] * fact,
        arc_length_rates=solution.sigma[1 : order + 1] * fact,
        residuals=solution.residuals[0, :order] * fact,
        condition=solution.condition,
        rank=rank,
        angle_residuals=solution.residuals[1, :order] * fact,
        singular_ratio=solution.singular_ratio,
    )
    if rank < n:
        dwell = "the path variable dwells (ds/dλ = 0), so " if abs(result.arc_length_rates[0]) <= 1e-9 else ""
        return replace(
            result,
            warning=(
                f"singular pose: the length-scaled Jacobian has rank {rank} < {n} (σ_min/σ_max = "
                f"{solution.singular_ratio:.2g}); the coordination equations were solved in the least-squares, "
                f"minimum-norm sense with {names[lead]!r} leading. They hold to order {result.matched_order}; {dwell}"
                f"the pose path is matched to order {result.geometric_order} (0: position only, 1: tangent, …)"
            ),
        )
    if solution.singular_ratio < NEAR_SINGULAR_RTOL:
        return replace(
            result,
            warning=(
                f"near a singular pose: σ_min/σ_max of the length-scaled Jacobian is {solution.singular_ratio:.2g}; "
                f"the ratios solve the equations exactly but are large (up to {np.abs(result.ratios).max():.3g})"
            ),
        )
    if solution.condition > NEAR_DWELL_CONDITION:
        return replace(
            result,
            warning=(
                f"the leading joint {names[lead]!r} is near a dwell for this motion (condition number "
                f"{solution.condition:.3g} of the coordination matrix): the ratios are large (up to "
                f"{np.abs(result.ratios).max():.3g}); lead with another joint, or pass leading=None to choose"
            ),
        )
    return result


def path_coefficients(
    pose_path: PosePath | Path, s: float, order: int, task: str = "pose", use_kernels: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Normalized coefficients in arc length at s: position (order+1, 3) with a unit tangent, and
    rotation (order+1, 3, 3) (zeros for the point task); the rotation by the law's compiled series
    where the path and the law have kernel forms (``use_kernels``)."""
    derivatives = np.ascontiguousarray(pose_path.derivatives(s, order), dtype=float)
    taylor = _solve_kernels.taylor_coefficients(derivatives, order, True)
    if task == "point":
        return taylor, np.zeros((order + 1, 3, 3))
    if not isinstance(pose_path, PosePath):
        raise InvalidPathError(f"the pose task takes a PosePath, got {type(pose_path).__name__}")
    forms = getattr(pose_path, "kernel_forms", None) if use_kernels else None
    if forms is not None:
        form, law = forms
        series = np.zeros((3, 3, order + 1))
        if _series_kernels.law_series(law, form, pose_path._check(s), order, series) == _series_kernels.LAW_OK:
            return taylor, np.ascontiguousarray(np.moveaxis(series, -1, 0))
    return taylor, np.ascontiguousarray(np.moveaxis(pose_path.rotation_series(s, order), -1, 0))


def pose_speed_ratios(
    pchain: PoseChain,
    q0: ArrayLike,
    pose_path: PosePath | Path,
    order: int,
    leading: str | int | None = None,
    s: float | None = None,
    tol: float = 1e-6,
    angle_tol: float = 1e-6,
    task: str = "pose",
    compiled: bool = True,
) -> PoseSpeedRatios:
    """Speed ratios of orders 1..order at ``q0`` for the pose path ``pose_path``
    (:class:`PosePath`): the frame's origin within ``tol`` [m] of the position path at ``s``
    (default: the closest point) and its orientation within ``angle_tol`` [rad] of the path's
    there. ``leading`` names (or indexes) the leading joint (default: the best). ``task="point"`` solves the
    position rows alone (a 3-joint chain and any :class:`tracker.Path`): the point case.

    ``compiled=False`` takes the numpy route throughout (:func:`solve`, the orientation laws'
    numpy series): the reference the compiled one is tested against.

    Raises :class:`PointNotOnPathError`, :class:`OrientationNotOnPathError`,
    :class:`LeadingJointDwellError` and the input errors of the chain and the path."""
    order = check_order(order)
    if task not in TASKS:
        raise InvalidParameterError(f"task must be one of {sorted(TASKS)}, got {task!r}", "task", task)
    rows = TASKS[task]
    if not isinstance(pchain, PoseChain):
        raise InvalidParameterError(
            f"pchain must be a PoseChain (tracker.pose.load_pose_chain), got {type(pchain).__name__}", "pchain", pchain
        )
    if pchain.n_joints != rows:
        raise InvalidParameterError(
            f"the {task} task needs {rows} joints, the chain has {pchain.n_joints}: {pchain.joint_names}", "task", task
        )
    if task == "pose" and not isinstance(pose_path, PosePath):
        raise InvalidPathError(
            f"pose_path must be a PosePath (a position path and an orientation law), got {type(pose_path).__name__}"
        )
    if task == "point" and not isinstance(pose_path, (Path, PosePath)):
        raise InvalidPathError(f"the point task takes a tracker Path, got {type(pose_path).__name__}")
    tol = check_positive(tol, "tol", "m")
    angle_tol = check_positive(angle_tol, "angle_tol", "rad")
    q0 = np.array(pchain.check_q(q0, "q0", within_limits=True), dtype=float)
    s = None if s is None else check_s(s, "s")
    lead = -1 if leading is None else pchain.chain.joint_index(leading)
    forms = getattr(pose_path, "kernel_forms", None) if compiled and task == "pose" else None
    max_order = (
        getattr(pose_path.path, "max_order", None) if forms is not None and isinstance(pose_path, PosePath) else None
    )
    if forms is not None and (max_order is None or order <= max_order):
        lo, hi = pose_path.s_range
        at = math.nan if s is None else min(max(s, lo - 1.0), hi + 1.0)  # outside: refused below, by _check
        *out, s_used, distance, angle = _step_kernels.ratios_at(
            pchain.links, pchain.tip, pchain.axes, pchain.prismatic, pchain.row_scale, pchain.joint_scale,
            pchain.length_scale, *forms, at, q0, order, lead,
        )  # fmt: skip
        inside = lo <= s_used <= hi
        if out[0] == _step_kernels.SOLVED and inside and distance <= tol and angle <= angle_tol:
            _, jac, rank, ratio, velocity, lead_, a, sigma, residuals, condition = out
            solution = PoseSolution(jac, int(rank), float(ratio), velocity, int(lead_), a, sigma, residuals, condition)
            return ratios_of(pchain, q0, solution, float(s_used))
    point, rotation = pchain.placement(q0)  # the numpy route, which also says what is wrong
    s = pose_path.closest(point).s if s is None else s
    taylor, rot_taylor = path_coefficients(pose_path, float(s), order, task, use_kernels=compiled)
    distance = float(np.linalg.norm(pose_path.derivatives(float(s), 0)[0] - point))
    if distance > tol:
        raise PointNotOnPathError(
            f"the frame's origin {np.round(point, 6).tolist()} is {distance:.3g} m from the path at s = {s:.6g} m "
            f"(tolerance {tol:g} m); start from a pose on the path",
            distance,
        )
    if task == "pose":
        angle = so3.angle_between(rot_taylor[0], rotation)
        if angle > angle_tol:
            raise OrientationNotOnPathError(
                f"the frame's orientation is {angle:.3g} rad from the path's at s = {s:.6g} m (tolerance "
                f"{angle_tol:g} rad); start from a pose with the path's orientation",
                angle,
            )
    solution = (solve_compiled if compiled else solve)(pchain, q0, taylor, rot_taylor, order, lead, -1, rows)
    return ratios_of(pchain, q0, solution, float(s))
