"""Speed ratios for many poses at once, vectorized over the poses.

``speed_ratios_batch`` solves the same coordination equations as :func:`tracker.speed_ratios`
for N poses in one pass (one batched SVD, one compiled loop), each with its own local path
geometry. ``workspace_map`` uses it to chart how well a chain can track a given direction
(and curvature) across a grid of poses: the conditioning of the coordination matrix (large
near a dwell of the best leading joint or a singular pose) and the size of the ratios.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidConfigurationError, InvalidPathError, JointSelectionError
from ..kinematics.chain import Chain, check_order
from ..kinematics.jets import factorials
from ..paths import frenet_derivatives
from . import _ratios_kernel
from .coordination import _CONSTANTS, jacobian_rank, solve_coefficients


@dataclass(frozen=True)
class BatchRatios:
    """Speed ratios of N poses: ``ratios`` (N, n, order) with ratios[k, j, i-1] = d^i q_j/dλ^i at
    pose k, ``arc_length_rates`` (N, order), ``leading`` (N,) joint indices, ``condition`` (N,)
    the Frobenius condition number of the coordination matrix (inf where singular), ``rank``
    (N,) of the Jacobian, ``residuals`` (N, order) [m]."""

    joint_names: list[str]
    q0: np.ndarray
    ratios: np.ndarray
    arc_length_rates: np.ndarray
    leading: np.ndarray
    condition: np.ndarray
    rank: np.ndarray
    residuals: np.ndarray

    def __len__(self) -> int:
        return int(self.q0.shape[0])

    @property
    def magnitude(self) -> np.ndarray:
        """Largest |ratio| of each pose, (N,): how hard the other joints must work per unit λ."""
        return np.abs(self.ratios).max(axis=(1, 2))


def speed_ratios_batch(
    chain: Chain,
    q0: ArrayLike,
    derivatives: ArrayLike,
    order: int,
    leading: str | int | Sequence[int] | np.ndarray | None = None,
) -> BatchRatios:
    """Speed ratios for poses ``q0`` (N, n) with path derivatives ``derivatives`` in arc length at
    each P: shape (N, order+1, 3) (rows R, R', R'', …; row 0 unused), or (order+1, 3) shared by
    all poses. ``leading``: None (best joint per pose), a joint name or index (every pose), or (N,) indices.

    No distance check and no errors for singular poses (least-squares, minimum-norm, as
    speed_ratios): inspect ``rank``, ``condition`` and ``residuals``.
    """
    order = check_order(order)
    n = chain.n_joints
    try:
        q0 = np.asarray(q0, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidConfigurationError(f"q0 must be a finite (N, {n}) array for joints {chain.joint_names}") from e
    if q0.ndim != 2 or q0.shape[1] != n or q0.shape[0] == 0 or not np.all(np.isfinite(q0)):
        raise InvalidConfigurationError(
            f"q0 must be a finite (N, {n}) array (N >= 1) for joints {chain.joint_names}, got shape {q0.shape}"
        )
    try:
        derivs = np.asarray(derivatives, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidPathError("derivatives must be an (N, order+1, 3) or (order+1, 3) array of numbers") from e
    if derivs.ndim not in (2, 3):
        raise InvalidPathError(f"derivatives must have shape (N, order+1, 3) or (order+1, 3); got {derivs.shape}")
    if derivs.ndim == 2:
        derivs = np.broadcast_to(derivs, (q0.shape[0], *derivs.shape))
    if derivs.shape[0] != q0.shape[0] or derivs.shape[1] < order + 1 or derivs.shape[2] != 3:
        raise InvalidPathError(
            f"derivatives must have shape (N, order+1, 3) = ({q0.shape[0]}, {order + 1}, 3) "
            f"or ({order + 1}, 3); got {np.shape(derivatives)}"
        )
    if not np.all(np.isfinite(derivs[:, 1 : order + 1])):
        bad = np.flatnonzero(~np.all(np.isfinite(derivs[:, 1 : order + 1]), axis=(1, 2)))
        raise InvalidPathError(f"derivatives must be finite; poses {bad[:10].tolist()} have NaN or inf")
    shared = derivs.ndim == 3 and derivs.strides[0] == 0  # one geometry for every pose (workspace_map)
    rows = derivs[:1] if shared else derivs
    with np.errstate(all="ignore"):
        taylor = np.ascontiguousarray(rows[:, : order + 1] / factorials(order + 1)[:, None])
        norm = np.linalg.norm(taylor[:, 1], axis=-1, keepdims=True)
    flat = np.flatnonzero(~(norm[:, 0] > 1e-12) | ~np.isfinite(norm[:, 0]))
    if flat.size:
        where = list(range(min(10, q0.shape[0]))) if shared else flat[:10].tolist()
        raise InvalidPathError(f"the tangent R' must be a non-zero vector at every pose; zero at poses {where}")
    taylor[:, 1] /= norm  # unit tangent
    if leading is None:
        lead = np.full(q0.shape[0], -1)
    elif isinstance(leading, str):
        if leading not in chain.joint_names:
            raise JointSelectionError(f"leading joint {leading[:80]!r} is not one of {chain.joint_names}")
        lead = np.full(q0.shape[0], chain.joint_names.index(leading))
    elif isinstance(leading, (int, np.integer)) and not isinstance(leading, bool):
        lead = np.full(q0.shape[0], chain.joint_index(leading))  # an index out of 0..n-1: JointSelectionError
    else:
        try:
            lead = np.asarray(leading)
        except (TypeError, ValueError):
            lead = np.array([None])
        if lead.dtype.kind not in "iu" or lead.shape != (q0.shape[0],) or np.any(lead < 0) or np.any(lead >= n):
            raise JointSelectionError(
                f"leading must be None, a joint name of {chain.joint_names} or index, or {q0.shape[0]} "
                f"joint indices in 0..{n - 1}; got {leading!r:.80}"
            )
        lead = lead.astype(int)
    q0 = np.ascontiguousarray(q0)
    fact = factorials(order + 1)
    kin = chain.kinematics
    # the regular poses across every core, in one compiled call; the rest by the general route
    with np.errstate(all="ignore"):
        ratios, rates, residuals, condition, lead, general = _ratios_kernel.batch_solve(
            kin.tensor, kin.prismatic, np.ascontiguousarray(chain.joint_scale), q0, taylor,
            np.ascontiguousarray(lead, dtype=np.int64), order, _CONSTANTS, np.array(fact), 8 * numba.get_num_threads(),
        )  # fmt: skip
    rank = np.full(q0.shape[0], n)
    rest = np.flatnonzero(general)
    if rest.size:
        jac = kin.jacobian(q0[rest])
        rank[rest] = jacobian_rank(jac)
        sub_taylor = np.ascontiguousarray(np.broadcast_to(taylor, (q0.shape[0], *taylor.shape[1:]))[rest])
        a, sigma, res, cond, sub_lead = solve_coefficients(chain, q0[rest], sub_taylor, lead[rest], order, jac)
        with np.errstate(all="ignore"):  # an overflow is refused just below, in words
            ratios[rest] = a[:, :, 1:] * fact[1:]
            rates[rest] = sigma[:, 1:] * fact[1:]
        residuals[rest], condition[rest], lead[rest] = res * fact[1:], cond, sub_lead
    # the whole arrays first (9 ns a pose); the poses, by a reduction over each one's axes (54 ns), only
    # where one is not finite
    broken = np.zeros(0, dtype=int)
    if not (np.isfinite(ratios).all() and np.isfinite(rates).all()):
        broken = np.flatnonzero(~(np.all(np.isfinite(ratios), axis=(1, 2)) & np.all(np.isfinite(rates), axis=1)))
    if broken.size:
        raise InvalidConfigurationError(
            f"the speed ratios are not finite at poses {broken[:10].tolist()} (order "
            f"{order} overflows there); lower the order"
        )
    return BatchRatios(chain.joint_names, q0, ratios, rates, lead, condition, rank, residuals)


def workspace_map(
    chain: Chain,
    q0: ArrayLike,
    tangent: ArrayLike,
    normal: ArrayLike | None = None,
    curvature: float | Sequence[float] | np.ndarray = 0.0,
    torsion: float | Sequence[float] | np.ndarray = 0.0,
    order: int = 2,
    leading: str | int | Sequence[int] | np.ndarray | None = None,
) -> BatchRatios:
    """How well the chain tracks the direction ``tangent`` (with optional ``normal``, κ and τ: the
    same local path geometry at every pose) over the poses ``q0`` (N, n), e.g. a grid."""
    try:
        t = np.asarray(tangent, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidPathError(f"tangent must be 3 numbers, got {tangent!r:.80}") from e
    if t.shape != (3,) or not np.all(np.isfinite(t)) or not np.linalg.norm(t) > 1e-12:
        raise InvalidPathError(f"tangent must be a finite non-zero 3-vector, got {tangent!r:.80}")
    t = t / np.linalg.norm(t)
    if normal is None:
        normal = np.cross(t, np.eye(3)[np.argmin(np.abs(t))])
        normal /= np.linalg.norm(normal)
        if np.any(np.asarray(curvature) != 0):
            raise InvalidPathError("give the normal when the curvature is not zero")
    derivs = np.vstack([np.zeros(3), frenet_derivatives(t, normal, curvature, torsion, order)])
    return speed_ratios_batch(chain, q0, derivs, order, leading)
