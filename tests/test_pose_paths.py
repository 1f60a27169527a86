"""Pose paths: the orientation laws' derivatives of any order in arc length, checked by routes
that share nothing with the series arithmetic (closed forms of the Frenet frame, finite
differences on SO(3), scipy's own RotationSpline rates), and their input errors."""

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation, RotationSpline

import tracker as tk
from tracker.exceptions import InvalidParameterError, InvalidPathError, TrackerError
from tracker.pose import (
    ConstantOrientation,
    FrenetOrientation,
    KeyOrientations,
    PosePath,
    TurningOrientation,
    poses_from_csv,
    so3,
)

OFFSET = pin.exp3(np.array([0.3, -0.5, 0.8]))


def _fd_rate(pose_path, s, h=1e-5):
    """ω(s) by a central difference on SO(3): log(R(s+h) R(s-h)ᵀ) / 2h (world frame)."""
    return pin.log3(pose_path.rotation(s + h) @ pose_path.rotation(s - h).T) / (2 * h)


def test_frenet_law_on_a_helix_is_the_closed_form():
    """On a helix (κ, τ constant) [T N B]' = [T N B] Ω with Ω = [[0,-κ,0],[κ,0,-τ],[0,τ,0]], so
    R_d^(k) = F Ω^k R_off: every order to 7 agrees to rounding, and R_d(s)'s columns are the
    helix's own tangent and normal (Path.frenet)."""
    helix = tk.Helix.from_frenet([0.1, 0.2, 0.3], [1.0, 0.0, 0.0], [0.0, 0.6, 0.8], 1.7, -0.6)
    pose = PosePath(helix, FrenetOrientation(OFFSET))
    kappa, tau = helix.curvature, helix.torsion
    omega = np.array([[0.0, -kappa, 0.0], [kappa, 0.0, -tau], [0.0, tau, 0.0]])
    for s in (0.0, 0.37, -1.2):
        d = pose.rotation_derivatives(s, 7)
        frame = d[0] @ OFFSET.T
        tangent, normal, _ = helix.frenet(s)
        assert np.allclose(frame[:, 0], tangent, atol=1e-14) and np.allclose(frame[:, 1], normal, atol=1e-14)
        for k in range(8):
            expected = frame @ np.linalg.matrix_power(omega, k) @ OFFSET
            assert np.abs(d[k] - expected).max() < 1e-13 * max(1.0, np.abs(expected).max())


def test_frenet_law_on_a_spline_matches_finite_differences_on_so3():
    """On a spline (curvature and torsion varying) the angular rate equals the central difference
    log(R(s+h) R(s-h)ᵀ)/2h, R' = [ω]× R, and R'' and R''' equal central differences of the order
    below."""
    t = np.linspace(0.0, 1.0, 9)
    points = np.c_[np.cos(2 * t), np.sin(3 * t), t**2]
    pose = PosePath(tk.SplinePath(points), FrenetOrientation(OFFSET))
    h = 1e-5
    for s in (0.4, 1.1):
        d = pose.rotation_derivatives(s, 3)
        omega = pose.angular_rate(s)
        assert np.abs(omega - _fd_rate(pose, s)).max() < 1e-6 * max(1.0, np.linalg.norm(omega))
        assert np.abs(d[1] - so3.skew(omega) @ d[0]).max() < 1e-12
        for k in (2, 3):
            fd = (pose.rotation_derivatives(s + h, k - 1)[k - 1] - pose.rotation_derivatives(s - h, k - 1)[k - 1]) / (
                2 * h
            )
            assert np.abs(d[k] - fd).max() < 1e-5 * max(1.0, np.abs(d[k]).max())


