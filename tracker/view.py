"""Meshcat replay: the robot's meshes, the desired path, generated paths, the Frenet trihedron
at P and the tracked motion, in a viewer served on loopback or as a self-contained page.

meshcat and Pinocchio's MeshcatVisualizer are imported here only (the ``view`` face).
Paths are drawn as lines plus unlit points, so they keep exact colours in a screenshot; the
points, the trihedron and the marker at P are sized from the chain and the framed view.

Framing: meshcat's orbit controls always look at the world origin, and its camera target
cannot be set from Python. So the scene is moved instead: the nodes ``robot`` and ``paths``
are translated by −c, c the point the camera looks at, and the camera is put at the nearest
eye from which every framed point (the robot's visual geometry, the drawn paths) projects
inside the central part of the view, with equal margins (:func:`frame_camera`, in closed
form). Of a ring of candidate directions, the one that shows the robot largest with the paths
unhidden is taken (:func:`best_view`); :meth:`Scene.project` gives the same projection.
"""

from __future__ import annotations

import atexit
import contextlib
import html
import io
import os
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path as FilePath

import numpy as np

from ._loopback_server import LEGEND_COMMAND
from .chain import Chain
from .exceptions import ViewerError
from .files import atomic_write_text
from .generated import GeneratedPath, chain_size

# colours (0xRRGGBB): desired path, generated paths of orders 1.., trihedron T, N, B, P marker
DESIRED_COLOR = 0x000000
ORDER_COLORS = {1: 0xFF0000, 2: 0x00C800, 3: 0x0000FF, 4: 0xFF8C00, 5: 0xC800C8, 6: 0x00C8C8}
FRAME_COLORS = (0xFF00FF, 0x00FFFF, 0xFFFF00)
POINT_SIZE = 0.02  # [m] default size of a path's points
MARKER_COLOR = 0x303030  # the sphere at P
CAMERA_FOV = 75.0  # [deg] meshcat's default camera: vertical field of view
VIEW_DIRECTION = np.array([1.2, -1.05, 0.7])  # from the scene's centre towards the eye
FILL = 0.945  # framed points project inside this fraction of the half-width and lower half-height
FILL_TOP = 0.88  # ... and of the upper half-height, clear of meshcat's "Open Controls" bar
AZIMUTH_STEP = 10.0  # [deg] between candidate viewing directions around Z
ELEVATIONS = (15.0, 25.0, 35.0, 45.0)  # [deg] of the candidate viewing directions above the horizon
NEAREST = 0.3  # [bounding radii] the eye stays at least this far from the nearest framed point
SEARCH_POINTS = 400  # path points on which best_view checks what the robot hides
SHARE_GRID = (96, 128)  # rows, columns of the page raster on which robot_share counts the robot
TRIHEDRON = 0.15  # [chain sizes] the length of the trihedron's arrows
DESIRED_MARGIN = 0.03  # the desired path runs on this share of the generated paths' span each way
PAGE_ASPECT = 4 / 3  # the narrowest page (width / height) the camera is framed for


def _meshcat():
    try:
        import meshcat
        import meshcat.geometry as g
        from meshcat.animation import Animation
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as e:
        raise ImportError("meshcat not found, try `pip install tracker[view]`") from e
    return meshcat, g, Animation, MeshcatVisualizer


