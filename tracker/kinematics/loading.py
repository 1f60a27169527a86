"""Loading a chain: a URDF (or an example-robot-data robot by name) into Pinocchio, the joints
that move chosen and checked (mimic joints, frames, axes, lengths), every other joint locked
with ``pin.buildReducedModel``, and the frame whose origin is P kept (:func:`load_chain`)."""

from __future__ import annotations

import difflib
import os
import re
import sys
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import ChainLoadError, FrameNotFoundError, InvalidConfigurationError, JointSelectionError
from ..files import input_problem
from .bundled import bundled_names, bundled_urdf
from .chain import Chain, Joint, find_frame

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
MAX_SOURCE_CHARS = 4096  # a URDF path or robot name
MAX_OFFSET = 1e3  # [m] largest |offset| of the tracked point from its frame
MAX_LENGTH = 1e6  # [m] largest distance of a joint or the tracked frame from its parent (squares stay finite)


def _example_robot_urdf(name: str) -> tuple[str, list[str]]:
    import example_robot_data as erd
    from example_robot_data.robots_loader import getModelPath

    loader = erd.ROBOTS[name]
    if not getattr(loader, "urdf_filename", ""):
        raise ChainLoadError(f"example-robot-data robot {name!r} has no URDF (it is described by SDF)")
    rel = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    model_path = getModelPath(rel)
    return os.path.join(model_path, rel), [os.path.join(model_path, "..", "..")]


def _example_robot_names() -> list[str]:
    """example-robot-data robots that have a URDF (the SDF-only ones cannot be loaded here)."""
    try:
        import example_robot_data as erd
    except ImportError:
        return []
    return sorted(name for name, loader in erd.ROBOTS.items() if getattr(loader, "urdf_filename", ""))


def _diagnose_urdf(path: str) -> str:
    """A readable reason why a URDF failed to load."""
    try:
        ElementTree.parse(path)
    except ElementTree.ParseError as e:
        return f"it is not well-formed XML ({e})"
    import logging

    log = logging.getLogger("yourdfpy")
    was_level = log.level
    log.setLevel(logging.CRITICAL + 1)  # its module loggers log "Using different parsing approach." on stderr
    try:
        import yourdfpy

        yourdfpy.URDF.load(path, build_scene_graph=True, load_meshes=False, build_collision_scene_graph=False)
    except Exception as e:  # yourdfpy raises many kinds; we only want its words
        return f"it is not a valid URDF ({type(e).__name__}: {e})"
    finally:
        log.setLevel(was_level)
    return "Pinocchio rejected it"


def resolve_source(source: str | os.PathLike[str]) -> tuple[str, str, list[str]]:
    """(name, URDF file, package folders) of a URDF path, a bundled robot's name
    (:mod:`tracker.kinematics.bundled`, e.g. ``"spatial_3r"``) or an example-robot-data name."""
    text = os.fspath(source)
    path = Path(text)
    named_file = path.suffix.lower() in {".urdf", ".xml"} or (os.path.lexists(text) and not path.is_dir())
    if named_file:
        problem = input_problem(text)
        if problem == "does not exist":
            raise ChainLoadError(f"URDF file not found: {text}")
        if problem:
            raise ChainLoadError(f"URDF file {text} {problem}; give a URDF file or a robot name")
        return text, str(path.resolve()), [str(path.resolve().parent)]
    bundled = bundled_urdf(text)
    if bundled is not None:
        return text, str(bundled), [str(bundled.parent)]
    names = _example_robot_names()
    if text in names:
        urdf, dirs = _example_robot_urdf(text)
        return text, urdf, dirs
    known = bundled_names() + names
    close = difflib.get_close_matches(text.lower(), known, n=8, cutoff=0.6)
    close += [n for n in known if n not in close and (text.lower() in n or n in text.lower())][: 8 - len(close)]
    hint = f"did you mean one of {close}?" if close else f"known robots: {known}"
    error = ChainLoadError(f"{text!r} is neither a URDF file nor a bundled or example-robot-data robot name; {hint}")
    error.value, error.valid = text, known
    raise error