def test_key_orientations_are_scipys_spline_with_its_rates():
    """KeyOrientations reproduces scipy's RotationSpline: its value, its angular rate and angular
    acceleration (scipy's are in the body frame: vee(Rᵀ R'), vee(R'ᵀR' + Rᵀ R'')), through every
    key; R''' (beyond scipy) equals the central difference of R''."""
    knots = np.array([0.0, 0.4, 1.1, 1.5, 2.3])
    keys = Rotation.random(5, random_state=4)
    law = KeyOrientations(knots, keys)
    pose = PosePath(tk.Line([0, 0, 0], [1, 0, 0]), law)
    spline = RotationSpline(knots, keys)
    for i, s in enumerate(knots):
        assert so3.angle_between(pose.rotation(s), keys[i].as_matrix()) < 1e-12
    for s in np.linspace(0.01, 2.29, 13):
        d = pose.rotation_derivatives(s, 3)
        assert np.abs(d[0] - spline(s).as_matrix()).max() < 1e-12
        assert np.abs(so3.vee(d[0].T @ d[1]) - spline(s, 1)).max() < 1e-10
        assert np.abs(so3.vee(d[1].T @ d[1] + d[0].T @ d[2]) - spline(s, 2)).max() < 1e-9
        h = 1e-5
        fd = (pose.rotation_derivatives(s + h, 2)[2] - pose.rotation_derivatives(s - h, 2)[2]) / (2 * h)
        assert np.abs(d[3] - fd).max() < 1e-5 * max(1.0, np.abs(d[3]).max())


def test_key_orientations_are_c2_at_the_keys_and_not_c3():
    """At an inner key the one-sided derivatives of orders 0..2 agree (C²), that of order 3 does
    not (so the law says smoothness 2)."""
    knots = np.array([0.0, 0.5, 1.0, 1.7])
    law = KeyOrientations(knots, Rotation.random(4, random_state=9))
    pose = PosePath(tk.Line([0, 0, 0], [0, 1, 0]), law)
    left = pose.rotation_derivatives(0.5 - 1e-12, 3)
    right = pose.rotation_derivatives(0.5, 3)
    for k in range(3):
        assert np.abs(left[k] - right[k]).max() < 1e-8 * max(1.0, np.abs(right[k]).max())
    assert np.abs(left[3] - right[3]).max() > 1e-3
    assert law.smoothness == 2 and pose.smoothness == 2


def test_turning_orientation_has_a_constant_rate():
    """R_d(s) = Exp(s ω) R_0: the finite-difference rate is ω everywhere and R_d^(k) = [ω]×^k R_d."""
    rate = np.array([0.4, -1.0, 2.0])
    pose = PosePath(tk.Line([0, 0, 0], [0, 0, 1]), TurningOrientation(OFFSET, rate, s0=0.2))
    assert so3.angle_between(pose.rotation(0.2), OFFSET) < 1e-15
    for s in (0.0, 0.9):
        assert np.abs(_fd_rate(pose, s) - rate).max() < 1e-8
        d = pose.rotation_derivatives(s, 6)
        for k in range(7):
            assert np.abs(d[k] - np.linalg.matrix_power(so3.skew(rate), k) @ d[0]).max() < 1e-11 * 2.3**k


