"""Bad input: each is a named TrackerError subclass whose message says what is valid."""

import dataclasses

import numpy as np
import pytest
from problems import PAPER_N, PAPER_Q0, PAPER_T, SPATIAL_3R, paper_chain, paper_helix

import tracker as tk


def test_missing_urdf(tmp_path):
    with pytest.raises(tk.ChainLoadError, match="URDF file not found"):
        tk.load_chain(tmp_path / "nope.urdf")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(tk.ChainLoadError, match="not well-formed XML"):
        tk.load_chain(bad)


def _missing_link_urdf(tmp_path):
    """A URDF whose joint points at a child link that does not exist ("ghost")."""
    bad = tmp_path / "bad.urdf"
    bad.write_text(
        "<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/>"
        "<child link='ghost'/><axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/>"
        "</joint></robot>"
    )
    return bad


def test_urdf_with_a_joint_to_a_missing_link(tmp_path):
    bad = _missing_link_urdf(tmp_path)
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
    with pytest.raises(tk.PointNotOnPathError, match=r"0\.01 m from the path") as info:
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
    for order in (1, 3):  # tracking checks the order it predicts the error with, p + 1
        with pytest.raises(tk.PathNotTrackableError, match="leaves it at order 2"):
            tk.track(chain, q0, helix, order, error_limit=1e-4, length=0.1)


def test_every_error_is_a_tracker_error():
    """Every exception tracker exports is a TrackerError; its warnings (not errors) are UserWarnings."""
    for name in tk.__all__:
        obj = getattr(tk, name)
        if isinstance(obj, type) and issubclass(obj, Warning):
            assert issubclass(obj, UserWarning) and not issubclass(obj, tk.TrackerError)
        elif isinstance(obj, type) and issubclass(obj, Exception):
            assert issubclass(obj, tk.TrackerError)


# -- hardening: chains ---------------------------------------------------------------------

MIMIC_URDF = """<robot name="mimic">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="m" type="revolute"><parent link="l3"/><child link="l4"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/><mimic joint="{leader}" multiplier="2" offset="0.1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l4"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>
</robot>"""


def _mimic_chain_file(tmp_path, leader="j3"):
    file = tmp_path / "mimic.urdf"
    file.write_text(MIMIC_URDF.format(leader=leader))
    return file


def test_a_mimic_joint_is_never_free(tmp_path):
    """The default selection skips it (as `tracker inspect` does); selecting it is refused by name."""
    file = _mimic_chain_file(tmp_path)
    with pytest.raises(tk.JointSelectionError, match="'m' is a mimic joint"):
        tk.load_chain(file, joints=["j1", "j2", "m"])
    with pytest.raises(tk.InvalidConfigurationError, match="mimic joint"):
        tk.load_chain(file, joints=["j1", "j2"], locked={"m": 0.2}, frame="l3", offset=(0.1, 0, 0))


def test_a_mimic_driven_by_a_chain_joint_and_carrying_p_is_refused(tmp_path):
    """m follows j3 and carries the tip: tracking j3 as if m stood still would be silently wrong."""
    with pytest.raises(tk.JointSelectionError, match=r"mimic joints \['m'\] follow chain joints \['j3'\]"):
        tk.load_chain(_mimic_chain_file(tmp_path), joints=["j1", "j2", "j3"])


def test_a_locked_mimic_follows_its_locked_leader(tmp_path):
    """j3 locked at 0.5 rad: m sits at 2·0.5 + 0.1 = 1.1 rad; P equals the full model's forward
    kinematics with that value (Pinocchio, the leader and the mimic set by hand)."""
    import pinocchio as pin

    file = _mimic_chain_file(tmp_path)
    chain = tk.load_chain(file, joints=["j1", "j2"], locked={"j3": 0.5}, frame="tip")
    full = pin.buildModelFromUrdf(str(file))
    q = np.array([0.2, -0.4, 0.5, 1.1])
    data = full.createData()
    pin.framesForwardKinematics(full, data, q)
    np.testing.assert_allclose(chain.position([0.2, -0.4]), data.oMf[full.getFrameId("tip")].translation, atol=1e-12)