def _urdf_mimics(urdf: str) -> dict[str, tuple[str, float, float]]:
    """The URDF's ``<mimic>`` joints: name → (leader, multiplier, offset), q = multiplier·q_leader + offset."""
    try:
        root = ElementTree.parse(urdf).getroot()
    except (ElementTree.ParseError, OSError):
        return {}
    out = {}
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        name, leader = joint.get("name"), None if mimic is None else mimic.get("joint")
        if mimic is not None and name and leader:
            try:
                out[name] = (
                    leader,
                    float(mimic.get("multiplier", 1.0)),
                    float(mimic.get("offset", 0.0)),
                )
            except ValueError as e:
                raise ChainLoadError(f"URDF {urdf}: joint {joint.get('name')!r} has a malformed <mimic>: {e}") from e
    return out


def joint_kind(joint_model: pin.JointModel) -> str | None:
    short = joint_model.shortname()
    if short in _REVOLUTE:
        return "revolute"
    if short in _CONTINUOUS:
        return "continuous"
    if short in _PRISMATIC:
        return "prismatic"
    return None


def _movable_joint_names(model: pin.Model) -> list[str]:
    return [model.names[i] for i in range(1, model.njoints) if joint_kind(model.joints[i]) is not None]


# words in the names of frames that are not the end of a chain: meshes, fingers (and their
# digits), sensors
NOT_A_TIP = (
    "visual",
    "collision",
    "finger",
    "thumb",
    "index",
    "middle",
    "ring",
    "little",
    "pinky",
    "mrl",
    "knuckle",
    "optical",
    "camera",
    "rgb",
    "depth",
    "laser",
    "imu",
    "sonar",
)


# words that name a tool or end-effector frame, preferred as the default tracked point; short
# ones (ee, tcp, tip) only as a whole word or with a number (ee1, tool0), long ones anywhere
TOOL_WORDS = ("tool", "tcp", "ee", "eef", "effector", "hand", "gripper", "flange", "tip", "endpoint")
# words of sensor frames that ride on the hand (baxter's left_hand_range_link): taken last
SENSOR_WORDS = ("range", "accelerometer", "sensor", "lidar", "sonar")


def _has_word(name: str, words: Iterable[str]) -> bool:
    low = name.lower()
    return any(re.search(rf"(^|[^a-z]){w}(\d*)($|[^a-z])", low) if len(w) <= 3 else w in low for w in words)


def _frame_depth(model: pin.Model, frame_id: int) -> int:
    """The number of frames between ``frame_id`` and its joint's frame (the fixed links below the
    joint), following ``parentFrame`` (:func:`reduce_model` repairs those of locked joints)."""
    steps, seen = 0, set()
    while model.frames[frame_id].type != pin.FrameType.JOINT and frame_id not in seen and frame_id > 0:
        seen.add(frame_id)
        frame_id = model.frames[frame_id].parentFrame
        steps += 1
    return steps


def default_tip(model: pin.Model, last_joint: int) -> str:
    """The end of the chain: among the frames carried by ``last_joint`` that are not a visual,
    collision, finger or camera frame (:data:`NOT_A_TIP`), a tool or end-effector frame first
    (:data:`TOOL_WORDS`: ``tool0``, ``panda_hand_tcp``, baxter's ``left_gripper``), sensor frames
    last (:data:`SENSOR_WORDS`), a link's frame before a fixed joint's, then the deepest (most
    fixed joints below the joint; the last declared among equals). The joint itself when it carries none."""
    candidates = [
        i
        for i, f in enumerate(model.frames)
        if f.parentJoint == last_joint
        and f.type != pin.FrameType.JOINT
        and not any(w in f.name.lower() for w in NOT_A_TIP)
    ]
    if not candidates:
        return model.names[last_joint]

    def rank(i: int) -> tuple:
        name = model.frames[i].name
        link = model.frames[i].type != pin.FrameType.FIXED_JOINT
        return (not _has_word(name, SENSOR_WORDS), _has_word(name, TOOL_WORDS), link, _frame_depth(model, i), i)

    return model.frames[max(candidates, key=rank)].name


