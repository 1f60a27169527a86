"""Speed ratios for many poses at once, vectorized over the poses.

``speed_ratios_batch`` solves the same coordination equations as :func:`tracker.speed_ratios`
for N poses in one pass (one batched SVD, one compiled loop), each with its own local path
geometry. ``workspace_map`` uses it to chart how well a chain can track a given direction
(and curvature) across a grid of poses: the conditioning of the coordination matrix (large
near a dwell of the best leading joint or a singular pose) and the size of the ratios.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .chain import Chain, check_order
from .exceptions import InvalidConfigurationError, InvalidPathError
from .jets import factorials
from .paths import frenet_derivatives
from .ratios import jacobian_rank, solve_coefficients


@dataclass(frozen=True)
class BatchRatios:
    """Speed ratios of N poses: ``ratios`` (N, n, order) with ratios[k, j, i-1] = d^i q_j/dλ^i at
    pose k, ``arc_length_rates`` (N, order), ``leading`` (N,) joint indices, ``condition`` (N,)
    the Frobenius condition number of the coordination matrix (inf where singular), ``rank`` (N,) of the Jacobian, ``residuals`` (N, order) [m]."""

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


def speed_ratios_batch(chain: Chain, q0, derivatives, order: int, leading=None) -> BatchRatios:
    """Speed ratios for poses ``q0`` (N, n) with path derivatives ``derivatives`` in arc length at
    each P: shape (N, order+1, 3) (rows R, R', R'', …; row 0 unused), or (order+1, 3) shared by
    all poses. ``leading``: None (best joint per pose), a joint name, or (N,) indices.

    No distance check and no errors for singular poses (least-squares, minimum-norm, as
    speed_ratios): inspect ``rank``, ``condition`` and ``residuals``.
    """
    order = check_order(order)
    q0 = np.asarray(q0, dtype=float)
    n = chain.n_joints
    if q0.ndim != 2 or q0.shape[1] != n or not np.all(np.isfinite(q0)):
        raise InvalidConfigurationError(f"q0 must be a finite (N, {n}) array for joints {chain.joint_names}, "
                                        f"got shape {q0.shape}")
    derivs = np.asarray(derivatives, dtype=float)
    if derivs.ndim == 2:
        derivs = np.broadcast_to(derivs, (q0.shape[0],) + derivs.shape)
    if derivs.shape[0] != q0.shape[0] or derivs.shape[1] < order + 1 or derivs.shape[2] != 3:
        raise InvalidPathError(f"derivatives must have shape (N, order+1, 3) = ({q0.shape[0]}, {order + 1}, 3) "
                               f"or ({order + 1}, 3); got {np.shape(derivatives)}")
    taylor = np.ascontiguousarray(derivs[:, : order + 1] / factorials(order + 1)[:, None])
    norm = np.linalg.norm(taylor[:, 1], axis=-1, keepdims=True)
    taylor[:, 1] /= norm  # unit tangent
    jac = chain.kinematics.jacobian(q0)
    if leading is None:
        lead = np.full(q0.shape[0], -1)
    elif isinstance(leading, str):
        lead = np.full(q0.shape[0], chain.joint_names.index(leading))
    else:
        lead = np.asarray(leading, dtype=int)
    rank = jacobian_rank(jac)
    a, sigma, residuals, condition, lead = solve_coefficients(chain, q0, taylor, lead, order, jac)
    fact = factorials(order + 1)
    return BatchRatios(chain.joint_names, q0, a[:, :, 1:] * fact[1:], sigma[:, 1:] * fact[1:], lead, condition,
                       rank, residuals * fact[1:])


def workspace_map(chain: Chain, q0, tangent, normal=None, curvature=0.0, torsion=0.0, order: int = 2,
                  leading=None) -> BatchRatios:
    """How well the chain tracks the direction ``tangent`` (with optional ``normal``, κ and τ: the
    same local path geometry at every pose) over the poses ``q0`` (N, n), e.g. a grid."""
    t = np.asarray(tangent, dtype=float)
    t = t / np.linalg.norm(t)
    if normal is None:
        normal = np.cross(t, np.eye(3)[np.argmin(np.abs(t))])
        normal /= np.linalg.norm(normal)
        if np.any(np.asarray(curvature) != 0):
            raise InvalidPathError("give the normal when the curvature is not zero")
    derivs = np.vstack([np.zeros(3), frenet_derivatives(t, normal, curvature, torsion, order)])
    return speed_ratios_batch(chain, q0, derivs, order, leading)
