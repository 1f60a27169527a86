"""The command line's pose half: a six-joint chain (``--joints`` with six names) tracks a pose
path, the SPEC's position path with its tool law (``tool=``, :func:`tracker.cli.spec.build_pose`),
every pose within ``--error-limit`` [m] and ``--angle-limit`` [rad].

A command runs in pose mode when ``--joints`` names six joints, or when the SPEC gives a tool law
(or is of kind ``poses``) and ``--joints`` is left out (then all the robot's joints, which must be
six). A tool law with 3 (or 2) joints, or six joints with ``--frame``'s offset refused by the
loader, is bad input (exit status 2) in the loader's or the SPEC's words.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import JointSelectionError
from ..kinematics.inspection import POSE_JOINTS

if TYPE_CHECKING:  # for the annotations only (imported where they are used)
    from ..pose import PoseChain, PosePath, PoseSpeedRatios, PoseTrackResult
    from ..tracking.generated import GeneratedPath
    from ..tracking.result import TrackResult

DEFAULT_ANGLE_LIMIT = 1e-2  # [rad] as tracker.pose.track_pose's
POSE_HINT = "give the SPEC a tool law, tool=constant, tool=frenet or tool=turning(ωx,ωy,ωz) [rad/m]"


def spec_is_pose(text: object) -> bool:
    """True when the SPEC text gives a tool law or is of kind ``poses``; a SPEC that does not
    parse is judged by its words (its first word ``poses`` or a word ``tool=…``; a JSON object's
    keys), so that building it as a pose path reports what is wrong with it."""
    from ..exceptions import InvalidPathError
    from . import spec

    try:
        data = spec.parse(text)
    except InvalidPathError:
        data = _words(text)
    return data.get("kind") == "poses" or spec.TOOL_KEY in data


def _words(text: object) -> dict[str, Any]:
    """The kind and keys a SPEC names, read loosely (no checks)."""
    import json

    if not isinstance(text, str):
        return {}
    text = text.strip()
    if text.startswith("{"):
        try:
            data = json.loads(text)
        except (ValueError, RecursionError):
            return {}
        return data if isinstance(data, dict) else {}
    words = text.split()
    return {"kind": words[0] if words else None} | {w.split("=", 1)[0]: w for w in words[1:] if "=" in w}


def is_pose(args: argparse.Namespace) -> bool:
    """Pose mode (module docstring)."""
    joints = getattr(args, "joints", None)
    if joints is not None:
        if len(joints) == POSE_JOINTS:
            return True
        if getattr(args, "path", None) is not None and spec_is_pose(args.path):
            raise JointSelectionError(
                f"the path SPEC gives a tool law (tool=...): a pose path needs {POSE_JOINTS} joints "
                f"(--joints with six names), got {len(joints)}: {joints}; or leave tool= out for a point's path"
            )
        return False
    return getattr(args, "path", None) is not None and spec_is_pose(args.path)


def pose_chain(args: argparse.Namespace) -> PoseChain:
    """The six-joint chain; without --joints, a robot of other than six joints is refused in words
    that say why six are needed (the SPEC's tool law)."""
    from ..pose import load_pose_chain

    try:
        return load_pose_chain(args.source, joints=args.joints, frame=args.frame, offset=args.offset)
    except JointSelectionError as e:
        if args.joints is None:
            raise JointSelectionError(
                f"the path SPEC is a pose path (a tool law, tool=...), tracked by {POSE_JOINTS} joints: {e}",
                list(e.valid),
            ) from e
        raise


def pose_path(args: argparse.Namespace, pchain: PoseChain, q0: ArrayLike) -> PosePath:
    from . import spec

    point, rotation = pchain.placement(q0)
    return spec.build_pose(args.path, point, rotation, s_start=getattr(args, "s_start", None))


def ratios(args: argparse.Namespace, pchain: PoseChain, q0: ArrayLike, path: PosePath) -> PoseSpeedRatios:
    from ..pose import pose_speed_ratios

    return pose_speed_ratios(pchain, q0, path, args.order, leading=args.leading)


def ratio_fields(result: PoseSpeedRatios) -> dict[str, Any]:
    """What the JSON output adds for a pose: the orientation rows' residuals [rad] of each order and
    σ_min/σ_max of the length-scaled 6×6 Jacobian."""
    return {
        "angle_residuals": np.asarray(result.angle_residuals).tolist(),
        "angle_residual": result.angle_residual,
        "singular_ratio": result.singular_ratio,
    }


def track(
    args: argparse.Namespace,
    pchain: PoseChain,
    q0: ArrayLike,
    path: PosePath,
    progress: Callable[[float, float], object] | None = None,
) -> PoseTrackResult:
    from ..pose import track_pose

    return track_pose(
        pchain,
        q0,
        path,
        args.order,
        step=args.step,
        error_limit=args.error_limit,
        angle_limit=args.angle_limit,
        length=args.length,
        leading=args.leading,
        s_start=args.s_start,
        progress=progress,
    )


def pose_generated_paths(
    args: argparse.Namespace, pchain: PoseChain, q0: ArrayLike, path: PosePath
) -> dict[int, GeneratedPath]:
    """The generated paths of orders 1..--order: where the pose ratios' joint series carry P
    (:func:`tracker.tracking.generated.generated_paths` on the position path)."""
    from ..pose import pose_speed_ratios
    from ..tracking.generated import generated_paths as generate

    def solve(order: int, leading: str | int | None) -> PoseSpeedRatios:
        return pose_speed_ratios(pchain, q0, path, order, leading=leading)

    return generate(pchain.chain, q0, path.path, range(1, args.order + 1), leading=args.leading, ratios=solve)


def load_run(file: str | os.PathLike[str]) -> TrackResult:
    """A saved pose run (:class:`tracker.pose.PoseTrackResult`, its rotations and angle errors)."""
    from ..pose import PoseTrackResult

    return PoseTrackResult.load(file)


def law_name(path: PosePath) -> str:
    """The tool law of a pose path, as its summary line says it."""
    return {
        "ConstantOrientation": "constant",
        "FrenetOrientation": "frenet",
        "TurningOrientation": "turning",
        "KeyOrientations": "the poses' quaternions",
    }.get(type(path.orientation).__name__, type(path.orientation).__name__)
