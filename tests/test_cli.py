"""The command line: every subcommand on the bundled 3R (short settings), and bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest
from problems import PAPER_Q0, ROOT, SPATIAL_3R, paper_chain, paper_helix

import tracker as tk
from tracker.cli import commands as cli

PAPER = ["--q0", "40", "10", "70", "--degrees", "--path", cli.PAPER_PATH_SPEC, "--leading", "joint2"]


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_ratios_json_equals_the_library(capsys):
    """`tracker ratios ... --json` on the bundled 3R equals speed_ratios, all orders 1-6."""
    code, out, _ = run_cli(capsys, "ratios", SPATIAL_3R, *PAPER, "--order", 6, "--json")
    assert code == 0
    data = json.loads(out)
    chain = paper_chain()
    lib = tk.speed_ratios(chain, PAPER_Q0, paper_helix(chain), 6, leading="joint2")
    assert data["joint_names"] == lib.joint_names and data["leading"] == "joint2"
    for name, row in zip(lib.joint_names, lib.ratios, strict=False):
        np.testing.assert_allclose(data["ratios"][name], row, atol=1e-12)
    np.testing.assert_allclose(data["arc_length_rates"], lib.arc_length_rates, atol=1e-12)


def test_ratios_table(capsys):
    code, out, _ = run_cli(capsys, "ratios", SPATIAL_3R, *PAPER, "--order", 3)
    assert code == 0 and "-1.4905" in out and "0.5272" in out and "(lead)" in out


def test_ratios_says_which_joint_leads_and_why(capsys):
    """Without --leading the 3R leads with joint3 on the paper's example, whose table uses joint2:
    the output says which joint leads, why, and how to get the paper's; --leading is named as
    the reason when given; --json carries the reason too."""
    spec = ["--q0", 40, 10, 70, "--degrees", "--path", cli.PAPER_PATH_SPEC, "--order", 3]
    code, out, _ = run_cli(capsys, "ratios", "spatial_3r", *spec)
    first = out.splitlines()[0]
    assert code == 0 and first.startswith("lead: joint3 (the default: the joint that moves fastest")
    assert "the paper's table and `tracker demo` use joint2: --leading joint2" in first
    code, out, _ = run_cli(capsys, "ratios", "spatial_3r", *spec, "--leading", "joint2")
    assert code == 0 and out.splitlines()[0] == "lead: joint2 (--leading)"
    code, out, _ = run_cli(capsys, "ratios", "spatial_3r", *spec, "--json")
    assert code == 0 and json.loads(out)["leading_reason"].startswith("the default")


def test_ratios_with_a_frenet_spec_in_json(capsys):
    spec = json.dumps(
        {"kind": "frenet", "tangent": [0, 1, 1], "normal": [-1, 0, 0], "curvature": [0.5], "torsion": [0.5]}
    )
    code, out, _ = run_cli(
        capsys, "ratios", SPATIAL_3R, "--q0", 40, 10, 70, "--degrees", "--path", spec, "--leading", "joint2", "--json"
    )
    assert code == 0 and json.loads(out)["ratios"]["joint3"][2] == pytest.approx(0.3481, abs=5e-5)


@pytest.mark.lowest
def test_inspect_lists_joints_and_chains(capsys):
    code, out, _ = run_cli(capsys, "inspect", SPATIAL_3R)
    assert code == 0 and "tip_joint" in out and "fixed" in out and "joint1, joint2, joint3 -> tip" in out


def test_inspect_by_bundled_name_from_any_folder(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = run_cli(capsys, "inspect", "spatial_3r")
    assert code == 0 and "joint1, joint2, joint3 -> tip" in out


def test_inspect_chains_are_the_ones_load_chain_builds(capsys):
    """Every chain `tracker inspect tiago --all` lists loads with load_chain, tracks the frame
    inspect names by default, and has a full-rank Jacobian; the listing fits long joint names in
    aligned columns, and without --all it is cut with a pointer to --all."""
    code, out, _ = run_cli(capsys, "inspect", "tiago", "--all")
    assert code == 0
    rows = [line.strip() for line in out.split("regional chains")[1].splitlines()[1:] if " -> " in line]
    assert len(rows) > 40
    assert (
        len(
            {
                line.index(" -> ")
                for line in out.splitlines()
                if line.startswith("  ") and " -> " in line and "," in line
            }
        )
        == 1
    )  # one column for the frames
    for row in rows[:: max(1, len(rows) // 8)]:
        joints, frame = row.split(" -> ")
        chain = tk.load_chain("tiago", joints=[j.strip() for j in joints.split(",")])
        assert chain.frame_name == frame.strip()
        q = np.random.default_rng(1).uniform(-1, 1, 3)
        assert np.linalg.matrix_rank(chain.jacobian(q)) == 3
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("joint "))
    joint_rows = lines[start + 1 : lines.index("", start)]
    column = lines[start].index("type")
    assert all(row[column - 2 : column] == "  " and row[column] != " " for row in joint_rows)  # no name overflows
    code, out, _ = run_cli(capsys, "inspect", "tiago")
    assert code == 0 and "--all lists them" in out


def test_inspect_so100_whose_joint_is_named_like_a_link(capsys):
    """so100 (joint ``gripper`` carried by link ``gripper``): inspect lists its chains, each
    loads, and `ratios --frame jaw` solves."""
    code, out, _ = run_cli(capsys, "inspect", "so100")
    assert code == 0
    rows = [line.strip() for line in out.split("regional chains")[1].splitlines()[1:] if " -> " in line]
    assert rows
    for row in rows[:3]:
        joints, frame = row.split(" -> ")
        assert tk.load_chain("so100", joints=[j.strip() for j in joints.split(",")]).frame_name == frame.strip()
    argv = ["ratios", "so100", "--joints", "shoulder_lift", "elbow_flex", "wrist_flex", "--frame", "jaw"]
    code, out, _ = run_cli(capsys, *argv, "--q0", 0.3, -0.5, 0.4, "--path", "line direction=1,0,0")
    assert code == 0 and "elbow_flex" in out


def test_default_frame_is_the_end_of_the_chain():
    """The default tracked frame is the chain's end, not a visual, finger or sensor frame."""
    assert (
        tk.load_chain("ur10", joints=["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]).frame_name == "tool0"
    )
    assert (
        tk.load_chain("panda", joints=["panda_joint1", "panda_joint2", "panda_joint4"]).frame_name == "panda_hand_tcp"
    )
    assert tk.load_chain("solo12", joints=["FL_HAA", "FL_HFE", "FL_KFE"]).frame_name == "FL_FOOT"
    kinova = tk.load_chain("kinova", joints=["j2s6s200_joint_1", "j2s6s200_joint_2", "j2s6s200_joint_3"])
    assert "finger" not in kinova.frame_name


def test_default_frame_prefers_the_tool_to_sensors_on_the_hand(capsys):
    """baxter: inspect proposed left_hand_range_link (a range sensor on the hand) and left_w0_fixed
    (a visual's frame on the elbow); every listed chain now tracks the gripper frame, and so does
    load_chain. "ee" is a tool word as a word (ee_link), not inside another (knee)."""
    from tracker.kinematics.loading import TOOL_WORDS, _has_word

    code, out, _ = run_cli(capsys, "inspect", "baxter", "--all")
    rows = out.split("regional chains")[1].splitlines()[1:]
    frames = {line.split(" -> ")[1].strip() for line in rows if " -> " in line}
    assert code == 0 and frames == {"left_gripper", "right_gripper"}
    assert tk.load_chain("baxter", joints=["left_s0", "left_s1", "left_e0"]).frame_name == "left_gripper"
    assert [_has_word(n, TOOL_WORDS) for n in ("ee_link", "tool0", "LF_KNEE", "wheel", "panda_hand_tcp")] == [
        True,
        True,
        False,
        False,
        True,
    ]


def test_unknown_robot_names_the_closest_matches():
    with pytest.raises(tk.ChainLoadError) as e:
        tk.load_chain("tiagoo")
    assert "'tiago'" in str(e.value) and e.value.value == "tiagoo" and "spatial_3r" in e.value.valid
    with pytest.raises(tk.ChainLoadError) as e:
        tk.load_chain("zzqqxx")
    assert all(name in str(e.value) for name in ("spatial_3r", "ur5", "tiago", "xarm7"))


def test_track_saves_a_run(capsys, tmp_path):
    target = tmp_path / "run.npz"
    code, out, _ = run_cli(
        capsys, "track", SPATIAL_3R, *PAPER, "--order", 3, "--step", 0.02, "--length", 0.3, "--out", target, "--quiet"
    )
    assert code == 0 and "end of path" in out
    run = tk.TrackResult.load(target)
    assert run.arc_length == pytest.approx(0.3, abs=1e-9) and run.max_error < 1e-3


SHORT_LINE = ["--q0", "40", "10", "70", "--degrees", "--path", "line direction=1,0,0", "--quiet"]


def test_track_streams_a_run_to_a_folder(capsys, tmp_path):
    """--stream FOLDER: the poses and steps are in .npy files there, the same as the saved run's
    (the run saved from the streamed arrays), every pose within the limit; a folder that is a file
    is refused before the run, in one line, exit status 2; six joints are refused in words."""
    folder, target = tmp_path / "steps", tmp_path / "run.npz"
    argv = ("track", SPATIAL_3R, *PAPER, "--order", 3, "--length", 0.5, "--error-limit", 1e-5, "--quiet")
    code, out, _ = run_cli(capsys, *argv, "--stream", folder, "--out", target)
    assert code == 0 and "end of path" in out
    run = tk.TrackResult.load(target)
    q, errors = np.load(folder / "q.npy"), np.load(folder / "errors.npy")
    assert len(q) == len(run.q) > 5 and np.array_equal(q, run.q) and np.array_equal(errors, run.errors)
    assert np.load(folder / "ratios.npy").shape == (len(q) - 1, 3, 3) and errors.max() <= 1e-5
    (tmp_path / "a_file").write_text("")
    code, _, err = run_cli(capsys, *argv, "--stream", tmp_path / "a_file")
    assert code == 2 and "--stream folder" in err and "not a folder" in err and len(err.strip().splitlines()) == 1
    pose = ("track", "ur5", "--path", "line direction=1,0,0 tool=constant", "--length", 0.01, "--quiet")
    code, _, err = run_cli(capsys, *pose, "--stream", folder)
    assert code == 2 and "--stream" in err and "six-joint" in err


def test_a_run_that_stops_short_exits_3_and_is_saved(capsys, tmp_path):
    """2 m asked of a line the 3R leaves at 0.74 m (unreachable): exit status 3, one stderr line
    with the length covered and asked; the run, which kept its limit, is saved. The same run
    asked for 0.3 m exits 0."""
    target = tmp_path / "run.npz"
    code, out, err = run_cli(capsys, "track", "spatial_3r", *SHORT_LINE, "--length", 2, "--out", target)
    assert code == cli.SHORT == 3 and "stopped: unreachable" in out
    assert "stopped short: covered 0.74" in err and "of the 2 m asked" in err and len(err.strip().splitlines()) == 1
    assert tk.TrackResult.load(target).stop_reason == "unreachable"
    code, _, err = run_cli(capsys, "track", "spatial_3r", *SHORT_LINE, "--length", 0.3)
    assert code == 0 and "stopped short" not in err


def test_view_of_a_run_that_stops_short_writes_the_page_and_exits_3(capsys, tmp_path):
    target = tmp_path / "scene.html"
    code, _, err = run_cli(capsys, "view", "spatial_3r", *SHORT_LINE, "--length", 2, "--no-robot", "--html", target)
    assert code == 3 and target.stat().st_size > 1000 and "stopped short" in err


def test_help_documents_the_exit_statuses(capsys):
    """`tracker --help`, `tracker track --help` and `tracker view --help` list the exit statuses."""
    for argv in ([], ["track"], ["view"]):
        code, out, _ = run_cli(capsys, *argv, "--help")
        assert code == 0 and "exit status:" in out and "3    the run stopped short" in out, argv


@pytest.mark.lowest
def test_view_writes_a_page(capsys, tmp_path):
    target = tmp_path / "scene.html"
    code, _out, _ = run_cli(
        capsys, "view", SPATIAL_3R, *PAPER, "--order", 2, "--length", 0.2, "--step", 0.02, "--html", target, "--quiet"
    )
    assert code == 0 and target.stat().st_size > 10_000 and "<html" in target.read_text()[:2000].lower()


@pytest.mark.lowest
def test_reproduce_writes_figures_whose_error_falls_with_the_order(capsys, tmp_path):
    """`tracker reproduce`: the PNGs exist, and by the data saved beside them the error near s = 0
    (|s| < 0.05 m) is smaller for each higher order."""
    code, out, _ = run_cli(capsys, "reproduce", "--out", tmp_path, "--step-degrees", 0.01)
    assert code == 0 and "-1.4905" in out
    for name in ("fig2_generated_paths.png", "fig3_tracking_error.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = np.load(tmp_path / "fig3_tracking_error.npz")
    near = [data[f"error_{p}"][np.abs(data[f"s_{p}"]) < 0.05].max() for p in (1, 2, 3)]
    assert near[0] > near[1] > near[2] > 0


@pytest.mark.lowest
def test_demo(capsys):
    code, out, _ = run_cli(capsys, "demo", "--order", 3)
    assert code == 0 and out.count("end of path") == 3


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv, words",
    [
        (["ratios", "ur55", "--path", "line direction=0,0,1"], "neither a URDF file"),
        (["ratios", "missing.urdf", "--path", "line direction=0,0,1"], "not found"),
        (["ratios", str(SPATIAL_3R), "--path", "blob x=1"], "unknown path kind"),
        (["ratios", str(SPATIAL_3R), "--path", "helix tangent=0,1,1"], "needs keys"),
        (
            ["ratios", str(SPATIAL_3R), "--path", "helix tangent=0,1,1 normal=0,1,0 curvature=1 torsion=0"],
            "perpendicular",
        ),
        (["ratios", str(SPATIAL_3R), "--q0", "1", "2", "--path", "line direction=0,0,1"], "3 entries"),
        (["ratios", str(SPATIAL_3R), "--q0", "a", "--path", "line direction=0,0,1"], "invalid float"),
        (["ratios", str(SPATIAL_3R), "--order", "0", "--path", "line direction=0,0,1"], ">= 1"),
        (["track", str(SPATIAL_3R), "--step", "-1", "--path", "line direction=0,0,1 length=1"], "step"),
    ],
)
def test_bad_input_prints_one_line_and_exits_non_zero(argv, words):
    """Run as a user would (a subprocess): exit code 2, one line on stderr, no traceback."""
    proc = subprocess.run([sys.executable, "-m", "tracker.cli", *argv], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.slow
def test_first_run_says_that_numba_compiles(tmp_path):
    """With an empty numba cache `tracker demo` says on stderr that it compiles the kernels (a
    first line, then reminders with the time waited); once they are cached it says nothing."""
    import os

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    command = [sys.executable, "-m", "tracker.cli", "demo", "--order", "1"]
    first = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    second = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert first.returncode == second.returncode == 0, first.stderr
    notice = [line for line in first.stderr.splitlines() if "compiling" in line]
    assert notice and "compiling numba kernels" in notice[0] and all("still compiling" in n for n in notice[1:])
    assert "compiling" not in second.stderr
