"""The viewer draws the tool's frame of a pose path as triads: x, y, z segments along the frame's
axes, as many as TRIAD_MARKS at most along the desired path and along the run, each the frame it
stands for (the path's orientation at its s; the run's pose by Pinocchio), all of one size set by
the framed view."""

import numpy as np
import pinocchio as pin
import pytest

import tracker as tk
from tracker.cli import commands as cli
from tracker.pose import PoseTrackResult, load_pose_chain
from tracker.viewer import camera, view

Q0 = [0.3, -1.0, 1.2, -0.5, 1.0, 0.4]
SPEC = "helix tangent=-1,0,0 normal=0,0.6,0.8 curvature=4 torsion=2 tool=frenet"
COMMON = ["ur5", "--q0", *map(str, Q0), "--path", SPEC, "--order", "3"]


def test_triad_segments_run_along_the_frames_axes():
    """Segment pair i of axis k goes from p_i to p_i + L R_i e_k (random frames)."""
    rng = np.random.default_rng(3)
    points = rng.normal(size=(5, 3))
    rotations = np.array([pin.exp3(rng.normal(size=3)) for _ in points])
    for k, ends in enumerate(view.triad_segments(points, rotations, 0.07)):
        assert ends.shape == (10, 3) and np.allclose(ends[0::2], points)
        assert np.allclose((ends[1::2] - ends[0::2]) / 0.07, rotations[:, :, k], atol=1e-15)


def test_marked_is_bounded_and_keeps_both_ends():
    for count in (1, 5, 12, 13, 1000):
        idx = view.marked(count, view.TRIAD_MARKS)
        assert len(idx) == min(count, view.TRIAD_MARKS) and idx[0] == 0 and idx[-1] == count - 1


@pytest.fixture
def captured(monkeypatch):
    """The scene `tracker view` builds (view.replay's return value)."""
    scenes = []
    replay = view.replay

    def keep(*args, **kwargs):
        scenes.append(replay(*args, **kwargs))
        return scenes[-1]

    monkeypatch.setattr(view, "replay", keep)
    return scenes


def test_view_of_a_pose_run_draws_the_tool_frames(capsys, tmp_path, captured):
    """`tracker view ur5 --run RUN` of a saved pose run of many poses: at most TRIAD_MARKS triads
    each along the desired path and the run; a desired triad sits on the helix with the rotation
    [T N B](s) [T N B](0)ᵀ R(q0) of its s (closed-form Frenet frame); a tracked triad is the pose
    Pinocchio gives at its q; every axis is TRIAD view heights long, and the legend names them."""
    run_file, page = tmp_path / "run.npz", tmp_path / "scene.html"
    code = cli.main(["track", *COMMON, "--step", "0.01", "--length", "0.3", "--out", str(run_file), "--quiet"])
    assert code == 0
    run = PoseTrackResult.load(run_file)
    assert len(run.q) > 2 * view.TRIAD_MARKS  # enough poses for the bound to matter
    code = cli.main(["view", *COMMON, "--run", str(run_file), "--no-robot", "--html", str(page), "--quiet"])
    capsys.readouterr()
    assert code == 0 and page.stat().st_size > 10_000
    scene = captured[-1]
    arm = load_pose_chain("ur5")
    point, r0 = arm.placement(np.array(Q0))
    helix = tk.Helix.from_frenet(point, [-1, 0, 0], [0, 0.6, 0.8], 4.0, 2.0)

    def frame(s):
        t, n, _ = helix.frenet(s)
        return np.column_stack([t, n, np.cross(t, n)])

    points, rotations = scene.triads["tool_desired"]
    assert len(points) == view.TRIAD_MARKS
    for p, r in zip(points, rotations, strict=True):
        near = helix.closest(p)
        assert near.distance < 1e-12
        assert np.linalg.norm(pin.log3((frame(near.s) @ frame(0.0).T @ r0).T @ r)) < 1e-9

    points, rotations = scene.triads["tool_tracked"]
    assert len(points) == view.TRIAD_MARKS
    placements = [arm.pinocchio_placement(q) for q in run.q[view.marked(len(run.q), view.TRIAD_MARKS)]]
    assert np.allclose(points, [m.translation for m in placements], atol=1e-12)
    assert np.allclose(rotations, [m.rotation for m in placements], atol=1e-12)

    height = 2 * np.linalg.norm(scene.eye) * np.tan(np.radians(camera.CAMERA_FOV) / 2)
    for name in ("tool_desired", "tool_tracked"):
        for axis in "xyz":
            ends = scene.drawn[f"{name}_{axis}"]
            assert np.allclose(np.linalg.norm(ends[1::2] - ends[0::2], axis=1), view.TRIAD * height)
    legend = dict(scene.legend)
    assert [legend[f"tracked tool {a}"] for a in "xyz"] == [0xFF0000, 0x00B400, 0x0000FF]
    assert all(f"desired tool {a}" in legend for a in "xyz")


def test_a_point_run_draws_no_tool_frames(capsys, tmp_path, captured):
    """The 3R's view (a point's path, no orientation): no triads, no tool in the legend."""
    page = tmp_path / "scene.html"
    argv = ["view", "spatial_3r", "--q0", "40", "10", "70", "--degrees", "--path", cli.PAPER_PATH_SPEC]
    code = cli.main([*argv, "--order", "2", "--length", "0.1", "--no-robot", "--html", str(page), "--quiet"])
    capsys.readouterr()
    assert code == 0 and captured[-1].triads == {}
    assert not any("tool" in label for label, _ in captured[-1].legend)