@dataclass
class Scene:
    """A live Meshcat scene: ``viewer`` (meshcat.Visualizer) and ``robot`` (Pinocchio's
    MeshcatVisualizer of the full model)."""

    viewer: object
    robot: object
    chain: Chain
    server: subprocess.Popen | None = field(default=None, repr=False)
    legend: list = field(default_factory=list)  # (label, colour 0xRRGGBB) shown on the page
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))  # world -> scene translation
    eye: np.ndarray | None = None  # camera position in scene coordinates (target: the origin)

    @property
    def url(self) -> str:
        return self.viewer.url()

    def display(self, q) -> None:
        self.robot.display(self.chain.full_configuration(q))

    def show_robot(self, visible: bool) -> None:
        self.viewer["robot"].set_property("visible", bool(visible))

    def add_path(self, name: str, points: np.ndarray, color: int, size: float = POINT_SIZE) -> None:
        """A polyline plus points of ``size`` [m] through ``points`` (N, 3)."""
        _, g, _, _ = _meshcat()
        pts = np.asarray(points, dtype=np.float32).T
        node = self.viewer["paths"][name]
        node["line"].set_object(g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=color, linewidth=3)))
        node["points"].set_object(
            g.Points(
                g.PointsGeometry(pts, color=np.tile(_rgb(color), (pts.shape[1], 1)).T), g.PointsMaterial(size=size)
            )
        )

    def add_trihedron(self, point, tangent, normal, length: float = 0.3, size: float = POINT_SIZE) -> None:
        """The Frenet trihedron T, N, B at P: three segments of ``length`` [m], drawn with
        points of ``size`` [m] (over the paths, so none hides under them)."""
        binormal = np.cross(tangent, normal)
        for name, vec, color in zip("TNB", (tangent, normal, binormal), FRAME_COLORS, strict=False):
            if np.linalg.norm(vec) < 1e-12:  # no normal on a straight line
                continue
            seg = np.linspace(0.0, length, 24)[:, None] * np.asarray(vec)[None, :] + np.asarray(point)
            self.add_path(f"frenet_{name}", seg, color, size=size)

    def add_marker(self, name: str, point, radius: float, color: int = MARKER_COLOR) -> None:
        """A sphere of ``radius`` [m] at ``point`` (P at the start pose)."""
        _, g, _, _ = _meshcat()
        node = self.viewer["paths"][name]
        node.set_object(g.Sphere(radius), g.MeshLambertMaterial(color=color))
        transform = np.eye(4)
        transform[:3, 3] = point
        node.set_transform(transform)

    def animate(self, q_path: np.ndarray, fps: int = 30, max_frames: int = 300, play: bool = True) -> None:
        """The tracked motion as a Meshcat animation (played in the page, also when exported;
        with ``play=False`` the page opens on the first pose and plays from its controls)."""
        _, _, Animation, _ = _meshcat()
        idx = np.unique(np.linspace(0, len(q_path) - 1, min(len(q_path), max_frames)).astype(int))
        anim = Animation(default_framerate=fps)
        live = self.robot.viewer
        for frame_no, i in enumerate(idx):
            with anim.at_frame(self.viewer, frame_no) as frame:
                self.robot.viewer = frame  # Pinocchio writes the link transforms into the frame
                self.display(q_path[i])
        self.robot.viewer = live
        self.display(q_path[0])
        self.viewer.set_animation(anim, play=bool(play), repetitions=0)

    def look_from(self, eye) -> None:
        """Camera at ``eye`` (scene coordinates, Z up), looking at the scene's origin (meshcat's
        orbit controls always target it)."""
        eye = np.asarray(eye, dtype=float)
        self.eye = eye
        # meshcat's camera node is Y-up: (x, y, z)_world -> (x, z, -y)
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(eye[0]), float(eye[2]), float(-eye[1])]
        )

    def move_scene(self, shift) -> None:
        """Translate the robot and the paths by ``shift`` [m] (world -> scene coordinates)."""
        self.shift = np.asarray(shift, dtype=float)
        transform = np.eye(4)
        transform[:3, 3] = self.shift
        for node in ("robot", "paths"):
            self.viewer[node].set_transform(transform)

    def project(self, points, aspect: float = 1.0) -> np.ndarray:
        """Where world ``points`` (N, 3) appear in the view: (N, 2) normalized device
        coordinates, x right and y up, each in [-1, 1] inside the picture; ``aspect`` is the
        page's width / height. NaN for points behind the camera."""
        if self.eye is None:
            raise ValueError("the camera is not placed yet (look_from)")
        return _project(np.asarray(points, dtype=float) + self.shift, self.eye, aspect)

    def legend_html(self) -> str:
        """The legend as an HTML overlay for the page's top-left corner ("" without a legend)."""
        if not self.legend:
            return ""
        rows = "".join(
            f'<div><span style="display:inline-block;width:28px;height:6px;margin:0 8px 3px 0;'
            f'background:#{color:06x}"></span>{html.escape(label)}</div>'
            for label, color in self.legend
        )
        return (
            f'<div id="tracker-legend" style="position:absolute;top:8px;left:8px;padding:6px 10px;'
            f"background:rgba(255,255,255,0.85);font:14px sans-serif;color:#000;border-radius:4px;"
            f'z-index:10">{rows}</div>'
        )

    def publish_legend(self) -> None:
        """Hand the legend to the live server, whose page (:attr:`url`) shows it from then on
        (a page already open shows it when reloaded)."""
        self.viewer.window.send(_LegendCommand(self.legend_html()))

    def static_html(self) -> str:
        """The page, with the legend as an HTML overlay in its top-left corner."""
        page = self.viewer.static_html()
        overlay = self.legend_html()
        at = page.rfind("</body>")
        return page[:at] + overlay + page[at:] if at >= 0 else page + overlay

    def save_html(self, file) -> FilePath:
        """Write the scene as one self-contained page (works offline, no server needed), atomically:
        a full disk or a Ctrl-C leaves no half-written page (:func:`tracker.files.atomic_write`)."""
        return atomic_write_text(file, self.static_html(), "HTML page")

    def close(self) -> None:
        """Stop this scene's Meshcat server (also done at exit, on SIGTERM and on Ctrl-C)."""
        if self.server is not None:
            _stop_server(self.server)


