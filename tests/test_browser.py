"""A real browser renders the Meshcat replay: headless Chromium screenshots of the static page,
checked from pixels (SwiftShader renders deterministically)."""

import os
import shutil
import subprocess
import tempfile

import numpy as np
import pytest

from problems import SPATIAL_3R
from tracker import cli
from tracker.view import ORDER_COLORS

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None:
    if os.environ.get("CI"):
        raise RuntimeError("CI must install chromium (.ci/run does): the browser test may not be skipped there")
    pytest.skip("chromium is not installed on this machine (CI installs it)", allow_module_level=True)

UR5 = ["ur5", "--joints", "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "--q0", "0", "-60", "90",
       "--degrees"]
PAPER = [str(SPATIAL_3R), "--q0", "40", "10", "70", "--degrees"]
SPEC = ["--path", cli.PAPER_PATH_SPEC]


def screenshot(html, png) -> np.ndarray:
    import matplotlib.image

    command = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
               "--disable-dev-shm-usage", "--disable-quic", "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--window-size=1000,750", "--virtual-time-budget=8000",
               f"--screenshot={png}", f"file://{html}"]
    for attempt in range(3):  # a headless start can hang now and then: retry with a fresh profile
        try:
            subprocess.run(command + [f"--user-data-dir={tempfile.mkdtemp()}"], check=True, capture_output=True,
                           timeout=60)
            break
        except subprocess.TimeoutExpired:
            if attempt == 2:
                raise
    image = (matplotlib.image.imread(png)[..., :3] * 255).astype(int)
    return image[30:]  # below the "Open Controls" bar


def count(image, color: int, tol: int = 40) -> int:
    rgb = np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255])
    return int((np.abs(image - rgb).max(axis=-1) < tol).sum())


@pytest.mark.parametrize("robot", ["spatial_3r", "ur5"])
def test_replay_draws_the_robot_and_the_coloured_paths(robot, tmp_path):
    """The page of a tracked run shows each generated path's colour (orders 1-3) and the desired
    path; hiding the robot changes thousands of pixels and leaves the paths drawn."""
    args = (PAPER if robot == "spatial_3r" else UR5) + SPEC + ["--order", "3", "--length", "0.2", "--step", "0.02",
                                                               "--quiet"]
    shown, hidden = tmp_path / "shown.html", tmp_path / "hidden.html"
    assert cli.main(["view", *args, "--html", str(shown)]) == 0
    assert cli.main(["view", *args, "--html", str(hidden), "--no-robot"]) == 0
    with_robot = screenshot(shown, tmp_path / "shown.png")
    without = screenshot(hidden, tmp_path / "hidden.png")
    for order in (1, 2, 3):
        assert count(with_robot, ORDER_COLORS[order]) > 50, order
        assert count(without, ORDER_COLORS[order]) > 50, order
    assert count(without, 0x000000) > 200  # the desired path (black)
    changed = int((np.abs(with_robot - without).max(axis=-1) > 30).sum())
    assert changed > 2000, changed
