"""Timed trajectories of pose runs: :func:`tracker.timing.timed.timed_trajectory`'s joint motion, with the
frame's orientation kept within the run's angle limit too.

The position is what :func:`tracker.timing.timed.timed_trajectory` certifies for a point run, on the
pose path's *position* path: the curve timed (the C² joint path through the poses, or each
step's own series) has its distance from the path bounded between samples (:mod:`tracker.timing.onpath`)
within ``error_limit``. The angle has no such bound yet: it is *measured*, the timed motion
sampled every ``spacing`` [m] of path between the first and the last of the times asked for
(Pinocchio's placement of the frame, its closest point s*, |log3(R_d(s*)ᵀ R)|), refined REFINE
times by 8 around the largest sample (a maximum between samples is found, not skipped), and a
motion measured over ``angle_limit`` is refused (:class:`tracker.exceptions.TrajectoryOffPathError`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..checks import check_finite_list, check_positive
from ..exceptions import InvalidParameterError, TrajectoryOffPathError, UncheckedRunError
from ..kinematics.chain import Chain
from ..timing.timed import TimedTrajectory, timed_trajectory
from ..tracking.result import TrackResult
from . import _step_kernels, so3
from .chain import PoseChain
from .orientation import PosePath

SPACING = 2e-4  # [m] of path between the samples of the angle check
MAX_SAMPLES = 200_000  # the angle check's samples at most
REFINE = 3  # rounds of refinement (×8 each) around the largest angle sampled


@dataclass(frozen=True)
class TimedPoseTrajectory(TimedTrajectory):
    """:class:`tracker.timing.timed.TimedTrajectory` of a pose run, with the frame's ``rotations`` (len(times),
    3, 3) and ``angle_errors`` [rad] at the times, and ``max_angle_error`` [rad], the largest angle
    measured along the motion between the first and the last time (``samples`` of it)."""

    rotations: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))
    angle_errors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    max_angle_error: float = 0.0
    samples: int = 0


def _dense_times(s_of_t: Callable, times: np.ndarray, spacing: float) -> np.ndarray:
    """Times between the first and the last of ``times`` with s(t) at most ``spacing`` apart."""
    lo, hi = float(times.min()), float(times.max())
    count = 64
    while True:
        grid = np.linspace(lo, hi, count + 1)
        s = np.array([float(s_of_t(t)) for t in grid])
        if np.max(np.abs(np.diff(s)), initial=0.0) <= spacing or count >= MAX_SAMPLES:
            return grid
        count = min(MAX_SAMPLES, 2 * count)


class _AngleMeter:
    """|log3(R_d(s*)ᵀ R)| of the frame at joint coordinates, R by Pinocchio, s* searched from the last."""

    def __init__(self, chain: Chain, pose_path: PosePath, s0: float) -> None:
        self.chain, self.path, self.s = chain, pose_path, s0
        self.data = chain.model.createData()

    def __call__(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        chain = self.chain
        pin.framesForwardKinematics(chain.model, self.data, chain.to_pinocchio(q))
        placement = self.data.oMf[chain.frame_id]
        lo, hi = self.path.s_range
        near = self.path.closest(placement.translation.copy(), s_guess=min(max(self.s, lo), hi))
        self.s = min(max(near.s, lo), hi)
        rotation = placement.rotation.copy()
        forms = self.path.kernel_forms
        if forms is not None:
            status, angle = _step_kernels.desired_angle(*forms, self.s, rotation)
            if status == _step_kernels.SOLVED:
                return angle, rotation
        return so3.angle_between(self.path.rotation(self.s), rotation), rotation


def timed_pose_trajectory(
    result: TrackResult, s_of_t: Callable, times: ArrayLike, order: int = 2, smooth: bool = True, *,
    chain: Chain | PoseChain | None = None, pose_path: PosePath | None = None, spacing: float = SPACING,
) -> TimedPoseTrajectory:  # fmt: skip
    """q(t) and its time derivatives up to ``order`` for a pose run (:func:`tracker.pose.track_pose`)
    and a speed law s(t), within the run's error limit of the position path at every time (bounded)
    and within its angle limit of the orientation (measured every ``spacing`` [m]: module docstring).
    The arguments are :func:`tracker.timing.timed.timed_trajectory`'s; ``chain`` (a PoseChain or its
    Chain) and ``pose_path`` default to the run's own."""
    if chain is None:
        chain = getattr(result, "chain", None)
    elif isinstance(chain, PoseChain):
        chain = chain.chain
    pose_path = getattr(result, "path", None) if pose_path is None else pose_path
    if not isinstance(pose_path, PosePath) or chain is None:
        raise UncheckedRunError(
            "timing a pose run needs the chain and the pose path it was tracked with (a run loaded from a file "
            f"carries none): pass chain= and pose_path=; got {type(chain).__name__} and {type(pose_path).__name__}"
        )
    angle_limit = getattr(result, "angle_limit", math.inf)
    if not math.isfinite(angle_limit):
        raise InvalidParameterError("the run has no angle limit: time a pose run (tracker.pose.track_pose)")
    spacing = check_positive(spacing, "spacing", "m")
    times = check_finite_list(times, "times", "[s]")
    timed = timed_trajectory(result, s_of_t, times, order, smooth, chain=chain, path=pose_path.path)
    meter = _AngleMeter(chain, pose_path, float(result.s[0]))
    angles, rotations = [], []
    for q in timed.q:
        angle, rotation = meter(q)
        angles.append(angle)
        rotations.append(rotation)
    worst, samples = max(angles, default=0.0), len(angles)
    # (t, s) of the worst angle; no sample: no angle over the limit, nothing to say where
    first = int(np.argmax(angles)) if angles else -1
    where = (float(times[first]), float(timed.s[first])) if angles else (math.nan, math.nan)
    if times.size > 1:
        dense = _dense_times(s_of_t, times, spacing)
        along = timed_trajectory(result, s_of_t, dense, 1, smooth, chain=chain, path=pose_path.path)
        meter = _AngleMeter(chain, pose_path, float(result.s[0]))
        for t, q in zip(dense, along.q, strict=True):
            angle, _ = meter(q)
            samples += 1
            if angle > worst:
                worst, where = angle, (float(t), meter.s)
        step = float(dense[1] - dense[0]) if dense.size > 1 else 0.0
        for _ in range(
            REFINE if step > 0 and where is not None else 0
        ):  # around the largest: a maximum between samples
            fine = np.clip(np.linspace(where[0] - step, where[0] + step, 17), dense[0], dense[-1])
            near = timed_trajectory(result, s_of_t, fine, 1, smooth, chain=chain, path=pose_path.path)
            meter = _AngleMeter(chain, pose_path, where[1])
            for t, q in zip(fine, near.q, strict=True):
                angle, _ = meter(q)
                samples += 1
                if angle > worst:
                    worst, where = angle, (float(t), meter.s)
            step /= 8.0
    if worst > angle_limit:
        raise TrajectoryOffPathError(
            f"the timed motion turns the frame {worst:.3g} rad from the path's orientation at t = {where[0]:.6g} s "
            f"(s = {where[1]:.6g} m), over the run's angle limit {angle_limit:g} rad: time it with smooth=False "
            "(each step's own series), or track with a smaller angle_limit",
            worst,
            angle_limit,
            where[1],
        )
    return TimedPoseTrajectory(
        timed.times, timed.s, timed.derivatives, timed.trimmed, np.array(rotations).reshape(-1, 3, 3),
        np.array(angles), float(worst), samples,
    )  # fmt: skip