def test_z1_frames_sharing_a_name():
    """z1's link and fixed joint both named gripperStator: the chain loads; the link's frame is P."""
    chain = tk.load_chain("z1", joints=["joint1", "joint2", "joint3"], frame="gripperStator")
    assert chain.frame_name == "gripperStator" and np.all(np.isfinite(chain.position(np.zeros(3))))
    tk.load_chain("z1", joints=["joint4", "joint5", "joint6"], frame="gripperStator", offset=(0.1, 0.05, 0))


def test_so100_a_moving_joint_named_like_a_link():
    """so100's joint ``gripper`` shares its name with the link it is carried by (Pinocchio's
    buildReducedModel: "several frames match the filter"). Chains load with that joint locked and
    with it moving; the joint keeps its URDF name and P equals the full model's forward kinematics."""
    import pinocchio as pin

    locked = tk.load_chain("so100", joints=["shoulder_lift", "elbow_flex", "wrist_flex"], frame="jaw")
    wrist = ["wrist_flex", "wrist_roll", "gripper"]
    moving = tk.load_chain("so100", joints=wrist, frame="jaw", offset=(0.0, -0.05, 0.02))
    assert moving.joint_names == ["wrist_flex", "wrist_roll", "gripper"]
    full = pin.buildModelFromUrdf(locked.urdf_path)
    data = full.createData()
    jaw = next(i for i, f in enumerate(full.frames) if f.name == "jaw" and f.type == pin.FrameType.BODY)
    for chain, q in ((locked, [0.3, -0.5, 0.4]), (moving, [0.3, -0.5, 0.4])):
        pin.framesForwardKinematics(full, data, chain.full_configuration(q))
        placement = data.oMf[jaw]
        expected = placement.act(np.array([0.0, -0.05, 0.02]) if chain is moving else np.zeros(3))
        np.testing.assert_allclose(chain.position(q), expected, atol=1e-12)


def test_a_zero_joint_axis(tmp_path):
    text = SPATIAL_3R.read_text()
    import re

    file = tmp_path / "zero_axis.urdf"
    file.write_text(re.sub(r'<axis xyz="[^"]*"', '<axis xyz="0 0 0"', text, count=1))
    with pytest.raises(tk.ChainLoadError, match="zero or non-finite axis"):
        tk.load_chain(file)


@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        (dict(joints=[1, 2, 3]), tk.JointSelectionError, "joint names"),
        (dict(joints="joint1"), tk.JointSelectionError, "list of joint names"),
        (dict(frame=3), tk.FrameNotFoundError, "frame name"),
        (
            dict(joints=["joint1", "joint2"], locked={"joint3": "abc"}, frame="tip"),
            tk.InvalidConfigurationError,
            "finite number",
        ),
        (dict(locked={"joint1": 0.3}), tk.InvalidConfigurationError, "cannot be locked"),
        (dict(locked=[("joint1", 0.3)]), tk.InvalidConfigurationError, "mapping"),
        (dict(offset="abc"), tk.InvalidConfigurationError, "offset"),
        (dict(offset=(1e200, 0, 0)), tk.InvalidConfigurationError, "at most"),
        (dict(offset=(0, 0)), tk.InvalidConfigurationError, "offset"),
    ],
)
def test_wrong_argument_types_are_named(kwargs, error, words):
    with pytest.raises(error, match=words):
        tk.load_chain(SPATIAL_3R, **kwargs)


@pytest.mark.parametrize("source", ["x" * 5000, "/tmp/" + "y" * 300 + ".urdf", 3, None, "bad\0name"])
def test_unusable_source_names(source):
    with pytest.raises(tk.ChainLoadError):
        tk.load_chain(source)


@pytest.mark.parametrize("length", ["1e200", "1e7"])
def test_huge_link_lengths_are_refused(tmp_path, length):
    """A joint 1e200 m away gave NaN ratios; lengths beyond 1e6 m are refused at loading."""
    joint2 = '<origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>'
    assert joint2 in SPATIAL_3R.read_text()
    file = tmp_path / "huge.urdf"
    file.write_text(SPATIAL_3R.read_text().replace(joint2, joint2.replace('xyz="0 0 0"', f'xyz="{length} 0 0"')))
    with pytest.raises(tk.ChainLoadError, match="lengths up to"):
        tk.load_chain(file)


