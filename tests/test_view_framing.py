"""The replay's camera, without a browser: the framing is tight, centred and keeps every point
inside the page; the robot-share estimate agrees with closed forms; the chosen view shows a
long link broadside."""

import numpy as np
import pytest

from tracker.viewer import camera

RNG = np.random.default_rng(7)


def _fits(ndc) -> bool:
    """Every point within the fill each side and below, within FILL_TOP above."""
    ndc = np.asarray(ndc)
    return bool(
        np.all(np.isfinite(ndc))
        and np.abs(ndc[:, 0]).max() <= camera.FILL + 1e-9
        and ndc[:, 1].min() >= -camera.FILL - 1e-9
        and ndc[:, 1].max() <= camera.FILL_TOP + 1e-9
    )


def _directions(n):
    d = RNG.normal(size=(n, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.1  # from above the horizon, never straight down Z
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize("aspect", [1.0, 4 / 3, 16 / 9])
def test_frame_camera_fits_every_point_tightly_and_centred(aspect):
    """From random directions on random clouds: every point projects within the fills; one
    touches an edge, or the eye is as near as NEAREST lets it (it is at the least distance);
    the margins each side are equal (to 1e-3)."""
    for direction in _directions(20):
        points = RNG.normal(size=(200, 3)) * RNG.uniform(0.1, 3.0, size=3) + RNG.normal(size=3)
        target, eye = camera.frame_camera(points, direction, aspect=aspect)
        assert np.allclose(eye / np.linalg.norm(eye), direction)
        ndc = camera.project(points - target, eye, aspect)
        assert _fits(ndc)
        nearest = np.min((points - target - eye) @ (-eye / np.linalg.norm(eye)))
        radius = 0.5 * np.linalg.norm(np.ptp(points, axis=0))
        # tight: some point on an edge, or the eye as near as it may come
        edges = [
            np.abs(ndc[:, 0]).max() - camera.FILL,
            -ndc[:, 1].min() - camera.FILL,
            ndc[:, 1].max() - camera.FILL_TOP,
        ]
        assert max(edges) == pytest.approx(0.0, abs=1e-9) or nearest == pytest.approx(camera.NEAREST * radius, rel=1e-9)
        assert nearest >= camera.NEAREST * radius * (1 - 1e-9)
        # equal margins each side
        assert ndc[:, 0].max() + ndc[:, 0].min() == pytest.approx(0.0, abs=1e-3)
        assert ndc[:, 1].max() + ndc[:, 1].min() == pytest.approx(camera.FILL_TOP - camera.FILL, abs=1e-3)


def test_frame_camera_is_the_nearest_eye():
    """No eye nearer the scene fits: moving the eye forward by 0.1 % of its distance, wherever
    it is moved sideways on a fine grid, leaves some point outside the fill (on a cloud for
    which the eye is not held back by NEAREST)."""
    checked = 0
    for direction in _directions(12):
        points = RNG.uniform(-1.0, 1.0, size=(60, 3))
        target, eye = camera.frame_camera(points, direction)
        nearest = np.min((points - target - eye) @ (-eye / np.linalg.norm(eye)))
        if nearest < 1.01 * camera.NEAREST * 0.5 * np.linalg.norm(np.ptp(points, axis=0)):
            continue
        checked += 1
        forward, right, up = camera.camera_axes(eye)
        d = np.linalg.norm(eye)
        world_eye = target + eye
        for dr in np.linspace(-0.05, 0.05, 11) * d:
            for du in np.linspace(-0.05, 0.05, 11) * d:
                moved = world_eye + 0.001 * d * forward + dr * right + du * up
                # _project looks from its eye at the origin: look from `moved` at `moved + forward`
                ndc = camera.project(points - moved - forward, -forward, camera.PAGE_ASPECT)
                assert not _fits(ndc)
    assert checked >= 3


def test_robot_share_of_a_square_facing_the_camera():
    """A square of side a at the target, facing the camera at distance d, projects to a square
    of height a / (d tan(φ/2)) in normalized coordinates (2 across the page): its share is
    (a / (2 d tan φ/2))² / aspect, to within the raster's cells."""
    direction = np.array([0.0, -1.0, 0.0])
    eye = 4.0 * direction
    a, aspect = 1.2, 4 / 3
    corners = np.array([[x, 0.0, z] for x in (-a / 2, a / 2) for z in (-a / 2, a / 2)])
    half = np.tan(np.radians(camera.CAMERA_FOV) / 2)
    expected = (a / (2 * 4.0 * half)) ** 2 / aspect
    width, height = a / (4.0 * half * aspect), a / (4.0 * half)  # in normalized coordinates
    band = 2 * (width + height) * (2 / min(camera.SHARE_GRID)) / 4  # the cells along its edges
    assert camera.robot_share([corners], np.zeros(3), eye, aspect) == pytest.approx(expected, abs=band)


def test_robot_share_counts_overlapping_parts_once():
    """Two copies of one part cover what one covers."""
    part = RNG.normal(size=(50, 3)) * 0.3
    eye = np.array([3.0, -2.0, 1.5])
    one = camera.robot_share([part], np.zeros(3), eye)
    assert one > 0.01
    assert camera.robot_share([part, part + 1e-9], np.zeros(3), eye) == pytest.approx(one)


def test_best_view_shows_a_long_link_broadside():
    """A rod along X amid a ball of path points (which frames the same from every side): the
    chosen viewing direction is nearly perpendicular to the rod (|cos| < 0.3), as a person
    would look at it; seen end-on it would be a disc."""
    t = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    rim = np.stack([np.zeros_like(t), 0.05 * np.cos(t), 0.05 * np.sin(t)], axis=1)
    rod = np.vstack([rim, rim + np.array([2.0, 0.0, 0.0])])
    ball = RNG.normal(size=(400, 3))
    ball = 1.5 * ball / np.linalg.norm(ball, axis=1, keepdims=True) + np.array([1.0, 0.0, 0.0])
    target, eye = camera.best_view([rod], np.vstack([rod, ball]))
    assert abs((eye / np.linalg.norm(eye))[0]) < 0.3
    assert camera.robot_share([rod], target, eye) > 0.005


def test_robot_points_wrap_the_bundled_3r_visuals():
    """The 3R's framing points reach its pedestal (0.3 m below the base, radius 0.25 m) and
    its tip marker (0.06 m around P): the meshes, not only the frame origins, are framed."""
    import tracker as tk

    chain = tk.load_chain("spatial_3r")
    q = np.radians([40, 10, 70])
    points = camera.robot_points(chain, q)
    assert points[:, 2].min() == pytest.approx(-0.3, abs=1e-9)
    assert np.hypot(points[:, 0], points[:, 1]).max() >= 0.25 - 1e-9
    assert np.linalg.norm(points - chain.position(q), axis=1).min() == pytest.approx(0.06, abs=1e-9)


def test_a_level_circle_is_framed_from_the_highest_view_allowed():
    """A horizontal circle (its plane normal vertical): every view within MAX_TILT of face-on is
    higher than MAX_ELEVATION, which left no candidate and crashed `tracker view` (found on
    simple_humanoid_classical and hextilt). Now both presets are finite, seen from the cap:
    90° − MAX_ELEVATION from face-on, inside the issue's 30°."""
    angle = np.linspace(0.0, 2 * np.pi, 200)
    circle = np.column_stack([0.1 * np.cos(angle), 0.1 * np.sin(angle), np.full_like(angle, 0.4)])
    directions = camera.path_directions(circle)
    tilts = np.degrees(np.arccos(np.abs(directions[:, 2])))
    assert len(directions) and np.allclose(tilts, 90.0 - camera.MAX_ELEVATION) and tilts.max() <= 30.0
    for target, eye in camera.path_views(circle, circle).values():  # eye: relative to the target
        assert np.all(np.isfinite(target)) and np.all(np.isfinite(eye))
        tilt = np.degrees(np.arccos(eye[2] / np.linalg.norm(eye)))
        assert tilt == pytest.approx(90.0 - camera.MAX_ELEVATION, abs=1e-6)  # from above, at the cap
