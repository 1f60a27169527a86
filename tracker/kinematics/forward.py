"""Forward kinematics of a serial chain as a multilinear form, and its Taylor jets.

A revolute joint about a unit axis w moves its child by
:math:`R(q) = (I + K^2) + \\cos q\\,(-K^2) + \\sin q\\,K` (Rodrigues, K = [w]×), a prismatic
joint by the translation q w. Each joint's homogeneous transform is therefore linear in the
basis :math:`u(q) = (1, \\cos q, \\sin q)` (prismatic: :math:`(1, q, 0)`):
:math:`T_j(q) = \\sum_b u_b(q) G_{j,b}`. Composing the fixed placements M_j of the model,

.. math::  P(q) = M_1 T_1(q_1) M_2 T_2(q_2) \\cdots M_n T_n(q_n) M_f\\, o
           = \\sum_{b_1 \\dots b_n} C_{b_1 \\dots b_n}\\, u_{b_1}(q_1) \\cdots u_{b_n}(q_n),

a tensor C of shape (3, 3, …, 3) computed once per chain. Along a joint series
q(λ) = Σ a_k λ^k the jet of P is then the Cauchy product of the n basis series contracted
with C, one coefficient at a time (coefficient m needs only a_1..a_m, which is what the
order-by-order speed-ratio solve needs): the kernels of :mod:`tracker.kinematics._kernels`, O(3^n p)
per coefficient.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from . import _kernels


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def joint_basis_transforms(axis: np.ndarray, prismatic: bool) -> np.ndarray:
    """The three 4×4 matrices G_b with T(q) = G_0 + u_1(q) G_1 + u_2(q) G_2."""
    w = np.asarray(axis, dtype=float)
    w = w / np.linalg.norm(w)
    g = np.zeros((3, 4, 4))
    if prismatic:
        g[0] = np.eye(4)
        g[1, :3, 3] = w
    else:
        k = _skew(w)
        g[0, :3, :3] = np.eye(3) + k @ k
        g[0, 3, 3] = 1.0
        g[1, :3, :3] = -k @ k
        g[2, :3, :3] = k
    return g


@dataclass(frozen=True)
class MultilinearChain:
    """P(q) as the tensor C (3, 3^n) over the joint bases; see the module docstring."""

    tensor: np.ndarray  # (3, 3**n): row x, column (b_1, ..., b_n) in C order
    prismatic: np.ndarray  # (n,) bool

    @classmethod
    def from_placements(
        cls, placements: Sequence[np.ndarray], axes: Sequence[np.ndarray], prismatic: Sequence[bool], tip: np.ndarray
    ) -> MultilinearChain:
        """Build C from the joint placements M_j (4×4, parent joint to joint j), the joint
        axes (in joint frames), the joint kinds, and the tip M_f (4×4, last joint to frame)."""
        n = len(placements)
        gs = [joint_basis_transforms(axes[j], prismatic[j]) for j in range(n)]
        origin = np.array([0.0, 0.0, 0.0, 1.0])
        tensor = np.zeros((3,) + (3,) * n)
        for combo in itertools.product(range(3), repeat=n):
            h = np.eye(4)
            for j, b in enumerate(combo):
                h = h @ placements[j] @ gs[j][b]
            index: tuple[slice | int, ...] = (slice(None), *combo)
            tensor[index] = (h @ tip @ origin)[:3]
        return cls(tensor.reshape(3, -1), np.asarray(prismatic, dtype=bool))

    @property
    def n_joints(self) -> int:
        return int(self.prismatic.shape[0])

    def basis(self, q: np.ndarray) -> np.ndarray:
        """u(q) of every joint, shape (..., n, 3) (q may be complex: an analytic extension)."""
        q = np.asarray(q)
        u = np.empty((*q.shape, 3), dtype=np.result_type(q, float))
        u[..., 0] = 1.0
        u[..., 1] = np.cos(q)
        u[..., 2] = np.sin(q)
        if self.prismatic.any():
            u[..., 1] = np.where(self.prismatic, q, u[..., 1])
            u[..., 2] = np.where(self.prismatic, 0.0, u[..., 2])
        return u

    def _contract(self, u: np.ndarray) -> np.ndarray:
        """C contracted with one basis vector per joint, u of shape (..., n, 3) → (..., 3)."""
        w = u[..., 0, :]
        for j in range(1, self.n_joints):
            w = (w[..., :, None] * u[..., j, None, :]).reshape((*u.shape[:-2], -1))
        return w @ self.tensor.T

    def positions(self, q: np.ndarray) -> np.ndarray:
        """P(q) by the compiled multilinear form, shape (..., 3), for any batch of poses (the
        engine's forward kinematics; :meth:`tracker.kinematics.chain.Chain.position` is Pinocchio's, the
        reference the tests hold it to). A complex q gives the analytic extension (cos and sin of complex
        angles, contracted with C by numpy): the closed form the tests integrate on a circle of
        the complex plane (Cauchy) to check the jets with no series arithmetic."""
        q = np.asarray(q)
        if q.dtype.kind == "c":
            return self._contract(self.basis(q))
        flat = np.ascontiguousarray(q.reshape(-1, q.shape[-1]), dtype=float)
        return _kernels.position_batch(self.tensor, self.prismatic, flat).reshape((*q.shape[:-1], 3))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂P/∂q, shape (..., 3, n): all n columns in one pass, column j with joint j's basis
        replaced by its derivative."""
        q = np.asarray(q, dtype=float)
        flat = np.ascontiguousarray(q.reshape(-1, q.shape[-1]))
        out = _kernels.jacobian_batch(self.tensor, self.prismatic, flat)
        return out.reshape((*q.shape[:-1], 3, q.shape[-1]))


def position_series(chain: MultilinearChain, joint_series: np.ndarray) -> np.ndarray:
    """Normalized jet of P along a whole joint series a (..., n, K+1); returns (..., 3, K+1)."""
    a = np.asarray(joint_series, dtype=float)
    flat = np.ascontiguousarray(a.reshape((-1, *a.shape[-2:])))
    out = _kernels.position_series(chain.tensor, chain.prismatic, flat)
    return out.reshape(a.shape[:-2] + out.shape[-2:])
