"""Six-joint chains moving a frame's pose: :class:`PoseChain` wraps a :class:`tracker.Chain` of 6
joints (:func:`load_pose_chain`) and adds the frame's rotation to its multilinear kinematics.

With the joint transforms T_j(q) = Σ_b u_b(q) G_{j,b} (:mod:`tracker.kinematics.forward`), the whole
frame placement M_1 T_1 ⋯ M_n T_n M_f is multilinear in the bases u(q_j); its origin is the
chain's tensor C, its rotation a second tensor (column k of R is the placement applied to the
direction e_k). Along a joint series q(λ) both jets come from the same partial products
(:mod:`tracker.pose._kernels`, the reference route of :func:`tracker.pose.ratios.solve`), to any
order. The same polynomial multiplied out joint by joint, as products of the transforms' series
(:mod:`tracker.pose._step_kernels`: O(n p) 3×4 products a coefficient instead of 3^n), gives the
placement, the Jacobian and the jets below and the compiled step; the two agree to rounding.

The Jacobian is world-aligned, rows [∂P/∂q; ω] with ω the world angular velocity per unit joint
rate: Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian (the test holds them equal).
Lengths and angles are compared through the chain's length scale L (:attr:`Chain.length_scale`):
the *scaled* Jacobian is W J D with W = diag(1/L, 1/L, 1/L, 1, 1, 1) and D the joint scale.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Mapping, Sequence
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import InvalidConfigurationError
from ..kinematics.chain import Chain, check_order
from ..kinematics.forward import joint_basis_transforms
from ..kinematics.jets import factorials
from ..kinematics.loading import load_chain
from . import _step_kernels


def rotation_tensor(
    placements: Sequence[np.ndarray], axes: Sequence[np.ndarray], prismatic: Sequence[bool], tip: np.ndarray
) -> np.ndarray:
    """The tensor (3, 3, 3^n) of the frame's rotation: rot[k, i, (b_1…b_n)] is entry (i, k) of
    M_1 G_{1,b_1} ⋯ M_n G_{n,b_n} M_f (the same product as the origin's tensor)."""
    n = len(placements)
    gs = [joint_basis_transforms(axes[j], prismatic[j]) for j in range(n)]
    out = np.zeros((3, 3) + (3,) * n)
    for combo in itertools.product(range(3), repeat=n):
        h = np.eye(4)
        for j, b in enumerate(combo):
            h = h @ placements[j] @ gs[j][b]
        index: tuple[slice | int, ...] = (slice(None), slice(None), *combo)
        out[index] = (h @ tip)[:3, :3].T
    return np.ascontiguousarray(out.reshape(3, 3, -1))


def link_series_form(
    placements: Sequence[np.ndarray], axes: Sequence[np.ndarray], prismatic: Sequence[bool], tip: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The chain as the compiled step multiplies it (:mod:`tracker.pose._step_kernels`): ``links``
    (n, 3, 3, 4), the top rows of M_j G_{j,b}; ``tip`` (3, 4), those of M_f; the unit joint
    ``axes`` (n, 3) in their joint frames."""
    n = len(placements)
    links = np.zeros((n, 3, 3, 4))
    units = np.zeros((n, 3))
    for j in range(n):
        gs = joint_basis_transforms(axes[j], prismatic[j])
        for b in range(3):
            links[j, b] = (placements[j] @ gs[b])[:3]
        units[j] = np.asarray(axes[j], dtype=float) / np.linalg.norm(axes[j])
    return links, np.ascontiguousarray(np.asarray(tip, dtype=float)[:3]), units


class PoseChain:
    """A chain of 6 joints whose frame's position and orientation are tracked. ``chain`` is the
    underlying :class:`tracker.Chain` (joints, limits, Pinocchio model, length scale)."""

    def __init__(self, chain: Chain):
        self.chain = chain
        model = chain.model
        n = chain.n_joints
        placements = [model.jointPlacements[i + 1].homogeneous for i in range(n)]
        tip = model.frames[chain.frame_id].placement.homogeneous
        self.rot = rotation_tensor(
            placements, [j.axis for j in chain.joints], [j.kind == "prismatic" for j in chain.joints], tip
        )
        self.tensor = chain.kinematics.tensor
        self.prismatic = chain.kinematics.prismatic
        self.links, self.tip, self.axes = link_series_form(
            placements, [j.axis for j in chain.joints], [j.kind == "prismatic" for j in chain.joints], tip
        )

    # -- what the chain says -------------------------------------------------------------
    def __getattr__(self, name: str) -> Any:  # joint_names, n_joints, check_q, limits, length_scale, ...
        if name == "chain":
            raise AttributeError(name)
        return getattr(self.chain, name)

    def __repr__(self) -> str:
        return f"Pose{self.chain!r}"

    @cached_property
    def row_scale(self) -> np.ndarray:
        """W's diagonal (6,): 1/L on the position rows, 1 on the orientation rows."""
        return np.array([1.0 / self.chain.length_scale] * 3 + [1.0] * 3)

    # -- kinematics (multilinear) --------------------------------------------------------
    def placement(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(P [m], R) of the frame at joint coordinates q, by the multilinear form."""
        q = np.ascontiguousarray(self.chain.check_q(q), dtype=float)
        return _step_kernels.placement(self.links, self.tip, self.prismatic, q)

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """The world-aligned Jacobian (6, n), rows [∂P/∂q; ω], by the multilinear form."""
        q = np.ascontiguousarray(self.chain.check_q(q), dtype=float)
        return _step_kernels.pose_jacobian(self.links, self.tip, self.axes, self.prismatic, q)[2]

    def pose_series(self, joint_series: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalized jets of P (..., 3, K+1) and R (..., 3, 3, K+1) along normalized joint series
        a (..., n, K+1), a[:, 0] = q0."""
        a = np.asarray(joint_series, dtype=float)
        flat = np.ascontiguousarray(a.reshape((-1, *a.shape[-2:])))
        p, r = _step_kernels.chain_series(self.links, self.tip, self.prismatic, flat)
        return p.reshape(a.shape[:-2] + p.shape[-2:]), r.reshape(a.shape[:-2] + r.shape[-3:])

    def pose_derivatives(self, q0: ArrayLike, joint_series: ArrayLike, order: int) -> tuple[np.ndarray, np.ndarray]:
        """d^i P/dλ^i (order, 3) and d^i R/dλ^i (order, 3, 3), i = 1..order, at λ = 0 along
        q(λ) = q0 + Σ_i q^{(i)} λ^i / i!; ``joint_series`` (n, k): column i-1 = d^i q/dλ^i (n
        numbers: the first derivatives)."""
        order = check_order(order)
        q0 = self.chain.check_q(q0, "q0")
        n = self.chain.n_joints
        given = np.asarray(joint_series, dtype=float)
        if given.ndim == 1:
            given = given[:, None]
        if given.ndim != 2 or given.shape[0] != n or not np.all(np.isfinite(given)):
            raise InvalidConfigurationError(
                f"joint_series must be finite numbers of shape ({n}, k), joints × orders (column i-1 = d^i q/dλ^i "
                f"for joints {self.chain.joint_names}); got shape {given.shape}"
            )
        fact = factorials(order + 1)
        a = np.zeros((n, order + 1))
        a[:, 0] = q0
        cols = min(order, given.shape[1])
        a[:, 1 : cols + 1] = given[:, :cols] / fact[1 : cols + 1]
        p, r = self.pose_series(a)
        return (p[:, 1:] * fact[1:]).T, np.moveaxis(r[..., 1:] * fact[1:], -1, 0)

    # -- Pinocchio's, for reference ------------------------------------------------------
    def pinocchio_placement(self, q: ArrayLike) -> pin.SE3:
        """The frame's placement by Pinocchio's forward kinematics."""
        chain = self.chain
        pin.framesForwardKinematics(chain.model, chain.data, chain.to_pinocchio(q))
        return pin.SE3(chain.data.oMf[chain.frame_id])

    def pinocchio_jacobian(self, q: ArrayLike) -> np.ndarray:
        """Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian (6, n), rows [v; ω]."""
        chain = self.chain
        return pin.computeFrameJacobian(
            chain.model, chain.data, chain.to_pinocchio(q), chain.frame_id, pin.LOCAL_WORLD_ALIGNED
        ).copy()

    def pinocchio_hessian(self, q: ArrayLike) -> np.ndarray:
        """Pinocchio's kinematic Hessian (6, n, n), H[:, col, var] = ∂J[:, col]/∂q_var, LOCAL_WORLD_ALIGNED,
        its memory order repaired as :meth:`tracker.Chain.hessian` decides (pin 4.1.0's is wrong)."""
        from ..kinematics.chain import _hessian_layout_is_transposed

        raw = self.chain._raw_hessian(q)
        if _hessian_layout_is_transposed(self.chain):
            raw = raw.ravel(order="C").reshape(raw.shape, order="F")
        return raw.copy()


def load_pose_chain(
    source: str | os.PathLike[str],
    joints: Sequence[str] | None = None,
    frame: str | None = None,
    locked: Mapping[str, float] | None = None,
    offset: ArrayLike | None = None,
) -> PoseChain:
    """A :class:`PoseChain` of 6 joints of a URDF or example-robot-data robot (``"ur5"``, ``"ur10"``
    whole; ``"panda"``, ``"iiwa"``, ``"kinova"`` with one joint in ``locked``); the arguments are
    :func:`tracker.load_chain`'s. The frame's origin and axes are tracked."""
    return PoseChain(load_chain(source, joints, frame, locked, offset, pose=True))
