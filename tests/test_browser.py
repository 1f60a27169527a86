"""A real browser renders the Meshcat replay: headless Chromium screenshots of the static page,
checked from pixels (SwiftShader renders deterministically). The camera is on the paths: on six
robots (three of them legs: go1, anymal, bolt) the drawn paths span at least a third of the
page's smaller side, the desired path's plane is seen within 30 degrees of face-on (also in
pixels: its outline keeps its proportions), the legend shows every colour, the tracked run's
dots are drawn, and the chain's links are in the view. One page per robot, rendered with the
meshes hidden (paths are drawn over the robot, so these are the pixels a user sees of them)."""

import os
import shutil
import subprocess
import tempfile

import numpy as np
import pytest

import tracker as tk
from tracker.cli import commands as cli
from tracker.cli import spec
from tracker.tracking.generated import generated_paths
from tracker.viewer import camera, view
from tracker.viewer.view import DESIRED_COLOR, ORDER_COLORS, TRACKED_COLOR

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
if CHROMIUM is None:
    if os.environ.get("CI"):
        raise RuntimeError("CI must install chromium (.ci/run does): the browser test may not be skipped there")
    pytest.skip("chromium is not installed on this machine (CI installs it)", allow_module_level=True)

WIDTH, HEIGHT = 1000, 750
TOP = 30  # the "Open Controls" bar
LEGEND = (200, 300)  # rows, columns the legend overlay and its buttons cover (top left)
PATH_SHARE = 1 / 3  # the issue: the paths take at least a third of the frame's smaller side
MAX_ANGLE = 30.0  # [deg] the desired path's plane from face-on

# robot, joints, start pose [deg], a path sized for the robot, arc length of the run [m]
ROBOTS = {
    "spatial_3r": ("spatial_3r", None, (40, 10, 70), cli.PAPER_PATH_SPEC, 0.2),
    "panda": (
        "panda",
        ["panda_joint1", "panda_joint2", "panda_joint4"],
        (0, 30, -90),
        "helix tangent=0,1,1 normal=-1,0,0 curvature=2 torsion=1",
        0.1,
    ),
    "go1_leg": (
        "go1",
        ["FL_hip_joint", "FL_thigh_joint", "FL_calf_joint"],
        (0, 40, -80),
        "circle tangent=0,1,0 normal=0,0,1 curvature=20",
        0.1,
    ),
    "anymal_leg": (
        "anymal",
        ["LF_HAA", "LF_HFE", "LF_KFE"],
        (0, 40, -80),
        "circle tangent=1,0,0 normal=0,0,1 curvature=15",
        0.1,
    ),
    "bolt_leg": (
        "bolt",
        ["FL_HAA", "FL_HFE", "FL_KFE"],
        (0, 30, -60),
        "helix tangent=1,0,1 normal=0,1,0 curvature=20 torsion=5",
        0.05,
    ),
    "solo12_leg": (
        "solo12",
        ["FL_HAA", "FL_HFE", "FL_KFE"],
        (0, 40, -80),
        "helix tangent=0,1,1 normal=-1,0,0 curvature=5 torsion=2",
        0.05,
    ),
}


def screenshot(html, png, script: str = "") -> np.ndarray:
    """The page rendered by headless Chromium; ``script`` (JavaScript) runs in it every 100 ms
    of the page's (virtual) time once the scene is built, so a slow start cannot miss it."""
    import matplotlib.image

    if script:
        page = html.read_text().replace(
            "</body>", f"<script>setInterval(function () {{ {script} }}, 100);</script></body>"
        )
        html = html.with_name(html.stem + "_scripted.html")
        html.write_text(page)
    command = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--disable-dev-shm-usage",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--window-size={WIDTH},{HEIGHT}",
        "--virtual-time-budget=8000",
        f"--screenshot={png}",
        f"file://{html}",
    ]
    for attempt in range(3):  # a headless start can hang now and then: retry with a fresh profile
        try:
            subprocess.run(
                [*command, f"--user-data-dir={tempfile.mkdtemp()}"], check=True, capture_output=True, timeout=60
            )
            break
        except subprocess.TimeoutExpired:
            if attempt == 2:
                raise
    return (matplotlib.image.imread(png)[..., :3] * 255).astype(int)


