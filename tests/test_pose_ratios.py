"""Pose speed ratios: the point case as a special case with the same numbers, the error law in
position and geodesic angle on several robots, singular poses and dwelling joints."""

import warnings

import numpy as np
import pytest
from pose_problems import helix_pose_path, pose_chain, pose_errors, regular_pose, slope
from problems import PAPER_Q0, paper_chain, paper_helix
from scipy.optimize import brentq

import tracker as tk
from tracker.exceptions import (
    InvalidParameterError,
    InvalidPathError,
    LeadingJointDwellError,
    OrientationNotOnPathError,
    PointNotOnPathError,
)
from tracker.pose import PoseChain, PosePath, TurningOrientation, pose_speed_ratios
from tracker.pose.ratios import _scaled, least_squares_rates


def test_the_point_task_is_the_3_joint_case_with_the_same_numbers():
    """With the position rows alone a 3-joint chain's pose solve is tracker.speed_ratios: the same
    leading joint, ratios and arc-length rates to rounding (paper's 3R and helix, order 6; a 3-joint
    UR5 on a random helix, order 5)."""
    chain = paper_chain()
    cases = [(chain, PAPER_Q0, paper_helix(chain), 6)]
    ur5 = tk.load_chain("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
    q0 = np.array([0.4, -1.1, 1.3])
    cases.append((ur5, q0, tk.Helix.from_frenet(ur5.position(q0), [0.0, 0.6, 0.8], [1.0, 0.0, 0.0], 3.0, -1.0), 5))
    for c, q, path, order in cases:
        expected = tk.speed_ratios(c, q, path, order)
        got = pose_speed_ratios(PoseChain(c), q, path, order, task="point")
        assert got.leading == expected.leading
        scale = np.abs(expected.ratios).max()
        assert np.abs(got.ratios - expected.ratios).max() < 1e-12 * scale
        assert np.abs(got.arc_length_rates - expected.arc_length_rates).max() < 1e-12 * scale


@pytest.mark.parametrize(
    ("name", "law"), [("ur5", "frenet"), ("kinova", "frenet"), ("panda", "keys"), ("ur10", "keys")]
)
def test_error_law_in_position_and_angle(name, law):
    """With order-p ratios the frame's distance to the path and its geodesic angle to the path's
    orientation at the closest point (Pinocchio's forward kinematics, log3) grow like |λ|^(p+1):
    fitted log-log slopes within 0.15 of p + 1, p = 1..3, on a helix with the Frenet law or a
    spline of key orientations."""
    pchain = pose_chain(name)
    rng = np.random.default_rng(21)
    q0 = regular_pose(pchain, rng)
    pose_path = helix_pose_path(pchain, q0, rng, law=law)
    lambdas = np.geomspace(3e-3, 3e-2, 6)
    for p in (1, 2, 3):
        ratios = pose_speed_ratios(pchain, q0, pose_path, p)
        assert ratios.warning is None and ratios.is_exact(1e-12)
        position, angle = pose_errors(pchain, pose_path, ratios, lambdas)
        assert abs(slope(lambdas, position) - (p + 1)) < 0.15, (p, slope(lambdas, position))
        assert abs(slope(lambdas, angle) - (p + 1)) < 0.15, (p, slope(lambdas, angle))


def _motion_path(pchain, q, rates):
    """A pose path through the frame's pose at q whose velocity V = [T; ω] is J rates / |J_v rates|
    (a line and a uniform turn)."""
    jac = pchain.jacobian(q)
    v = jac @ rates
    speed = np.linalg.norm(v[:3])
    point, rotation = pchain.placement(q)
    return PosePath(tk.Line(point, v[:3] / speed), TurningOrientation(rotation, v[3:] / speed))


def _shoulder_singular(pchain):
    w = pchain.row_scale

    def det(q2):
        return np.linalg.det(pchain.jacobian(np.array([0.3, q2, 1.0, 0.3, 1.0, 0.2])) * w[:, None])

    return np.array([0.3, brentq(det, 0.5, 1.5), 1.0, 0.3, 1.0, 0.2])


SINGULAR = {
    "wrist aligned": lambda c: np.array([0.3, -1.0, 1.2, -0.5, 0.0, 0.4]),
    "elbow straight": lambda c: np.array([0.3, -1.0, 0.0, -0.5, 1.0, 0.4]),
    "wrist over the shoulder axis": _shoulder_singular,
}


@pytest.mark.parametrize("kind", sorted(SINGULAR))
def test_singular_poses_are_found_warned_and_solved_by_least_squares(kind):
    """At the UR5's three singular poses the length-scaled Jacobian has rank 5; for a motion the
    arm can make in which one joint (off the null space) dwells, the ratios are the least-squares
    ones, finite, with a warning; the leading joint is the one of largest least-squares rate, never
    the dwelling one; the first-order equations still hold."""
    pchain = pose_chain("ur5")
    q = SINGULAR[kind](pchain)
    null = np.linalg.svd(pchain.jacobian(q) * pchain.row_scale[:, None])[2][-1]
    dwelling = 0  # the rates below: orthogonal to the null space (least-squares rates) with joint 0's zero
    constraints = np.array([np.eye(6)[dwelling], null])
    rates = np.array([0.7, 0.4, -0.3, 0.5, 0.2, -0.6])
    rates -= constraints.T @ np.linalg.solve(constraints @ constraints.T, constraints @ rates)
    pose_path = _motion_path(pchain, q, rates)
    ratios = pose_speed_ratios(pchain, q, pose_path, 3)
    assert ratios.rank == 5 and ratios.singular
    assert ratios.warning is not None and "singular pose" in ratios.warning
    assert np.all(np.isfinite(ratios.ratios))
    _, _, js, vs = _scaled(
        pchain, pchain.jacobian(q), np.r_[pose_path.derivatives(0.0, 1)[1], pose_path.angular_rate(0.0)], 6
    )
    ls = np.abs(least_squares_rates(js, vs))
    assert ratios.leading_index == int(np.argmax(ls)) != dwelling
    assert ls[dwelling] < 1e-9 * ls.max()
    assert ratios.residuals[0] < 1e-12 and ratios.angle_residuals[0] < 1e-12


def test_a_fixed_leading_joint_at_a_dwell_is_refused():
    """At a regular pose a motion with the elbow's rate zero cannot be led by the elbow:
    LeadingJointDwellError naming the joints that can lead."""
    pchain = pose_chain("ur5")
    q = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    pose_path = _motion_path(pchain, q, np.array([0.3, 0.4, 0.0, 0.5, 0.2, -0.6]))
    with pytest.raises(LeadingJointDwellError, match="elbow_joint") as e:
        pose_speed_ratios(pchain, q, pose_path, 2, leading="elbow_joint")
    assert "elbow_joint" not in e.value.valid and "shoulder_pan_joint" in e.value.valid
    assert pose_speed_ratios(pchain, q, pose_path, 2).leading != "elbow_joint"


def test_off_path_starts_and_wrong_inputs_are_refused():
    """A frame off the path in position or in angle, a point task on 6 joints, a plain Path for the
    pose task: TrackerErrors saying what is valid."""
    pchain = pose_chain("ur5")
    q = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, rotation = pchain.placement(q)
    turned = PosePath(
        tk.Line(point, [1, 0, 0]), TurningOrientation(rotation @ tk.pose.so3.skew([0, 0, 0]) + rotation, [0, 0, 1])
    )
    assert pose_speed_ratios(pchain, q, turned, 1).rank == 6
    shifted = PosePath(tk.Line(point + np.array([0.0, 0.0, 1e-3]), [1, 0, 0]), TurningOrientation(rotation, [0, 0, 1]))
    with pytest.raises(PointNotOnPathError):
        pose_speed_ratios(pchain, q, shifted, 1)
    tilted = PosePath(tk.Line(point, [1, 0, 0]), TurningOrientation(rotation, [0, 0, 1], s0=1e-3))
    with pytest.raises(OrientationNotOnPathError, match="rad"):
        pose_speed_ratios(pchain, q, tilted, 1, s=0.0)
    with pytest.raises(InvalidParameterError, match="3 joints"):
        pose_speed_ratios(pchain, q, turned, 1, task="point")
    with pytest.raises(InvalidPathError, match="PosePath"):
        pose_speed_ratios(pchain, q, tk.Line(point, [1, 0, 0]), 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pose_speed_ratios(pchain, q, turned, 2)
