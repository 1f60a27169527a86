"""Six-joint chains: the frame's pose and its jets along joint series, from the multilinear form,
against Pinocchio's forward kinematics, its LOCAL_WORLD_ALIGNED Jacobian and kinematic Hessian,
and polynomial fits of Pinocchio's poses along the series (orders 3 and 4)."""

import numpy as np
import pinocchio as pin
import pytest
from pose_problems import ROBOTS, pose_chain

from tracker.exceptions import JointSelectionError
from tracker.pose import load_pose_chain, so3


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_pose_and_jacobian_are_pinocchios(name):
    """At seeded random poses: P and R equal Pinocchio's frame placement, and the 6×n Jacobian its
    LOCAL_WORLD_ALIGNED frame Jacobian (rows [v; ω])."""
    pchain = pose_chain(name)
    assert pchain.n_joints == 6
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = rng.uniform(-2.0, 2.0, 6)
        point, rotation = pchain.placement(q)
        ref = pchain.pinocchio_placement(q)
        assert np.abs(point - ref.translation).max() < 1e-12
        assert np.abs(rotation - ref.rotation).max() < 1e-12
        assert np.abs(pchain.jacobian(q) - pchain.pinocchio_jacobian(q)).max() < 1e-12


@pytest.mark.parametrize("name", ["ur5", "kinova", "panda"])
def test_second_order_jets_are_the_kinematic_hessian(name):
    """Along q(λ) with rates q' and q'': d²P/dλ² = J_v q'' + H_v(q', q') with Pinocchio's Hessian
    (layout repaired), and d²R/dλ² = ([J_ω q'' + H_ω(q', q')]× + [J_ω q']×²) R."""
    pchain = pose_chain(name)
    rng = np.random.default_rng(5)
    q = rng.uniform(-2.0, 2.0, 6)
    qd, qdd = rng.normal(size=6), rng.normal(size=6)
    dp, dr = pchain.pose_derivatives(q, np.c_[qd, qdd], 2)
    jac, hess = pchain.pinocchio_jacobian(q), pchain.pinocchio_hessian(q)
    _, rotation = pchain.placement(q)
    acc = jac @ qdd + np.einsum("xij,i,j->x", hess, qd, qd)
    assert np.abs(dp[0] - jac[:3] @ qd).max() < 1e-12
    assert np.abs(dp[1] - acc[:3]).max() < 1e-12
    w = jac[3:] @ qd
    assert np.abs(dr[0] - so3.skew(w) @ rotation).max() < 1e-12
    assert np.abs(dr[1] - (so3.skew(acc[3:]) + so3.skew(w) @ so3.skew(w)) @ rotation).max() < 1e-12


@pytest.mark.parametrize("name", ["ur10", "xarm7"])
def test_higher_order_jets_match_a_fit_of_pinocchios_poses(name):
    """Orders 1..4 of P and R along a cubic joint series equal the Taylor coefficients of a
    degree-12 polynomial fitted to Pinocchio's poses at 25 points of λ ∈ [-0.12, 0.12]."""
    pchain = pose_chain(name)
    rng = np.random.default_rng(8)
    q = rng.uniform(-2.0, 2.0, 6)
    series = rng.normal(size=(6, 3))
    dp, dr = pchain.pose_derivatives(q, series, 4)
    lams = np.linspace(-0.12, 0.12, 25)
    fact = np.array([1.0, 1.0, 2.0, 6.0])
    poses = [pchain.pinocchio_placement(q + series @ (lam ** np.arange(1, 4) / fact[1:])) for lam in lams]
    values = np.array([np.r_[m.translation, m.rotation.ravel()] for m in poses])
    coeffs = np.polynomial.polynomial.polyfit(lams, values, 12)  # (13, 12)
    for k in range(1, 5):
        got = np.r_[dp[k - 1], dr[k - 1].ravel()]
        fitted = coeffs[k] * np.prod(np.arange(1, k + 1))
        assert np.abs(got - fitted).max() < 1e-6 * max(1.0, np.abs(got).max()), k


def test_wrong_joint_counts_are_refused_with_the_valid_ones():
    """A pose chain has 6 joints: 3 names, or a 7-joint arm with none locked, are refused naming
    the movable joints."""
    with pytest.raises(JointSelectionError, match="6 joints"):
        load_pose_chain("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
    with pytest.raises(JointSelectionError, match="panda_joint7"):
        load_pose_chain("panda")


def test_orientation_of_a_rotated_tool_frame():
    """The frame's axes are tracked, not only its origin: an offset tool frame's rotation is its
    parent's, and the wrist joint whose axis passes through the origin still moves the pose."""
    pchain = pose_chain("ur5")
    q = np.array([0.1, -1.0, 1.2, -0.4, 0.9, 0.3])
    jac = pchain.jacobian(q)
    assert np.linalg.norm(jac[:3, 5]) < 1e-12 < np.linalg.norm(jac[3:, 5])
    m = pchain.pinocchio_placement(q)
    assert np.abs(pin.log3(m.rotation.T @ pchain.placement(q)[1])).max() < 1e-12