def _camera_axes(eye: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward, right and up unit vectors of a camera at ``eye`` looking at the origin, Z up."""
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


@dataclass(frozen=True)
class _LegendCommand:
    """The legend for the live page, sent as meshcat sends its own commands (tracker's
    loopback server stores it; a plain meshcat server answers that it does not know it)."""

    html: str

    def lower(self) -> dict:
        return {"type": LEGEND_COMMAND.decode(), "path": "", "html": self.html}


def _project(points: np.ndarray, eye: np.ndarray, aspect: float) -> np.ndarray:
    r"""Normalized device coordinates of ``points`` for a perspective camera at ``eye`` looking
    at the origin, Z up, vertical field of view CAMERA_FOV (three.js's PerspectiveCamera):

    .. math:: x_{ndc} = \frac{(p - e)\cdot r}{((p - e)\cdot f)\,\tan(\phi/2)\,a}, \quad
              y_{ndc} = \frac{(p - e)\cdot u}{((p - e)\cdot f)\,\tan(\phi/2)}

    with f, r, u the camera's forward, right and up axes, φ the field of view, a the aspect."""
    forward, right, up = _camera_axes(eye)
    rel = points - eye
    depth = rel @ forward
    half = np.tan(np.radians(CAMERA_FOV) / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = np.stack([(rel @ right) / (depth * half * aspect), (rel @ up) / (depth * half)], axis=-1)
    ndc[depth <= 1e-9] = np.nan
    return ndc


def frame_camera(
    points: np.ndarray,
    direction=VIEW_DIRECTION,
    fill: float = FILL,
    aspect: float = PAGE_ASPECT,
    fill_top: float = FILL_TOP,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Where to look and from where: ``(target, eye)``, the world point the camera looks at and
        the eye relative to it (along ``direction``), nearest the scene such that every point of
        ``points`` (N, 3) projects within ``fill`` of the half-width and of the lower half-height,
        and within ``fill_top`` of the upper one (meshcat's controls bar sits at the top), on a
        page of width / height ``aspect`` (so on any wider page), with equal margins each side.

        In the camera's axes (right r, up v, forward f) with the eye at :math:`(e_r, e_v, e_f)`,
        a point p fits sideways when :math:`-k_- (p_f - e_f) \le p_r - e_r \le k_+ (p_f - e_f)`,
        :math:`k_\pm = F_\pm 	an(\phi/2)\,a` (F the fills, φ the field of view, a the aspect;
        upwards without a), so the eye may come forward to

        .. math:: e_f \le \min\left(A + rac{e_r}{k_+},\; B - rac{e_r}{k_-}
    ight),\quad
                  A = \min_p \left(p_f - rac{p_r}{k_+}
    ight),\; B = \min_p \left(p_f + rac{p_r}{k_-}
    ight),

        largest at :math:`e_r = (B - A) / (1/k_+ + 1/k_-)`, where the extreme points touch both
        edges. The eye takes the smaller reach of the two axes, and stays NEAREST times the points'
        bounding radius behind the nearest of them (no close-up whose perspective blows one part
        up); on an axis with room to spare it is moved sideways (by bisection) until the margins
        each side are equal. The target is the point of the line of sight at the depth of the
        points' bounding-box centre."""
    points = np.asarray(points, dtype=float)
    unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    forward, right, up = _camera_axes(unit)
    half = np.tan(np.radians(CAMERA_FOV) / 2)
    depth = points @ forward
    # per axis: coordinates, scale of one unit of ndc per unit of depth, fills below and above
    axes = {"x": (points @ right, half * aspect, fill, fill), "y": (points @ up, half, fill, fill_top)}
    best = {}
    for axis, (coord, scale, low, high) in axes.items():
        k_neg, k_pos = low * scale, high * scale
        a, b = np.min(depth - coord / k_pos), np.min(depth + coord / k_neg)
        offset = (b - a) / (1 / k_pos + 1 / k_neg)
        best[axis] = (offset, a + offset / k_pos)  # (sideways offset, forward reach)
    radius = 0.5 * float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    e_f = min(*(reach for _, reach in best.values()), depth.min() - NEAREST * radius)
    offsets = {}
    for axis, (coord, scale, low, high) in axes.items():
        if best[axis][1] <= e_f:  # the binding axis: both edges touched
            offsets[axis] = best[axis][0]
            continue
        lo, hi = coord.min(), coord.max()  # equal margins: max + min of the ndc falls as e grows
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            ndc = (coord - mid) / ((depth - e_f) * scale)
            lo, hi = (mid, hi) if ndc.max() + ndc.min() > high - low else (lo, mid)
        offsets[axis] = 0.5 * (lo + hi)
    eye_world = offsets["x"] * right + offsets["y"] * up + e_f * forward
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    distance = max(float((centre - eye_world) @ forward), 1e-6)
    return eye_world + distance * forward, distance * unit


def view_directions() -> np.ndarray:
    """The candidate viewing directions (unit vectors from the scene towards the eye): every
    ``AZIMUTH_STEP`` degrees around Z at each elevation of ``ELEVATIONS``, and VIEW_DIRECTION."""
    az = np.radians(np.arange(0.0, 360.0, AZIMUTH_STEP))
    el = np.radians(np.asarray(ELEVATIONS, dtype=float))
    a, e = np.meshgrid(az, el)
    grid = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1).reshape(-1, 3)
    return np.vstack([VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION), grid])


def _silhouettes(parts, target, eye, aspect: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """Per part (world points (N, 3)) seen from ``eye`` looking at ``target``: the facet
    equations (n, b) of the convex hull of its projected points (inside: n·c + b ≤ 0), their
    lower and upper corners, and the depth of its nearest point. Parts seen edge-on are left
    out."""
    from scipy.spatial import ConvexHull, QhullError

    forward = _camera_axes(eye)[0]
    out = []
    for part in parts:
        rel = np.asarray(part, dtype=float) - target
        ndc = _project(rel, eye, aspect)
        keep = np.all(np.isfinite(ndc), axis=1)
        if keep.sum() < 3:
            continue
        try:
            hull = ConvexHull(ndc[keep])
        except QhullError:  # a part seen edge-on: no area
            continue
        out.append((hull.equations, ndc[keep].min(axis=0), ndc[keep].max(axis=0), float(((rel - eye) @ forward).min())))
    return out


def _inside(equations: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Which of the points (x, y) (arrays of one shape) satisfy every facet inequality."""
    return np.all(
        equations[:, 0, None] * x.ravel() + equations[:, 1, None] * y.ravel() + equations[:, 2, None] <= 0.0, axis=0
    ).reshape(x.shape)


def robot_share(parts, target, eye, aspect: float = PAGE_ASPECT) -> float:
    """An estimate of the share of the page the robot covers, seen from ``eye`` looking at
    ``target``: the union of the convex hulls of each part's projected points (``parts``:
    world points (N, 3) per visual geometry), rasterized on a SHARE_GRID of the page (a cell
    is covered when its centre is inside a hull). Links, housings and one link's mesh are
    nearly convex, so it comes close to what a renderer draws."""
    rows, cols = SHARE_GRID
    x = (np.arange(cols) + 0.5) / cols * 2.0 - 1.0
    y = 1.0 - (np.arange(rows) + 0.5) / rows * 2.0
    covered = np.zeros((rows, cols), dtype=bool)
    for equations, lo, hi, _ in _silhouettes(parts, target, eye, aspect):
        c = np.flatnonzero((x >= lo[0]) & (x <= hi[0]))
        r = np.flatnonzero((y >= lo[1]) & (y <= hi[1]))
        if c.size and r.size:
            gx, gy = np.meshgrid(x[c], y[r])
            covered[np.ix_(r, c)] |= _inside(equations, gx, gy)
    return float(covered.mean())


def hidden_share(points, parts, target, eye, aspect: float = PAGE_ASPECT) -> float:
    """The share of ``points`` (N, 3) the robot may hide, seen from ``eye`` looking at
    ``target``: those inside a part's silhouette and farther than that part's nearest point
    (a conservative test: a point beside a part but in front of its far side counts)."""
    points = np.asarray(points, dtype=float)
    if len(points) == 0:
        return 0.0
    rel = points - target
    ndc = _project(rel, eye, aspect)
    depth = (rel - eye) @ _camera_axes(eye)[0]
    hidden = np.zeros(len(points), dtype=bool)
    for equations, _, _, nearest in _silhouettes(parts, target, eye, aspect):
        behind = ~hidden & (depth > nearest)
        if behind.any():
            hidden[behind] = _inside(equations, ndc[behind, 0], ndc[behind, 1])
    return float(hidden.mean())


def _hull_points(points) -> np.ndarray:
    """The vertices of the convex hull of ``points`` (N, 3), or all of them when they are
    too few or flat for one. Framing and silhouettes depend on these alone: a point inside
    the hull projects inside the hull of the projected vertices."""
    from scipy.spatial import ConvexHull, QhullError

    points = np.asarray(points, dtype=float)
    if len(points) < 5:
        return points
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:
        return points


def best_view(parts, framed: np.ndarray, paths=None, aspect: float = PAGE_ASPECT) -> tuple[np.ndarray, np.ndarray]:
    """``(target, eye)`` of the candidate direction (:func:`view_directions`) that shows the
    robot (its ``parts``, framed with every point of ``framed``) largest and the ``paths``
    (points (N, 3)) unhidden: the one of largest :func:`robot_share` × (1 − :func:`hidden_share`).
    Only the vertices of the convex hulls of ``framed`` and of each part take part (the same
    frame and silhouettes from far fewer points), and at most SEARCH_POINTS path points."""
    framed = _hull_points(framed)
    parts = [_hull_points(p) for p in parts]
    paths = np.zeros((0, 3)) if paths is None else np.asarray(paths, dtype=float)
    paths = paths[:: max(1, len(paths) // SEARCH_POINTS)]
    best_score, best_direction = -1.0, VIEW_DIRECTION
    for direction in view_directions():
        target, eye = frame_camera(framed, direction, aspect=aspect)
        score = robot_share(parts, target, eye, aspect) * (1.0 - hidden_share(paths, parts, target, eye, aspect))
        if score > best_score:
            best_score, best_direction = score, direction
    return frame_camera(framed, best_direction, aspect=aspect)


def robot_points(chain: Chain, q, visual=None) -> np.ndarray:
    """Points on the robot's visual geometry at chain coordinates ``q`` (N, 3) [m], world
    frame: its extent, for framing (:func:`robot_parts`, stacked)."""
    return np.vstack(robot_parts(chain, q, visual))


def robot_parts(chain: Chain, q, visual=None) -> list[np.ndarray]:
    """Points on each of the robot's visual geometries at chain coordinates ``q``, world frame
    [m], one (N, 3) array per geometry. ``visual`` is its Pinocchio visual GeometryModel
    (built from the URDF when not given); without one, the origins of the robot's frames.

    A mesh gives its vertices (every ``MESH_STRIDE``-th, enough for an outline) in MESH_SLABS
    slabs, a cylinder its two rims, a sphere three great circles, anything else the corners of
    its bounding box."""
    import pinocchio as pin

    model = chain.full_model
    data = model.createData()
    if visual is None:
        try:
            visual = pin.buildGeomFromUrdf(
                model, chain.urdf_path, pin.GeometryType.VISUAL, package_dirs=chain.package_dirs
            )
        except (RuntimeError, ValueError, OSError, TypeError):  # no URDF, or meshes out of reach
            visual = None
    if visual is None or visual.ngeoms == 0:
        pin.framesForwardKinematics(model, data, chain.full_configuration(q))
        return [np.array([f.translation for f in data.oMf])]
    geometry_data = visual.createData()
    pin.forwardKinematics(model, data, chain.full_configuration(q))
    pin.updateGeometryPlacements(model, data, visual, geometry_data)
    parts = []
    for obj, placement in zip(visual.geometryObjects, geometry_data.oMg, strict=True):
        points = _surface_points(obj.geometry) @ placement.rotation.T + placement.translation
        parts += _slabs(points) if hasattr(obj.geometry, "vertices") else [points]
    return parts


MESH_SLABS = 4  # a mesh is cut into this many slabs along its longest axis: each nearly convex


def _slabs(points: np.ndarray) -> list[np.ndarray]:
    """A mesh's points cut across its principal axis into MESH_SLABS slabs of equal counts: a
    link's tube and the housings at its ends, each closer to convex than the whole (whose hull
    would fill the hollow of an elbow)."""
    if len(points) < 8 * MESH_SLABS:
        return [points]
    centred = points - points.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    order = np.argsort(centred @ axis)
    return [points[chunk] for chunk in np.array_split(order, MESH_SLABS)]


MESH_STRIDE = 4  # every 4th vertex of a mesh frames the robot (its outline, not its detail)
_CIRCLE = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)


def _surface_points(geometry) -> np.ndarray:
    """Points on (or, for unknown shapes, around) a coal geometry, in its own frame (N, 3)."""
    import coal

    cos, sin, zero = np.cos(_CIRCLE), np.sin(_CIRCLE), np.zeros_like(_CIRCLE)
    if isinstance(geometry, coal.Cylinder):
        rim = geometry.radius * np.stack([cos, sin, zero], axis=1)
        half = np.array([0.0, 0.0, geometry.halfLength])
        return np.vstack([rim + half, rim - half])
    if isinstance(geometry, coal.Sphere):
        r = geometry.radius
        return r * np.vstack(
            [np.stack([cos, sin, zero], 1), np.stack([cos, zero, sin], 1), np.stack([zero, cos, sin], 1)]
        )
    if hasattr(geometry, "vertices") and geometry.num_vertices > 0:
        return np.asarray(geometry.vertices(), dtype=float)[::MESH_STRIDE]
    geometry.computeLocalAABB()
    lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    corners = np.array(np.meshgrid([0, 1], [0, 1], [0, 1], indexing="ij")).reshape(3, -1).T
    return lo + corners * (hi - lo)


def _rgb(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255], dtype=np.float32) / 255.0


# -- the Meshcat server: our own child process, on 127.0.0.1, ended with us ---------------------

_SERVERS: list[subprocess.Popen] = []
_SERVER_SCRIPT = FilePath(__file__).with_name("_loopback_server.py")
SERVER_START_TIMEOUT = 60.0  # [s] for the server to print its URLs


def _stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=3)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc in _SERVERS:
        _SERVERS.remove(proc)


def _stop_all_servers() -> None:
    for proc in list(_SERVERS):
        _stop_server(proc)


def _on_sigterm(signum, frame):
    """End the servers, then die of SIGTERM as if it had not been caught."""
    _stop_all_servers()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGTERM)


def _install_cleanup() -> None:
    atexit.register(_stop_all_servers)  # normal exit, sys.exit, KeyboardInterrupt (SIGINT)
    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) in (
        signal.SIG_DFL,
        None,
    ):
        signal.signal(signal.SIGTERM, _on_sigterm)


def start_server() -> tuple[subprocess.Popen, str, str]:
    """Start meshcat's server on 127.0.0.1 (web and zmq) as a child process; returns it with its
    zmq and web URLs. It is ended at exit, on SIGTERM, and by itself if this process dies."""
    proc = subprocess.Popen(
        [sys.executable, "-u", str(_SERVER_SCRIPT), str(os.getpid())],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )  # a Ctrl-C reaches us, and we end it
    _SERVERS.append(proc)
    _install_cleanup()
    urls: dict[str, str] = {}

    def read_urls():
        for raw in proc.stdout:
            key, _, value = raw.decode("utf-8", "replace").strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
            if len(urls) == 2:
                return

    reader = threading.Thread(target=read_urls, daemon=True)
    reader.start()
    reader.join(SERVER_START_TIMEOUT)
    if len(urls) != 2:
        _stop_server(proc)
        raise ViewerError(
            f"the Meshcat server did not start within {SERVER_START_TIMEOUT:g} s "
            f"(exit code {proc.poll()}); try `python -m meshcat.servers.zmqserver` to see why"
        )
    return proc, urls["zmq_url"], urls["web_url"]


def open_scene(chain: Chain, q=None, grid: bool = False) -> Scene:
    """Start a Meshcat server on 127.0.0.1 and load the robot's visual meshes."""
    import pinocchio as pin

    meshcat, _, _, MeshcatVisualizer = _meshcat()
    server, zmq_url, _ = start_server()
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; the CLI prints its own line
        viewer = meshcat.Visualizer(zmq_url=zmq_url)
    try:
        visual = pin.buildGeomFromUrdf(
            chain.full_model, chain.urdf_path, pin.GeometryType.VISUAL, package_dirs=chain.package_dirs
        )
        robot = MeshcatVisualizer(chain.full_model, visual, visual)
        robot.initViewer(viewer=viewer)
        robot.loadViewerModel(rootNodeName="robot")
    except (RuntimeError, ValueError, OSError) as e:  # a missing mesh, an unresolvable package:// URI
        _stop_server(server)
        raise ViewerError(
            f"could not load the visual meshes of {chain.urdf_path} (package folders "
            f"{chain.package_dirs}): {str(e).strip()[:300]}"
        ) from e
    viewer["/Grid"].set_property("visible", grid)
    viewer["/Axes"].set_property("visible", grid)
    scene = Scene(viewer, robot, chain, server)
    scene.display(chain.reference_coordinates() if q is None else q)
    return scene


def replay(chain: Chain, path, q0, generated: dict, run=None, frenet=None, play: bool = True) -> Scene:
    """A scene with the desired path, the generated paths ``generated[order]`` (a
    :class:`~tracker.generated.GeneratedPath`, or points (N, 3)), the trihedron
    ``frenet = (P, T, N)``, a sphere at P, and the run's motion animated when ``run`` is given.

    The desired path is drawn over the arc length the generated paths cover (DESIRED_MARGIN of
    it more each way; a quarter of the chain's size each way when nothing is generated) and
    over the run. The camera frames the robot's visual geometry at ``q0`` and everything drawn
    (:func:`frame_camera`), from the candidate direction that shows the robot largest with
    the paths unhidden (:func:`best_view`); markers scale with the view, the trihedron with the
    chain. ``play=False`` opens the page on the start pose, the animation paused.
    """
    scene = open_scene(chain, q0)
    point = chain.position(q0)
    size = chain_size(chain, q0)
    curves = {
        p: (g.points if isinstance(g, GeneratedPath) else np.asarray(g, dtype=float))
        for p, g in sorted(generated.items())
    }

    near = path.closest(point).s
    covered = [near]
    for g in generated.values():
        if isinstance(g, GeneratedPath):
            covered += [float(g.s.min()), float(g.s.max())]
        else:
            covered += [near - np.ptp(g, axis=0).max(), near + np.ptp(g, axis=0).max()]
    if len(covered) == 1:  # nothing generated: a stretch of the chain's size around P
        covered += [near - 0.25 * size, near + 0.25 * size]
    first, last = min(covered), max(covered)
    margin = DESIRED_MARGIN * (last - first)
    first, last = first - margin, last + margin
    if run is not None:
        first, last = min(first, float(run.s.min())), max(last, float(run.s.max()))
    lo, hi = path.s_range
    desired = path.positions(np.linspace(max(lo, first), min(hi, last), 600))

    parts = robot_parts(chain, q0, scene.robot.visual_model)
    framed = np.vstack([*parts, desired, *curves.values(), point[None]] + ([run.points] if run is not None else []))
    if frenet is not None:  # the trihedron's three arrows are framed too
        tip, tangent, normal = (np.asarray(v, dtype=float) for v in frenet)
        arrows = tip + TRIHEDRON * size * np.array([tangent, normal, np.cross(tangent, normal)])
        framed = np.vstack([framed, arrows])
    center, eye = best_view(parts, framed, paths=np.vstack([desired, *curves.values()]))
    scene.move_scene(-center)
    view_height = 2 * np.linalg.norm(eye) * np.tan(np.radians(CAMERA_FOV) / 2)  # at the centre [m]
    dot = 0.006 * view_height  # ≈ 4 px on a 750 px page

    scene.add_path("desired", desired, DESIRED_COLOR, size=dot)
    scene.legend.append(("desired path", DESIRED_COLOR))
    for order, pts in curves.items():
        color = ORDER_COLORS.get(order, 0x808080)
        scene.add_path(f"order_{order}", pts, color, size=dot)
        scene.legend.append((f"generated path, order {order}", color))
    if run is not None:
        scene.add_path("tracked", run.points, 0x808080, size=0.6 * dot)
        scene.legend.append(("tracked run", 0x808080))
    if frenet is not None:
        scene.add_trihedron(*frenet, length=TRIHEDRON * size, size=0.8 * dot)
        scene.legend += [("tangent T", FRAME_COLORS[0]), ("normal N", FRAME_COLORS[1]), ("binormal B", FRAME_COLORS[2])]
    scene.add_marker("P", point, radius=1.2 * dot)
    if run is not None:
        scene.animate(run.q, play=play)
    scene.look_from(eye)
    scene.publish_legend()
    return scene
