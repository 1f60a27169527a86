"""Chains: a robot reduced to the 2 or 3 joints that move, and the point P they track
(:class:`Chain`; :func:`tracker.kinematics.forward.loading.load_chain` builds one from a URDF).

Coordinates are one number per joint, root to tip: an angle [rad] for revolute and
continuous joints (Pinocchio's continuous joints carry (cos q, sin q); the conversion is
done here), a displacement [m] for prismatic ones.

Two routes give the derivatives of P along a joint series
q(λ) = q0 + Σ_i q^{(i)} λ^i / i!:

* ``method="pinocchio"`` (orders 1, 2): the frame Jacobian and kinematic Hessian,
  :math:`P_\\lambda = J q'`, :math:`P_{\\lambda\\lambda} = J q'' + H(q', q')`;
* ``method="jet"`` (any order): the multilinear form of :mod:`tracker.kinematics.forward.forward`, built from
  the reduced model's joint placements and axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..checks import check_order  # re-exported: tracker.kinematics.chain.check_order
from ..exceptions import (
    ChainLoadError,
    FrameNotFoundError,
    InvalidConfigurationError,
    InvalidOrderError,
    JointLimitError,
    JointSelectionError,
)
from .forward import MultilinearChain, position_series
from .jets import factorials

LIMIT_TOLERANCE = 1e-9  # [rad or m] slack of the joint-limit check


@dataclass(frozen=True)
class Joint:
    """One moving joint of a chain; ``axis`` is in the joint's own frame."""

    name: str
    kind: str  # "revolute" | "continuous" | "prismatic"
    axis: np.ndarray
    lower: float  # [rad] or [m]; -inf when unbounded (also when the URDF gives lower >= upper)
    upper: float


def _read_only(values: ArrayLike) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.flags.writeable = False
    return arr


