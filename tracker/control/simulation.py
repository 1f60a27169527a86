"""A physics simulator in the loop: MuJoCo driven by a joint-level PD plus inverse dynamics.

Every control cycle (period dt, the simulator's own step):

1. the joints are measured, q_m = q + n with n ~ N(0, σ²) per joint (``noise`` σ [rad]; the
   velocity q̇ is read without noise, as from a filtered velocity sensor);
2. the policy — :class:`tracker.control.controller.Controller` or the time-based peer :class:`PinkPolicy` —
   returns the command (q_d, q̇_d, q̈_d) for t + dt from q_m (and from q̇ too, with ``velocity=True``);
3. the joint torques, held over the cycle, are

   .. math::  \\tau = \\mathrm{RNEA}(q_d, \\dot q_d, \\ddot q_d) + K_p (q_d - q_m) + K_d (\\dot q_d - \\dot q),

   Pinocchio's inverse dynamics (gravity included) of the full robot as feed-forward; joints
   outside the tracked chain are held at their reference by the same PD (their q_d is fixed);
4. MuJoCo integrates the full robot over dt (RK4), read from the same URDF (visuals, collisions
   and Gazebo tags stripped: no contacts; MuJoCo needs ``<inertial>`` on every moving link).

The measured quantity is the path error of the *simulated* point P (MuJoCo's body of the tracked
frame, checked against Pinocchio's P) — its distance from the desired path — and the torques.
``mujoco`` (and ``pink`` for the peer) are optional: install ``tracker[sim]``.
"""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameterError, SimulationError, TrackerError
from ..kinematics.chain import Chain
from ..paths import Path
from ..timing.speed import SpeedLaw, as_speed_law

DEFAULT_KP = 400.0  # [N m/rad] joint stiffness of the PD
DEFAULT_KD = 40.0  # [N m s/rad] joint damping of the PD

__all__ = [
    "PinkPolicy",
    "Simulation",
    "SimulationResult",
    "StepVelocity",
    "inertia_scaled_gains",
    "mujoco_model",
    "simulate",
]


def _mujoco() -> ModuleType:
    try:
        import mujoco
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise ImportError("mujoco not found, try `pip install tracker[sim]`") from e
    return mujoco


def _pink() -> ModuleType:
    try:
        import pink
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise ImportError("pink not found, try `pip install tracker[sim]` (pin-pink and daqp)") from e
    return pink


def mujoco_urdf(urdf_path: str) -> str:
    """The URDF as MuJoCo should read it: ``<visual>``, ``<collision>``, ``<gazebo>`` and
    ``<transmission>`` removed (no meshes to find, no contacts), fixed-joint links kept as bodies."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (OSError, ET.ParseError) as e:
        raise SimulationError(f"cannot read the URDF {urdf_path!r} for MuJoCo: {e}") from e
    for tag in ("gazebo", "transmission", "mujoco"):
        for element in root.findall(tag):
            root.remove(element)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    compiler = ET.SubElement(ET.SubElement(root, "mujoco"), "compiler")
    compiler.set("fusestatic", "false")
    compiler.set("discardvisual", "true")
    return ET.tostring(root, encoding="unicode")


def mujoco_model(chain: Chain, dt: float, integrator: str = "RK4") -> tuple[Any, Any]:  # mujoco has no types
    """(MjModel, MjData) of the chain's whole robot, time step ``dt`` [s], no contacts."""
    mujoco = _mujoco()
    if chain.urdf_path is None:
        raise SimulationError(f"{chain!r} has no URDF file for MuJoCo to read")
    try:
        model = mujoco.MjModel.from_xml_string(mujoco_urdf(chain.urdf_path))
    except ValueError as e:
        raise SimulationError(
            f"MuJoCo cannot build {chain.urdf_path!r}: {e} (every moving link needs an <inertial> with mass > 0)"
        ) from e
    model.opt.timestep = float(dt)
    model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    return model, mujoco.MjData(model)


