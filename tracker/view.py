"""Meshcat replay: the robot's meshes, the desired path, generated paths, the Frenet trihedron
at P and the tracked motion, in a viewer served on loopback or as a self-contained page.

meshcat and Pinocchio's MeshcatVisualizer are imported here only (the ``view`` face).
Paths are drawn as lines plus unlit points (about 2 cm wide), so they stay visible at any
zoom and keep exact colours in a screenshot.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path as FilePath

import numpy as np

from .chain import Chain
from .exceptions import ViewerError
from .files import atomic_write_text

# colours (0xRRGGBB): desired path, generated paths of orders 1.., trihedron T, N, B, P marker
DESIRED_COLOR = 0x000000
ORDER_COLORS = {1: 0xFF0000, 2: 0x00C800, 3: 0x0000FF, 4: 0xFF8C00, 5: 0xC800C8, 6: 0x00C8C8}
FRAME_COLORS = (0xFF00FF, 0x00FFFF, 0xFFFF00)
POINT_SIZE = 0.02  # [m]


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
        node["points"].set_object(g.Points(g.PointsGeometry(pts, color=np.tile(_rgb(color), (pts.shape[1], 1)).T),
                                           g.PointsMaterial(size=size)))

    def add_trihedron(self, point, tangent, normal, length: float = 0.3) -> None:
        """The Frenet trihedron T, N, B at P, as three short segments."""
        binormal = np.cross(tangent, normal)
        for name, vec, color in zip("TNB", (tangent, normal, binormal), FRAME_COLORS):
            seg = np.linspace(0.0, length, 16)[:, None] * np.asarray(vec)[None, :] + np.asarray(point)
            self.add_path(f"frenet_{name}", seg, color, size=POINT_SIZE * 0.75)

    def animate(self, q_path: np.ndarray, fps: int = 30, max_frames: int = 300) -> None:
        """The tracked motion as a Meshcat animation (played in the page, also when exported)."""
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
        self.viewer.set_animation(anim, play=True, repetitions=0)

    def look_from(self, eye) -> None:
        """Camera at ``eye`` (world coordinates, Z up), looking at the origin: meshcat's orbit
        controls always target the origin of the scene (here the robot's base)."""
        eye = np.asarray(eye, dtype=float)
        # meshcat's camera node is Y-up: (x, y, z)_world -> (x, z, -y)
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(eye[0]), float(eye[2]), float(-eye[1])])

    def static_html(self) -> str:
        return self.viewer.static_html()

    def save_html(self, file) -> FilePath:
        """Write the scene as one self-contained page (works offline, no server needed), atomically:
        a full disk or a Ctrl-C leaves no half-written page (:func:`tracker.files.atomic_write`)."""
        return atomic_write_text(file, self.static_html(), "HTML page")

    def close(self) -> None:
        """Stop this scene's Meshcat server (also done at exit, on SIGTERM and on Ctrl-C)."""
        if self.server is not None:
            _stop_server(self.server)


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
            signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _on_sigterm)


def start_server() -> tuple[subprocess.Popen, str, str]:
    """Start meshcat's server on 127.0.0.1 (web and zmq) as a child process; returns it with its
    zmq and web URLs. It is ended at exit, on SIGTERM, and by itself if this process dies."""
    proc = subprocess.Popen([sys.executable, "-u", str(_SERVER_SCRIPT), str(os.getpid())],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            start_new_session=True)  # a Ctrl-C reaches us, and we end it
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
        raise ViewerError(f"the Meshcat server did not start within {SERVER_START_TIMEOUT:g} s "
                          f"(exit code {proc.poll()}); try `python -m meshcat.servers.zmqserver` to see why")
    return proc, urls["zmq_url"], urls["web_url"]


def open_scene(chain: Chain, q=None, grid: bool = False) -> Scene:
    """Start a Meshcat server on 127.0.0.1 and load the robot's visual meshes."""
    import pinocchio as pin

    meshcat, _, _, MeshcatVisualizer = _meshcat()
    server, zmq_url, _ = start_server()
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; the CLI prints its own line
        viewer = meshcat.Visualizer(zmq_url=zmq_url)
    try:
        visual = pin.buildGeomFromUrdf(chain.full_model, chain.urdf_path, pin.GeometryType.VISUAL,
                                       package_dirs=chain.package_dirs)
        robot = MeshcatVisualizer(chain.full_model, visual, visual)
        robot.initViewer(viewer=viewer)
        robot.loadViewerModel(rootNodeName="robot")
    except (RuntimeError, ValueError, OSError) as e:  # a missing mesh, an unresolvable package:// URI
        _stop_server(server)
        raise ViewerError(f"could not load the visual meshes of {chain.urdf_path} (package folders "
                          f"{chain.package_dirs}): {str(e).strip()[:300]}") from e
    viewer["/Grid"].set_property("visible", grid)
    viewer["/Axes"].set_property("visible", grid)
    scene = Scene(viewer, robot, chain, server)
    scene.display(chain.reference_coordinates() if q is None else q)
    return scene


def replay(chain: Chain, path, q0, generated: dict, run=None, frenet=None) -> Scene:
    """A scene with the desired path (sampled over the run, or near P), the generated paths
    ``generated[order] = points (N, 3)``, the trihedron ``frenet = (P, T, N)``, and the run's
    motion animated when ``run`` is given. The camera frames everything."""
    scene = open_scene(chain, q0)
    point = chain.position(q0)
    # the desired path over the generated paths' extent each way from P, and over the run
    span = max((np.ptp(p, axis=0).max() for p in generated.values()), default=1.0)
    near = path.closest(point).s
    first, last = near - span, near + span
    if run is not None:
        first, last = min(first, run.s.min()), max(last, run.s.max())
    lo, hi = path.s_range
    s = np.linspace(max(lo, first), min(hi, last), 600)
    desired = path.positions(s)
    scene.add_path("desired", desired, DESIRED_COLOR)
    for order, pts in sorted(generated.items()):
        scene.add_path(f"order_{order}", pts, ORDER_COLORS.get(order, 0x808080))
    if frenet is not None:
        scene.add_trihedron(*frenet)
    if run is not None:
        scene.add_path("tracked", run.points, 0x808080, size=POINT_SIZE * 0.5)
        scene.animate(run.q)
    everything = np.vstack([desired, *generated.values(), point[None], np.zeros((1, 3))])
    center = 0.5 * (everything.min(axis=0) + everything.max(axis=0))
    radius = max(float(np.ptp(everything, axis=0).max()), 0.5)
    scene.look_from(center + radius * np.array([1.2, -1.05, 0.7]))  # the orbit target stays the origin
    return scene