def load_chain(
    source: str | os.PathLike[str],
    joints: Sequence[str] | None = None,
    frame: str | None = None,
    locked: Mapping[str, float] | None = None,
    offset: ArrayLike | None = None,
    *,
    pose: bool = False,
) -> Chain:
    """Load a tracked chain.

    Parameters
    ----------
    source : str or path
        A URDF file, or an example-robot-data robot name (``"ur5"``, ``"solo12"``,
        ``"double_pendulum"``). The base is fixed (no free-flyer).
    joints : list of str, optional
        The 3 joints (spatial) or 2 (planar / on a surface) that move; default: all joints
        when the robot has 2 or 3. They are ordered root to tip in the chain.
    frame : str, optional
        The frame whose origin is the tracked point P; default: the last frame carried by
        the chain's last joint (the tip).
    locked : dict of str to float, optional
        Values of the other joints (one coordinate each, as above); default: neutral.
    offset : 3 numbers, optional
        P is this point of ``frame`` [m, in the frame's axes] instead of its origin (a tool
        tip, or the end of a link that has no frame there); it becomes a frame named
        ``"<frame>_offset"``.
    pose : bool
        A chain of 6 joints moving the frame's pose (:func:`tracker.pose.load_pose_chain`): the
        joints' count is 6, and a joint that turns the frame about its origin is kept.
    """
    counts = (6,) if pose else (2, 3)
    wanted = "6 (a pose: position and orientation)" if pose else "3 of them (spatial) or 2 (planar)"
    if not isinstance(source, (str, os.PathLike)):
        raise ChainLoadError(
            f"source must be a URDF file name or an example-robot-data robot name (text), "
            f"got {type(source).__name__} {source!r:.80}"
        )
    if len(os.fspath(source)) > MAX_SOURCE_CHARS or "\0" in os.fspath(source):
        raise ChainLoadError(
            f"source name has {len(os.fspath(source))} characters (or a NUL); a URDF file name or "
            f"robot name has at most {MAX_SOURCE_CHARS}"
        )
    try:
        name, urdf, package_dirs = resolve_source(source)
    except OSError as e:  # a file name too long for the file system, a loop of links
        raise ChainLoadError(f"source {os.fspath(source)[:200]!r} cannot be read: {e.strerror or e}") from e
    with _captured_stderr() as noise:  # urdfdom prints "Error: ..." lines itself; we say it in one line
        try:
            full = pin.buildModelFromUrdf(urdf)
        except Exception as e:  # Pinocchio raises RuntimeError/ValueError with parser text
            failure: Exception | None = e
        else:
            failure = None
    if failure is not None:
        said = " ".join(line.strip() for line in noise.text().splitlines() if line.strip())[:300]
        raise ChainLoadError(
            f"could not load URDF {urdf}: {_diagnose_urdf(urdf)}" + (f" (parser: {said})" if said else "")
        ) from failure

    mimics = _urdf_mimics(urdf)
    movable = [j for j in _movable_joint_names(full) if j not in mimics]
    if joints is None:
        if len(movable) not in counts:
            example = None if pose else _suggested_joints(full, frame, name)
            hint = f", e.g. {example} (`tracker inspect {name}` lists the chains that can track)" if example else ""
            raise JointSelectionError(
                f"{name} has {len(movable)} movable joints; pass joints=[...] (--joints) with {wanted}{hint}; "
                f"movable joints: {movable}"
            )
        joints = movable
    if isinstance(joints, (str, bytes)) or not hasattr(joints, "__iter__"):
        raise JointSelectionError(
            f"joints must be a list of joint names, got {joints!r:.80}; movable joints: {movable}"
        )
    joints = list(joints)
    bad = [j for j in joints if not isinstance(j, str)]
    if bad:
        raise JointSelectionError(f"joints must be joint names (text), got {bad!r:.80}; movable joints: {movable}")
    if len(joints) not in counts:
        what = (
            "a non-redundant pose chain has 6 joints"
            if pose
            else "a non-redundant regional chain has 3 joints (spatial) or 2 (planar)"
        )
        raise JointSelectionError(f"{what}; got {len(joints)}: {joints!r:.200}")
    if len(set(joints)) != len(joints):
        raise JointSelectionError(f"joints must be distinct, got {joints}")
    for j in joints:
        if not full.existJointName(j):
            raise JointSelectionError(f"{j[:200]!r} is not a joint of {name}; movable joints: {movable}")
        if j in mimics:
            leader, mult, off = mimics[j]
            raise JointSelectionError(
                f"joint {j!r} is a mimic joint (q = {mult:g}·q[{leader!r}] + {off:g}): it "
                f"is not free; movable joints: {movable}"
            )
        if j not in movable:
            raise JointSelectionError(
                f"joint {j!r} ({full.joints[full.getJointId(j)].shortname()}) is not a 1-DOF revolute, "
                f"continuous or prismatic joint; movable joints: {movable}"
            )

    reference = pin.neutral(full)
    if locked is None:
        locked = {}
    if not isinstance(locked, Mapping):
        raise InvalidConfigurationError(f"locked must be a mapping of joint name to value, got {locked!r:.80}")
    values = {}
    for jname, value in locked.items():
        if not isinstance(jname, str) or not full.existJointName(jname):
            raise JointSelectionError(
                f"locked joint {jname!r:.200} is not a joint of {name}; joints: {_movable_joint_names(full)}"
            )
        if jname in joints:
            raise InvalidConfigurationError(
                f"joint {jname!r} is one of the chain's joints {joints}: it moves, so "
                "it cannot be locked; give its start value in q0 instead"
            )
        if jname in mimics:
            leader, mult, off = mimics[jname]
            raise InvalidConfigurationError(
                f"joint {jname!r} is a mimic joint: it follows {leader!r} "
                f"(q = {mult:g}·q_leader + {off:g}); lock {leader!r} instead"
            )
        kind = joint_kind(full.joints[full.getJointId(jname)])
        try:
            number = float(value)
        except (TypeError, ValueError, OverflowError):
            number = np.nan
        if kind is None or isinstance(value, bool) or not np.isfinite(number):
            raise InvalidConfigurationError(
                f"locked value for {jname!r} must be a finite number for a 1-DOF joint, got {value!r:.80}"
            )
        values[jname] = number
    for jname, (leader, mult, off) in mimics.items():  # mimic joints follow their leaders
        if full.existJointName(jname) and jname not in joints:
            lead_value = values.get(leader, 0.0)
            values.setdefault(jname, mult * lead_value + off)
    for jname, number in values.items():
        jm = full.joints[full.getJointId(jname)]
        if joint_kind(jm) == "continuous":
            reference[jm.idx_q : jm.idx_q + 2] = np.cos(number), np.sin(number)
        elif joint_kind(jm) is not None:
            reference[jm.idx_q] = number

    rename_shadowed_joint_frames(full)
    to_lock = [i for i in range(1, full.njoints) if full.names[i] not in joints]
    try:
        model = reduce_model(full, to_lock, reference)
    except (RuntimeError, ValueError) as e:
        raise ChainLoadError(f"Pinocchio could not lock the joints of {name} other than {joints}: {e}") from e

    if frame is None:
        ordered = [model.names[i] for i in range(1, model.njoints)]
        frame = default_tip(model, model.getJointId(ordered[-1]))
    frame_id = find_frame(model, frame, name)
    base_frame = frame
    if offset is not None:
        try:
            shift = np.asarray(offset, dtype=float).reshape(-1)
        except (TypeError, ValueError, OverflowError):
            shift = np.full(1, np.nan)
        if shift.shape != (3,) or not np.all(np.isfinite(shift)) or np.abs(shift).max() > MAX_OFFSET:
            raise InvalidConfigurationError(
                f"offset must be 3 finite numbers [m] of size at most {MAX_OFFSET:g} m, got {offset!r:.80}"
            )
        parent = model.frames[frame_id]
        placement = parent.placement * pin.SE3(np.eye(3), shift)
        frame = f"{frame}_offset"
        frame_id = model.addFrame(pin.Frame(frame, parent.parentJoint, frame_id, placement, pin.FrameType.OP_FRAME))

    ancestors = []
    j = model.frames[frame_id].parentJoint
    while j > 0:
        ancestors.append(model.names[j])
        j = model.parents[j]
    off_chain = [jn for jn in joints if jn not in ancestors]
    if off_chain:
        raise JointSelectionError(
            f"joints {off_chain} do not move frame {frame!r}; the joints on its chain are {list(reversed(ancestors))}"
        )
    carriers = _full_ancestors(full, full.frames[find_frame(full, base_frame, name)])
    driven = [(m, leader) for m, (leader, _, _) in mimics.items() if leader in joints and m in carriers]
    if driven:
        raise JointSelectionError(
            f"mimic joints {[m for m, _ in driven]} follow chain joints {[lead for _, lead in driven]} and move frame "
            f"{frame!r}: tracker does not follow mimic joints; choose joints whose mimics do not carry the frame"
        )

    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    chain_joints = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        kind = joint_kind(jm)
        motion = np.asarray(data.joints[i].S).reshape(6)
        axis = motion[:3] if kind == "prismatic" else motion[3:]
        if not np.isfinite(np.linalg.norm(axis)) or np.linalg.norm(axis) < 1e-12:
            raise ChainLoadError(
                f"joint {model.names[i]!r} of {name} has a zero or non-finite axis ({axis.tolist()}); "
                "the URDF must give <axis xyz=...> a non-zero vector"
            )
        lo, hi = -np.inf, np.inf
        if kind != "continuous":
            lo, hi = float(model.lowerPositionLimit[jm.idx_q]), float(model.upperPositionLimit[jm.idx_q])
            lo = -np.inf if lo < -1e300 else lo
            hi = np.inf if hi > 1e300 else hi
            if lo >= hi:  # e.g. lower = upper = 0, as some exporters write "no limit"
                lo, hi = -np.inf, np.inf
        assert kind is not None  # the reduced model holds the chain's movable joints only
        chain_joints.append(Joint(model.names[i], kind, axis / np.linalg.norm(axis), lo, hi))
    chain = Chain(model, frame, chain_joints, name, urdf, full, reference, package_dirs, frame_id=frame_id)
    if not pose:  # a wrist joint turns the frame about its origin: it moves the pose, not P
        _check_every_joint_moves_p(chain)
    return chain


