"""Which joints of a robot can track: the robot's joints and links as its URDF states them, and
the non-redundant regional chains of its kinematic tree (what ``tracker inspect`` lists), found
from the tree and a few Jacobians, without loading a reduced model per combination of joints."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import ChainLoadError
from .loading import (
    NOT_A_TIP,
    default_tip,
    joint_kind,
    reduce_model,
    rename_shadowed_joint_frames,
    resolve_source,
)

POSE_JOINTS = 6  # the joints of a pose chain (position and orientation)


@dataclass(frozen=True)
class UrdfJoint:
    """A joint as the URDF states it: ``axis`` None for a fixed joint, ``limits`` (lower, upper)
    for a revolute or prismatic joint that states both."""

    name: str
    kind: str
    axis: np.ndarray | None
    limits: tuple[float, float] | None
    parent: str
    child: str


@dataclass(frozen=True)
class RobotInspection:
    """A robot's joints and links (yourdfpy) and the joints that can track (Pinocchio): the
    regional chains of 3 joints (or, when none, 2) with their default tracked frames, and the
    six-joint pose chains."""

    name: str
    urdf: str
    joints: list[UrdfJoint]
    links: list[str]
    chains: list[tuple[tuple[str, ...], str]]
    pose_chains: list[tuple[tuple[str, ...], str]]


def inspect_robot(source: str) -> RobotInspection:
    """Read robot ``source`` (a URDF path, a bundled or an example-robot-data name) without
    loading a chain: what ``tracker inspect`` prints."""
    import yourdfpy

    name, urdf, _ = resolve_source(source)
    try:
        robot = yourdfpy.URDF.load(urdf, build_scene_graph=False, load_meshes=False)
        model = pin.buildModelFromUrdf(urdf)
    except Exception as e:  # yourdfpy and Pinocchio raise many kinds; report their words
        raise ChainLoadError(f"could not read URDF {urdf}: {e}") from e
    joints = []
    for joint in robot.robot.joints:
        axis = None if joint.type == "fixed" else np.asarray(joint.axis, dtype=float)
        limits = None
        if joint.limit is not None and joint.type in ("revolute", "prismatic"):
            lo, hi = joint.limit.lower, joint.limit.upper
            if lo is not None and hi is not None:
                limits = (float(lo), float(hi))
        joints.append(UrdfJoint(joint.name, joint.type, axis, limits, joint.parent, joint.child))
    return RobotInspection(
        name,
        str(urdf),
        joints,
        [link.name for link in robot.robot.links],
        regional_chains(model, 3) or regional_chains(model, 2),
        regional_chains(model, POSE_JOINTS, pose=True),
    )


def end_frame(model: pin.Model, joint: int) -> str:
    """The frame ``load_chain`` tracks by default when ``joint`` is the chain's last joint:
    :func:`tracker.kinematics.loading.default_tip` on the model with the joints after it locked (the joints
    before it do not change the frames below it)."""

    below, stack = [], [joint]
    while stack:
        j = stack.pop()
        kids = [i for i in range(j + 1, model.njoints) if model.parents[i] == j]
        below += kids
        stack += kids
    reduced = reduce_model(model, below, pin.neutral(model))
    return default_tip(reduced, reduced.getJointId(model.names[joint]))


def regional_chains(model: pin.Model, size: int, pose: bool = False) -> list[tuple[tuple[str, ...], str]]:
    """(joints, default tracked frame) of every ``size`` movable joints on one root-to-leaf path
    of the kinematic tree (finger joints left out) whose Jacobian at the chain's end frame
    (:func:`end_frame`) has full rank at two random poses: the 3 rows of the frame's origin, or
    with ``pose`` all 6 (origin and orientation, the chains :func:`tracker.pose.load_pose_chain`
    builds: ``size`` 6).

    One Jacobian of the full model per end frame: a few ms per branch, not one model load per
    combination of joints.
    """

    model = pin.Model(model)
    rename_shadowed_joint_frames(model)  # frame names as load_chain sees them, each one frame
    children: dict[int, list[int]] = {i: [] for i in range(model.njoints)}
    for i in range(1, model.njoints):
        children[model.parents[i]].append(i)
    leaves = [i for i in range(1, model.njoints) if not children[i]]
    data = model.createData()
    rng = np.random.default_rng(0)
    poses = []
    for _ in range(2):  # every 1-DOF joint at a random coordinate in [-1, 1] (continuous: cos, sin)
        q = pin.neutral(model)
        for i in range(1, model.njoints):
            kind, idx = joint_kind(model.joints[i]), model.joints[i].idx_q
            value = rng.uniform(-1.0, 1.0)
            if kind == "continuous":
                q[idx : idx + 2] = np.cos(value), np.sin(value)
            elif kind is not None:
                q[idx] = value
        poses.append(q)
    ends, jacobians, found, seen = {}, {}, [], set()
    for leaf in leaves:
        path, j = [], leaf
        while j > 0:
            if joint_kind(model.joints[j]) is not None and not any(w in model.names[j].lower() for w in NOT_A_TIP):
                path.append(j)
            j = model.parents[j]
        path.reverse()
        for combo in itertools.combinations(path, size):
            names = tuple(model.names[j] for j in combo)
            if names in seen:
                continue
            seen.add(names)
            last = combo[-1]
            if last not in ends:
                ends[last] = end_frame(model, last)
                if not model.existFrame(ends[last]):
                    continue
                fid = model.getFrameId(ends[last])
                jacobians[last] = [
                    pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[: 6 if pose else 3]
                    for q in poses
                ]
            if last not in jacobians:
                continue
            cols = [model.joints[j].idx_v for j in combo]
            if max(np.linalg.matrix_rank(jac[:, cols], tol=1e-9) for jac in jacobians[last]) == size:
                found.append((names, ends[last]))
    return found