def mask(image, color: int, tol: int = 40) -> np.ndarray:
    rgb = np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255])
    return np.abs(image - rgb).max(axis=-1) < tol


def body_mask() -> np.ndarray:
    body = np.ones((HEIGHT, WIDTH), bool)
    body[:TOP] = False
    body[: LEGEND[0], : LEGEND[1]] = False
    return body


def hidden_page(name, tmp_path):
    """The replay of a short tracked run with the robot hidden, the scene and its desired path."""
    source, joints, q_deg, path_spec, length = ROBOTS[name]
    chain = tk.load_chain(source, joints=joints)
    q0 = np.radians(q_deg)
    path = spec.build(path_spec, chain.position(q0))
    generated = generated_paths(chain, q0, path, (1, 2, 3))
    run = tk.track(chain, q0, path, order=3, step=0.02, error_limit=1e-3, length=length)
    t, n, _ = path.frenet(path.closest(chain.position(q0)).s)
    scene = view.replay(chain, path, q0, generated, run=run, frenet=(chain.position(q0), t, n))
    scene.show_robot(False)
    page = tmp_path / "hidden.html"
    scene.save_html(page)
    desired = scene.drawn["desired"]
    return scene, chain, q0, desired, page


def spread_ratio(points2d) -> float:
    """The second over the first principal spread of 2-D points."""
    centred = points2d - points2d.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    return float(s[1] / s[0])


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ROBOTS))
def test_replay_is_framed_on_the_paths(name, tmp_path):
    """The paths (desired and orders 1-3) span at least a third of the page's smaller side and
    touch no border; the desired path's plane is within 30 degrees of face-on: by the camera's
    own geometry, checked in pixels (the black pixels lie on the path as that camera projects
    it, whose second/first spread keeps at least cos 30 of its in-plane value); the tracked
    run's dots are drawn; every legend colour is in the legend; a visual of the tracked link has
    points inside the view, and every link the chain moves inside the "whole robot" preset's."""
    scene, chain, q0, desired, page = hidden_page(name, tmp_path)
    image = screenshot(page, tmp_path / "hidden.png")
    assert image.shape[:2] == (HEIGHT, WIDTH)
    body = body_mask()

    drawn = np.zeros((HEIGHT, WIDTH), bool)
    for color in (DESIRED_COLOR, *(ORDER_COLORS[o] for o in (1, 2, 3))):
        drawn |= mask(image, color) & body
    rows, cols = np.nonzero(drawn)
    extent = max(np.ptp(rows), np.ptp(cols))
    assert extent >= PATH_SHARE * HEIGHT, f"the paths span {extent} px of {HEIGHT}"
    border = np.zeros_like(drawn)
    border[TOP : TOP + 3], border[-3:], border[:, :3], border[:, -3:] = True, True, True, True
    assert not (drawn & border).any(), "a path touches the border"
    for order in (1, 2, 3):
        assert (mask(image, ORDER_COLORS[order]) & body).sum() > 50, order
    assert (mask(image, TRACKED_COLOR, tol=30) & body).sum() > 20, "no dot of the tracked run"

    normal = camera.plane_normal(desired)
    if normal is not None:
        angle = np.degrees(np.arccos(min(1.0, abs(normal @ scene.eye) / np.linalg.norm(scene.eye))))
        assert angle <= MAX_ANGLE, angle
        centred = desired - desired.mean(axis=0)
        in_plane = spread_ratio(centred @ np.linalg.svd(centred, full_matrices=False)[2][:2].T)
        # the page's camera is the one the scene projects with: the desired path's black pixels
        # lie on its projected polyline (the generated paths, drawn over it, hide some of them)
        ndc = scene.project(desired, WIDTH / HEIGHT)
        px = np.stack([(ndc[:, 0] + 1) / 2 * WIDTH, (1 - ndc[:, 1]) / 2 * HEIGHT], axis=1)
        ys, xs = np.nonzero(mask(image, DESIRED_COLOR, tol=30) & body)
        assert len(xs) > 200
        near = np.array([np.min(np.hypot(px[:, 0] - x, px[:, 1] - y)) for x, y in zip(xs[::7], ys[::7], strict=True)])
        assert np.quantile(near, 0.95) < 6.0, np.quantile(near, 0.95)
        if in_plane > 0.2:  # an outline with a width to measure: it keeps its proportions on the page
            assert spread_ratio(px) >= np.cos(np.radians(MAX_ANGLE)) * in_plane, (spread_ratio(px), in_plane)

    legend = image[: LEGEND[0], : LEGEND[1]]
    for label, color in scene.legend:
        assert mask(legend, color, tol=30).sum() >= 40, f"legend swatch {label} #{color:06x}"

    # a visual of the tracked link (the one P is on: anymal's foot adapter, not its whole shank)
    # is in the paths' view, every link the chain moves in the whole robot's (a 0.1 m circle on a
    # leg: its hip is out of the paths' close-up)
    tracked = chain.full_model.getJointId(chain.joint_names[-1])
    moved = view.chain_links(chain, chain.full_model)
    visual, mesh_points = scene.robot.visual_model, scene.robot.mesh_points
    shift, robot_eye = scene.views["whole robot"]
    tracked_in_view = []
    for obj in visual.geometryObjects:
        if obj.parentJoint in moved and obj.name in mesh_points:
            part = camera.robot_parts(chain, q0, visual, {obj.name: mesh_points[obj.name]}, joints={obj.parentJoint})
            points = np.vstack(part)
            ndc = camera.project(points + shift, robot_eye, WIDTH / HEIGHT)
            assert (np.abs(ndc) < 1).all(axis=1).any(), f"link {obj.name} is out of the whole robot's view"
    for part in camera.robot_parts(chain, q0, visual, mesh_points, joints={tracked}):
        tracked_in_view.append(bool((np.abs(scene.project(part, WIDTH / HEIGHT)) < 1).all(axis=1).any()))
    assert any(tracked_in_view), "no visual of the tracked link is in the paths' view"


