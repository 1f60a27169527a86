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
with C. :class:`ChainJet` computes it one coefficient at a time (coefficient m needs only
a_1..a_m), which is what the order-by-order speed-ratio solve needs: O(n p²) per order,
vectorised over a batch of poses.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np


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
    def from_placements(cls, placements, axes, prismatic, tip) -> "MultilinearChain":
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
            tensor[(slice(None),) + combo] = (h @ tip @ origin)[:3]
        return cls(tensor.reshape(3, -1), np.asarray(prismatic, dtype=bool))

    @property
    def n_joints(self) -> int:
        return int(self.prismatic.shape[0])

    def basis(self, q: np.ndarray) -> np.ndarray:
        """u(q) of every joint, shape (..., n, 3) (q may be complex: an analytic extension)."""
        q = np.asarray(q)
        return np.stack(
            [np.ones_like(q), np.where(self.prismatic, q, np.cos(q)), np.where(self.prismatic, 0.0, np.sin(q))],
            axis=-1,
        )

    def _contract(self, u: np.ndarray) -> np.ndarray:
        """C contracted with one basis vector per joint, u of shape (..., n, 3) → (..., 3)."""
        w = u[..., 0, :]
        for j in range(1, self.n_joints):
            w = (w[..., :, None] * u[..., j, None, :]).reshape(u.shape[:-2] + (-1,))
        return w @ self.tensor.T

    def position(self, q: np.ndarray) -> np.ndarray:
        """P(q), shape (..., 3)."""
        return self._contract(self.basis(q))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂P/∂q, shape (..., 3, n): joint j's basis replaced by its derivative."""
        q = np.asarray(q, dtype=float)
        u = self.basis(q)
        du = np.stack(
            [np.zeros_like(q), np.where(self.prismatic, 1.0, -np.sin(q)), np.where(self.prismatic, 0.0, np.cos(q))],
            axis=-1,
        )
        cols = []
        for j in range(self.n_joints):
            v = u.copy()
            v[..., j, :] = du[..., j, :]
            cols.append(self._contract(v))
        return np.stack(cols, axis=-1)


class ChainJet:
    """The Taylor jet of P(q(λ)) for a batch of joint series, one coefficient at a time.

    ``a`` (batch, n, K+1) holds the normalized joint coefficients a_k = q^{(k)}/k!; the caller
    fills ``a[..., m]`` and calls :meth:`coefficient` (m) for m = 1, 2, … in order. The
    coefficient returned is linear in a[..., m] with slope the Jacobian:
    P_m = P_m|_{a_m=0} + J a_m, which the speed-ratio solve exploits.
    """

    def __init__(self, chain: MultilinearChain, q0: np.ndarray, order: int):
        q0 = np.asarray(q0, dtype=float)
        self.chain = chain
        self.order = order
        batch = q0.shape[:-1]
        n = chain.n_joints
        size = order + 1
        self.a = np.zeros(batch + (n, size))
        self.a[..., 0] = q0
        self.cs = np.zeros(batch + (n, 2, size))  # cos, sin series
        self.cs[..., 0, 0] = np.cos(q0)
        self.cs[..., 1, 0] = np.sin(q0)
        self.u = np.zeros(batch + (n, 3, size))
        self.u[..., 0] = chain.basis(q0)
        self._k = np.arange(1, size, dtype=float)
        # partial products W_j = u_1 ⊗ ... ⊗ u_j as series, shape (batch, 3**j, K+1)
        self.w = [self.u[..., 0, :, :]]
        for j in range(1, n):
            self.w.append(np.zeros(batch + (3 ** (j + 1), size)))
            self._product(j, 0)
        self.p = np.zeros(batch + (3, size))
        self.p[..., 0] = self.w[-1][..., 0] @ chain.tensor.T

    def _product(self, j: int, m: int) -> None:
        """W_j[m] = Σ_i W_{j-1}[i] ⊗ u_j[m-i]."""
        left = self.w[j - 1][..., : m + 1]
        right = self.u[..., j, :, m::-1] if m > 0 else self.u[..., j, :, :1]
        prod = left @ np.swapaxes(right, -1, -2)
        self.w[j][..., m] = prod.reshape(prod.shape[:-2] + (-1,))

    def coefficient(self, m: int) -> np.ndarray:
        """Compute and store coefficient m (≥ 1) of every series from a[..., :m+1]; return P_m."""
        ka = self.a[..., 1 : m + 1] * self._k[:m]
        # (Σ j a_j c_{m-j}, Σ j a_j s_{m-j}) / m = (s_m, -c_m)
        acc = np.einsum("...k,...ck->...c", ka, self.cs[..., m - 1 :: -1][..., :m]) / m
        self.cs[..., 0, m] = -acc[..., 1]
        self.cs[..., 1, m] = acc[..., 0]
        prism = self.chain.prismatic
        self.u[..., 1, m] = np.where(prism, self.a[..., m], self.cs[..., 0, m])
        self.u[..., 2, m] = np.where(prism, 0.0, self.cs[..., 1, m])
        for j in range(1, self.chain.n_joints):
            self._product(j, m)
        self.p[..., m] = self.w[-1][..., m] @ self.chain.tensor.T
        return self.p[..., m]


def position_series(chain: MultilinearChain, joint_series: np.ndarray) -> np.ndarray:
    """Normalized jet of P along a whole joint series a (..., n, K+1); returns (..., 3, K+1)."""
    a = np.asarray(joint_series, dtype=float)
    order = a.shape[-1] - 1
    jet = ChainJet(chain, a[..., 0], order)
    jet.a[...] = a
    for m in range(1, order + 1):
        jet.coefficient(m)
    return jet.p
