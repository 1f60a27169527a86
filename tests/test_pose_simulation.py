"""The pose controller in MuJoCo on the full UR5 (all six joints driven), beside pink's FrameTask
with an orientation cost: the simulated tool within stated bounds of the pose path in position and
angle, no command over the URDF's limits, and tracker's noisy errors below pink's in the same loop;
the script's table."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pink")

import tracker as tk
from tracker.control.controller import RampedSpeed
from tracker.control.simulation import Simulation, inertia_scaled_gains
from tracker.pose import FrenetOrientation, PoseController, PosePath, load_pose_chain
from tracker.pose.simulation import CommandRecorder, PinkPosePolicy, pose_errors

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([0.3, -1.0, 1.2, -0.5, 1.0, 0.4])


@pytest.fixture(scope="module")
def setup():
    arm = load_pose_chain("ur5")
    point, rotation = arm.placement(Q0)
    helix = tk.Helix.from_frenet(point, -rotation[:, 1], rotation[:, 2], curvature=4.0, torsion=2.0)
    frame = FrenetOrientation().frame_series(helix, 0.0, 0)[..., 0]
    seam = PosePath(helix, FrenetOrientation(frame.T @ rotation))
    sim = Simulation(arm.chain, 1e-3, *inertia_scaled_gains(arm.chain, Q0, 20.0, 1.0))
    return arm, seam, sim


def run(setup, policy, noise, velocity):
    arm, seam, sim = setup
    recorder = CommandRecorder(policy)
    result = sim.run(Q0, seam.path, recorder, 1.2, noise=noise, seed=7, velocity=velocity)
    assert result.message == ""
    return pose_errors(arm, seam, result, recorder)


def test_the_pose_controller_keeps_the_simulated_tool_on_the_path(setup):
    """1.2 s on the helix (ramp to 0.1 m/s in 1 s), no noise: MuJoCo's tool body within 1e-7 m of
    the helix and the simulated tool within 1e-6 rad of the desired orientation at its closest
    point; Pinocchio's P of MuJoCo's joints is MuJoCo's body (1e-8 m); no command breaches the
    URDF's position or velocity limits or the step v_max dt."""
    arm, seam, _ = setup
    errors = run(setup, PoseController(arm, seam, 3, 1e-4, 1e-3, RampedSpeed(0.1, 1.0)), 0.0, True)
    assert errors.max_error <= 1e-7 and errors.max_angle_error <= 1e-6
    assert errors.fk_gap <= 1e-8
    assert errors.total_breaches == 0, errors.breaches


def test_with_sensor_noise_tracker_is_closer_than_pink_in_the_same_loop(setup):
    """σ = 1e-4 rad of joint noise, the same seed and loop: tracker's largest position and angle
    errors are below a third of pink's FrameTask (position and orientation cost 1); neither
    breaches a limit."""
    arm, seam, _ = setup
    law = RampedSpeed(0.1, 1.0)
    ours = run(setup, PoseController(arm, seam, 3, 1e-4, 1e-3, law), 1e-4, True)
    pink = run(setup, PinkPosePolicy(arm, seam, law), 1e-4, False)
    assert ours.max_error <= pink.max_error / 3 and ours.max_angle_error <= pink.max_angle_error / 3
    assert ours.total_breaches == 0 and pink.total_breaches == 0


@pytest.mark.slow
def test_simulate_script_prints_the_pose_table_for_both_peers(tmp_path):
    """scripts/simulate.py --pose-only --quick, from another folder: one row per peer with six
    numbers, the tracker row without a breach, and both wirings stated."""
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "simulate.py"), "--pose-only", "--quick"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, env={**os.environ, "MPLBACKEND": "Agg"},
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    rows = {line.split()[3]: line.split() for line in out.stdout.splitlines() if line.startswith("ur5 pose helix")}
    assert set(rows) == {"tracker", "pink"}
    for peer, row in rows.items():
        numbers = [float(x) for x in row[4:]]
        assert len(numbers) == 8 and all(np.isfinite(numbers)), (peer, row)
    assert int(rows["tracker"][-1]) == 0
    assert "pink FrameTask(position_cost=1, orientation_cost=1" in out.stdout
    assert "tracker PoseController(order 3)" in out.stdout
