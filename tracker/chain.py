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
import sys
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from .bundled import bundled_names, bundled_urdf
from .checks import check_order  # re-exported: tracker.chain.check_order
from .exceptions import (
    ChainLoadError,
    FrameNotFoundError,
    InvalidConfigurationError,
    InvalidOrderError,
    JointLimitError,
    JointSelectionError,
)
from .jets import factorials
from .kinematics import MultilinearChain, position_series

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
MAX_SOURCE_CHARS = 4096  # a URDF path or robot name
MAX_OFFSET = 1e3  # [m] largest |offset| of the tracked point from its frame
MAX_LENGTH = 1e6  # [m] largest distance of a joint or the tracked frame from its parent (squares stay finite)
LIMIT_TOLERANCE = 1e-9  # [rad or m] slack of the joint-limit check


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

    def __init__(
        self,
        model: pin.Model,
        frame_name: str,
        joints: list[Joint],
        source: str,
        urdf_path: str | None,
        full_model: pin.Model,
        reference_q: np.ndarray,
        package_dirs: list[str],
        frame_id: int | None = None,
    ):
        self.model = model
        self.data = model.createData()
        self.frame_name = frame_name
        self.frame_id = _find_frame(model, frame_name, source) if frame_id is None else int(frame_id)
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

    @cached_property
    def length_scale(self) -> float:
        """L [m], the chain's characteristic length: the median distance P moves per radian of
        its revolute joints (the Jacobian's column lengths) over random poses; 1 m when every
        joint is prismatic. Prismatic coordinates are measured in units of L wherever revolute
        and prismatic columns are compared (rank, choice of the leading joint)."""
        revolute = np.array([j.kind != "prismatic" for j in self.joints])
        if not revolute.any():
            return 1.0
        qs = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(16, self.n_joints))
        norms = np.linalg.norm(self.kinematics.jacobian(qs), axis=-2)[:, revolute]
        value = float(np.median(norms))
        return value if value > 0 else 1.0

    @cached_property
    def joint_scale(self) -> np.ndarray:
        """D (n,): 1 for revolute and continuous joints, :attr:`length_scale` for prismatic ones."""
        return np.array([self.length_scale if j.kind == "prismatic" else 1.0 for j in self.joints])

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
    def check_q(self, q, name: str = "q", within_limits: bool = False) -> np.ndarray:
        """A joint vector of this chain: n finite numbers, root to tip; with ``within_limits``, each
        inside its joint's [lower, upper] (to :data:`LIMIT_TOLERANCE`), else :class:`JointLimitError`
        naming the joint, its value and its limits."""
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError, OverflowError) as e:
            raise InvalidConfigurationError(
                f"{name} must be {self.n_joints} numbers for joints {self.joint_names}, got {q!r}"
            ) from e
        if arr.shape != (self.n_joints,):
            raise InvalidConfigurationError(
                f"{name} must have {self.n_joints} entries, one per joint {self.joint_names}; got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidConfigurationError(f"{name} must be finite, got {arr.tolist()}")
        if within_limits:
            for joint, value in zip(self.joints, arr, strict=False):
                if not joint.lower - LIMIT_TOLERANCE <= value <= joint.upper + LIMIT_TOLERANCE:
                    unit = "m" if joint.kind == "prismatic" else "rad"
                    raise JointLimitError(
                        f"{name}: joint {joint.name!r} at {value:.6g} {unit} is outside its limits "
                        f"[{joint.lower:.6g}, {joint.upper:.6g}] {unit}",
                        joint.name,
                        float(value),
                        joint.lower,
                        joint.upper,
                    )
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
        jac = pin.computeFrameJacobian(
            self.model, self.data, self.to_pinocchio(q), self.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return jac[:3].copy()

    def _raw_hessian(self, q) -> np.ndarray:
        pq = self.to_pinocchio(q)
        pin.computeJointJacobians(self.model, self.data, pq)
        pin.computeJointKinematicHessians(self.model, self.data, pq)
        pin.updateFramePlacements(self.model, self.data)
        return np.asarray(pin.getFrameKinematicHessian(self.model, self.data, self.frame_id, pin.LOCAL_WORLD_ALIGNED))

    def hessian(self, q) -> np.ndarray:
        """∂²P/∂q_i∂q_j (3, n, n) from Pinocchio's kinematic Hessian.

        pin 4.1.0 returns the (6, nv, nv) tensor with the wrong memory order (re-reading the
        C-ordered buffer in Fortran order repairs it); a later release may fix it. Which reading
        holds is decided once per process by :func:`_hessian_layout_is_transposed`, against a
        central difference of the frame Jacobian, not assumed.
        """
        raw = self._raw_hessian(q)
        if _hessian_layout_is_transposed(self):
            raw = raw.ravel(order="C").reshape(raw.shape, order="F")
        return raw[:3].copy()

    def position_derivatives(
        self, q0, joint_series, order: int, method: str = "jet", layout: str | None = None
    ) -> np.ndarray:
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
            error = InvalidConfigurationError(
                f"layout must be 'joint-major' (n, k) or 'order-major' (k, n), got {layout!r}"
            )
            error.value, error.valid = layout, ["joint-major", "order-major"]
            raise error
        ratios = getattr(joint_series, "ratios", None)
        if ratios is not None and getattr(joint_series, "joint_names", None) == self.joint_names:
            joint_series, layout = ratios, "joint-major"
        try:
            given = np.asarray(joint_series, dtype=float)
        except (TypeError, ValueError) as e:
            raise InvalidConfigurationError(
                f"joint_series must be numbers of shape ({n}, k), got {joint_series!r}"
            ) from e
        if given.ndim == 1 and given.shape[0] == n:
            given, layout = given[:, None], "joint-major"
        if layout == "order-major" and given.ndim == 2:
            given = given.T
        elif layout is None and given.ndim == 2 and given.shape[0] == given.shape[1] == n:
            error = InvalidConfigurationError(
                f"joint_series of shape {given.shape} reads both ways (joints × orders or orders × joints); "
                f"pass layout='joint-major' (rows = joints {self.joint_names}) or layout='order-major'"
            )
            error.value, error.valid = given.shape, ["joint-major", "order-major"]
            raise error
        if given.ndim != 2 or given.shape[0] != n:
            hint = (
                "; it looks orders × joints: pass its transpose or layout='order-major'"
                if given.ndim == 2 and given.shape[1] == n
                else ""
            )
            error = InvalidConfigurationError(
                f"joint_series must have shape ({n}, k), joints × orders with column i-1 = d^i q/dλ^i for "
                f"joints {self.joint_names}; got shape {given.shape}{hint}"
            )
            error.value, error.valid = given.shape, (n, "k")
            raise error
        if not np.all(np.isfinite(given)):
            raise InvalidConfigurationError("joint_series must be finite")
        series = np.zeros((order, n))
        cols = min(order, given.shape[1])
        series[:cols] = given[:, :cols].T
        if method == "pinocchio":
            if order > 2:
                raise InvalidOrderError(
                    f"method='pinocchio' gives orders 1 and 2 only, got order {order}; use method='jet' for any order"
                )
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


def resolve_source(source) -> tuple[str, str, list[str]]:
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
    error = ChainLoadError(f"{text!r} is neither a URDF file nor a bundled or example-robot-data robot name; {hint}")
    error.value, error.valid = text, known
    raise error


_HESSIAN_LAYOUT: dict[str, bool] = {}  # "transposed" → the verdict, once decided


def _hessian_layout_is_transposed(chain: Chain) -> bool:
    """Whether Pinocchio's kinematic Hessian must be re-read in Fortran order (pin 4.1.0) or is
    right as returned: both readings are compared with a central difference of the frame
    Jacobian, ∂J[:, col]/∂q_var ≈ (J(q + h e_var) − J(q − h e_var))[:, col] / 2h, at a seeded
    pose. The verdict is kept for the process once the two readings differ (a pose where they
    agree decides nothing); if neither matches, :class:`ChainLoadError`."""
    if "transposed" in _HESSIAN_LAYOUT:
        return _HESSIAN_LAYOUT["transposed"]
    rng = np.random.default_rng(7)
    n, h = chain.n_joints, 1e-6
    for _ in range(4):
        q = rng.uniform(-1.0, 1.0, n)
        q = np.clip(q, chain.lower_limits, chain.upper_limits)
        raw = chain._raw_hessian(q)[:3]
        as_is = raw
        reread = chain._raw_hessian(q).ravel(order="C").reshape((6, n, n), order="F")[:3]
        fd = np.zeros((3, n, n))
        for var in range(n):
            e = np.zeros(n)
            e[var] = h
            fd[:, :, var] = (chain.jacobian(q + e) - chain.jacobian(q - e)) / (2 * h)
        scale = 1e-5 * max(1.0, float(np.abs(fd).max()))
        err_as_is, err_reread = np.abs(as_is - fd).max(), np.abs(reread - fd).max()
        if abs(err_as_is - err_reread) <= scale:
            continue  # both readings agree here: no verdict
        if err_reread <= scale:
            _HESSIAN_LAYOUT["transposed"] = True
        elif err_as_is <= scale:
            _HESSIAN_LAYOUT["transposed"] = False
        else:
            raise ChainLoadError(
                f"Pinocchio {pin.__version__}'s kinematic Hessian matches neither known layout "
                f"(errors {err_as_is:.3g}, {err_reread:.3g} against finite differences); "
                "use method='jet'"
            )
        return _HESSIAN_LAYOUT["transposed"]
    return False  # the readings agree at every pose tried: either is right for this chain


def _find_frame(model: pin.Model, name, source: str) -> int:
    """The id of frame ``name``. Several frames may share a name (a link and the fixed joint into
    it, e.g. z1's ``gripperStator``): when their placements coincide the link (BODY) frame is
    taken; otherwise the name is ambiguous and refused."""
    if not isinstance(name, str):
        raise FrameNotFoundError(f"frame must be a frame name (text), got {type(name).__name__} {name!r:.80}")
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        frames = sorted({f.name for f in model.frames})
        raise FrameNotFoundError(f"{name[:200]!r} is not a frame of {source}; frames: {frames}")
    if len(ids) == 1:
        return ids[0]
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    first = data.oMf[ids[0]]
    same = all(
        np.allclose(data.oMf[i].homogeneous, first.homogeneous, atol=1e-12)
        and model.frames[i].parentJoint == model.frames[ids[0]].parentJoint
        for i in ids
    )
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    if same:
        return bodies[0] if bodies else ids[0]
    kinds = [str(model.frames[i].type).rsplit(".", 1)[-1] for i in ids]
    raise FrameNotFoundError(
        f"{len(ids)} frames of {source} are named {name!r} ({kinds}) at different places; rename one in the URDF"
    )


def _urdf_mimics(urdf: str) -> dict[str, tuple[str, float, float]]:
    """The URDF's ``<mimic>`` joints: name → (leader, multiplier, offset), q = multiplier·q_leader + offset."""
    try:
        root = ElementTree.parse(urdf).getroot()
    except (ElementTree.ParseError, OSError):
        return {}
    out = {}
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name") and mimic.get("joint"):
            try:
                out[joint.get("name")] = (
                    mimic.get("joint"),
                    float(mimic.get("multiplier", 1.0)),
                    float(mimic.get("offset", 0.0)),
                )
            except ValueError as e:
                raise ChainLoadError(f"URDF {urdf}: joint {joint.get('name')!r} has a malformed <mimic>: {e}") from e
    return out


def joint_kind(joint_model) -> str | None:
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


def default_tip(model: pin.Model, last_joint: int) -> str:
    """The end of the chain: the deepest frame carried by ``last_joint`` (most fixed joints below
    the joint; the last declared among equals) that is not a visual, collision, finger or sensor
    frame. The joint itself when it carries none."""

    def depth(frame_id: int) -> int:
        steps = 0
        while model.frames[frame_id].type != pin.FrameType.JOINT and steps < len(model.frames):
            frame_id = model.frames[frame_id].parentFrame
            steps += 1
        return steps

    candidates = [
        i
        for i, f in enumerate(model.frames)
        if f.parentJoint == last_joint
        and f.type != pin.FrameType.JOINT
        and not any(w in f.name.lower() for w in NOT_A_TIP)
    ]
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
            failure = e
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
        if len(movable) not in (2, 3):
            raise JointSelectionError(
                f"{name} has {len(movable)} movable joints; pass joints=[...] with 3 of them (spatial) "
                f"or 2 (planar): {movable}"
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
    if len(joints) not in (2, 3):
        raise JointSelectionError(
            f"a non-redundant regional chain has 3 joints (spatial) or 2 (planar); got {len(joints)}: {joints!r:.200}"
        )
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

    _rename_shadowed_joint_frames(full)
    to_lock = [i for i in range(1, full.njoints) if full.names[i] not in joints]
    try:
        model = pin.buildReducedModel(full, to_lock, reference) if to_lock else full
    except (RuntimeError, ValueError) as e:
        raise ChainLoadError(f"Pinocchio could not lock the joints of {name} other than {joints}: {e}") from e

    if frame is None:
        ordered = [model.names[i] for i in range(1, model.njoints)]
        frame = default_tip(model, model.getJointId(ordered[-1]))
    frame_id = _find_frame(model, frame, name)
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
    carriers = _full_ancestors(full, full.frames[_find_frame(full, base_frame, name)])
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
        chain_joints.append(Joint(model.names[i], kind, axis / np.linalg.norm(axis), lo, hi))
    chain = Chain(model, frame, chain_joints, name, urdf, full, reference, package_dirs, frame_id=frame_id)
    _check_every_joint_moves_p(chain)
    return chain


def _rename_shadowed_joint_frames(model: pin.Model) -> None:
    """A fixed joint named like its child link (z1's ``gripperStator``) gives two frames of one
    name, which ``pin.buildReducedModel`` cannot tell apart: the joint's frame becomes
    ``<name>_joint``; the link's frame keeps the name."""
    bodies = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    taken = {f.name for f in model.frames}
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.FIXED_JOINT and f.name in bodies and f"{f.name}_joint" not in taken:
            renamed = model.frames[i]
            renamed.name = f"{f.name}_joint"
            model.frames[i] = renamed
            taken.add(renamed.name)


def _full_ancestors(model: pin.Model, frame) -> list[str]:
    names, j = [], frame.parentJoint
    while j > 0:
        names.append(model.names[j])
        j = model.parents[j]
    return names


class _Captured:
    def __init__(self):
        self.saved = ""

    def text(self) -> str:
        return self.saved


@contextmanager
def _captured_stderr():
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
