"""Chains: a robot reduced to the 2 or 3 joints that move, and the point P they track.

``load_chain`` reads a URDF (or an example-robot-data robot by name) into Pinocchio, locks
every other joint with ``pin.buildReducedModel`` and keeps the frame whose origin is P.
Coordinates are one number per joint, root to tip: an angle [rad] for revolute and
continuous joints (Pinocchio's continuous joints carry (cos q, sin q); the conversion is
done here), a displacement [m] for prismatic ones.

Two routes give the derivatives of P along a joint series
q(λ) = q0 + Σ_i q^{(i)} λ^i / i!:

* ``method="pinocchio"`` (orders 1, 2): the frame Jacobian and kinematic Hessian,
  :math:`P_\\lambda = J q'`, :math:`P_{\\lambda\\lambda} = J q'' + H(q', q')`;
* ``method="jet"`` (any order): the multilinear form of :mod:`tracker.kinematics`, built from
  the reduced model's joint placements and axes.
"""

from __future__ import annotations

import difflib
import os
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .exceptions import (
    ChainLoadError,
    FrameNotFoundError,
    InvalidConfigurationError,
    InvalidOrderError,
    JointSelectionError,
)
from .bundled import bundled_names, bundled_urdf
from .checks import check_order  # re-exported: tracker.chain.check_order
from .jets import factorials
from .kinematics import MultilinearChain, position_series

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class Joint:
    """One moving joint of a chain; ``axis`` is in the joint's own frame."""

    name: str
    kind: str  # "revolute" | "continuous" | "prismatic"
    axis: np.ndarray
    lower: float  # [rad] or [m]; -inf when unbounded (also when the URDF gives lower >= upper)
    upper: float


