"""Bad input: each is a named TrackerError subclass whose message says what is valid."""

import numpy as np
import pytest

import tracker as tk
from problems import PAPER_N, PAPER_Q0, PAPER_T, SPATIAL_3R, paper_chain, paper_helix


def test_missing_urdf(tmp_path):
    with pytest.raises(tk.ChainLoadError, match="URDF file not found"):
        tk.load_chain(tmp_path / "nope.urdf")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(tk.ChainLoadError, match="not well-formed XML"):
        tk.load_chain(bad)


def test_urdf_with_a_joint_to_a_missing_link(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
                   "<child link='ghost'/><axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/>"
                   "</joint></robot>")
    with pytest.raises(tk.ChainLoadError, match="could not load URDF"):
        tk.load_chain(bad)


def test_unknown_robot_name_suggests_names():
    with pytest.raises(tk.ChainLoadError, match="ur5"):
        tk.load_chain("ur55")


def test_unknown_joint_lists_the_joints():
    with pytest.raises(tk.JointSelectionError, match="shoulder_pan_joint"):
        tk.load_chain("ur5", joints=["shoulder_pan_joint", "elbow", "wrist_1_joint"])


def test_unknown_frame_lists_the_frames():
    with pytest.raises(tk.FrameNotFoundError, match="tip"):
        tk.load_chain(SPATIAL_3R, frame="gripper")


@pytest.mark.parametrize("joints", [["joint1"], ["joint1", "joint2", "joint3", "joint3"]])
def test_wrong_number_of_joints(joints):
    with pytest.raises(tk.JointSelectionError, match="3 joints"):
        tk.load_chain(SPATIAL_3R, joints=joints)


def test_robot_with_many_joints_needs_a_selection():
    with pytest.raises(tk.JointSelectionError, match="pass joints="):
        tk.load_chain("ur5")


def test_joints_that_do_not_move_the_frame():
    with pytest.raises(tk.JointSelectionError, match="do not move frame"):
        tk.load_chain("solo12", joints=["FL_HAA", "FR_HFE", "FR_KFE"], frame="FL_FOOT")


def test_frame_on_the_axis_of_its_last_joint():
    with pytest.raises(tk.JointSelectionError, match="offset="):
        tk.load_chain("double_pendulum")


@pytest.mark.parametrize("q0", [[0.1, 0.2], [0.1, 0.2, 0.3, 0.4], [0.1, np.nan, 0.3], "abc", [[0.1, 0.2, 0.3]]])
def test_bad_q0(q0):
    chain = paper_chain()
    with pytest.raises(tk.InvalidConfigurationError, match="q0"):
        tk.speed_ratios(chain, q0, paper_helix(chain), 2)


@pytest.mark.parametrize("order", [0, -1, 2.5, True, "3"])
def test_bad_order(order):
    chain = paper_chain()
    with pytest.raises(tk.InvalidOrderError, match=">= 1"):
        tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), order)


def test_point_not_on_path_reports_the_distance():
    chain = paper_chain()
    binormal = np.cross(PAPER_T, PAPER_N)  # the helix is 0.01 m away along its binormal
    shifted = tk.Helix.from_frenet(chain.position(PAPER_Q0) + 0.01 * binormal, PAPER_T, PAPER_N, 0.5, 0.5)
    with pytest.raises(tk.PointNotOnPathError, match="0.01 m from the path") as info:
        tk.speed_ratios(chain, PAPER_Q0, shifted, 2)
    assert info.value.distance == pytest.approx(0.01, rel=1e-3)


@pytest.mark.parametrize("normal", [[-1.0, 0.1, 0.0], [-2.0, 0.0, 0.0], PAPER_T])
def test_frame_not_orthonormal(normal):
    with pytest.raises(tk.InvalidPathError, match="orthonormal"):
        tk.FrenetPath([0, 0, 0], PAPER_T, normal, [0.5], [0.5])


def test_curved_frenet_path_needs_a_normal():
    with pytest.raises(tk.InvalidPathError, match="normal is required"):
        tk.FrenetPath([0, 0, 0], PAPER_T, None, [0.0, 1.0])


def test_leading_joint_at_a_dwell():
    """T in the span of joint1's and joint3's columns: joint2 does not move; leading with it fails,
    and the message names the joints that can lead."""
    chain = paper_chain()
    jac = chain.jacobian(PAPER_Q0)
    t = jac[:, 0] + jac[:, 2]
    t /= np.linalg.norm(t)
    line = tk.Line(chain.position(PAPER_Q0), t)
    with pytest.raises(tk.LeadingJointDwellError, match="joint1"):
        tk.speed_ratios(chain, PAPER_Q0, line, 2, leading="joint2")
    assert tk.speed_ratios(chain, PAPER_Q0, line, 2).leading in ("joint1", "joint3")


def test_unknown_leading_joint():
    chain = paper_chain()
    with pytest.raises(tk.JointSelectionError, match="joint2"):
        tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), 2, leading="elbow")


def test_planar_chain_with_a_path_out_of_its_plane():
    chain = tk.load_chain("double_pendulum", frame="link2", offset=(0, 0, 0.2))
    q0 = np.array([0.3, 0.8])
    point = chain.position(q0)
    jac = chain.jacobian(q0)
    t = jac[:, 0] / np.linalg.norm(jac[:, 0])
    out_of_plane = np.cross(jac[:, 0], jac[:, 1])
    out_of_plane /= np.linalg.norm(out_of_plane)
    helix = tk.Helix.from_frenet(point, t, out_of_plane, 1.0, 0.0)
    with pytest.raises(tk.PathNotTrackableError, match="leaves it at order 2"):
        tk.speed_ratios(chain, q0, helix, 3)


def test_every_error_is_a_tracker_error():
    for name in tk.__all__:
        obj = getattr(tk, name)
        if isinstance(obj, type) and issubclass(obj, Exception):
            assert issubclass(obj, tk.TrackerError)
