"""Shared problem factories of the pose tests: six-joint chains at random regular poses, pose
paths through the frame's pose there, and the error-law measurement by Pinocchio's forward
kinematics and SO(3) log."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import tracker as tk
from tracker.pose import FrenetOrientation, KeyOrientations, PosePath, load_pose_chain, so3

#: robot: load_pose_chain's keyword arguments (a 7-joint arm with one joint locked; iiwa is not in
#: this example-robot-data, xarm7 stands in for it)
ROBOTS = {
    "ur5": {},
    "ur10": {},
    "kinova": {"frame": "j2s6s200_end_effector"},
    "panda": {
        "joints": [f"panda_joint{i}" for i in range(1, 7)],
        "locked": {"panda_joint7": 0.3},
        "frame": "panda_hand_tcp",
    },
    "xarm7": {"joints": [f"joint{i}" for i in range(1, 7)], "locked": {"joint7": 0.2}, "frame": "link_eef"},
}
_CHAINS: dict = {}


def pose_chain(name: str):
    """The 6-joint chain of robot ``name`` (cached: loading builds a 729-column tensor)."""
    if name not in _CHAINS:
        _CHAINS[name] = load_pose_chain(name, **ROBOTS[name])
    return _CHAINS[name]


def regular_pose(pchain, rng, min_ratio=1e-2):
    """A random pose inside the limits whose scaled Jacobian has σ_min/σ_max ≥ ``min_ratio``."""
    lo = np.maximum(pchain.lower_limits, -np.pi)
    hi = np.minimum(pchain.upper_limits, np.pi)
    w = np.array([1.0 / pchain.length_scale] * 3 + [1.0] * 3)
    for _ in range(200):
        q = rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo))
        sv = np.linalg.svd(pchain.jacobian(q) * w[:, None], compute_uv=False)
        if sv[-1] / sv[0] >= min_ratio:
            return q
    raise RuntimeError("no regular pose found")


def random_frame(rng):
    t = rng.normal(size=3)
    t /= np.linalg.norm(t)
    n = np.cross(t, rng.normal(size=3))
    return t, n / np.linalg.norm(n)


def helix_pose_path(pchain, q0, rng, curvature=2.0, torsion=1.0, law="frenet"):
    """A helix through the frame's origin at q0 with a random frame; orientation ``law``:
    "frenet" (offset so that R_d(0) = R(q0)), "keys" (a spline through R(q0) and random turns)."""
    point, rotation = pchain.placement(q0)
    t, n = random_frame(rng)
    helix = tk.Helix.from_frenet(point, t, n, curvature, torsion)
    if law == "frenet":
        frame = FrenetOrientation().frame_series(helix, 0.0, 0)[..., 0]
        return PosePath(helix, FrenetOrientation(frame.T @ rotation))
    keys = [rotation]
    for _ in range(3):
        keys.append(keys[-1] @ pin.exp3(rng.normal(size=3) * 0.4))
    knots = [-0.3, 0.1, 0.35, 0.6]  # s = 0 inside a piece: the spline is analytic there
    at_zero = KeyOrientations(knots, keys).series(helix, 0.0, 0)[..., 0]
    left = rotation @ at_zero.T  # the spline is left-invariant: L R_d(s) passes through R(q0) at s = 0
    return PosePath(helix, KeyOrientations(knots, [left @ k for k in keys]))


def pose_errors(pchain, pose_path, ratios, lambdas):
    """(position error [m], geodesic angle error [rad]) of the frame at q(λ) for each λ: Pinocchio's
    forward kinematics, the closest point s* of the position path, |log3(R_d(s*)ᵀ R)|."""
    pos, ang = [], []
    for lam in lambdas:
        placement = pchain.pinocchio_placement(ratios.joint_positions(lam))
        near = pose_path.closest(placement.translation, s_guess=float(ratios.arc_length(lam)))
        pos.append(near.distance)
        ang.append(so3.angle_between(pose_path.rotation(near.s), placement.rotation))
    return np.array(pos), np.array(ang)


def slope(lambdas, errors):
    """The slope of log(error) against log|λ| (least squares)."""
    return float(np.polyfit(np.log(np.abs(lambdas)), np.log(errors), 1)[0])
