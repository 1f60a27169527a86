"""Every example script runs on the bundled URDF (short settings) and prints what it promises."""

import subprocess
import sys

import pytest
from problems import ROOT, SPATIAL_3R


def run(script, *args, cwd=None):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.mark.slow
def test_speed_ratios_script():
    out = run("speed_ratios.py", SPATIAL_3R, "--order", 3, "--leading", "joint2")
    assert "-1.4905" in out and "0.5272" in out


@pytest.mark.slow
def test_track_helix_script(tmp_path):
    out = run("track_helix.py", SPATIAL_3R, "--order", 2, "--step", 0.02, "--turns", 0.25, "--out", tmp_path / "r.npz")
    assert "end of path" in out and "at 0.5 m/s" in out and (tmp_path / "r.npz").exists()


@pytest.mark.slow
def test_view_in_meshcat_script(tmp_path):
    out = run("view_in_meshcat.py", SPATIAL_3R, "--order", 2, "--html", tmp_path / "s.html")
    assert (tmp_path / "s.html").stat().st_size > 10_000 and "wrote" in out


@pytest.mark.slow
def test_reproduce_paper_script(tmp_path):
    out = run("reproduce_paper.py", "--out", tmp_path, "--step-degrees", 0.05)
    assert "-0.5945" in out and (tmp_path / "fig3_tracking_error.png").exists()
