"""The README (and the guide pages in docs/ it links to) runs as written: every python snippet
executes from an empty folder (not the checkout) and prints what the README says; every SPEC it
shows builds a path the bundled 3R can follow; the main command prints the paper's table."""

import contextlib
import io
import re
import shlex

import numpy as np
import pytest
from problems import PAPER_Q0, PAPER_RATIOS, ROOT

import tracker as tk
from tracker.cli import commands as cli
from tracker.cli import spec

README = (ROOT / "README.md").read_text()
# the README and the guide pages it links to, README first (its snippets keep their places)
GUIDE = "\n".join([README, *((ROOT / "docs" / page).read_text() for page in ("pose.md", "speed.md", "control.md"))])


def _blocks(text: str, lang: str) -> list[str]:
    """Fenced code blocks whose opening fence names ``lang`` ("" for a bare fence)."""
    blocks, current, opened = [], None, None
    for line in text.splitlines():
        if line.startswith("```"):
            if current is None:
                current, opened = [], line[3:].strip()
            else:
                if opened == lang:
                    blocks.append("\n".join(current))
                current = None
        elif current is not None:
            current.append(line)
    return blocks


def _run(code: str, namespace: dict | None = None) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {} if namespace is None else namespace)
    return out.getvalue()


SNIPPETS = _blocks(GUIDE, "python")


def test_readme_has_the_snippets_this_test_knows():
    assert len(SNIPPETS) == 5


def test_controller_snippet_prints_what_its_comment_says(monkeypatch, tmp_path):
    """The controller fed a speed law far beyond the 3R's 2 rad/s: it lags, says so, and the lag it
    prints is the one the README's comment shows."""
    monkeypatch.chdir(tmp_path)
    code = next(s for s in SNIPPETS if "Controller(" in s)
    printed = _run(code).strip()
    expected = code.strip().splitlines()[-1].split("# ")[-1].strip()
    assert printed == expected
    assert printed.startswith("lagging") and float(printed.split()[1]) > 0.1


def test_example_prints_its_expected_output(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert _run(SNIPPETS[0]).strip() == _blocks(README, "")[0].strip()


def test_whole_paths_and_timing_snippet(monkeypatch, tmp_path):
    """It tracks within the error limit, saves the run where it says, and times it: q, q̇, q̈ of
    shape (times, joints), every timed P within the limit of the path (global closest points), with
    the trimmed stretch the README states (to 0.507 m, said by a TrajectoryTrimmedWarning)."""
    monkeypatch.chdir(tmp_path)
    names: dict = {}
    with pytest.warns(tk.TrajectoryTrimmedWarning, match=r"regular only up to s = 0\.507"):
        lines = _run(SNIPPETS[1], names).strip().splitlines()
    chain, path, traj = names["chain"], names["path"], names["traj"]
    assert max(path.closest(p).distance for p in chain.kinematics.positions(traj.q)) <= 1e-3
    assert "to 0.507 m" in README and abs(names["trajectory"].length - 0.507) < 5e-4
    summary, shapes = lines[0], lines[-1]
    error = float(re.search(r"max error ([0-9.e+-]+) m", summary).group(1))
    assert error < 1e-3 and "arc length" in summary and "stopped" in summary
    assert shapes == "(101, 3) (101, 3) (101, 3)"
    steps = int(re.match(r"(\d+) steps", summary).group(1))
    assert tk.TrackResult.load(tmp_path / "run.npz").n_steps == steps > 3  # the run it printed, saved
    if "unreachable" in summary:  # the README explains this stop: check its number
        arc = float(re.search(r"arc length ([0-9.]+) m", summary).group(1))
        assert "about 0.53 m" in README and abs(arc - 0.53) < 0.01


def test_pose_snippet_prints_what_its_comment_says_and_keeps_both_limits(monkeypatch, tmp_path):
    """The six-joint example tracks the seam to its end; what it prints is its comment, and its
    poses are within both limits by Pinocchio's placement (closest points by the helix's search)."""
    import pinocchio as pin

    monkeypatch.chdir(tmp_path)
    code = next(s for s in SNIPPETS if "track_pose" in s)
    names: dict = {}
    printed = _run(code, names).strip()
    assert printed == code.strip().splitlines()[-1].split("# ")[-1].strip() == "end of path True True"
    arm, seam, run = names["arm"], names["seam"], names["run"]
    for q in run.q:
        placement = arm.pinocchio_placement(q)
        near = seam.closest(placement.translation)
        assert near.distance <= 1e-6
        assert np.linalg.norm(pin.log3(seam.rotation(near.s).T @ placement.rotation)) <= 1e-5


def test_workspace_snippet(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    out = _run(SNIPPETS[2]).strip()
    total, good = map(int, re.match(r"(\d+) poses; well conditioned: (\d+)$", out).groups())
    assert total == 13**3 and 0 < good < total


def test_pose_command_prints_what_the_readme_shows_and_saves_the_run(monkeypatch, tmp_path, capsys):
    """The README's six-joint command, run as written from an empty folder: exit 0, the lines the
    README shows after it (numbers to 2 significant digits), and the saved run within both limits."""
    from tracker.pose import PoseTrackResult

    monkeypatch.chdir(tmp_path)
    found = re.search(r"^    (tracker track ur5 .*tool=frenet.*)$", README, flags=re.M)
    argv = shlex.split(found.group(1))[1:]
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out.strip()
    shown = next(b for b in _blocks(README[found.end() :], "") if b.strip()).strip()

    def rounded(text):
        return re.sub(r"\d+\.\d+e[-+]\d+", lambda m: f"{float(m.group()):.2g}", text)

    assert rounded(printed) == rounded(shown) and "end of path" in shown
    run = PoseTrackResult.load(tmp_path / argv[argv.index("--out") + 1])
    assert run.max_error <= 1e-6 and run.max_angle_error <= 1e-5 and run.arc_length == pytest.approx(0.3, abs=1e-6)


def test_readme_says_how_many_triads_the_viewer_draws():
    from tracker.viewer import view

    assert f"at most {view.TRIAD_MARKS} each" in README


SPECS = [shlex.split(m)[0] for m in re.findall(r"`(\"[a-z]+ [^`]*\"|'\{[^`]*\}')`", GUIDE)]
POSE_Q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])  # the README's UR5 start


