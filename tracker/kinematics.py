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

from . import compiled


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
        u = np.empty(q.shape + (3,), dtype=np.result_type(q, float))
        u[..., 0] = 1.0
        u[..., 1] = np.cos(q)
        u[..., 2] = np.sin(q)
        if self.prismatic.any():
            u[..., 1] = np.where(self.prismatic, q, u[..., 1])
            u[..., 2] = np.where(self.prismatic, 0.0, u[..., 2])
        return u

    def basis_derivative(self, q: np.ndarray) -> np.ndarray:
        """du/dq of every joint, shape (..., n, 3): (0, -sin q, cos q), prismatic (0, 1, 0)."""
        q = np.asarray(q, dtype=float)
        du = np.zeros(q.shape + (3,))
        du[..., 1] = np.where(self.prismatic, 1.0, -np.sin(q))
        du[..., 2] = np.where(self.prismatic, 0.0, np.cos(q))
        return du

    def _contract(self, u: np.ndarray) -> np.ndarray:
        """C contracted with one basis vector per joint, u of shape (..., n, 3) → (..., 3)."""
        w = u[..., 0, :]
        for j in range(1, self.n_joints):
            w = (w[..., :, None] * u[..., j, None, :]).reshape(u.shape[:-2] + (-1,))
        return w @ self.tensor.T

    def position(self, q: np.ndarray) -> np.ndarray:
        """P(q), shape (..., 3) (complex q: the analytic extension, by numpy)."""
        q = np.asarray(q)
        if compiled.active() and q.dtype.kind in "fi":
            flat = np.ascontiguousarray(q.reshape(-1, q.shape[-1]), dtype=float)
            return compiled.position_batch(self.tensor, self.prismatic, flat).reshape(q.shape[:-1] + (3,))
        return self._contract(self.basis(q))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """∂P/∂q, shape (..., 3, n): all n columns in one contraction, column j with joint j's
        basis replaced by its derivative."""
        q = np.asarray(q, dtype=float)
        if compiled.active():
            flat = np.ascontiguousarray(q.reshape(-1, q.shape[-1]))
            out = compiled.jacobian_batch(self.tensor, self.prismatic, flat)
            return out.reshape(q.shape[:-1] + (3, q.shape[-1]))
        n = self.n_joints
        u = self.basis(q)
        v = np.repeat(u[..., None, :, :], n, axis=-3)  # (..., n columns, n joints, 3)
        idx = np.arange(n)
        v[..., idx, idx, :] = self.basis_derivative(q)
        return np.swapaxes(self._contract(v), -1, -2)