def rename_shadowed_joint_frames(model: pin.Model) -> None:
    """A joint named like a link gives two frames of one name, which ``pin.buildReducedModel``
    cannot tell apart ("several frames match the filter"): a fixed joint into its child link
    (z1's ``gripperStator``), or a moving joint named like a link (so100's joint ``gripper``,
    which moves the link ``jaw`` and is carried by the link ``gripper``). The joint's frame
    becomes ``<name>_joint`` (or ``<name>_joint2``, ... when that is taken); the link's frame
    keeps the name, and the joint keeps its name."""
    bodies = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    taken = {f.name for f in model.frames}
    for i, f in enumerate(model.frames):
        if f.type not in (pin.FrameType.FIXED_JOINT, pin.FrameType.JOINT) or f.name not in bodies:
            continue
        new, k = f"{f.name}_joint", 2
        while new in taken:
            new, k = f"{f.name}_joint{k}", k + 1
        renamed = model.frames[i]
        renamed.name = new
        model.frames[i] = renamed
        taken.add(new)


def reduce_model(model: pin.Model, to_lock: list[int], reference: np.ndarray) -> pin.Model:
    """``pin.buildReducedModel(model, to_lock, reference)`` for a model whose frame names may
    repeat (a joint named like a link). The reduction runs on a copy whose joint frames are
    renamed ``<name>_joint`` (:func:`rename_shadowed_joint_frames`) and whose moving joints
    carry their frames' names for the reduction only (Pinocchio looks a joint's frame up by the
    joint's name). The reduced model's joints keep their URDF names; ``model`` is not changed."""
    work = pin.Model(model)
    rename_shadowed_joint_frames(work)
    restore = {}
    for f in work.frames:
        if f.type == pin.FrameType.JOINT and work.names[f.parentJoint] != f.name:
            restore[f.name] = work.names[f.parentJoint]
            work.names[f.parentJoint] = f.name
    reduced = pin.buildReducedModel(work, list(to_lock), reference) if len(to_lock) else work
    for i in range(1, reduced.njoints):
        if reduced.names[i] in restore:
            reduced.names[i] = restore[reduced.names[i]]
    ids = {(f.name, f.type): i for i, f in enumerate(reduced.frames)}
    for i, f in enumerate(reduced.frames):
        if i and f.parentFrame == i and work.existFrame(f.name):  # a locked joint's frame, its own parent
            parent = work.frames[work.frames[work.getFrameId(f.name)].parentFrame]
            if (parent.name, parent.type) in ids:
                repaired = reduced.frames[i]
                repaired.parentFrame = ids[(parent.name, parent.type)]
                reduced.frames[i] = repaired
    return reduced