def test_readme_lists_its_specs():
    assert {spec.parse(s)["kind"] for s in SPECS} == {"helix", "frenet", "line", "parametric"}


@pytest.mark.parametrize("text", SPECS)
def test_every_spec_in_the_readme_is_placed_through_p_and_solves(text):
    """Each SPEC builds a path through P at the paper's pose (distance < 1e-9 m) and order-3
    speed ratios solve there with a tiny residual; a pose SPEC (tool=) the same on the README's
    UR5 start, its orientation through the frame's there, both residuals tiny."""
    if "tool=" in text:
        from tracker.pose import load_pose_chain, pose_speed_ratios, so3

        arm = load_pose_chain("ur5")
        point, rotation = arm.placement(POSE_Q0)
        pose_path = spec.build_pose(text, point, rotation)
        near = pose_path.closest(point)
        assert near.distance < 1e-9 and so3.angle_between(pose_path.rotation(near.s), rotation) < 1e-12
        result = pose_speed_ratios(arm, POSE_Q0, pose_path, 3)
        assert result.residual < 1e-9 and result.angle_residual < 1e-9
        return
    chain = tk.load_chain("spatial_3r")
    point = chain.position(PAPER_Q0)
    path = spec.build(text, point)
    assert path.closest(point).distance < 1e-9
    assert tk.speed_ratios(chain, PAPER_Q0, path, 3).residual < 1e-9


def test_demo_prints_the_papers_values_beside_ours(capsys):
    """`tracker demo`: for orders 1-3 the tracker column equals the paper column, to 4 decimals."""
    assert cli.main(["demo"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if re.match(r"^[1-6]\s", line)]
    assert [r[0] for r in rows] == ["1", "2", "3", "4", "5", "6"]
    for row in rows[:3]:
        i = int(row[0])
        assert float(row[1]) == float(row[2]) == PAPER_RATIOS["joint3"][i - 1]
        assert float(row[3]) == float(row[4]) == PAPER_RATIOS["joint1"][i - 1]