class Chain:
    """A non-redundant regional chain: n = 2 or 3 joints moving the origin P of one frame."""

    def __init__(self, model: pin.Model, frame_name: str, joints: list[Joint], source: str,
                 urdf_path: str | None, full_model: pin.Model, reference_q: np.ndarray,
                 package_dirs: list[str]):
        self.model = model
        self.data = model.createData()
        self.frame_name = frame_name
        self.frame_id = model.getFrameId(frame_name)
        self.joints = joints
        self.source = source
        self.urdf_path = urdf_path
        self.full_model = full_model
        self.reference_q = reference_q  # full-model configuration used for the locked joints
        self.package_dirs = package_dirs
        self._continuous = np.array([j.kind == "continuous" for j in joints])
        self._idx_q = [model.joints[i + 1].idx_q for i in range(len(joints))]
        placements = [model.jointPlacements[i + 1].homogeneous for i in range(len(joints))]
        tip = model.frames[self.frame_id].placement.homogeneous
        self.kinematics = MultilinearChain.from_placements(
            placements, [j.axis for j in joints], [j.kind == "prismatic" for j in joints], tip
        )

    # -- description ---------------------------------------------------------------------
    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def lower_limits(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints])

    @property
    def upper_limits(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints])

    def __repr__(self) -> str:
        kinds = ", ".join(f"{j.name} ({j.kind})" for j in self.joints)
        return f"Chain({self.source!r}, joints=[{kinds}], frame={self.frame_name!r})"

    # -- validation ----------------------------------------------------------------------
    def check_q(self, q, name: str = "q") -> np.ndarray:
        """A joint vector of this chain: n finite numbers, root to tip."""
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as e:
            raise InvalidConfigurationError(f"{name} must be {self.n_joints} numbers for joints "
                                            f"{self.joint_names}, got {q!r}") from e
        if arr.shape != (self.n_joints,):
            raise InvalidConfigurationError(
                f"{name} must have {self.n_joints} entries, one per joint {self.joint_names}; "
                f"got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidConfigurationError(f"{name} must be finite, got {arr.tolist()}")
        return arr

    def to_pinocchio(self, q) -> np.ndarray:
        """Pinocchio's configuration vector of the reduced model for joint coordinates q."""
        q = self.check_q(q)
        out = np.zeros(self.model.nq)
        for j, idx in enumerate(self._idx_q):
            if self._continuous[j]:
                out[idx : idx + 2] = np.cos(q[j]), np.sin(q[j])
            else:
                out[idx] = q[j]
        return out

    def full_configuration(self, q) -> np.ndarray:
        """The full robot's Pinocchio configuration: the locked joints at their reference, the
        chain's joints at q (for display)."""
        q = self.check_q(q)
        out = self.reference_q.copy()
        for j, joint in enumerate(self.joints):
            idx = self.full_model.joints[self.full_model.getJointId(joint.name)].idx_q
            if joint.kind == "continuous":
                out[idx : idx + 2] = np.cos(q[j]), np.sin(q[j])
            else:
                out[idx] = q[j]
        return out

    def reference_coordinates(self) -> np.ndarray:
        """The chain's coordinates in the reference configuration (neutral unless locked)."""
        out = np.zeros(self.n_joints)
        for j, joint in enumerate(self.joints):
            idx = self.full_model.joints[self.full_model.getJointId(joint.name)].idx_q
            ref = self.reference_q
            out[j] = np.arctan2(ref[idx + 1], ref[idx]) if joint.kind == "continuous" else ref[idx]
        return out

    # -- kinematics ----------------------------------------------------------------------
    def position(self, q) -> np.ndarray:
        """P in the world frame [m] at joint coordinates q (Pinocchio forward kinematics)."""
        pin.framesForwardKinematics(self.model, self.data, self.to_pinocchio(q))
        return self.data.oMf[self.frame_id].translation.copy()

    def jacobian(self, q) -> np.ndarray:
        """∂P/∂q (3, n), world-aligned (Pinocchio's frame Jacobian)."""
        jac = pin.computeFrameJacobian(self.model, self.data, self.to_pinocchio(q), self.frame_id,
                                       pin.LOCAL_WORLD_ALIGNED)
        return jac[:3].copy()

    def hessian(self, q) -> np.ndarray:
        """∂²P/∂q_i∂q_j (3, n, n) from Pinocchio's kinematic Hessian.

        pin 4.1.0 returns the (6, nv, nv) tensor with the wrong memory order; re-reading the
        C-ordered buffer in Fortran order repairs it (checked against finite differences).
        """
        pq = self.to_pinocchio(q)
        pin.computeJointJacobians(self.model, self.data, pq)
        pin.computeJointKinematicHessians(self.model, self.data, pq)
        pin.updateFramePlacements(self.model, self.data)
        raw = pin.getFrameKinematicHessian(self.model, self.data, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        fixed = np.asarray(raw).ravel(order="C").reshape(raw.shape, order="F")
        return fixed[:3].copy()

    def position_derivatives(self, q0, joint_series, order: int, method: str = "jet",
                             layout: str | None = None) -> np.ndarray:
        """d^i P/dλ^i at λ = 0, i = 1..order, shape (order, 3), for
        q(λ) = q0 + Σ_i q^{(i)} λ^i / i!.

        ``joint_series`` is joint × order like :attr:`SpeedRatios.ratios`: shape (n, k), column
        i-1 = d^i q/dλ^i, one row per joint (missing columns are zero); a SpeedRatios result, or
        n numbers (the first derivatives), are taken as they are. When k = n the shape reads
        both ways, so it is refused unless ``layout`` says which: ``"joint-major"`` (n, k) or
        ``"order-major"`` (k, n), rows = orders.
        """
        order = check_order(order)
        q0 = self.check_q(q0, "q0")
        n = self.n_joints
        if layout not in (None, "joint-major", "order-major"):
            error = InvalidConfigurationError(f"layout must be 'joint-major' (n, k) or 'order-major' (k, n), "
                                              f"got {layout!r}")
            error.value, error.valid = layout, ["joint-major", "order-major"]
            raise error
        ratios = getattr(joint_series, "ratios", None)
        if ratios is not None and getattr(joint_series, "joint_names", None) == self.joint_names:
            joint_series, layout = ratios, "joint-major"
        try:
            given = np.asarray(joint_series, dtype=float)
        except (TypeError, ValueError) as e:
            raise InvalidConfigurationError(f"joint_series must be numbers of shape ({n}, k), got "
                                            f"{joint_series!r}") from e
        if given.ndim == 1 and given.shape[0] == n:
            given, layout = given[:, None], "joint-major"
        if layout == "order-major" and given.ndim == 2:
            given = given.T
        elif layout is None and given.ndim == 2 and given.shape[0] == given.shape[1] == n:
            error = InvalidConfigurationError(
                f"joint_series of shape {given.shape} reads both ways (joints × orders or orders × joints); "
                f"pass layout='joint-major' (rows = joints {self.joint_names}) or layout='order-major'")
            error.value, error.valid = given.shape, ["joint-major", "order-major"]
            raise error
        if given.ndim != 2 or given.shape[0] != n:
            hint = (f"; it looks orders × joints: pass its transpose or layout='order-major'"
                    if given.ndim == 2 and given.shape[1] == n else "")
            error = InvalidConfigurationError(
                f"joint_series must have shape ({n}, k), joints × orders with column i-1 = d^i q/dλ^i for "
                f"joints {self.joint_names}; got shape {given.shape}{hint}")
            error.value, error.valid = given.shape, (n, "k")
            raise error
        if not np.all(np.isfinite(given)):
            raise InvalidConfigurationError("joint_series must be finite")
        series = np.zeros((order, n))
        cols = min(order, given.shape[1])
        series[:cols] = given[:, :cols].T
        if method == "pinocchio":
            if order > 2:
                raise InvalidOrderError(f"method='pinocchio' gives orders 1 and 2 only, got order {order}; "
                                        "use method='jet' for any order")
            jac = self.jacobian(q0)
            out = [jac @ series[0]]
            if order == 2:
                out.append(jac @ series[1] + np.einsum("xij,i,j->x", self.hessian(q0), series[0], series[0]))
            return np.array(out)
        if method != "jet":
            raise InvalidOrderError(f"method must be 'jet' or 'pinocchio', got {method!r}")
        fact = factorials(order + 1)
        a = np.zeros((self.n_joints, order + 1))
        a[:, 0] = q0
        a[:, 1:] = series.T / fact[1:]
        return (position_series(self.kinematics, a)[:, 1:] * fact[1:]).T


# -- loading -----------------------------------------------------------------------------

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
    try:
        import yourdfpy

        yourdfpy.URDF.load(path, build_scene_graph=True, load_meshes=False, build_collision_scene_graph=False)
    except Exception as e:  # yourdfpy raises many kinds; we only want its words
        return f"it is not a valid URDF ({type(e).__name__}: {e})"
    return "Pinocchio rejected it"


def _resolve_source(source) -> tuple[str, str, list[str]]:
    """(name, URDF file, package folders) of a URDF path, a bundled robot's name
    (:mod:`tracker.bundled`, e.g. ``"spatial_3r"``) or an example-robot-data name."""
    text = os.fspath(source)
    path = Path(text)
    if path.suffix.lower() in {".urdf", ".xml"} or path.is_file():
        if not path.is_file():
            raise ChainLoadError(f"URDF file not found: {text}")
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
    error = ChainLoadError(f"{text!r} is neither a URDF file nor a bundled or example-robot-data robot "
                           f"name; {hint}")
    error.value, error.valid = text, known
    raise error


def _joint_kind(joint_model) -> str | None:
    short = joint_model.shortname()
    if short in _REVOLUTE:
        return "revolute"
    if short in _CONTINUOUS:
        return "continuous"
    if short in _PRISMATIC:
        return "prismatic"
    return None


def _movable_joint_names(model: pin.Model) -> list[str]:
    return [model.names[i] for i in range(1, model.njoints) if _joint_kind(model.joints[i]) is not None]


# words in the names of frames that are not the end of a chain: meshes, fingers (and their
# digits), sensors
_NOT_A_TIP = ("visual", "collision", "finger", "thumb", "index", "middle", "ring", "little", "pinky", "mrl", "knuckle",
              "optical", "camera", "rgb", "depth", "laser", "imu", "sonar")


def _default_tip(model: pin.Model, last_joint: int) -> str:
    """The end of the chain: the deepest frame carried by ``last_joint`` (most fixed joints below
    the joint; the last declared among equals) that is not a visual, collision, finger or sensor
    frame. The joint itself when it carries none."""

    def depth(frame_id: int) -> int:
        steps = 0
        while model.frames[frame_id].type != pin.FrameType.JOINT and steps < len(model.frames):
            frame_id = model.frames[frame_id].parentFrame
            steps += 1
        return steps

    candidates = [i for i, f in enumerate(model.frames) if f.parentJoint == last_joint
                  and f.type != pin.FrameType.JOINT and not any(w in f.name.lower() for w in _NOT_A_TIP)]
    if not candidates:
        return model.names[last_joint]
    best = max(candidates, key=lambda i: (depth(i), i))
    return model.frames[best].name


def load_chain(source, joints=None, frame=None, locked=None, offset=None) -> Chain:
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
    """
    name, urdf, package_dirs = _resolve_source(source)
    try:
        full = pin.buildModelFromUrdf(urdf)
    except Exception as e:  # Pinocchio raises RuntimeError/ValueError with parser text
        raise ChainLoadError(f"could not load URDF {urdf}: {_diagnose_urdf(urdf)}") from e

    movable = _movable_joint_names(full)
    if joints is None:
        if len(movable) not in (2, 3):
            raise JointSelectionError(
                f"{name} has {len(movable)} movable joints; pass joints=[...] with 3 of them (spatial) "
                f"or 2 (planar): {movable}")
        joints = movable
    joints = list(joints)
    if len(joints) not in (2, 3):
        raise JointSelectionError(f"a non-redundant regional chain has 3 joints (spatial) or 2 (planar); "
                                  f"got {len(joints)}: {joints}")
    if len(set(joints)) != len(joints):
        raise JointSelectionError(f"joints must be distinct, got {joints}")
    for j in joints:
        if not full.existJointName(j):
            raise JointSelectionError(f"{j!r} is not a joint of {name}; movable joints: {movable}")
        if j not in movable:
            raise JointSelectionError(
                f"joint {j!r} ({full.joints[full.getJointId(j)].shortname()}) is not a 1-DOF revolute, "
                f"continuous or prismatic joint; movable joints: {movable}")

    reference = pin.neutral(full)
    for jname, value in dict(locked or {}).items():
        if not full.existJointName(jname):
            raise JointSelectionError(f"locked joint {jname!r} is not a joint of {name}; joints: {movable}")
        jm = full.joints[full.getJointId(jname)]
        kind = _joint_kind(jm)
        if kind is None or not np.isfinite(value):
            raise InvalidConfigurationError(f"locked value for {jname!r} must be a finite number for a "
                                            f"1-DOF joint, got {value!r}")
        if kind == "continuous":
            reference[jm.idx_q : jm.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            reference[jm.idx_q] = value

    to_lock = [i for i in range(1, full.njoints) if full.names[i] not in joints]
    model = pin.buildReducedModel(full, to_lock, reference) if to_lock else full

    if frame is None:
        ordered = [model.names[i] for i in range(1, model.njoints)]
        frame = _default_tip(model, model.getJointId(ordered[-1]))
    if not model.existFrame(frame):
        frames = [f.name for f in full.frames]
        raise FrameNotFoundError(f"{frame!r} is not a frame of {name}; frames: {frames}")
    frame_id = model.getFrameId(frame)
    if offset is not None:
        shift = np.asarray(offset, dtype=float).reshape(-1)
        if shift.shape != (3,) or not np.all(np.isfinite(shift)):
            raise InvalidConfigurationError(f"offset must be 3 finite numbers [m], got {offset!r}")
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
        raise JointSelectionError(f"joints {off_chain} do not move frame {frame!r}; the joints on its chain "
                                  f"are {list(reversed(ancestors))}")

    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    chain_joints = []
    for i in range(1, model.njoints):
        jm = model.joints[i]
        kind = _joint_kind(jm)
        motion = np.asarray(data.joints[i].S).reshape(6)
        axis = motion[:3] if kind == "prismatic" else motion[3:]
        lo, hi = -np.inf, np.inf
        if kind != "continuous":
            lo, hi = float(model.lowerPositionLimit[jm.idx_q]), float(model.upperPositionLimit[jm.idx_q])
            lo = -np.inf if lo < -1e300 else lo
            hi = np.inf if hi > 1e300 else hi
            if lo >= hi:  # e.g. lower = upper = 0, as some exporters write "no limit"
                lo, hi = -np.inf, np.inf
        chain_joints.append(Joint(model.names[i], kind, axis / np.linalg.norm(axis), lo, hi))
    chain = Chain(model, frame, chain_joints, name, urdf, full, reference, package_dirs)
    _check_every_joint_moves_p(chain)
    return chain


def _check_every_joint_moves_p(chain: Chain) -> None:
    """A joint whose Jacobian column vanishes at every pose (P on its axis) cannot track."""
    rng = np.random.default_rng(0)
    qs = rng.uniform(-np.pi, np.pi, size=(4, chain.n_joints))
    norms = np.linalg.norm(chain.kinematics.jacobian(qs), axis=-2).max(axis=0)  # (n,)
    dead = [chain.joint_names[j] for j in range(chain.n_joints) if norms[j] < 1e-12]
    if dead:
        raise JointSelectionError(
            f"joints {dead} never move the origin of frame {chain.frame_name!r} (it lies on their axis); "
            f"track another frame, or a point of it with offset=(x, y, z)")
