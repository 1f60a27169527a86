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


def _robots_table():
    import importlib.util

    spec = importlib.util.spec_from_file_location("robots_table", ROOT / "scripts" / "robots_table.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["robots_table"] = module  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


def test_robots_table_chooses_a_consecutive_well_conditioned_chain():
    """ur5: the chosen chain is three joints that follow one another (shoulder pan, lift, elbow),
    its tracked frame the tool, its start pose inside the limits and away from a singular pose;
    the circle's plane is that of the Jacobian's two best directions (tangent ⟂ normal, unit)."""
    import numpy as np

    import tracker as tk

    table = _robots_table()
    row = table.Row("ur5")
    table.choose_chain("ur5", row)
    assert row.joints == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"] and row.frame == "tool0"
    chain = tk.load_chain("ur5", joints=row.joints, frame=row.frame)
    q0 = chain.check_q(row.q0)
    sv = np.linalg.svd(chain.jacobian(q0), compute_uv=False)
    assert sv[-1] / sv[0] > 0.05
    words = dict(w.split("=") for w in row.spec.split()[1:])
    t, n = (np.array(words[k].split(","), dtype=float) for k in ("tangent", "normal"))
    assert abs(t @ n) < 1e-6 and abs(np.linalg.norm(t) - 1) < 1e-6 and row.length > 0


@pytest.mark.slow
def test_robots_table_on_two_robots(tmp_path):
    """The table script on ur5 and so100 (its joint named like a link), from another folder: both
    pass all four commands, each page is under the issue's 20 MB and 15 s, and the Markdown has
    one row per robot."""
    out = tmp_path / "robots.md"
    printed = run("robots_table.py", "--robots", "ur5", "so100", "--out", out, cwd=tmp_path)
    assert "2 of 2 pass" in printed
    rows = [line.split(" | ") for line in out.read_text().splitlines() if line.startswith(("| ur5 ", "| so100 "))]
    assert len(rows) == 2
    for cells in rows:
        assert cells[3] == "**pass**" and float(cells[7]) <= 15 and float(cells[8]) <= 20, cells
