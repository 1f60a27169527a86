"""A clock on a pose run: timed_pose_trajectory keeps the run's position limit (bounded, by
tracker.timing.timed) and its angle limit (measured densely), and refuses what it cannot keep."""

import numpy as np
import pinocchio as pin
import pytest
from pose_problems import pose_chain

import tracker as tk
from tracker.exceptions import InvalidParameterError, TrajectoryOffPathError
from tracker.pose import FrenetOrientation, PosePath, so3, timed_pose_trajectory, track_pose
from tracker.timing.timed import constant_speed

SPEED = 0.1  # [m/s]


def _seam_run(length=0.1):
    pchain = pose_chain("ur5")
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])
    point, rotation = pchain.placement(q0)
    helix = tk.Helix.from_frenet(point, [-1, 0, 0], [0, 0.6, 0.8], curvature=4.0, torsion=2.0)
    frame = FrenetOrientation().frame_series(helix, 0.0, 0)[..., 0]
    seam = PosePath(helix, FrenetOrientation(frame.T @ rotation))
    run = track_pose(pchain, q0, seam, 4, error_limit=1e-6, angle_limit=1e-5, length=length)
    assert run.stop_reason == "end of path"
    return pchain, seam, run


@pytest.mark.parametrize("smooth", [True, False])
def test_a_timed_pose_run_keeps_both_limits(smooth):
    """At 0.1 m/s along 0.1 m of the README's seam, every sampled pose is within 1e-6 m of the helix
    and 1e-5 rad of its Frenet orientation, measured apart (Pinocchio's placement, the path's closest
    point, the numpy law, log3); the clock starts at the run's first pose, s(t) is the speed law's, and
    the angle was measured every 0.2 mm along the motion."""
    pchain, seam, run = _seam_run()
    times = np.linspace(0.0, 0.1 / SPEED * 0.999, 40)
    timed = timed_pose_trajectory(run, constant_speed(SPEED, float(run.s[0])), times, smooth=smooth)
    assert np.abs(timed.q[0] - run.q[0]).max() < 1e-9
    assert np.allclose(timed.s, run.s[0] + SPEED * times, atol=1e-9)
    s_guess = float(run.s[0])
    for q, rotation, angle in zip(timed.q, timed.rotations, timed.angle_errors, strict=True):
        placement = pchain.pinocchio_placement(q)
        near = seam.closest(placement.translation, s_guess=s_guess)
        s_guess = near.s
        assert near.distance <= 1e-6
        measured = so3.angle_between(seam.orientation.series(seam.path, near.s, 0)[..., 0], placement.rotation)
        assert measured <= 1e-5 and abs(measured - angle) < 1e-10
        assert np.abs(rotation - placement.rotation).max() < 1e-12
    assert timed.max_angle_error >= timed.angle_errors.max() and timed.max_angle_error <= 1e-5
    assert timed.samples >= 0.1 / 2e-4


def test_an_orientation_the_run_did_not_keep_is_refused():
    """Timed against the same helix with the tool turned 3e-5 rad (three angle limits) from the run's
    orientation, the position is kept but the motion is refused, with the angle and where."""
    _, seam, run = _seam_run()
    frame = FrenetOrientation().frame_series(seam.path, 0.0, 0)[..., 0]
    tilted = PosePath(seam.path, FrenetOrientation(frame.T @ run.rotations[0] @ pin.exp3(np.array([3e-5, 0, 0]))))
    with pytest.raises(TrajectoryOffPathError, match="angle limit 1e-05 rad") as info:
        timed_pose_trajectory(run, constant_speed(SPEED), [0.0, 0.5], pose_path=tilted)
    assert info.value.distance == pytest.approx(3e-5, rel=0.3)


def test_a_point_run_is_refused_with_what_to_time():
    """A point run (tk.track) has no orientation: timed_pose_trajectory refuses it and says which runs
    it times."""
    chain = tk.load_chain("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"])
    q0 = np.array([0.3, -1.0, 1.4])
    run = tk.track(chain, q0, tk.Line(chain.position(q0), [0, 1, 0]), 2, error_limit=1e-4, length=0.05)
    with pytest.raises((InvalidParameterError, tk.TrackerError), match="pose"):
        timed_pose_trajectory(run, constant_speed(SPEED), [0.0, 0.1])
