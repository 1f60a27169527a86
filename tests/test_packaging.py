"""The built wheel carries the bundled robots: unpacked alone (no checkout beside it) and
imported from an empty folder, it loads the 3R by name and finds the paper's table."""

import subprocess
import sys
import zipfile

import pytest
from problems import ROOT

import tracker as tk


@pytest.mark.slow
def test_wheel_ships_the_robots_and_loads_them_by_name_from_any_folder(tmp_path):
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--quiet",
            "--no-deps",
            "--wheel-dir",
            str(tmp_path / "dist"),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    (wheel,) = (tmp_path / "dist").glob("tracker-*.whl")
    assert wheel.name.startswith(f"tracker-{tk.__version__}-")  # the version is written once, in tracker/__init__.py
    names = zipfile.ZipFile(wheel).namelist()
    assert {"tracker/robots/spatial_3r.urdf", "tracker/robots/planar_2r.urdf", "tracker/py.typed"} <= set(names)
    zipfile.ZipFile(wheel).extractall(tmp_path / "site")
    empty = tmp_path / "empty"
    empty.mkdir()
    code = (
        "import tracker as tk, tracker.kinematics.bundled as b; from tracker import paper; "
        "print(tk.__file__); print(b.robots_dir()); "
        "print(tk.load_chain('spatial_3r').joint_names); print(paper.paper_ratios(3).ratio('joint3', 1))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=empty,
        timeout=300,
        env={"PYTHONPATH": str(tmp_path / "site"), "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode == 0, proc.stderr
    module, robots, joints, ratio = proc.stdout.strip().splitlines()
    assert module.startswith(str(tmp_path / "site")) and robots == str(tmp_path / "site" / "tracker" / "robots")
    assert joints == "['joint1', 'joint2', 'joint3']" and abs(float(ratio) + 1.4905) < 5e-5


def test_every_extra_a_message_names_exists():
    """`pip install tracker[x]` in an error message names an extra pyproject.toml defines (the
    viewer's message named tracker[view], which never existed: meshcat is a dependency)."""
    import re

    import tomllib
    from problems import ROOT

    extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])
    named = set()
    for source in (ROOT / "tracker").rglob("*.py"):
        named |= set(re.findall(r"tracker\[(\w+)\]", source.read_text()))
    assert named and named <= extras, named - extras