@pytest.mark.slow
def test_robot_preset_button_zooms_out_and_play_is_offered(tmp_path):
    """The page's "whole robot" button (go1: a 0.1 m circle on a 0.6 m robot) moves the camera
    out: the paths then span less than half of what they span in the first view; the page
    offers play / pause and opens on the start pose, paused."""
    scene, *_, page = hidden_page("go1_leg", tmp_path)
    text = page.read_text()
    assert 'id="tracker-play"' in text and "trackerPlay()" in text
    first = screenshot(page, tmp_path / "paths.png")
    zoomed = screenshot(page, tmp_path / "robot.png", script="trackerView('whole robot');")

    def extent(image):
        rows, cols = np.nonzero(mask(image, DESIRED_COLOR, tol=30) & body_mask())
        return max(np.ptp(rows), np.ptp(cols))

    assert extent(zoomed) < 0.5 * extent(first), (extent(zoomed), extent(first))
    assert list(scene.views) == ["paths", "whole robot"]


def test_generated_paths_stay_near_the_desired_path_and_are_smooth():
    """Each drawn order stays within 3 % of the chain's size of the desired path, and its polyline
    turns by less than 10 degrees from one segment to the next (smooth, not a jagged tangle)."""
    from tracker.tracking.generated import TOLERANCE, chain_size

    for name, (source, joints, q_deg, path_spec, _) in ROBOTS.items():
        chain = tk.load_chain(source, joints=joints)
        q0 = np.radians(q_deg)
        path = spec.build(path_spec, chain.position(q0))
        for order, g in generated_paths(chain, q0, path, (1, 2, 3)).items():
            assert g.error.max() <= TOLERANCE * chain_size(chain, q0) * 1.05, (name, order)
            seg = np.diff(g.points, axis=0)
            cos = (
                np.sum(seg[1:] * seg[:-1], axis=1) / np.linalg.norm(seg[1:], axis=1) / np.linalg.norm(seg[:-1], axis=1)
            )
            assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 10, (name, order)
