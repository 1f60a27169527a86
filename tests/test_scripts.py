"""Every example script runs on the bundled URDF (short settings) and prints what it promises, from
a folder that is not the checkout, with the robot given by name (or not at all: spatial_3r)."""

import subprocess
import sys

import pytest
from problems import ROOT


def run(script, *args, cwd):
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.mark.slow
def test_speed_ratios_script(tmp_path):
    out = run("speed_ratios.py", "spatial_3r", "--order", 3, "--leading", "joint2", cwd=tmp_path)
    assert "-1.4905" in out and "0.5272" in out


@pytest.mark.slow
def test_track_helix_script(tmp_path):
    args = ["--order", 2, "--step", 0.02, "--turns", 0.25, "--out", tmp_path / "r.npz"]
    out = run("track_helix.py", *args, cwd=tmp_path)
    assert "end of path" in out and "at 0.5 m/s" in out and (tmp_path / "r.npz").exists()


@pytest.mark.slow
def test_view_in_meshcat_script(tmp_path):
    out = run("view_in_meshcat.py", "spatial_3r", "--order", 2, "--html", tmp_path / "s.html", cwd=tmp_path)
    assert (tmp_path / "s.html").stat().st_size > 10_000 and "wrote" in out


@pytest.mark.slow
def test_reproduce_paper_script(tmp_path):
    out = run("reproduce_paper.py", "--out", tmp_path, "--step-degrees", 0.05, cwd=tmp_path)
    assert "-0.5945" in out and (tmp_path / "fig3_tracking_error.png").exists()


SCRIPTS = sorted(p.name for p in (ROOT / "scripts").glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_script_starts_from_any_folder(script, tmp_path):
    """Each script's --help runs from a folder that is not the checkout (its imports resolve), and
    no script names a robot by a path relative to the checkout (``robots/...``): bundled robots
    are loaded by name."""
    out = run(script, "--help", cwd=tmp_path)
    assert "usage" in out
    assert "robots/" not in (ROOT / "scripts" / script).read_text()
