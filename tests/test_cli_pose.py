"""The command line on six joints: a SPEC's tool law tracks a pose path with both limits kept, as
measured independently (Pinocchio's forward kinematics, a dense search of the path refined by a
bounded scalar minimization, the desired frame from the path's closed-form Frenet frame, log3);
saved runs carry the orientation; bad input exits 2 in words that name what is valid."""

import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize_scalar

import tracker as tk
from tracker.cli import commands as cli
from tracker.cli import spec
from tracker.pose import PoseTrackResult, load_pose_chain

Q0 = [0.3, -1.0, 1.2, -0.5, 1.0, 0.4]
Q0_ARGS = ["--q0", *map(str, Q0)]
HELIX = "helix tangent=-1,0,0 normal=0,0.6,0.8 curvature=4 torsion=2"
LIMITS = ["--error-limit", "1e-6", "--angle-limit", "1e-5"]


@pytest.fixture(scope="module")
def arm():
    return load_pose_chain("ur5")


def run_cli(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def closest(path, point, s_range, spacing=1e-4):
    """The arc length of ``path``'s closest point to ``point`` in ``s_range``: the nearest of a
    grid ``spacing`` apart, refined by a bounded scalar minimization of the squared distance."""
    grid = np.arange(s_range[0], s_range[1] + spacing / 2, spacing)
    s0 = grid[np.argmin(np.linalg.norm(path.positions(grid) - point, axis=1))]
    found = minimize_scalar(
        lambda s: float(np.sum((path.position(s) - point) ** 2)),
        bounds=(max(s_range[0], s0 - spacing), min(s_range[1], s0 + spacing)),
        method="bounded",
        options={"xatol": 1e-12},
    )
    return float(found.x)


def frenet_frame(path, s):
    t, n, _ = path.frenet(s)
    return np.column_stack([t, n, np.cross(t, n)])


def measured_errors(arm, path, desired_rotation, qs, s_range):
    """(distances [m], angles [rad]) of the frame at each q: Pinocchio's placement, the closest
    point by :func:`closest`, |log3(R_d(s)ᵀ R)|."""
    distances, angles = [], []
    for q in qs:
        placement = arm.pinocchio_placement(q)
        s = closest(path, placement.translation, s_range)
        distances.append(np.linalg.norm(path.position(s) - placement.translation))
        angles.append(np.linalg.norm(pin.log3(desired_rotation(s).T @ placement.rotation)))
    return np.array(distances), np.array(angles)


def test_track_with_a_frenet_tool_keeps_both_limits_measured_by_pinocchio(capsys, tmp_path, arm):
    """`tracker track ur5 ... tool=frenet` covers the 0.3 m asked (exit 0), and every saved pose
    is within 1e-6 m of the helix and 1e-5 rad of R_d(s) = [T N B](s) [T N B](0)ᵀ R(q0), measured
    independently; the saved angle errors are those measured (to 1e-9 rad), and so are the saved
    rotations (Pinocchio's, to 1e-12)."""
    target = tmp_path / "run.npz"
    code, out, _ = run_cli(
        capsys, "track", "ur5", *Q0_ARGS, "--path", f"{HELIX} tool=frenet", "--order", 4, *LIMITS,
        "--length", 0.3, "--out", target, "--quiet",
    )  # fmt: skip
    assert code == 0 and "end of path" in out and "tool frenet" in out
    run = PoseTrackResult.load(target)
    assert run.arc_length == pytest.approx(0.3, abs=1e-6) and run.angle_limit == 1e-5  # to the end, within the limit
    point, r0 = arm.placement(np.array(Q0))
    helix = tk.Helix.from_frenet(point, [-1, 0, 0], [0, 0.6, 0.8], 4.0, 2.0)
    offset = frenet_frame(helix, 0.0).T @ r0
    distances, angles = measured_errors(arm, helix, lambda s: frenet_frame(helix, s) @ offset, run.q, (-0.01, 0.31))
    assert distances.max() <= 1e-6 and angles.max() <= 1e-5
    assert angles[1:].max() > 1e-8  # the orientation was tracked, not trivially matched
    assert np.allclose(run.angle_errors, angles, atol=1e-9)
    assert np.allclose(run.rotations, [arm.pinocchio_placement(q).rotation for q in run.q], atol=1e-12)


def test_track_with_a_turning_tool_turns_at_the_rate_asked(capsys, tmp_path, arm):
    """`tool=turning(0, 0, 2)` on a 0.1 m line: every pose within both limits of
    R_d(s) = Exp((s − s0) ω) R(q0) (pin.exp3), and the tool turned 0.2 rad (to 1e-5) about z."""
    target = tmp_path / "run.npz"
    code, out, _ = run_cli(
        capsys, "track", "ur5", *Q0_ARGS, "--path", "line direction=0,1,0 tool=turning(0, 0, 2)", *LIMITS,
        "--order", 4, "--length", 0.1, "--out", target, "--quiet",
    )  # fmt: skip
    assert code == 0 and "tool turning" in out
    run = PoseTrackResult.load(target)
    point, r0 = arm.placement(np.array(Q0))
    line = tk.Line(point, [0, 1, 0])
    omega = np.array([0.0, 0.0, 2.0])
    distances, angles = measured_errors(arm, line, lambda s: pin.exp3(s * omega) @ r0, run.q, (0.0, 0.1))
    assert distances.max() <= 1e-6 and angles.max() <= 1e-5
    turn = pin.log3(run.rotations[-1] @ run.rotations[0].T)
    assert np.allclose(turn, [0, 0, 0.2], atol=1e-5)


def test_a_pose_run_that_stops_short_exits_3_and_saves_its_angles(capsys, tmp_path):
    """2 m of a line the UR5's tool leaves at ~0.17 m: exit status 3, the stderr line says how far
    it got; the saved run holds its angle errors (one per pose, each within the limit)."""
    target = tmp_path / "run.npz"
    code, out, err = run_cli(
        capsys, "track", "ur5", *Q0_ARGS, "--path", "line direction=1,0,0 tool=constant", "--length", 2,
        "--out", target, "--quiet",
    )  # fmt: skip
    assert code == cli.SHORT == 3 and "stopped: unreachable" in out and "of the 2 m asked" in err
    run = PoseTrackResult.load(target)
    assert run.stop_reason == "unreachable" and 0.1 < run.arc_length < 2
    assert run.angle_errors.shape == (len(run.q),) and run.angle_errors.max() <= run.angle_limit == 1e-2


def test_a_fixed_step_over_the_limits_exits_1_and_is_not_saved(capsys, tmp_path):
    target = tmp_path / "run.npz"
    code, _, err = run_cli(
        capsys, "track", "ur5", *Q0_ARGS, "--path", "line direction=1,0,0 tool=constant", "--length", 0.1,
        "--step", 0.2, "--error-limit", "1e-6", "--out", target, "--quiet",
    )  # fmt: skip
    assert code == 1 and "not saved" in err and not target.exists()


def test_ratios_json_on_six_joints_equals_the_library(capsys, arm):
    """`tracker ratios --json` with a tool law prints pose_speed_ratios' numbers for the same pose
    path (built through the Python API), with its angle residuals and the law."""
    from tracker.pose import PosePath, TurningOrientation, pose_speed_ratios

    code, out, _ = run_cli(
        capsys, "ratios", "ur5", *Q0_ARGS, "--path", "line direction=0,1,0 tool=turning(0,0,2)", "--order", 3, "--json"
    )
    assert code == 0
    data = json.loads(out)
    point, r0 = arm.placement(np.array(Q0))
    want = pose_speed_ratios(arm, Q0, PosePath(tk.Line(point, [0, 1, 0]), TurningOrientation(r0, [0, 0, 2])), 3)
    assert data["leading"] == want.leading and data["tool"] == "turning"
    got = np.array([data["ratios"][name] for name in want.joint_names])
    assert np.allclose(got, want.ratios, atol=1e-12) and len(data["angle_residuals"]) == 3
    assert data["angle_residual"] < 1e-9


@pytest.mark.parametrize(
    "tool, words",
    [
        ("tool=sideways", "laws: constant, frenet, turning(ωx,ωy,ωz)"),
        ("tool=turning(1,2)", "3 numbers"),
        ("tool=turning(a,b,c)", "comma-separated numbers"),
    ],
)
def test_a_bad_tool_law_exits_2_naming_the_laws(capsys, tool, words):
    code, out, err = run_cli(capsys, "ratios", "ur5", *Q0_ARGS, "--path", f"line direction=1,0,0 {tool}")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert words in err and "laws: constant, frenet, turning(ωx,ωy,ωz)" in err


def test_frenet_tool_on_a_straight_line_says_why_and_what_to_use(capsys):
    code, _, err = run_cli(capsys, "ratios", "ur5", *Q0_ARGS, "--path", "line direction=1,0,0 tool=frenet")
    assert code == 2 and "needs a curved path" in err and "tool=constant" in err


def test_a_tool_law_with_three_joints_asks_for_six(capsys):
    three = ["--joints", "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]
    code, _, err = run_cli(capsys, "ratios", "ur5", *three, "--path", "line direction=1,0,0 tool=constant")
    assert code == 2 and "needs 6 joints" in err and "got 3" in err


def test_six_joints_without_a_tool_law_hold_the_start_orientation(capsys, tmp_path, arm):
    """--joints with six names and no tool=: the constant law, every pose within the angle limit
    of R(q0) (Pinocchio), and a point SPEC on ur5 without --joints names the tool laws."""
    six = ["--joints", *arm.joint_names]
    target = tmp_path / "run.npz"
    code, out, _ = run_cli(
        capsys, "track", "ur5", *six, *Q0_ARGS, "--path", "line direction=0,1,0", "--length", 0.05,
        "--angle-limit", "1e-4", "--out", target, "--quiet",
    )  # fmt: skip
    assert code == 0 and "tool constant" in out
    r0 = arm.placement(np.array(Q0))[1]
    run = PoseTrackResult.load(target)
    assert max(np.linalg.norm(pin.log3(r0.T @ arm.pinocchio_placement(q).rotation)) for q in run.q) <= 1e-4
    code, _, err = run_cli(capsys, "ratios", "ur5", *Q0_ARGS, "--path", "line direction=0,1,0")
    assert code == 2 and "tool=frenet" in err


def test_angle_limit_is_checked_before_any_work(capsys):
    code, _, err = run_cli(capsys, "track", "ur5", *Q0_ARGS, "--path", f"{HELIX} tool=frenet", "--angle-limit", "0")
    assert code == 2 and "--angle-limit must be a finite number > 0 [rad]" in err


def test_a_poses_file_is_tracked_as_given(capsys, tmp_path, arm):
    """`poses points=FILE.csv`: measured poses (here sampled from the README's seam at the UR5's
    start pose) tracked at order 2 within both limits of the path poses_from_csv builds."""
    from scipy.spatial.transform import Rotation

    from tracker.pose import FrenetOrientation, PosePath, poses_from_csv

    point, r0 = arm.placement(np.array(Q0))
    helix = tk.Helix.from_frenet(point, [-1, 0, 0], [0, 0.6, 0.8], 4.0, 2.0)
    seam = PosePath(helix, FrenetOrientation(frenet_frame(helix, 0.0).T @ r0))
    s = np.linspace(0.0, 0.2, 41)
    rows = [[*helix.position(v), *Rotation.from_matrix(seam.rotation(v)).as_quat()] for v in s]
    csv = tmp_path / "seam.csv"
    csv.write_text("x,y,z,qx,qy,qz,qw\n" + "\n".join(",".join(f"{x:.17g}" for x in row) for row in rows) + "\n")
    target = tmp_path / "run.npz"
    code, out, _ = run_cli(
        capsys, "track", "ur5", *Q0_ARGS, "--path", f"poses points={csv}", "--order", 2, "--error-limit", "1e-5",
        "--angle-limit", "1e-4", "--length", 0.15, "--out", target, "--quiet",
    )  # fmt: skip
    assert code == 0 and "the poses' quaternions" in out
    path = poses_from_csv(csv)
    run = PoseTrackResult.load(target)
    distances, angles = measured_errors(arm, path.path, path.rotation, run.q, (0.0, path.s_range[1]))
    assert distances.max() <= 1e-5 and angles.max() <= 1e-4 and run.arc_length == pytest.approx(0.15, abs=1e-5)


def test_inspect_lists_the_six_joint_chains_load_pose_chain_builds(capsys):
    """`tracker inspect` lists six-joint pose chains (ur5: one; panda: the 7 choices of 6 of its 7);
    each loads with load_pose_chain, tracks the frame listed, and has a full-rank 6×6 Jacobian."""
    for robot, count in (("ur5", 1), ("panda", 7)):
        code, out, _ = run_cli(capsys, "inspect", robot)
        assert code == 0
        rows = [line.split("  (frame ") for line in out.split("six-joint pose chains")[1].splitlines()[1:]]
        assert len(rows) == count
        for joints, frame in rows[:: max(1, count // 3)]:
            pchain = load_pose_chain(robot, joints=joints.split(), frame=None)
            assert pchain.frame_name == frame.rstrip(")")
            q = np.random.default_rng(2).uniform(-1, 1, 6)
            assert np.linalg.matrix_rank(pchain.jacobian(q)) == 6


def test_build_pose_refuses_what_is_not_a_law_by_a_named_error():
    """The library's words: InvalidOrientationLawError (an InvalidPathError) with the laws in
    ``valid``; build() refuses a tool law (a point's path), naming build_pose."""
    with pytest.raises(tk.InvalidOrientationLawError) as caught:
        spec.build_pose("line direction=1,0,0 tool=wobble", np.zeros(3), np.eye(3))
    assert caught.value.valid == list(spec.TOOL_LAWS) and caught.value.value == "wobble"
    with pytest.raises(tk.InvalidPathError, match="build_pose"):
        spec.build("line direction=1,0,0 tool=constant", np.zeros(3))


def test_tool_laws_in_text_and_json_are_the_same_law():
    """tool=turning(0, 0, 2) (spaces inside), tool=turning(0,0,2) and the JSON form give the same
    rotation at s = 0.3 m: Exp(0.3 ω) R0."""
    r0 = pin.exp3(np.array([0.1, -0.2, 0.3]))
    texts = [
        "line direction=1,0,0 tool=turning(0, 0, 2)",
        "line direction=1,0,0 tool=turning(0,0,2)",
        '{"kind": "line", "direction": [1, 0, 0], "tool": "turning(0,0,2)"}',
    ]
    for text in texts:
        pose_path = spec.build_pose(text, np.zeros(3), r0)
        assert np.allclose(pose_path.rotation(0.3), pin.exp3(np.array([0, 0, 0.6])) @ r0, atol=1e-14)


def test_a_point_run_is_not_read_as_a_pose_run(capsys, tmp_path):
    """A run of the 3R loaded as a PoseTrackResult is a RunFileError naming the arrays it lacks;
    `tracker view` with six joints and that --run says so in one line (exit 2)."""
    point_run = tmp_path / "point.npz"
    argv = ["--q0", "40", "10", "70", "--degrees", "--path", "line direction=0,0,1", "--length", 0.05]
    assert run_cli(capsys, "track", "spatial_3r", *argv, "--out", point_run, "--quiet")[0] == 0
    with pytest.raises(tk.RunFileError, match=r"lacks \['rotations', 'angle_errors', 'angle_limit'\]"):
        PoseTrackResult.load(point_run)
    code, _, err = run_cli(
        capsys, "view", "ur5", *Q0_ARGS, "--path", f"{HELIX} tool=frenet", "--run", point_run, "--no-robot",
        "--html", tmp_path / "page.html",
    )  # fmt: skip
    assert code == 2 and "lacks" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "robot, path, words",
    [
        (
            "spatial_3r",
            "line direction=1,0,0 tool=frenet",
            "is a pose path (a tool law, tool=...), tracked by 6 joints",
        ),
        ("ur5", "poses points=seam.csv tool=frenet", "from the file's quaternions"),
        ("ur5", "poses points=missing.csv", "poses file 'missing.csv' does not exist"),
    ],
)
def test_pose_specs_that_cannot_be_tracked_say_why(capsys, robot, path, words):
    """A tool law on a 3-joint robot, a tool law on measured poses, a missing poses file: exit 2,
    one line saying why (not the point loader's words about 3 joints)."""
    code, _, err = run_cli(capsys, "ratios", robot, "--path", path)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1
