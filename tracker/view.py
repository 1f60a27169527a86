"""Meshcat replay: the robot's meshes, the desired path, generated paths, the Frenet trihedron
at P and the tracked motion, in a viewer served on loopback or as a self-contained page.

meshcat and Pinocchio's MeshcatVisualizer are imported here only (the ``view`` face).
Paths are drawn as lines plus unlit points, so they keep exact colours in a screenshot; the
points, the trihedron and the marker at P are sized from the chain and the framed view.

Framing (:mod:`tracker.camera`): meshcat's orbit controls always look at the world origin, so
the nodes ``robot`` and ``paths`` are translated by −c, c the point the camera looks at, and the
camera is put where :func:`tracker.camera.best_view` says; :meth:`Scene.project` gives the
same projection.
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

from . import camera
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
TRIHEDRON = 0.15  # [chain sizes] the length of the trihedron's arrows
DESIRED_MARGIN = 0.03  # the desired path runs on this share of the generated paths' span each way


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
        return camera.project(np.asarray(points, dtype=float) + self.shift, self.eye, aspect)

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


@dataclass(frozen=True)
class _LegendCommand:
    """The legend for the live page, sent as meshcat sends its own commands (tracker's
    loopback server stores it; a plain meshcat server answers that it does not know it)."""

    html: str

    def lower(self) -> dict:
        return {"type": LEGEND_COMMAND.decode(), "path": "", "html": self.html}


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

    parts = camera.robot_parts(chain, q0, scene.robot.visual_model)
    framed = np.vstack([*parts, desired, *curves.values(), point[None]] + ([run.points] if run is not None else []))
    if frenet is not None:  # the trihedron's three arrows are framed too
        tip, tangent, normal = (np.asarray(v, dtype=float) for v in frenet)
        arrows = tip + TRIHEDRON * size * np.array([tangent, normal, np.cross(tangent, normal)])
        framed = np.vstack([framed, arrows])
    center, eye = camera.best_view(parts, framed, paths=np.vstack([desired, *curves.values()]))
    scene.move_scene(-center)
    view_height = 2 * np.linalg.norm(eye) * np.tan(np.radians(camera.CAMERA_FOV) / 2)  # at the centre [m]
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
