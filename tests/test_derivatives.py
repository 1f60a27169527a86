"""Derivatives of P along a joint series, checked by independent routes."""

from math import factorial

import numpy as np
import pytest
from problems import paper_chain, write_random_chain

import tracker as tk

NAMED = [
    ("ur5", ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]),
    ("solo12", ["FL_HAA", "FL_HFE", "FL_KFE"]),
]


def _chains(tmp_path, count=6):
    rng = np.random.default_rng(42)
    chains = [paper_chain()] + [write_random_chain(tmp_path, rng) for _ in range(count)]
    chains.append(write_random_chain(tmp_path, rng, kinds=["prismatic", "revolute", "prismatic"]))
    chains.append(write_random_chain(tmp_path, rng, kinds=["continuous", "revolute"]))
    return chains


@pytest.fixture(scope="module")
def named_chains():
    chains = [tk.load_chain(name, joints=joints) for name, joints in NAMED if name != "double_pendulum"]
    return [*chains, tk.load_chain("double_pendulum", frame="link2", offset=(0.0, 0.0, 0.2))]


@pytest.mark.lowest
def test_multilinear_form_equals_pinocchio_forward_kinematics(tmp_path, named_chains):
    """The chain's multilinear tensor reproduces Pinocchio's frame position and Jacobian."""
    rng = np.random.default_rng(1)
    for chain in _chains(tmp_path) + named_chains:
        for _ in range(5):
            q = rng.uniform(-3, 3, chain.n_joints)
            np.testing.assert_allclose(chain.kinematics.positions(q), chain.position(q), atol=1e-13)
            np.testing.assert_allclose(chain.kinematics.jacobian(q), chain.jacobian(q), atol=1e-13)


def test_hessian_wrapper_equals_finite_differences_of_the_jacobian(tmp_path, named_chains):
    """Chain.hessian (Pinocchio's kinematic Hessian, layout repaired) equals central finite
    differences of Pinocchio's frame Jacobian: H[:, i, j] = ∂J[:, i]/∂q_j."""
    rng = np.random.default_rng(2)
    h = 1e-6
    for chain in _chains(tmp_path, 3) + named_chains:
        q = rng.uniform(-3, 3, chain.n_joints)
        hess = chain.hessian(q)
        for j in range(chain.n_joints):
            dq = np.zeros(chain.n_joints)
            dq[j] = h
            fd = (chain.jacobian(q + dq) - chain.jacobian(q - dq)) / (2 * h)
            np.testing.assert_allclose(hess[:, :, j], fd, atol=1e-7)


@pytest.mark.lowest
def test_orders_one_and_two_equal_pinocchio_jacobian_and_hessian_route(tmp_path, named_chains):
    """position_derivatives by Taylor jets equals J q' and J q'' + H(q', q') from Pinocchio."""
    rng = np.random.default_rng(3)
    for chain in _chains(tmp_path) + named_chains:
        for _ in range(3):
            q0 = rng.uniform(-3, 3, chain.n_joints)
            series = rng.normal(size=(2, chain.n_joints))
            jet = chain.position_derivatives(q0, series.T, 2, layout="joint-major")
            pin_route = chain.position_derivatives(q0, series.T, 2, method="pinocchio", layout="joint-major")
            np.testing.assert_allclose(jet, pin_route, atol=1e-12)


def _fd_weights(order: int, points: np.ndarray) -> np.ndarray:
    """Weights w with Σ w_k f(x_k) ≈ f^{(order)}(0) (Fornberg-style, by a Vandermonde solve)."""
    vander = np.array([points**j / factorial(j) for j in range(len(points))])
    rhs = np.zeros(len(points))
    rhs[order] = 1.0
    return np.linalg.solve(vander, rhs)


# (stencil half-width, step [rad]) per order: chosen by measuring truncation against rounding
FD_STENCILS = {3: (5, 0.02), 4: (6, 0.08), 5: (6, 0.04), 6: (7, 0.08)}


@pytest.mark.lowest
@pytest.mark.parametrize("order", sorted(FD_STENCILS))
def test_high_orders_equal_finite_differences_of_pinocchio(tmp_path, order):
    """d^p P/dλ^p equals a central finite difference of Pinocchio's forward kinematics along
    q(λ), with a stencil and step chosen for the order (FD_STENCILS), to 1e-6 relative."""
    rng = np.random.default_rng(10 + order)
    half, h = FD_STENCILS[order]
    points = h * np.arange(-half, half + 1)
    weights = _fd_weights(order, points)
    for chain in _chains(tmp_path, 4):
        q0 = rng.uniform(-3, 3, chain.n_joints)
        series = rng.normal(size=(order, chain.n_joints)) * 0.5
        fact = np.array([factorial(i) for i in range(1, order + 1)])

        def q_of(lam):
            return q0 + (lam ** np.arange(1, order + 1) / fact) @ series

        fd = sum(w * chain.position(q_of(x)) for w, x in zip(weights, points, strict=False))
        jet = chain.position_derivatives(q0, series, order, layout="order-major")[-1]
        np.testing.assert_allclose(jet, fd, rtol=0, atol=1e-6 * max(1.0, np.abs(jet).max()))


