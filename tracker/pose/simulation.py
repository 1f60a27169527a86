"""Pose paths in the simulated loop (:mod:`tracker.control.simulation`): the time-based peer with an
orientation cost, and the pose errors and limit breaches of a simulated run.

The loop is :class:`tracker.control.simulation.Simulation`'s, unchanged (τ = RNEA(q_d, q̇_d, q̈_d) +
K_p (q_d − q_m) + K_d (q̇_d − q̇), MuJoCo at the cycle). Its run records the simulated joints q
and the distance of MuJoCo's tracked body from the position path at its closest point s; the
angle error is the simulated frame's, |log3(R_d(s)ᵀ R(q))| with R(q) by Pinocchio's forward
kinematics of the simulated joints (the same URDF: Pinocchio's P agrees with MuJoCo's body, see
:func:`pose_errors`' ``fk_gap``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..kinematics.jets import Jet
from ..timing.speed import SpeedLaw, as_speed_law
from .chain import PoseChain
from .orientation import PosePath

if TYPE_CHECKING:  # imported where it runs, as before (the loop and pink's policy are optional)
    from ..control.simulation import SimulationResult

__all__ = ["CommandRecorder", "PinkPosePolicy", "PoseRunErrors", "pose_errors"]


class PinkPosePolicy:
    """pink's differential IK with one ``FrameTask`` on the tracked frame, position and orientation
    cost 1, solved every cycle from the measured pose (wiring in :attr:`wiring`): target
    (R(s(t + dt)), R_d(s(t + dt))) of the same speed law, v = pink.solve_ik(conf(q_m), [task], dt)
    (daqp; pink's default configuration and velocity limits of the URDF), command q_d = q_m + v dt,
    q̇_d = v, q̈_d = (v − v_previous)/dt — :class:`tracker.control.simulation.PinkPolicy` with an orientation."""

    def __init__(
        self,
        pchain: PoseChain,
        pose_path: PosePath,
        speed_law: SpeedLaw | Callable[[Jet], Jet],
        gain: float = 1.0,
        orientation_cost: float = 1.0,
        solver: str = "daqp",
        damping: float = 1e-12,
    ) -> None:
        from ..control.simulation import _pink

        self.pink = _pink()
        self.chain, self.path = pchain.chain, pose_path
        self.speed_law = as_speed_law(speed_law)
        self.task = self.pink.tasks.FrameTask(
            self.chain.frame_name, position_cost=1.0, orientation_cost=orientation_cost, gain=gain
        )
        self.solver, self.damping = solver, damping
        self.wiring = (
            f"pink FrameTask(position_cost=1, orientation_cost={orientation_cost:g}, gain={gain:g}) at "
            "(R, R_d)(s(t+dt)); q_d = q_m + v dt, qd_d = v, qdd_d = (v - v_prev)/dt; solver daqp"
        )
        self._v = None

    def command(self, q_measured: ArrayLike, t: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = float(self.speed_law(float(t) + float(dt)))
        lo, hi = self.path.s_range
        s = min(max(s, lo), hi)
        self.task.set_target(pin.SE3(self.path.rotation(s), self.path.position(s)))
        chain = self.chain
        conf = self.pink.Configuration(chain.model, chain.data, chain.to_pinocchio(q_measured))
        v = self.pink.solve_ik(conf, [self.task], dt, solver=self.solver, damping=self.damping)
        a = np.zeros_like(v) if self._v is None else (v - self._v) / dt
        self._v = v
        return np.asarray(q_measured) + v * dt, v, a


class CommandRecorder:
    """A policy whose every command is kept: ``measured`` q_m, ``q``, ``qd`` (lists of (n,))."""

    measured: list[np.ndarray]
    q: list[np.ndarray]
    qd: list[np.ndarray]

    def __init__(self, policy: Any) -> None:  # any policy: an object with command(q_measured, t, dt, ...)
        self.policy = policy
        self.wiring = getattr(policy, "wiring", "")
        self.measured, self.q, self.qd = [], [], []

    def command(self, q_measured: ArrayLike, t: float, dt: float, **measured: Any) -> tuple[Any, Any, Any]:
        q_d, qd_d, qdd_d = self.policy.command(q_measured, t, dt, **measured)
        self.measured.append(np.array(q_measured, dtype=float))
        self.q.append(np.array(q_d, dtype=float))
        self.qd.append(np.array(qd_d, dtype=float))
        return q_d, qd_d, qdd_d


@dataclass(frozen=True)
class PoseRunErrors:
    """A simulated pose run's figures: ``max_error`` [m] (MuJoCo's body from the position path),
    ``angle_errors`` [rad] per cycle and their max, ``fk_gap`` [m] (the largest distance between
    Pinocchio's P of the simulated joints and MuJoCo's body: the two models agree), and the
    ``breaches`` of the commands: counts of cycles with q_d outside the URDF's position limits,
    |q̇_d| over the velocity limits, |q_d − q_m| over v_max dt, and non-finite values."""

    max_error: float
    angle_errors: np.ndarray
    fk_gap: float
    breaches: dict

    @property
    def max_angle_error(self) -> float:
        return float(np.max(self.angle_errors, initial=0.0))

    @property
    def total_breaches(self) -> int:
        return int(sum(self.breaches.values()))


def pose_errors(
    pchain: PoseChain,
    pose_path: PosePath,
    result: SimulationResult,
    recorder: CommandRecorder | None = None,
    dt: float = 1e-3,
) -> PoseRunErrors:
    """The :class:`PoseRunErrors` of a :class:`tracker.control.simulation.SimulationResult` of ``pose_path``
    (its ``s``: closest points on the position path), the commands from ``recorder``."""
    chain = pchain.chain
    data = chain.model.createData()
    lo, hi = pose_path.s_range
    angles, gap = [], 0.0
    for q, s, point in zip(result.q, result.s, result.points, strict=True):
        pin.framesForwardKinematics(chain.model, data, chain.to_pinocchio(q))
        placement = data.oMf[chain.frame_id]
        gap = max(gap, float(np.linalg.norm(placement.translation - point)))
        desired = pose_path.rotation(min(max(float(s), lo), hi))
        angles.append(float(np.linalg.norm(pin.log3(desired.T @ placement.rotation))))
    breaches = {"position limit": 0, "velocity limit": 0, "step": 0, "non-finite": 0}
    if recorder is not None and recorder.q:
        v_max = np.array([float(chain.model.velocityLimit[chain.model.joints[i + 1].idx_v]) for i in range(6)])
        q_d, qd_d, q_m = np.array(recorder.q), np.array(recorder.qd), np.array(recorder.measured)
        tol = 1e-12
        breaches["position limit"] = int(
            np.sum(np.any((q_d < chain.lower_limits - tol) | (q_d > chain.upper_limits + tol), axis=1))
        )
        breaches["velocity limit"] = int(np.sum(np.any(np.abs(qd_d) > v_max * (1 + 1e-9), axis=1)))
        breaches["step"] = int(np.sum(np.any(np.abs(q_d - q_m) > v_max * dt * (1 + 1e-9), axis=1)))
        breaches["non-finite"] = int(np.sum(~np.all(np.isfinite(q_d) & np.isfinite(qd_d), axis=1)))
    return PoseRunErrors(float(np.max(result.errors, initial=0.0)), np.array(angles), gap, breaches)