class ChainJet:
    """The Taylor jet of P(q(λ)) for a batch of joint series, one coefficient at a time.

    ``a`` (batch, n, K+1) holds the normalized joint coefficients a_k = q^{(k)}/k!; the caller
    fills ``a[..., m]`` and calls :meth:`coefficient` (m) for m = 1, 2, … in order. The
    coefficient is affine in a[..., m] with slope the Jacobian, P_m = P_m|_{a_m=0} + J a_m:
    the speed-ratio solve computes the known part with a_m = 0, solves, then applies
    :meth:`add_newest` — every series at coefficient m is affine in a_m (through
    u_m += u'(q0) a_m), so no second pass is needed.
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
        self.cs = np.zeros(batch + (n, size, 2))  # (cos, sin) series, coefficient axis before the pair
        self.cs[..., 0, 0] = np.cos(q0)
        self.cs[..., 0, 1] = np.sin(q0)
        self.u = np.zeros(batch + (n, size, 3))  # basis series, coefficient axis before the basis
        self.u[..., 0, :] = chain.basis(q0)
        self.du0 = chain.basis_derivative(q0)  # (batch, n, 3)
        self.dcs0 = np.stack([-np.sin(q0), np.cos(q0)], axis=-1)  # (batch, n, 2)
        self._k = np.arange(1, size, dtype=float)
        self._any_prismatic = bool(chain.prismatic.any())
        # partial products W_j = u_1 ⊗ ... ⊗ u_{j+1} as series, shape (batch, K+1, 3**(j+1))
        self.w = [self.u[..., 0, :, :]]
        for j in range(1, n):
            self.w.append(np.zeros(batch + (size, 3 ** (j + 1))))
        for j in range(1, n):
            self._product(j, 0)
        self.p = np.zeros(batch + (size, 3))
        self.p[..., 0, :] = self.w[-1][..., 0, :] @ chain.tensor.T

    def _product(self, j: int, m: int) -> None:
        """W_j[m] = Σ_i W_{j-1}[i] ⊗ u_j[m-i]."""
        left = self.w[j - 1][..., : m + 1, :]  # (batch, m+1, 3^j)
        right = self.u[..., j, m::-1, :] if m > 0 else self.u[..., j, :1, :]  # (batch, m+1, 3)
        prod = np.swapaxes(left, -1, -2) @ right  # (batch, 3^j, 3)
        self.w[j][..., m, :] = prod.reshape(prod.shape[:-2] + (-1,))

    def coefficient(self, m: int) -> np.ndarray:
        """Compute and store coefficient m (≥ 1) of every series from a[..., :m+1]; return P_m."""
        ka = (self.a[..., 1 : m + 1] * self._k[:m])[..., None, :]  # (batch, n, 1, m)
        # (Σ j a_j c_{m-j}, Σ j a_j s_{m-j}) / m = (s_m, -c_m)
        acc = (ka @ self.cs[..., m - 1 :: -1, :][..., :m, :])[..., 0, :] / m  # (batch, n, 2)
        self.cs[..., m, 0] = -acc[..., 1]
        self.cs[..., m, 1] = acc[..., 0]
        self.u[..., m, 1:] = self.cs[..., m, :]
        if self._any_prismatic:
            prism = self.chain.prismatic
            self.u[..., m, 1] = np.where(prism, self.a[..., m], self.u[..., m, 1])
            self.u[..., m, 2] = np.where(prism, 0.0, self.u[..., m, 2])
        for j in range(1, self.chain.n_joints):
            self._product(j, m)
        self.p[..., m, :] = self.w[-1][..., m, :] @ self.chain.tensor.T
        return self.p[..., m, :]

    def add_newest(self, m: int, a_m: np.ndarray, jacobian: np.ndarray) -> None:
        """Add a_m (batch, n) to coefficient m of the joints and update every series at m
        (coefficient m must have been computed with a[..., m] = 0)."""
        self.a[..., m] += a_m
        self.cs[..., m, :] += self.dcs0 * a_m[..., None]
        delta_u = self.du0 * a_m[..., None]  # (batch, n, 3)
        self.u[..., m, :] += delta_u  # W_0 is a view of u_1: already updated
        delta_w = delta_u[..., 0, :]
        for j in range(1, self.chain.n_joints):
            delta_w = (delta_w[..., :, None] * self.u[..., j, 0, None, :]
                       + self.w[j - 1][..., 0, :, None] * delta_u[..., j, None, :])
            delta_w = delta_w.reshape(delta_w.shape[:-2] + (-1,))
            self.w[j][..., m, :] += delta_w
        self.p[..., m, :] += (jacobian @ a_m[..., None])[..., 0]


def position_series(chain: MultilinearChain, joint_series: np.ndarray) -> np.ndarray:
    """Normalized jet of P along a whole joint series a (..., n, K+1); returns (..., 3, K+1)."""
    a = np.asarray(joint_series, dtype=float)
    order = a.shape[-1] - 1
    if compiled.active():
        flat = np.ascontiguousarray(a.reshape((-1,) + a.shape[-2:]))
        out = compiled.position_series(chain.tensor, chain.prismatic, flat)
        return out.reshape(a.shape[:-2] + out.shape[-2:])
    jet = ChainJet(chain, a[..., 0], order)
    jet.a[...] = a
    for m in range(1, order + 1):
        jet.coefficient(m)
    return np.swapaxes(jet.p, -1, -2)