_FLOAT64 = np.dtype(np.float64)  # an array's dtype is this one object, or another byte order / a foreign copy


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
        self.frame_id = find_frame(model, frame_name, source) if frame_id is None else int(frame_id)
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
    @cached_property
    def _names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def joint_names(self) -> list[str]:
        """The chain's joints, root to tip: a new list at each call, so that editing a result's
        ``joint_names`` never renames the chain's joints for later calls."""
        return list(self._names)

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
        """D (n,): 1 for revolute and continuous joints, :attr:`length_scale` for prismatic ones (read-only)."""
        return _read_only([self.length_scale if j.kind == "prismatic" else 1.0 for j in self.joints])

    @cached_property
    def lower_limits(self) -> np.ndarray:
        """The joints' lower limits (n,), read-only."""
        return _read_only([j.lower for j in self.joints])

    @cached_property
    def upper_limits(self) -> np.ndarray:
        """The joints' upper limits (n,), read-only."""
        return _read_only([j.upper for j in self.joints])

    @cached_property
    def kernel_form(self) -> np.ndarray:
        """The chain as one array for compiled loops (:mod:`tracker.tracking._ratios_kernel`): n, the limit
        tolerance, the multilinear form C (3, 3^n) row by row, then per joint prismatic (0/1), the
        scale D, the lower and the upper limit. Writeable (the kernels are compiled for writeable
        arrays, as every other array they take) but not to be edited."""
        kin = self.kinematics
        return np.array(
            [
                self.n_joints,
                LIMIT_TOLERANCE,
                *kin.tensor.ravel(),
                *kin.prismatic.astype(float),
                *self.joint_scale,
                *self.lower_limits,
                *self.upper_limits,
            ]
        )

    def __repr__(self) -> str:
        kinds = ", ".join(f"{j.name} ({j.kind})" for j in self.joints)
        return f"Chain({self.source!r}, joints=[{kinds}], frame={self.frame_name!r})"

    # -- validation ----------------------------------------------------------------------
    def check_q(self, q: ArrayLike, name: str = "q", within_limits: bool = False) -> np.ndarray:
        """A joint vector of this chain: n finite numbers, root to tip; with ``within_limits``, each
        inside its joint's [lower, upper] (to :data:`LIMIT_TOLERANCE`), else :class:`JointLimitError`
        naming the joint, its value and its limits. The array returned is float64, C-contiguous and
        writeable (the caller's own when it already is)."""
        if type(q) is np.ndarray and q.dtype is _FLOAT64 and q.shape == self._shape:  # numpy's native float64
            flags = q.flags
            if flags.c_contiguous and flags.writeable:  # the one layout the kernels are compiled for
                # (a sum of floats overflowing to inf takes the long way, which accepts it)
                values = q.tolist()
                usual = True
                if within_limits:  # inside finite limits a value is finite too: no separate test then
                    usual = self._inside(values) and (self._bounded or math.isfinite(sum(values)))
                if usual and (within_limits or math.isfinite(sum(values))):
                    return q  # the usual case, checked at once
        try:
            raw = np.asarray(q)
            if raw.dtype.kind not in "iufO":  # booleans, complex numbers, strings are no coordinates
                raise TypeError(f"an array of {raw.dtype}")
            arr = np.array(raw, dtype=float)  # a new, C-contiguous, writeable array (a strided or
            # read-only one would have the compiled kernels compiled again for its layout, ~3 s each)
        except (TypeError, ValueError, OverflowError) as e:
            raise InvalidConfigurationError(
                f"{name} must be {self.n_joints} real numbers for joints {self.joint_names}, got {q!r:.200}"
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
                    revolute = [float(v) for v, j in zip(arr, self.joints, strict=False) if j.kind != "prismatic"]
                    degrees = (
                        unit == "rad"
                        and abs(float(value)) > 2 * math.pi
                        and all(
                            j.kind == "prismatic" or j.lower - 1e-9 <= math.radians(float(v)) <= j.upper + 1e-9
                            for v, j in zip(arr, self.joints, strict=False)
                        )
                    )
                    hint = (
                        f" (read as degrees, {[round(v, 6) for v in revolute]} would be inside: convert with "
                        "np.radians, or pass --degrees on the command line)"
                        if degrees
                        else ""
                    )
                    raise JointLimitError(
                        f"{name}: joint {joint.name!r} at {float(value)!r} {unit} is outside its limits "
                        f"[{joint.lower!r}, {joint.upper!r}] {unit}{hint}",
                        joint.name,
                        float(value),
                        joint.lower,
                        joint.upper,
                    )
        return arr

    @cached_property
    def _shape(self) -> tuple[int]:
        return (self.n_joints,)

    @cached_property
    def _bounded(self) -> bool:
        """Every joint's limits finite: inside them, a value is finite too."""
        return all(math.isfinite(lo) and math.isfinite(hi) for lo, hi in self._bounds)

    @cached_property
    def _bounds(self) -> list[tuple[float, float]]:
        return [(j.lower - LIMIT_TOLERANCE, j.upper + LIMIT_TOLERANCE) for j in self.joints]

    def _inside(self, values: list[float]) -> bool:
        return all(lo <= v <= hi for v, (lo, hi) in zip(values, self._bounds, strict=True))

    def joint_index(self, joint: str | int) -> int:
        """The index of ``joint``, given by name or by index (0 = the root's); a
        :class:`JointSelectionError` naming the valid ones otherwise."""
        n = self.n_joints
        if isinstance(joint, (int, np.integer)) and not isinstance(joint, bool) and 0 <= joint < n:
            return int(joint)
        if isinstance(joint, str) and joint in self.joint_names:
            return self.joint_names.index(joint)
        raise JointSelectionError(
            f"joint {joint!r} is not in the chain; give a name of {self.joint_names} or an index 0..{n - 1}",
            self.joint_names,
        )

    def to_pinocchio(self, q: ArrayLike) -> np.ndarray:
        """Pinocchio's configuration vector of the reduced model for joint coordinates q."""
        q = self.check_q(q)
        out = np.zeros(self.model.nq)
        for j, idx in enumerate(self._idx_q):
            if self._continuous[j]:
                out[idx : idx + 2] = np.cos(q[j]), np.sin(q[j])
            else:
                out[idx] = q[j]
        return out

    def full_configuration(self, q: ArrayLike) -> np.ndarray:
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
    def position(self, q: ArrayLike) -> np.ndarray:
        """P in the world frame [m] at joint coordinates q (Pinocchio forward kinematics)."""
        pin.framesForwardKinematics(self.model, self.data, self.to_pinocchio(q))
        return self.data.oMf[self.frame_id].translation.copy()

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """∂P/∂q (3, n), world-aligned (Pinocchio's frame Jacobian)."""
        jac = pin.computeFrameJacobian(
            self.model, self.data, self.to_pinocchio(q), self.frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return jac[:3].copy()

    def _raw_hessian(self, q: ArrayLike) -> np.ndarray:
        pq = self.to_pinocchio(q)
        pin.computeJointJacobians(self.model, self.data, pq)
        pin.computeJointKinematicHessians(self.model, self.data, pq)
        pin.updateFramePlacements(self.model, self.data)
        return np.asarray(pin.getFrameKinematicHessian(self.model, self.data, self.frame_id, pin.LOCAL_WORLD_ALIGNED))

    def hessian(self, q: ArrayLike) -> np.ndarray:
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
        self, q0: ArrayLike, joint_series: object, order: int, method: str = "jet", layout: str | None = None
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


def _unknown_frame_message(model: pin.Model, name: str, source: str) -> str:
    """What to say of a frame name the model lacks: the names close to it, then the frames at the
    ends of the kinematic tree (where a tool or a foot is), not every frame (a humanoid has ~90)."""
    import difflib

    names = sorted({f.name for f in model.frames if f.name != "universe"})
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.6)
    parents = set(model.parents[1:])
    leaves = {j for j in range(1, model.njoints) if j not in parents}
    links = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    tips = sorted({f.name for f in model.frames if f.parentJoint in leaves and f.type in links})[:12]
    hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else "."
    return (
        f"{name[:200]!r} is not a frame of {source}{hint} Frames at the ends of its chains: {tips} "
        f"({len(names)} frames in all; `tracker inspect SOURCE --all` lists them)"
    )


def find_frame(model: pin.Model, name: object, source: str) -> int:
    """The id of frame ``name``. Several frames may share a name (a link and the fixed joint into
    it, e.g. z1's ``gripperStator``): when their placements coincide the link (BODY) frame is
    taken; otherwise the name is ambiguous and refused."""
    if not isinstance(name, str):
        raise FrameNotFoundError(f"frame must be a frame name (text), got {type(name).__name__} {name!r:.80}")
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        raise FrameNotFoundError(
            _unknown_frame_message(model, name, source), valid=sorted({f.name for f in model.frames})
        )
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