def test_measured_poses_from_a_csv(tmp_path):
    """A CSV of poses (header in any column order, an extra column) gives a spline through the
    points whose orientation at each point's arc length is that row's quaternion, and whose
    position there is the point."""
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 8)
    points = np.c_[0.5 * np.cos(t), 0.5 * np.sin(t), 0.2 * t]
    quats = Rotation.from_rotvec(np.c_[t, 0.5 * t, -t] + rng.normal(size=(8, 3)) * 0.05).as_quat()
    lines = ["id,qw,x,y,z,qx,qy,qz"] + [
        f"{i},{q[3]:.17g},{p[0]:.17g},{p[1]:.17g},{p[2]:.17g},{q[0]:.17g},{q[1]:.17g},{q[2]:.17g}"
        for i, (p, q) in enumerate(zip(points, quats, strict=True))
    ]
    file = tmp_path / "poses.csv"
    file.write_text("\n".join(lines) + "\n")
    pose = poses_from_csv(file)
    knots = pose.orientation.knots
    assert knots[0] == pytest.approx(0.0, abs=1e-12)
    for i in range(8):
        assert np.linalg.norm(pose.position(knots[i]) - points[i]) < 1e-9
        assert so3.angle_between(pose.rotation(knots[i]), Rotation.from_quat(quats[i]).as_matrix()) < 1e-9
    assert pose.smoothness == 2


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("x,y,z,qx,qy,qz\n0,0,0,0,0,0\n", "lacks columns ['qw']"),
        ("x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,2\n1,0,0,0,0,0,1\n", "norm 2"),
        ("x,y,z,qx,qy,qz,qw\n0,0,zero,0,0,0,1\n", "must be numbers"),
        ("", "is empty"),
    ],
)
def test_bad_csv_says_what_is_wrong(tmp_path, text, words):
    file = tmp_path / "bad.csv"
    file.write_text(text)
    with pytest.raises(InvalidPathError, match=words.replace("[", r"\[").replace("]", r"\]")):
        poses_from_csv(file)


def test_bad_laws_are_refused_with_what_is_valid():
    """A non-rotation, a Frenet frame on a straight line, keys not increasing or π apart, s
    outside the keys: TrackerErrors that say what is wrong."""
    with pytest.raises(InvalidPathError, match="must be a rotation"):
        FrenetOrientation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InvalidPathError, match="3×3"):
        ConstantOrientation([1.0, 2.0])
    with pytest.raises(InvalidPathError, match="curved path"):
        PosePath(tk.Line([0, 0, 0], [1, 0, 0]), FrenetOrientation()).rotation(0.0)
    with pytest.raises(InvalidPathError, match="strictly increasing"):
        KeyOrientations([0.0, 0.0], [np.eye(3), np.eye(3)])
    with pytest.raises(InvalidPathError, match="less than π apart"):
        KeyOrientations([0.0, 1.0], [np.eye(3), pin.exp3(np.array([0.0, 0.0, math.pi]))])
    pose = PosePath(tk.Line([0, 0, 0], [1, 0, 0]), KeyOrientations([0.0, 1.0], [np.eye(3), OFFSET]))
    assert pose.s_range == (0.0, 1.0)
    with pytest.raises(InvalidParameterError, match="outside"):
        pose.rotation(1.5)
    with pytest.raises(InvalidPathError, match="start pose"):
        PosePath(tk.Line([0, 0, 0], [1, 0, 0])).rotation(0.0)
    with pytest.raises(TrackerError, match="not a law"):
        PosePath(tk.Line([0, 0, 0], [1, 0, 0]), "sideways")


def test_exp_series_is_pinocchios_exp3_along_a_curve():
    """The series of Exp(v(h)) (a turning axis, |v| up to ~5 rad, and v(0) = 0) equals the Taylor
    coefficients of a degree-14 fit of pin.exp3(v(h)) on h ∈ [-0.1, 0.1] (orders 0-4); about a
    fixed axis the sin/cos route gives the same series."""
    rng = np.random.default_rng(3)
    for size in (0.0, 1.0, 5.0):
        v = rng.normal(size=(3, 6))
        v[:, 0] *= size / max(np.linalg.norm(v[:, 0]), 1e-300) if size else 0.0
        series = so3.exp_series(v)
        hs = np.linspace(-0.1, 0.1, 31)
        values = np.array([pin.exp3(v @ h ** np.arange(6)).ravel() for h in hs])
        fit = np.polynomial.polynomial.polyfit(hs, values, 14)
        for k in range(5):
            assert np.abs(series[..., k].ravel() - fit[k]).max() < 1e-7 * 10**k, (size, k)
    axis = np.array([0.6, 0.0, 0.8])
    angle = rng.normal(size=7)
    assert np.abs(so3.exp_axis_series(axis, angle) - so3.exp_series(axis[:, None] * angle)).max() < 1e-14