@dataclass(frozen=True)
class SimulationResult:
    """A simulated run: at each cycle ``times`` [s], the simulated joints ``q`` and point
    ``points`` [m], their distance ``errors`` [m] from the path (closest point ``s``), the
    commanded joints ``q_cmd``, the torques ``torques`` [N m] of the chain's joints, and the
    policy's time per call ``call_us`` [µs]. ``wiring`` says how the policy was connected."""

    name: str
    wiring: str
    times: np.ndarray
    q: np.ndarray
    q_cmd: np.ndarray
    points: np.ndarray
    s: np.ndarray
    errors: np.ndarray
    torques: np.ndarray
    call_us: np.ndarray = field(repr=False)
    message: str = ""  # why the run stopped early ("" if it ran to the end)

    @property
    def max_error(self) -> float:
        return float(np.max(self.errors))

    @property
    def max_torque(self) -> float:
        return float(np.max(np.abs(self.torques)))

    def max_error_after(self, t: float) -> float:
        """The largest path error from time t on [m]."""
        return float(np.max(self.errors[self.times >= t]))

    def torque_step(self) -> float:
        """The largest change of any torque between two cycles [N m]."""
        return float(np.max(np.abs(np.diff(self.torques, axis=0))))


class PinkPolicy:
    """The time-based peer: pink's differential IK with one position ``FrameTask`` on the tracked
    frame, solved every cycle from the measured pose (wiring, stated in :attr:`wiring`): target
    R(s(t + dt)) of the same speed law, v = pink.solve_ik(conf(q_m), [task], dt) (daqp), command
    q_d = q_m + v dt, q̇_d = v, q̈_d = (v − v_previous)/dt."""

    wiring = (
        "pink FrameTask(position_cost=1, orientation_cost=0, gain=1) at R(s(t+dt)); q_d = q_m + v dt, "
        "qd_d = v, qdd_d = (v - v_prev)/dt; solver daqp"
    )

    def __init__(
        self,
        chain: Chain,
        path: Path,
        speed_law: SpeedLaw | Callable,
        gain: float = 1.0,
        solver: str = "daqp",
        damping: float = 1e-12,
    ) -> None:

        self.pink = _pink()
        self.chain, self.path = chain, path
        self.speed_law = as_speed_law(speed_law)
        self.task = self.pink.tasks.FrameTask(chain.frame_name, position_cost=1.0, orientation_cost=0.0, gain=gain)
        self.solver, self.damping = solver, damping
        self._v = None

    def command(self, q_measured: ArrayLike, t: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        chain = self.chain
        target = self.path.position(float(self.speed_law(float(t) + float(dt))))
        self.task.set_target(pin.SE3(np.eye(3), target))
        conf = self.pink.Configuration(chain.model, chain.data, chain.to_pinocchio(q_measured))
        v = self.pink.solve_ik(conf, [self.task], dt, solver=self.solver, damping=self.damping)
        a = np.zeros_like(v) if self._v is None else (v - self._v) / dt
        self._v = v
        return np.asarray(q_measured) + v * dt, v, a


class StepVelocity:
    """A policy's command with the velocity replaced by the step's mean velocity, q̇_d = (q_d − q_m)/dt
    (the wiring of :class:`PinkPolicy`): the damping term K_d (q̇_d − q̇) then also acts on the
    position error, as a stiffness K_d/dt — stiff against model and discretization errors,
    and as sensitive to noise in q_m. The acceleration is the policy's own."""

    def __init__(self, policy: Any) -> None:  # any policy: an object with command(q_measured, t, dt, ...)
        self.policy = policy
        self.wiring = getattr(policy, "wiring", "") + "; qd_d replaced by (q_d - q_m)/dt"

    def command(self, q_measured: ArrayLike, t: float, dt: float, **measured: Any) -> tuple[Any, np.ndarray, Any]:
        q_d, _, qdd_d = self.policy.command(q_measured, t, dt, **measured)
        return q_d, (np.asarray(q_d) - np.asarray(q_measured)) / dt, qdd_d


def _gains(value: object, name: str, nv: int) -> np.ndarray:
    """A gain per joint of the whole robot (nv,), from one number or nv numbers, each > 0."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (nv,)).copy()
    except (TypeError, ValueError) as e:
        raise InvalidParameterError(
            f"{name} must be a number > 0 or {nv} of them (one per joint), got {value!r}"
        ) from e
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise InvalidParameterError(f"{name} must be finite and > 0, got {value!r}")
    return arr


def inertia_scaled_gains(
    chain: Chain, q: ArrayLike, frequency: float = 20.0, damping_ratio: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Joint gains (kp, kd) of the whole robot that give every joint the same natural frequency ω
    [rad/s] and damping ratio ζ about the pose q: K_p,i = ω² M_ii, K_d,i = 2ζω M_ii (M: Pinocchio's
    mass matrix). Light joints (a UR5's wrist) would be unstable at 1 kHz with the 3R's gains."""
    full = chain.full_model
    mass = pin.crba(full, full.createData(), chain.full_configuration(q))
    diag = np.diag(mass).copy()
    return frequency**2 * diag, 2.0 * damping_ratio * frequency * diag


class Simulation:
    """MuJoCo and Pinocchio for one chain's robot, with the PD gains (module docstring).

    The chain's joints are the tracked ones; the robot's other joints (e.g. a UR5's wrist) are
    held at the chain's reference configuration."""

    def __init__(
        self,
        chain: Chain,
        dt: float = 1e-3,
        kp: ArrayLike = DEFAULT_KP,
        kd: ArrayLike = DEFAULT_KD,
        substeps: int = 1,
        integrator: str = "RK4",
        *,
        mass_scale: float = 1.0,
        torque_limits: ArrayLike | str | None = None,
    ) -> None:
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise InvalidParameterError(f"dt must be a finite time > 0 [s], got {dt!r}")
        self.chain, self.dt = chain, float(dt)
        nv = chain.full_model.nv
        self.kp, self.kd = (_gains(value, name, nv) for name, value in (("kp", kp), ("kd", kd)))
        mujoco = self.mujoco = _mujoco()
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise InvalidParameterError(f"substeps must be a whole number >= 1, got {substeps!r}")
        self.substeps = substeps
        self.model, self.data = mujoco_model(chain, self.dt / substeps, integrator)
        if not (isinstance(mass_scale, (int, float)) and not isinstance(mass_scale, bool) and 0 < mass_scale < 1e3):
            raise InvalidParameterError(f"mass_scale must be a number in (0, 1000), got {mass_scale!r}")
        self.mass_scale = float(mass_scale)
        self.model.body_mass[1:] *= self.mass_scale  # the simulated robot heavier than the controller's model
        self.model.body_inertia[1:] *= self.mass_scale
        full = self.full = chain.full_model
        self.full_data = full.createData()
        if full.nq != full.nv or self.model.nq != full.nq:
            raise SimulationError(
                f"the simulation needs revolute or prismatic joints only (Pinocchio nq = {full.nq}, "
                f"nv = {full.nv}; MuJoCo nq = {self.model.nq})"
            )
        # MuJoCo's joint order, by name, in Pinocchio's coordinates
        index = []
        for j in range(1, full.njoints):
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, full.names[j])
            if jid < 0:
                raise SimulationError(f"MuJoCo's model has no joint {full.names[j]!r}")
            index.append(int(self.model.jnt_qposadr[jid]))
        self._mj_index = np.array(index)
        self._chain_index = np.array([full.joints[full.getJointId(n)].idx_q for n in chain.joint_names])
        body = full.frames[full.getFrameId(chain.frame_name)]
        self._body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, chain.frame_name)
        self._body_offset = np.zeros(3)
        if self._body < 0:  # the frame is not a link: use its parent joint's body and the placement
            parent = full.names[body.parentJoint]
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, parent)
            self._body = int(self.model.jnt_bodyid[jid])
            self._body_offset = body.placement.translation.copy()
        self._reference = chain.reference_q.copy()
        if torque_limits is None:
            self.torque_limits = None
        elif isinstance(torque_limits, str) and torque_limits == "urdf":
            self.torque_limits = _gains(np.asarray(full.effortLimit, dtype=float), "the URDF's effort limits", full.nv)
        else:
            self.torque_limits = _gains(torque_limits, "torque_limits", full.nv)

    def full_q(self, q_chain: ArrayLike) -> np.ndarray:
        """The whole robot's coordinates: the chain's joints at q_chain, the others at the reference
        (:meth:`Chain.full_configuration`)."""
        return self.chain.full_configuration(q_chain)

    def simulated_point(self) -> np.ndarray:
        """P of the simulated robot [m] (MuJoCo's body of the tracked frame)."""
        d = self.data
        return d.xpos[self._body] + d.xmat[self._body].reshape(3, 3) @ self._body_offset

    def run(
        self,
        q_start: ArrayLike,
        path: Path,
        policy: Any,
        duration: float,
        *,
        noise: float = 0.0,
        seed: int = 0,
        name: str = "",
        wiring: str | None = None,
        velocity: bool = False,
        push: tuple | None = None,
    ) -> SimulationResult:
        """Drive the robot from rest at ``q_start`` for ``duration`` [s] with ``policy.command(q_m, t, dt)``
        (with ``velocity``: ``policy.command(q_m, t, dt, qd_measured=q̇)``, q̇ as the PD reads it).
        ``push`` = (start [s], length [s], force (3,) [N]): an external force on the tracked link's
        body (at its centre of mass) over that window. With the simulation's ``torque_limits`` the
        joint torques saturate there (the recorded torques are the applied ones)."""
        mujoco, m, d, chain = self.mujoco, self.model, self.data, self.chain
        if not callable(getattr(policy, "command", None)):
            raise InvalidParameterError(
                f"policy must have a command(q_measured, t, dt) method, got {type(policy).__name__} "
                "(the arguments are run(q_start, path, policy, duration), in track's order)"
            )
        q_start = chain.check_q(q_start, "q_start")
        if not (np.isfinite(duration) and duration > 0):
            raise InvalidParameterError(f"duration must be a finite time > 0 [s], got {duration!r}")
        if not (np.isfinite(noise) and noise >= 0):
            raise InvalidParameterError(f"noise must be a standard deviation >= 0 [rad], got {noise!r}")
        rng = np.random.default_rng(seed)
        if push is not None:
            try:
                push_start, push_length = float(push[0]), float(push[1])
                push_force = np.asarray(push[2], dtype=float).reshape(3)
            except (TypeError, ValueError, IndexError) as e:
                raise InvalidParameterError(
                    f"push must be (start [s], length [s], force (3,) [N]), got {push!r}"
                ) from e
        mujoco.mj_resetData(m, d)
        d.qpos[self._mj_index] = self.full_q(q_start)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        steps = round(duration / self.dt)
        nc = chain.n_joints
        out: dict[str, list] = {k: [] for k in ("t", "q", "qc", "p", "s", "e", "tau", "us")}
        full, fdata, ci = self.full, self.full_data, self._chain_index
        s_guess, message = None, ""
        for k in range(steps + 1):
            t = k * self.dt
            q_full = d.qpos[self._mj_index].copy()
            v_full = d.qvel[self._mj_index].copy()
            point = self.simulated_point()
            near = path.closest(point, s_guess=s_guess)
            s_guess = near.s
            out["t"].append(t)
            out["q"].append(q_full[ci])
            out["p"].append(point.copy())
            out["s"].append(near.s)
            out["e"].append(near.distance)
            if k == steps:
                break
            q_meas = q_full[ci] + (rng.normal(0.0, noise, nc) if noise > 0 else 0.0)
            start = time.perf_counter()
            try:
                if velocity:
                    q_d, qd_d, qdd_d = policy.command(q_meas, t, self.dt, qd_measured=v_full[ci])
                else:
                    q_d, qd_d, qdd_d = policy.command(q_meas, t, self.dt)
            except TrackerError as e:  # the policy refuses (e.g. the robot lost the path): stop here
                message = f"stopped at t = {t:.3f} s: {e}"
                break
            out["us"].append((time.perf_counter() - start) * 1e6)
            qf, vf, af = self._reference.copy(), np.zeros(full.nv), np.zeros(full.nv)
            qf[ci], vf[ci], af[ci] = q_d, qd_d, qdd_d
            q_meas_full = q_full.copy()
            q_meas_full[ci] = q_meas
            tau = pin.rnea(full, fdata, qf, vf, af) + self.kp * (qf - q_meas_full) + self.kd * (vf - v_full)
            if self.torque_limits is not None:
                tau = np.clip(tau, -self.torque_limits, self.torque_limits)
            d.qfrc_applied[self._mj_index] = tau
            d.xfrc_applied[:] = 0.0
            if push is not None and push_start <= t < push_start + push_length:
                d.xfrc_applied[self._body, :3] = push_force
            out["tau"].append(tau[ci])
            out["qc"].append(np.asarray(q_d, dtype=float).copy())
            mujoco.mj_step(m, d, self.substeps)
        arr = {k: np.array(v) for k, v in out.items()}
        return SimulationResult(
            name,
            wiring if wiring is not None else getattr(policy, "wiring", ""),
            arr["t"],
            arr["q"],
            arr["qc"],
            arr["p"],
            arr["s"],
            arr["e"],
            arr["tau"],
            arr["us"],
            message,
        )


def simulate(
    chain: Chain,
    q_start: ArrayLike,
    path: Path,
    policy: Any,
    duration: float,
    *,
    dt: float = 1e-3,
    kp: ArrayLike = DEFAULT_KP,
    kd: ArrayLike = DEFAULT_KD,
    noise: float = 0.0,
    seed: int = 0,
    name: str = "",
    velocity: bool = False,
) -> SimulationResult:
    """One simulated run (see :class:`Simulation` and the module docstring)."""
    return Simulation(chain, dt, kp, kd).run(
        q_start, path, policy, duration, noise=noise, seed=seed, name=name, velocity=velocity
    )