def test_q_outside_the_joint_limits():
    """check_q(within_limits=True) names the joint, its value and its limits (as attributes too)."""
    chain = paper_chain()
    assert np.allclose(chain.check_q(PAPER_Q0, within_limits=True), PAPER_Q0)
    with pytest.raises(tk.InvalidConfigurationError, match="joint2") as info:
        chain.check_q([0.1, 4.0, 0.2], "q0", within_limits=True)
    err = info.value
    assert (err.joint, err.value, err.lower, err.upper) == ("joint2", 4.0, chain.joints[1].lower, chain.joints[1].upper)


def test_hessian_layout_is_decided_by_finite_differences():
    """The verdict exists after one call, and the returned Hessian matches a central difference of
    the Jacobian whatever the verdict."""
    from tracker.kinematics import chain as chain_module

    chain = paper_chain()
    q, h = np.array([0.3, -0.7, 1.1]), 1e-6
    hess = chain.hessian(q)
    assert "transposed" in chain_module._HESSIAN_LAYOUT
    for var in range(3):
        e = np.zeros(3)
        e[var] = h
        np.testing.assert_allclose(
            hess[:, :, var], (chain.jacobian(q + e) - chain.jacobian(q - e)) / (2 * h), atol=1e-7
        )


def test_urdfdom_error_lines_stay_off_stderr(tmp_path, capfd):
    bad = _missing_link_urdf(tmp_path)
    with pytest.raises(tk.ChainLoadError, match="ghost"):
        tk.load_chain(bad)
    assert capfd.readouterr().err == ""


# -- hardening: orders, jets, timing, batch ----------------------------------------------------


@pytest.mark.parametrize("order", [41, 64, 171, 10**6])
def test_orders_above_the_largest_supported(order):
    from tracker.checks import MAX_ORDER

    chain = paper_chain()
    with pytest.raises(tk.InvalidOrderError, match=f"<= {MAX_ORDER}"):
        tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), order)


def test_the_largest_supported_order_gives_finite_ratios():
    """Order 40 on the paper's problem: every ratio finite, the coordination residual small
    relative to the ratios' size."""
    from tracker.checks import MAX_ORDER

    chain = paper_chain()
    result = tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), MAX_ORDER, leading="joint2")
    assert np.all(np.isfinite(result.ratios)) and np.all(np.isfinite(result.arc_length_rates))
    assert result.residual <= 1e-10 * np.abs(result.ratios).max()


@pytest.mark.parametrize(
    "function",
    [
        lambda t: [__import__("math").sin(t), 0.0, t],
        lambda t: [float(t), 0.0, t],
        lambda t: [t if t > 0 else -t, 0.0, t],
        lambda t: [abs(t), 0.0, t],
        lambda t: [np.arcsin(t), 0.0, t],
        lambda t: [t, 0.0, 1.0 if t == 0 else t],
    ],
)
def test_functions_that_drop_the_taylor_variable_are_refused(function):
    """math.*, float(t), comparisons, branches and functions a Jet does not carry raise a
    TrackerError that says to use numpy functions (they used to give a constant curve)."""
    with pytest.raises(tk.TrackerError, match="numpy functions"):
        tk.ParametricPath(function, (0.1, 0.5)).derivatives(0.2, 2)


def test_parametric_path_with_numpy_functions_still_works():
    path = tk.ParametricPath(lambda t: [0.5 * np.cos(t), 0.5 * np.sin(t), 0.1 * t], (0.0, 2 * np.pi))
    assert path.s_range[1] == pytest.approx(2 * np.pi * np.hypot(0.5, 0.1), rel=1e-6)


@pytest.fixture(scope="module")
def short_run():
    chain = paper_chain()
    return tk.track(chain, PAPER_Q0, paper_helix(chain), 3, step=0.02, error_limit=1e-3, length=0.3)


