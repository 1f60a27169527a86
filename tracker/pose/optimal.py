"""Time-optimal timing of a pose run: toppra on the run's joint path within the URDF's limits, the
frame kept within both of the run's bounds along the whole motion.

A pose run (:func:`tracker.pose.track_pose`) is first made a C² joint path q(s)
(:func:`tracker.timing.trajectory.smooth` on the pose path's *position* path: its distance from the
path bounded within ``error_limit`` at every s). :func:`tracker.timing.optimal.optimal_timing` then finds
the fastest s(t) with every |q̇_i| ≤ v_i, |q̈_i| ≤ a_i (and |τ_i| ≤ τ̄_i) at every point of the
path, between toppra's grid points too (checked densely, re-solved with tightened limits).

Timing does not move the geometry: the frame's pose at time t is the pose of q(s(t)), so a pose
error bound that holds at every s of the curve holds at every t. The curve is checked in s
(:func:`check_pose_curve`): every ``spacing`` [m] of arc length, the frame's placement by
Pinocchio, its closest point s* on the position path, the distance |P − R(s*)| and the angle
|log3(R_d(s*)ᵀ R)|; around the largest angle and the largest distance the samples are refined
:data:`REFINE` times by 8 (a local maximum between samples is found, not skipped). A curve over
``angle_limit`` (or ``error_limit``) is refused by name
(:class:`tracker.exceptions.TrajectoryOffPathError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..checks import check_positive
from ..exceptions import InvalidParameterError, TrajectoryOffPathError, UncheckedRunError
from ..kinematics.chain import Chain
from ..timing.optimal import OptimalSpeed, OptimalTiming, optimal_timing
from ..timing.trajectory import SmoothTrajectory, TimedTrajectory, smooth
from ..tracking.result import TrackResult
from .chain import PoseChain
from .orientation import PosePath

SPACING = 2e-4  # [m] of arc length between the samples of the check
REFINE = 3  # rounds of refinement (×8 each) around the largest sampled errors

__all__ = ["OptimalPoseTiming", "check_pose_curve", "optimal_pose_timing"]


@dataclass(frozen=True)
class PoseCurveCheck:
    """What :func:`check_pose_curve` measured: the largest ``distance`` [m] and ``angle`` [rad]
    and where (``s_distance``, ``s_angle``: the curve's arc length), over ``samples`` samples."""

    distance: float
    angle: float
    s_distance: float
    s_angle: float
    samples: int


@dataclass(frozen=True)
class OptimalPoseTiming:
    """The fastest timing of a pose run: ``timing`` (:class:`tracker.timing.optimal.OptimalTiming`:
    its speed law, duration, shares of the limits) and ``check`` (:class:`PoseCurveCheck` of the
    curve timed, both bounds), with the run's ``error_limit`` [m] and ``angle_limit`` [rad]."""

    timing: OptimalTiming
    check: PoseCurveCheck
    error_limit: float
    angle_limit: float

    @property
    def duration(self) -> float:
        return self.timing.duration

    @property
    def speed(self) -> OptimalSpeed:
        return self.timing.speed

    @property
    def trajectory(self) -> SmoothTrajectory:
        return self.timing.trajectory

    def sample(self, times: ArrayLike) -> TimedTrajectory:
        return self.timing.sample(times)


class _PoseMeter:
    """(distance [m], angle [rad]) of the frame at q from the pose path at its closest point."""

    def __init__(self, chain: Chain, pose_path: PosePath) -> None:
        self.chain, self.path = chain, pose_path
        self.data = chain.model.createData()
        self.s: float | None = None

    def __call__(self, q: np.ndarray) -> tuple[float, float]:
        chain = self.chain
        pin.framesForwardKinematics(chain.model, self.data, chain.to_pinocchio(q))
        placement = self.data.oMf[chain.frame_id]
        lo, hi = self.path.s_range
        near = self.path.closest(placement.translation.copy(), s_guess=self.s)
        s = min(max(near.s, lo), hi)
        self.s = s
        distance = float(np.linalg.norm(placement.translation - self.path.position(s)))
        angle = float(np.linalg.norm(pin.log3(self.path.rotation(s).T @ placement.rotation)))
        return distance, angle


def check_pose_curve(
    chain: Chain, pose_path: PosePath, trajectory: SmoothTrajectory, spacing: float = SPACING
) -> PoseCurveCheck:
    """The largest distance and angle of the frame along the joint curve ``trajectory`` from
    ``pose_path`` (module docstring): a :class:`PoseCurveCheck`."""
    spacing = check_positive(spacing, "spacing", "m")
    length = trajectory.length
    count = max(2, math.ceil(length / spacing) + 1)
    u = np.linspace(0.0, length, count)

    def measure(us: np.ndarray) -> np.ndarray:
        qs = trajectory.derivatives(trajectory.s0 + trajectory.direction * us, 0)[0]
        meter = _PoseMeter(chain, pose_path)
        return np.array([meter(q) for q in qs])

    errors = measure(u)
    samples = count
    found = []
    for column in (0, 1):
        i = int(np.argmax(errors[:, column]))
        best_u, best, step = float(u[i]), float(errors[i, column]), length / (count - 1)
        for _ in range(REFINE):
            fine = np.clip(np.linspace(best_u - step, best_u + step, 17), 0.0, length)
            values = measure(fine)[:, column]
            samples += fine.size
            j = int(np.argmax(values))
            if values[j] > best:
                best, best_u = float(values[j]), float(fine[j])
            step /= 8.0
        found.append((best, trajectory.s0 + trajectory.direction * best_u))
    (distance, s_d), (angle, s_a) = found
    return PoseCurveCheck(max(distance, float(errors[:, 0].max())), max(angle, float(errors[:, 1].max())), s_d, s_a,
                          samples)  # fmt: skip


def optimal_pose_timing(
    result: TrackResult,
    acceleration_limits: ArrayLike,
    *,
    velocity_limits: ArrayLike | None = None,
    torque_limits: ArrayLike | str | None = None,
    grid: int | None = None,
    chain: Chain | PoseChain | None = None,
    pose_path: PosePath | None = None,
    spacing: float = SPACING,
) -> OptimalPoseTiming:
    """The fastest timing of a pose run (module docstring) within ``acceleration_limits``
    [rad/s²], ``velocity_limits`` [rad/s] (default: the URDF's) and ``torque_limits``
    (:func:`tracker.timing.optimal.optimal_timing`'s), its curve checked in position and angle. ``chain``
    (a PoseChain or its Chain) and ``pose_path`` default to the run's own."""
    chain = getattr(result, "chain", None) if chain is None else getattr(chain, "chain", chain)
    pose_path = getattr(result, "path", None) if pose_path is None else pose_path
    if not isinstance(pose_path, PosePath) or chain is None:
        raise UncheckedRunError(
            "timing a pose run needs the chain and the pose path it was tracked with (a run loaded from a file "
            f"carries none): pass chain= and pose_path=; got {type(chain).__name__} and {type(pose_path).__name__}"
        )
    angle_limit = float(getattr(result, "angle_limit", math.inf))
    if not math.isfinite(angle_limit):
        raise InvalidParameterError("the run has no angle limit: time a pose run (tracker.pose.track_pose)")
    # the ignores below: chain is a Chain here (a PoseChain unwrapped to its .chain above), which mypy cannot
    # read through getattr (Any | Chain | PoseChain)
    trajectory = smooth(result, chain, pose_path.path)  # type: ignore[arg-type]
    check = check_pose_curve(chain, pose_path, trajectory, spacing)  # type: ignore[arg-type]
    error_limit = float(result.error_limit)
    for what, value, limit, s, unit in (
        ("puts the frame", check.distance, error_limit, check.s_distance, "m from the path"),
        ("turns the frame", check.angle, angle_limit, check.s_angle, "rad from the path's orientation"),
    ):
        if value > limit:
            raise TrajectoryOffPathError(
                f"the smoothed joint path {what} {value:.3g} {unit} at s = {s:.6g} m, over the run's limit "
                f"{limit:g}: track with smaller limits",
                value,
                limit,
                s,
            )
    kwargs = {} if grid is None else {"grid": grid}
    timing = optimal_timing(
        chain,  # type: ignore[arg-type]
        trajectory,
        acceleration_limits,
        velocity_limits=velocity_limits,
        torque_limits=torque_limits,
        **kwargs,
    )
    return OptimalPoseTiming(timing, check, error_limit, angle_limit)