def _suggested_joints(full: pin.Model, frame: str | None, name: str) -> list[str] | None:
    """The first chain `tracker inspect` lists (:func:`tracker.kinematics.inspection.regional_chains`) whose
    joints all move ``frame`` (any chain when ``frame`` is None or unknown), or None."""
    from .inspection import regional_chains

    chains = regional_chains(full, 3) or regional_chains(full, 2)
    if isinstance(frame, str):
        try:
            carriers = set(_full_ancestors(full, full.frames[find_frame(full, frame, name)]))
        except FrameNotFoundError:
            carriers = None
        if carriers is not None:
            chains = [c for c in chains if set(c[0]) <= carriers]
    return list(chains[0][0]) if chains else None


def _full_ancestors(model: pin.Model, frame: pin.Frame) -> list[str]:
    names, j = [], frame.parentJoint
    while j > 0:
        names.append(model.names[j])
        j = model.parents[j]
    return names


class _Captured:
    def __init__(self) -> None:
        self.saved = ""

    def text(self) -> str:
        return self.saved


@contextmanager
def _captured_stderr() -> Iterator[_Captured]:
    """Capture what C++ libraries print on file descriptor 2 (urdfdom's "Error: ..." lines)."""
    import tempfile

    sys.stderr.flush()
    with tempfile.TemporaryFile() as tmp:
        saved, captured = os.dup(2), _Captured()
        try:
            os.dup2(tmp.fileno(), 2)
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            captured.saved = tmp.read(100_000).decode("utf-8", "replace")