@pytest.mark.parametrize(
    "law, times, words",
    [
        ("constant", [0.0, 100.0], "outside the run"),
        ("constant", [-1.0], "outside the run"),
        ("constant", [np.nan], "finite"),
        ("nan speed", [0.5], "finite number"),
        ("nan law", [0.5], "finite"),
        ("branching", [0.5], "numpy functions"),
    ],
)
def test_timing_never_returns_nan_or_extrapolates(short_run, law, times, words):
    from tracker.timing import timed as timing

    laws = {
        "constant": lambda: timing.constant_speed(0.1),
        "nan speed": lambda: timing.constant_speed(np.nan),
        "nan law": lambda: lambda t: np.sqrt(t - 10.0),
        "branching": lambda: lambda t: t if t > 0 else 0 * t,
    }
    with pytest.raises(tk.TrackerError, match=words):
        timing.timed_trajectory(short_run, laws[law](), times)


def test_timing_at_the_end_of_the_run_is_finite(short_run):
    from tracker.timing import timed as timing

    end = (short_run.s[-1] - short_run.s[0]) / 0.1
    traj = timing.timed_trajectory(short_run, timing.constant_speed(0.1, short_run.s[0]), [0.0, end], order=2)
    assert np.all(np.isfinite(traj.derivatives))
    np.testing.assert_allclose(traj.q[-1], short_run.q[-1], atol=1e-6)


@pytest.mark.parametrize("tangent", [[0.0, 0.0, 0.0], [np.nan, 1.0, 0.0]])
def test_batch_refuses_nan_or_zero_tangents(tangent):
    from tracker.tracking.batch import speed_ratios_batch

    derivs = np.zeros((3, 3))
    derivs[1] = tangent
    with pytest.raises(tk.InvalidPathError):
        speed_ratios_batch(paper_chain(), [PAPER_Q0, PAPER_Q0], derivs, 2)


def test_integer_powers_of_a_jet_are_fast_and_exact():
    """t**r for whole r by squaring equals exp(r log t), and t**1e9 returns at once (it looped
    r times)."""
    import time

    from tracker.kinematics import jets
    from tracker.kinematics.jets import Jet

    t = Jet.variable(0.7, 6)
    for r in (0, 1, 2, 5, 13):
        np.testing.assert_allclose((t**r).c, jets.exp(r * jets.log(t.c)), rtol=1e-12, atol=1e-12)
    start = time.perf_counter()
    t**1e9
    assert time.perf_counter() - start < 1.0


def test_a_leading_joint_near_a_dwell_is_warned_of():
    """A tangent the leading joint barely moves P along (its rate 1e-7 of the others') still solves
    exactly, with a warning naming the joint and how large the ratios are; left to choose, the
    tracker leads with another joint and says nothing."""
    chain = paper_chain()
    jac = chain.jacobian(PAPER_Q0)
    for lead in range(3):
        others = [j for j in range(3) if j != lead]
        tangent = jac[:, others] @ np.array([0.6, -0.8]) + 1e-7 * jac[:, lead]
        tangent /= np.linalg.norm(tangent)
        line = tk.Line(chain.position(PAPER_Q0), tangent)
        name = chain.joint_names[lead]
        near = tk.speed_ratios(chain, PAPER_Q0, line, 3, leading=name)
        assert near.warning is not None and "near a dwell" in near.warning and repr(name) in near.warning
        assert near.condition > 1e6 and np.abs(near.ratios).max() > 1e5
        chosen = tk.speed_ratios(chain, PAPER_Q0, line, 3)
        assert chosen.leading != name and chosen.warning is None


def test_a_wrong_frame_name_suggests_the_close_ones_and_the_tips_not_every_frame():
    """A misspelt frame on a humanoid-size model listed all its frames; now the message names the
    close ones ("did you mean") and the link frames at the ends of the chains, and keeps every frame
    in ``valid``."""
    with pytest.raises(tk.FrameNotFoundError) as caught:
        tk.load_chain("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"], frame="tool1")
    message = str(caught.value)
    assert "did you mean 'tool0'" in message and "'ee_link'" in message
    assert "wrist_1_joint" not in message  # joint frames are not offered as tracked points
    assert "tool0" in caught.value.valid and len(caught.value.valid) > 12