@pytest.mark.parametrize("order", [8, 12, 16])
def test_very_high_orders_equal_cauchy_integral_of_the_analytic_kinematics(tmp_path, order):
    """The jet's normalized coefficients equal the Taylor coefficients of λ ↦ P(q(λ)) obtained by
    the Cauchy integral (FFT over 256 points of the circle |λ| = 1 in the complex plane),
    evaluating the closed-form kinematics (cos, sin of complex angles) with no series
    arithmetic at all."""
    rng = np.random.default_rng(order)
    samples = 256
    z = np.exp(2j * np.pi * np.arange(samples) / samples)
    for chain in _chains(tmp_path, 4):
        q0 = rng.uniform(-3, 3, chain.n_joints)
        coeffs = rng.normal(size=(order, chain.n_joints)) / np.arange(1, order + 1)[:, None] ** 2
        q_circle = q0 + (z[:, None] ** np.arange(1, order + 1)) @ coeffs  # (samples, n)
        values = chain.kinematics.positions(q_circle)  # (samples, 3), complex
        cauchy = np.fft.fft(values, axis=0).real[: order + 1] / samples
        fact = np.array([factorial(i) for i in range(1, order + 1)], dtype=float)
        jet = chain.position_derivatives(q0, (coeffs * fact[:, None]).T, order, layout="joint-major") / fact[:, None]
        scale = np.abs(values).max()
        np.testing.assert_allclose(jet, cauchy[1:], atol=1e-11 * scale)


def test_missing_series_rows_are_zero():
    """Rows of joint_series beyond those given are zero: a first-order series gives the jets of
    q0 + q' λ, whose second derivative is the Hessian term alone."""
    chain = paper_chain()
    q0 = np.array([0.3, 0.2, 0.9])
    qd = np.array([0.5, -1.0, 0.25])
    d2 = chain.position_derivatives(q0, qd, 2)[1]
    np.testing.assert_allclose(d2, np.einsum("xij,i,j->x", chain.hessian(q0), qd, qd), atol=1e-12)


def test_joint_series_are_joints_by_orders_and_ambiguous_shapes_are_refused():
    """position_derivatives reads joint × order like SpeedRatios.ratios; a square series must
    state its layout (both readings give different answers), an orders × joints one is refused
    with a hint, and the two stated layouts of the same numbers agree."""
    chain = tk.load_chain("spatial_3r")
    q0 = np.radians([40.0, 10.0, 70.0])
    rng = np.random.default_rng(5)
    by_joint = rng.normal(size=(3, 5))  # (n, k)
    ref = chain.position_derivatives(q0, by_joint, 5)
    np.testing.assert_allclose(chain.position_derivatives(q0, by_joint.T, 5, layout="order-major"), ref)
    square = by_joint[:, :3]
    with pytest.raises(tk.InvalidConfigurationError, match="reads both ways") as e:
        chain.position_derivatives(q0, square, 3)
    assert e.value.valid == ["joint-major", "order-major"]
    joint_major = chain.position_derivatives(q0, square, 3, layout="joint-major")
    np.testing.assert_allclose(joint_major, chain.position_derivatives(q0, square.T, 3, layout="order-major"))
    assert not np.allclose(joint_major, chain.position_derivatives(q0, square, 3, layout="order-major"))
    with pytest.raises(tk.InvalidConfigurationError, match="looks orders × joints"):
        chain.position_derivatives(q0, by_joint.T, 5)
    with pytest.raises(tk.InvalidConfigurationError, match="layout must be"):
        chain.position_derivatives(q0, by_joint, 5, layout="rows")
    helix = tk.Helix.from_frenet(chain.position(q0), np.array([0, 1, 1]) / np.sqrt(2), [-1, 0, 0], 0.5, 0.5)
    result = tk.speed_ratios(chain, q0, helix, 3)
    np.testing.assert_allclose(
        chain.position_derivatives(q0, result, 3),
        chain.position_derivatives(q0, result.ratios, 3, layout="joint-major"),
    )