def _check_every_joint_moves_p(chain: Chain) -> None:
    """A joint whose Jacobian column vanishes at every pose (P on its axis) cannot track; a chain
    whose P or Jacobian is not finite (lengths of 1e200 m) cannot be computed with."""
    placements = [chain.model.jointPlacements[i] for i in range(1, chain.model.njoints)]
    placements.append(chain.model.frames[chain.frame_id].placement)
    sizes = [float(np.abs(m.translation).max()) for m in placements]
    if not all(np.isfinite(size) and size <= MAX_LENGTH for size in sizes):
        raise ChainLoadError(
            f"the chain of {chain.source} to frame {chain.frame_name!r} has a link of "
            f"{max(sizes):.3g} m; lengths up to {MAX_LENGTH:g} m are supported"
        )
    rng = np.random.default_rng(0)
    qs = rng.uniform(-np.pi, np.pi, size=(4, chain.n_joints))
    with np.errstate(all="ignore"):
        jac = chain.kinematics.jacobian(qs)
        point = chain.kinematics.positions(qs)
    if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(point))):
        raise ChainLoadError(
            f"the kinematics of {chain.source} to frame {chain.frame_name!r} are not finite (a "
            "length or offset too large for float64?)"
        )
    norms = np.linalg.norm(jac, axis=-2).max(axis=0)  # (n,)
    dead = [chain.joint_names[j] for j in range(chain.n_joints) if norms[j] < 1e-12]
    if dead:
        raise JointSelectionError(
            f"joints {dead} never move the origin of frame {chain.frame_name!r} (it lies on their axis); "
            f"track another frame, or a point of it with offset=(x, y, z)"
        )