def test_long_joint_names_keep_the_ratio_table_in_columns():
    """A leading joint named like a legged robot's (FL_thigh_joint (lead): 21 characters) pushed its
    row out of the table's columns: every row now has the same width and the numbers line up."""
    chain = paper_chain()
    result = tk.speed_ratios(chain, np.radians([40, 10, 70]), paper_helix(chain), 3, leading="joint2")
    long_names = ["front_left_hip_joint", "front_left_thigh_joint", "front_left_calf_joint"]
    table = dataclasses.replace(result, joint_names=long_names, leading=long_names[1]).table()
    lines = table.splitlines()
    assert len({len(line) for line in lines}) == 1
    assert "front_left_thigh_joint (lead)" in table


def test_joint_values_that_look_like_degrees_say_so():
    """q = (40, 10, 70) given in degrees to a chain that reads radians: '40.0 rad is outside its limits'
    now adds that the numbers read as degrees would be inside (np.radians, or --degrees); 4 rad, just
    past π and plausible as radians, gets no such hint."""
    chain = paper_chain()
    with pytest.raises(tk.JointLimitError, match="read as degrees") as caught:
        chain.check_q([40.0, 10.0, 70.0], within_limits=True)
    assert "--degrees" in str(caught.value) and "np.radians" in str(caught.value)
    with pytest.raises(tk.JointLimitError) as caught:
        chain.check_q([4.0, 1.0, 1.0], within_limits=True)
    assert "degrees" not in str(caught.value)


def test_every_error_lives_in_exceptions_and_is_exported():
    """One vocabulary: each TrackerError subclass defined anywhere in tracker is defined in
    tracker.exceptions and exported by the package (SimulationError and TimingInfeasibleError
    once lived beside their modules, unexported)."""
    import importlib
    import inspect
    import pkgutil

    found = {}
    for info in pkgutil.walk_packages(tk.__path__, "tracker."):
        if info.name.endswith(("__main__", "_loopback_server")):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if inspect.isclass(obj) and issubclass(obj, (tk.TrackerError, Warning)) and obj.__module__ == info.name:
                found[name] = info.name
    assert found, "no error classes found"
    assert {name: where for name, where in found.items() if where != "tracker.exceptions"} == {}
    assert {name for name in found if not hasattr(tk, name) and name != "TrackerWarning"} == set()


def test_too_many_joints_suggests_a_chain_for_the_frame():
    """`ratios so100 --frame jaw` without --joints was refused with the list of 6 joints only; the
    message now gives a chain inspect lists whose joints all move that frame, and it loads."""
    import ast

    with pytest.raises(tk.JointSelectionError) as e:
        tk.load_chain("so100", frame="jaw")
    text = str(e.value)
    assert "e.g. [" in text and "tracker inspect so100" in text
    example = ast.literal_eval(text[text.index("e.g. ") + 5 : text.index("]", text.index("e.g. ")) + 1])
    assert tk.load_chain("so100", joints=example, frame="jaw").frame_name == "jaw"


@pytest.mark.parametrize("order", [0, 41, 10**6, 2.5, True, "3", None])
def test_bad_order_of_a_frenet_geometry(order):
    """frenet_derivatives and workspace_map (which calls it first) refuse an order outside
    1..MAX_ORDER by name; an order of 10⁶ ran its O(order²) recursion for minutes."""
    from tracker.paths import frenet_derivatives
    from tracker.tracking.batch import workspace_map

    with pytest.raises(tk.InvalidOrderError, match=">= 1"):
        frenet_derivatives(PAPER_T, PAPER_N, [0.5], [0.5], order)
    with pytest.raises(tk.InvalidOrderError, match=">= 1"):
        workspace_map(paper_chain(), np.zeros((4, 3)), PAPER_T, PAPER_N, 0.5, 0.5, order=order)
