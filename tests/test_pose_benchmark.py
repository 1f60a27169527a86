"""The pose benchmark script: its measurement finds a breach where there is one, and its quick run,
started from another folder, prints every row with no deviation over the limits."""

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest
from problems import ROOT

spec = importlib.util.spec_from_file_location("pose_benchmark", ROOT / "scripts" / "pose_benchmark.py")
pose_benchmark = importlib.util.module_from_spec(spec)
spec.loader.exec_module(pose_benchmark)


def test_the_measurement_sees_between_the_poses():
    """Joint-linear motion between two poses of a run on the helix, each on the path, leaves the path
    between them: the dense measurement reports it (a measurement at the poses alone would not), and
    the closed-form desired rotations are the pose path's own."""
    ((_, pchain, q0, paths),) = pose_benchmark.problems(["ur5"])
    pose_path, length = paths["helix"]
    run = pose_benchmark.track_pose(pchain, q0, pose_path, 8, error_limit=1e-6, angle_limit=1e-5, length=length)
    for s in np.linspace(0.0, length, 5):
        assert np.abs(pose_benchmark.desired_rotation(pose_path, s) - pose_path.rotation(s)).max() < 1e-12
    configs = np.array([pchain.chain.to_pinocchio(q) for q in run.q])
    ends = pose_benchmark.Deviation(pchain, pose_path, 0.0)
    for c in configs:
        ends.add(c)
    assert ends.distance <= 1e-6 and ends.angle <= 1e-5
    between = pose_benchmark.joint_linear_deviation(pchain, pose_path, 0.0, configs)
    assert between.distance > 1e-5 and between.count > 10 * len(configs)
    along = pose_benchmark.series_deviation(pchain, pose_path, run)
    assert along.distance <= 1e-6 and along.angle <= 1e-5 and along.count > 10 * len(configs)


@pytest.mark.slow
def test_quick_pose_benchmark_prints_every_row_within_the_limits(tmp_path):
    """``pose_benchmark.py --quick`` run from another folder: a row per robot, path and method (ur5;
    helix and line; tracker, pink, cartesian) with every column; every row within both limits and
    through the whole path (the times are the benchmark's to report, not a test's to assert)."""
    out = tmp_path / "rows.json"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "pose_benchmark.py"), "--quick", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    header = lines[1].split()
    assert header[:3] == ["robot", "path", "method"] and header[-1] == "trk"
    body = [line.split() for line in lines[2:]]
    assert [(r[0], r[1], r[2]) for r in body] == [
        ("ur5", path, method) for path in ("helix", "line") for method in ("tracker", "pink", "cartesian")
    ]
    assert all(len(r) == len(pose_benchmark.COLUMNS) for r in body)
    data = json.loads(out.read_text())
    limits = data["limits"]
    assert limits == [1e-6, 1e-5]
    for row in data["rows"]:
        assert row["distance"] <= limits[0] and row["angle"] <= limits[1], row
        assert row["done"] == pytest.approx(1.0, abs=1e-6) and row["within"]
