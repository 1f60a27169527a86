"""Meshcat replay: the robot's meshes, the desired path, generated paths, the Frenet trihedron
at P and the tracked motion, in a viewer served on loopback or as a self-contained page; for a
pose path, the tool's frame as small triads along the desired path and the run.

meshcat is imported here only (the ``view`` face); the robot is drawn by :class:`RobotVisuals`.
Paths are drawn as lines plus unlit points, over the robot (no depth test), so they keep exact
colours in a screenshot and no link hides them; the points and the marker at P are sized from
the framed view, the trihedron from the paths. Meshes are light (:mod:`tracker.viewer.meshes`: read
once per file, decimated, binary): go1's page went from 163 MB to 7.7 MB.

Framing (:mod:`tracker.viewer.camera`): meshcat's orbit controls always look at the world origin, so
the nodes ``robot`` and ``paths`` are translated by −c, c the point the camera looks at, and the
camera is put where :func:`tracker.viewer.camera.path_views` says (on the paths; a second preset on
the whole robot, switched by the page's buttons); :meth:`Scene.project` gives the same
projection.
"""

from __future__ import annotations

import contextlib
import html
import io
import json
import os
import subprocess
from collections.abc import Callable, Mapping, Sequence, Set
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ViewerError
from ..files import PathInput, atomic_write_text
from ..kinematics.chain import Chain
from ..tracking.generated import GeneratedPath, chain_size
from . import camera
from ._loopback_server import LEGEND_COMMAND
from .server import start_server, stop_server

if TYPE_CHECKING:  # for the annotations only
    from ..paths.base import Path
    from ..pose.orientation import PosePath
    from ..tracking.result import TrackResult

# colours (0xRRGGBB): desired path, generated paths of orders 1.., trihedron T, N, B, P marker
DESIRED_COLOR = 0x000000
ORDER_COLORS = {1: 0xFF0000, 2: 0x00C800, 3: 0x0000FF, 4: 0xFF8C00, 5: 0xC800C8, 6: 0x00C8C8}
FRAME_COLORS = (0xFF00FF, 0x00FFFF, 0xFFFF00)
POINT_SIZE = 0.02  # [m] default size of a path's points
MARKER_COLOR = 0x303030  # the sphere at P
TRIHEDRON = 0.15  # [chain sizes] the length of the trihedron's arrows
DESIRED_MARGIN = 0.03  # the desired path runs on this share of the generated paths' span each way
TRACKED_COLOR = 0x8B4513  # the tracked run's poses (brown: no order's colour, nor the trihedron's)
TRACKED_MARKS = 40  # at most this many of its poses are marked
TRACKED_SIZE = 2.6  # [path dots] a marked pose's size: it stands out of the desired path's line
# the tool's frame (a pose path): axes x, y, z in red, green, blue; light along the desired path
TOOL_COLORS = (0xFF0000, 0x00B400, 0x0000FF)
DESIRED_TOOL_COLORS = (0xFF9090, 0x80D880, 0x9090FF)
TRIAD_MARKS = 12  # at most this many triads along the desired path, and as many along the run
TRIAD = 0.05  # [view heights] the length of a triad's axes (about 37 px on a 750 px page)


def _meshcat() -> tuple[Any, Any, Any, type[RobotVisuals]]:
    try:
        import meshcat
        import meshcat.geometry as g
        from meshcat.animation import Animation
    except ImportError as e:
        raise ImportError(
            "meshcat not found (a dependency of tracker): reinstall tracker or `pip install meshcat`"
        ) from e
    return meshcat, g, Animation, RobotVisuals


class RobotVisuals:
    """The robot's visuals in a Meshcat viewer: one node per geometry of Pinocchio's visual
    model under ``robot/visuals``, placed at a configuration of the full model by
    :meth:`display` (what Pinocchio's MeshcatVisualizer does, without importing
    ``pinocchio.visualize``, whose other viewers import trimesh: 2.2 s). ``viewer`` may be
    swapped for an animation frame, which then records the placements."""

    def __init__(self, viewer: Any, model: Any, visual_model: Any) -> None:
        self.viewer, self.model, self.visual_model = viewer, model, visual_model
        self.data, self.visual_data = model.createData(), visual_model.createData()
        self.extra: dict = {}  # geometry name -> a transform after its placement (meshcat's Y-up cylinders)
        self.mesh_points: dict = {}  # geometry name -> its mesh's points in its own frame

    @staticmethod
    def node(obj: Any) -> str:
        return f"robot/visuals/{obj.name}"

    def add_primitive(self, obj: Any, g: Any) -> None:
        """A box, cylinder, capsule (drawn as its cylinder and two spheres) or sphere of the URDF."""
        import coal

        shape, material = obj.geometry, _material(obj, g)
        node = self.viewer[self.node(obj)]
        if isinstance(shape, coal.Box):
            node.set_object(g.Box(list(2 * np.asarray(shape.halfSide, dtype=float))), material)
        elif isinstance(shape, coal.Sphere):
            node.set_object(g.Sphere(float(shape.radius)), material)
        elif isinstance(shape, (coal.Cylinder, coal.Capsule)):
            node["body"].set_object(g.Cylinder(2 * float(shape.halfLength), float(shape.radius)), material)
            if isinstance(shape, coal.Capsule):
                for end, sign in (("top", 1.0), ("bottom", -1.0)):
                    node[end].set_object(g.Sphere(float(shape.radius)), material)
                    node[end].set_transform(_translation([0.0, sign * float(shape.halfLength), 0.0]))
            turn = np.eye(4)  # meshcat's cylinder runs along Y, the URDF's along Z
            turn[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]
            self.extra[obj.name] = turn

    def display(self, q_full: ArrayLike) -> None:
        import pinocchio as pin

        pin.forwardKinematics(self.model, self.data, q_full)
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.visual_data)
        for obj, placement in zip(self.visual_model.geometryObjects, self.visual_data.oMg, strict=True):
            transform = placement.homogeneous
            if obj.name in self.extra:
                transform = transform @ self.extra[obj.name]
            self.viewer[self.node(obj)].set_transform(transform)


def _translation(vector: ArrayLike) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, 3] = vector
    return transform


@dataclass
class Scene:
    """A live Meshcat scene: ``viewer`` (meshcat.Visualizer) and ``robot`` (Pinocchio's
    visuals, :class:`RobotVisuals`; None in a scene of the paths alone)."""

    viewer: Any  # meshcat.Visualizer (imported only when a scene is made)
    robot: RobotVisuals | None
    chain: Chain
    server: subprocess.Popen | None = field(default=None, repr=False)
    legend: list = field(default_factory=list)  # (label, colour 0xRRGGBB) shown on the page
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))  # world -> scene translation
    eye: np.ndarray | None = None  # camera position in scene coordinates (target: the origin)
    views: dict = field(default_factory=dict)  # camera presets: name -> (scene shift, eye)
    playable: bool = False  # an animation to play and pause
    drawn: dict = field(default_factory=dict)  # name -> the points (N, 3) of what was drawn [m, world]
    triads: dict = field(default_factory=dict)  # name -> (points (N, 3), rotations (N, 3, 3)) drawn as triads

    @property
    def url(self) -> str:
        return self.viewer.url()

    def display(self, q: ArrayLike) -> None:
        if self.robot is not None:  # None: a scene of the paths alone (no meshes loaded)
            self.robot.display(self.chain.full_configuration(q))

    def robot_parts(self, q: ArrayLike, joints: Set[int] | None = None) -> list[np.ndarray]:
        """Points on each of the robot's visuals at chain coordinates ``q`` (world frame), as
        loaded in this scene (only those ``joints`` carry, when given); the origins of the
        robot's frames when no mesh is loaded."""
        if self.robot is None:
            return camera.robot_parts(self.chain, q, visual=_NO_GEOMETRY)
        return camera.robot_parts(self.chain, q, self.robot.visual_model, self.robot.mesh_points, joints=joints)

    def show_robot(self, visible: bool) -> None:
        self.viewer["robot"].set_property("visible", bool(visible))

    def add_path(self, name: str, points: np.ndarray, color: int, size: float = POINT_SIZE) -> None:
        """A polyline plus points of ``size`` [m] through ``points`` (N, 3)."""
        _, g, _, _ = _meshcat()
        pts = np.asarray(points, dtype=np.float32).T
        node = self.viewer["paths"][name]
        node["line"].set_object(g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=color, linewidth=3, **ON_TOP)))
        node["points"].set_object(
            g.Points(g.PointsGeometry(pts, color=np.tile(_rgb(color), (pts.shape[1], 1)).T), _points_material(size))
        )

    def add_points(self, name: str, points: np.ndarray, color: int, size: float) -> None:
        """Unlit points of ``size`` [m] at ``points`` (N, 3), no line between them."""
        _, g, _, _ = _meshcat()
        pts = np.asarray(points, dtype=np.float32).T
        self.viewer["paths"][name].set_object(
            g.Points(g.PointsGeometry(pts, color=np.tile(_rgb(color), (pts.shape[1], 1)).T), _points_material(size))
        )

    def add_trihedron(
        self, point: ArrayLike, tangent: np.ndarray, normal: np.ndarray, length: float = 0.3, size: float = POINT_SIZE
    ) -> None:
        """The Frenet trihedron T, N, B at P: three segments of ``length`` [m], drawn with
        points of ``size`` [m] (over the paths, so none hides under them)."""
        binormal = np.cross(tangent, normal)
        for name, vec, color in zip("TNB", (tangent, normal, binormal), FRAME_COLORS, strict=False):
            if np.linalg.norm(vec) < 1e-12:  # no normal on a straight line
                continue
            seg = np.linspace(0.0, length, 24)[:, None] * np.asarray(vec)[None, :] + np.asarray(point)
            self.add_path(f"frenet_{name}", seg, color, size=size)

    def add_triads(
        self, name: str, points: ArrayLike, rotations: ArrayLike, length: float, colors: Sequence[int] = TOOL_COLORS
    ) -> None:
        """Frames as triads: at each of ``points`` (N, 3) the axes x, y, z of ``rotations``
        (N, 3, 3), segments of ``length`` [m] in ``colors`` (:func:`triad_segments`); kept in
        :attr:`drawn` as ``{name}_x`` … (the segments' ends) and :attr:`triads` (the frames)."""
        _, g, _, _ = _meshcat()
        self.triads[name] = (np.asarray(points, dtype=float), np.asarray(rotations, dtype=float))
        for axis, segments, color in zip("xyz", triad_segments(points, rotations, length), colors, strict=True):
            node = self.viewer["paths"][f"{name}_{axis}"]
            pts = np.asarray(segments, dtype=np.float32).T
            node.set_object(
                g.LineSegments(g.PointsGeometry(pts), g.LineBasicMaterial(color=color, linewidth=3, **ON_TOP))
            )
            self.drawn[f"{name}_{axis}"] = segments

    def add_marker(self, name: str, point: ArrayLike, radius: float, color: int = MARKER_COLOR) -> None:
        """A sphere of ``radius`` [m] at ``point`` (P at the start pose)."""
        _, g, _, _ = _meshcat()
        node = self.viewer["paths"][name]
        node.set_object(g.Sphere(radius), g.MeshLambertMaterial(color=color, **ON_TOP))
        transform = np.eye(4)
        transform[:3, 3] = point
        node.set_transform(transform)

    def animate(self, q_path: np.ndarray, fps: int = 30, max_frames: int = 300, play: bool = True) -> None:
        """The tracked motion as a Meshcat animation (played in the page, also when exported;
        with ``play=False`` the page opens on the first pose and plays from its controls)."""
        _, _, Animation, _ = _meshcat()
        if self.robot is None:  # nothing moves in a scene of the paths alone
            return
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

    def look_from(self, eye: ArrayLike) -> None:
        """Camera at ``eye`` (scene coordinates, Z up), looking at the scene's origin (meshcat's
        orbit controls always target it)."""
        eye = np.asarray(eye, dtype=float)
        self.eye = eye
        # meshcat's camera node is Y-up: (x, y, z)_world -> (x, z, -y)
        self.viewer["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(eye[0]), float(eye[2]), float(-eye[1])]
        )

    def move_scene(self, shift: ArrayLike) -> None:
        """Translate the robot and the paths by ``shift`` [m] (world -> scene coordinates)."""
        self.shift = np.asarray(shift, dtype=float)
        transform = np.eye(4)
        transform[:3, 3] = self.shift
        for node in ("robot", "paths"):
            self.viewer[node].set_transform(transform)

    def project(self, points: ArrayLike, aspect: float = 1.0) -> np.ndarray:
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
            f'z-index:10">{rows}{self._controls_html()}</div>'
        )

    def _controls_html(self) -> str:
        """Buttons under the legend: one per camera preset (the paths first), and play / pause
        when the run is animated. They send the page's viewer the commands meshcat itself sends
        (the scene's shift, the camera's position), so they work offline and on the live page."""
        if not self.views and not self.playable:
            return ""
        views = {
            name: {"shift": [float(x) for x in shift], "eye": [float(eye[0]), float(eye[2]), float(-eye[1])]}
            for name, (shift, eye) in self.views.items()
        }
        nodes = [self.viewer[node].path.lower() for node in ("robot", "paths")]
        buttons = "".join(
            f'<button type="button" onclick="trackerView({json.dumps(name)})">{html.escape(name)}</button> '
            for name in views
        )
        if self.playable:
            buttons += '<button type="button" id="tracker-play" onclick="trackerPlay()">play / pause</button>'
        script = (
            f"var trackerViews = {json.dumps(views)}; var trackerNodes = {json.dumps(nodes)};"
            "function trackerView(name) { var v = trackerViews[name];"
            " var m = new Float32Array([1,0,0,0, 0,1,0,0, 0,0,1,0, v.shift[0], v.shift[1], v.shift[2], 1]);"
            " trackerNodes.forEach(function (p) {"
            " viewer.handle_command({type: 'set_transform', path: p, matrix: m}); });"
            " viewer.handle_command({type: 'set_property', path: '/Cameras/default/rotated/<object>',"
            " property: 'position', value: v.eye}); }"
            "function trackerPlay() { var a = viewer.animator; if (a.playing) { a.pause(); } else { a.play(); } }"
        )
        return f'<div id="tracker-controls" style="margin-top:4px">view: {buttons}</div><script>{script}</script>'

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

    def save_html(self, file: PathInput) -> FilePath:
        """Write the scene as one self-contained page (works offline, no server needed), atomically:
        a full disk or a Ctrl-C leaves no half-written page (:func:`tracker.files.atomic_write`)."""
        return atomic_write_text(file, self.static_html(), "HTML page")

    def close(self) -> None:
        """Stop this scene's Meshcat server (also done at exit, on SIGTERM and on Ctrl-C)."""
        if self.server is not None:
            stop_server(self.server)


class _NoGeometry:
    ngeoms = 0


_NO_GEOMETRY = _NoGeometry()


@dataclass(frozen=True)
class _LegendCommand:
    """The legend for the live page, sent as meshcat sends its own commands (tracker's
    loopback server stores it; a plain meshcat server answers that it does not know it)."""

    html: str

    def lower(self) -> dict[str, str]:
        return {"type": LEGEND_COMMAND.decode(), "path": "", "html": self.html}


# the paths are drawn over the robot: no depth test, and in three.js's pass for transparent
# objects, after every opaque mesh (a link in front of a path never hides it)
ON_TOP = {"depthTest": False, "transparent": True}


def _points_material(size: float) -> Any:
    _, g, _, _ = _meshcat()

    class _OnTopPoints(g.PointsMaterial):  # type: ignore[name-defined]  # meshcat's, imported here
        def lower(self, object_data: Any) -> dict[str, Any]:
            return {**super().lower(object_data), **ON_TOP}

    return _OnTopPoints(size=size)


def triad_segments(points: ArrayLike, rotations: ArrayLike, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The segments of triads: for axis k (x, y, z), (2N, 3) ends p_i, p_i + ``length`` R_i e_k,
    R_i e_k being column k of ``rotations[i]`` (the frame's axis k in the world)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    out = []
    for k in range(3):
        ends = np.empty((2 * len(points), 3))
        ends[0::2] = points
        ends[1::2] = points + length * rotations[:, :, k]
        out.append(ends)
    return out[0], out[1], out[2]


def marked(count: int, most: int) -> np.ndarray:
    """Indices of at most ``most`` of ``count`` items, evenly spread, the first and the last among them."""
    return np.unique(np.linspace(0, count - 1, min(count, most)).astype(int))


def _rgb(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255], dtype=np.float32) / 255.0


def open_scene(
    chain: Chain,
    q: ArrayLike | None = None,
    grid: bool = False,
    robot: bool = True,
    progress: Callable[[str], object] | None = None,
) -> Scene:
    """Start a Meshcat server on 127.0.0.1 and load the robot's visual meshes, light
    (:func:`load_robot`); with ``robot=False`` no mesh at all (the paths alone). ``progress``
    (a callable taking one line of text) hears what is being done."""
    meshcat, _, _, _ = _meshcat()
    say = progress or (lambda _line: None)
    server, zmq_url, _ = start_server()
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; the CLI prints its own line
        viewer = meshcat.Visualizer(zmq_url=zmq_url)
    visualizer = None
    if robot:
        try:
            visualizer = load_robot(viewer, chain, say)
        except ViewerError:
            stop_server(server)
            raise
    viewer["/Grid"].set_property("visible", grid)
    viewer["/Axes"].set_property("visible", grid)
    scene = Scene(viewer, visualizer, chain, server)
    scene.display(chain.reference_coordinates() if q is None else q)
    return scene


MESH_STAND_IN = 1e-6  # [m] the box that stands for a mesh in the geometry Pinocchio builds


def visual_model(chain: Chain) -> tuple[Any, dict[str, tuple[str, np.ndarray]]]:
    """The robot's visual geometry (Pinocchio's GeometryModel: placements, colours, boxes,
    cylinders and spheres) with every mesh replaced by a tiny box, and ``{geometry name: (mesh
    file, scale)}``: the meshes are read later, once per file (:func:`load_robot`), not once
    per link and again for the collision model (go1: 10.5 s before its page had a triangle)."""
    import xml.etree.ElementTree as ElementTree

    import pinocchio as pin

    try:
        root = ElementTree.parse(str(chain.urdf_path)).getroot()
    except (ElementTree.ParseError, OSError) as e:
        raise ViewerError(f"could not read {chain.urdf_path} for its visual meshes: {e}") from e
    meshes = {}
    for link in root.iter("link"):
        for index, visual in enumerate(link.findall("visual")):
            geometry = visual.find("geometry")
            mesh = geometry.find("mesh") if geometry is not None else None
            if geometry is None or mesh is None:
                continue
            scale = [float(x) for x in (mesh.get("scale") or "1 1 1").split()]
            meshes[f"{link.get('name')}_{index}"] = (
                _mesh_file(mesh.get("filename", ""), chain),
                np.array(scale * 3 if len(scale) == 1 else scale),
            )
            geometry.remove(mesh)
            ElementTree.SubElement(geometry, "box", size=" ".join([str(MESH_STAND_IN)] * 3))
    try:
        visual = pin.buildGeomFromUrdfString(
            chain.full_model,
            ElementTree.tostring(root, encoding="unicode"),
            pin.GeometryType.VISUAL,
            package_dirs=chain.package_dirs,
        )
    except (RuntimeError, ValueError, OSError) as e:
        raise ViewerError(f"could not load the visual geometry of {chain.urdf_path}: {str(e).strip()[:300]}") from e
    return visual, {name: m for name, m in meshes.items() if visual.existGeometryName(name)}


def _mesh_file(filename: str, chain: Chain) -> str:
    """A URDF mesh file name resolved as Pinocchio does: ``package://PKG/...`` in the package
    folders, ``file://`` and relative names beside the URDF."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        for folder in chain.package_dirs:
            for candidate in (os.path.join(folder, rest), os.path.join(folder, rest.split("/", 1)[-1])):
                if os.path.isfile(candidate):
                    return os.path.normpath(candidate)
        raise ViewerError(
            f"mesh {filename} of {chain.urdf_path} is in none of the package folders {chain.package_dirs}"
        )
    path = filename[len("file://") :] if filename.startswith("file://") else filename
    path = path if os.path.isabs(path) else os.path.join(os.path.dirname(str(chain.urdf_path)), path)
    if not os.path.isfile(path):
        raise ViewerError(f"mesh {filename} of {chain.urdf_path} not found (looked for {path})")
    return os.path.normpath(path)


def chain_links(chain: Chain, model: Any) -> set[int]:
    """The joints of the full model whose links the chain moves: its joints and every joint
    below them."""
    joints = {model.getJointId(name) for name in chain.joint_names if model.existJointName(name)}
    moved = set()
    for j in range(1, model.njoints):
        k = j
        while k > 0 and k not in joints:
            k = model.parents[k]
        if k > 0:
            moved.add(j)
    return moved


def load_robot(viewer: Any, chain: Chain, say: Callable[[str], object] = lambda _line: None) -> RobotVisuals:
    """The robot's visuals (:class:`RobotVisuals`, no collision geometry), each mesh file read
    once however many links use it and sent as binary triangles decimated by
    :mod:`tracker.viewer.meshes`: the chain's links in detail, the rest as context."""
    from . import meshes

    _, g, _, _ = _meshcat()
    visual, mesh_files = visual_model(chain)
    robot = RobotVisuals(viewer, chain.full_model, visual)
    moved = chain_links(chain, chain.full_model)
    objects = list(visual.geometryObjects)

    def key(obj: Any) -> tuple[str, tuple[float, ...], bool]:
        file, scale = mesh_files[obj.name]
        return file, tuple(np.round(scale, 12)), obj.parentJoint in moved

    loaded: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
    for obj in objects:
        if obj.name in mesh_files and key(obj)[:2] not in loaded:
            file, scale = mesh_files[obj.name]
            say(f"reading mesh file {len(loaded) + 1}: {os.path.basename(file)}")
            try:
                loaded[key(obj)[:2]] = meshes.read(file, scale)
            except (RuntimeError, ValueError, OSError) as e:
                raise ViewerError(f"could not read mesh {file} of {chain.urdf_path}: {str(e).strip()[:300]}") from e
    counts = {key(o): len(loaded[key(o)[:2]][1]) for o in objects if o.name in mesh_files}
    budget = meshes.budgets(counts, {k for k in counts if k[2]})
    say(
        f"sending {len(objects)} visuals ({len(loaded)} mesh files, {sum(counts.values()):,} triangles "
        f"decimated to {sum(budget.values()):,} at most)"
    )
    decimated: dict = {}
    for obj in objects:
        if obj.name not in mesh_files:
            robot.add_primitive(obj, g)
            continue
        k = key(obj)
        if k not in decimated:
            vertices, faces = meshes.decimate(*loaded[k[:2]], budget[k])  # scaled: the stand-in box is not
            decimated[k] = (meshes.mesh_geometry(vertices, faces), vertices)
        geometry, vertices = decimated[k]
        viewer[robot.node(obj)].set_object(geometry, _material(obj, g))
        robot.mesh_points[obj.name] = vertices
    return robot


def _material(obj: Any, g: Any) -> Any:
    """The URDF's colour of a geometry as Pinocchio's own loader gives it."""
    import pinocchio as pin

    def to_int(rgba: Any) -> int:
        return int(rgba[0] * 255) * 256**2 + int(rgba[1] * 255) * 256 + int(rgba[2] * 255)

    rgba = obj.meshColor
    material = g.MeshPhongMaterial(color=to_int(rgba))
    if float(rgba[3]) != 1.0:
        material.transparent = True
        material.opacity = float(rgba[3])
    if obj.overrideMaterial and isinstance(obj.meshMaterial, pin.GeometryPhongMaterial):
        material.emissive = to_int(obj.meshMaterial.meshEmissionColor)
        material.specular = to_int(obj.meshMaterial.meshSpecularColor)
        material.shininess = obj.meshMaterial.meshShininess * 100.0
    return material


def _add_tool_frames(scene: Scene, pose_path: PosePath, run: Any, span: tuple[float, float], length: float) -> None:
    """The triads of the desired pose over arc lengths ``span`` [m] (within the pose path's), and
    of the run's poses when it has their rotations (a pose run)."""
    lo, hi = max(span[0], pose_path.s_range[0]), min(span[1], pose_path.s_range[1])
    s = np.linspace(lo, hi, TRIAD_MARKS)
    rotations = np.array([pose_path.rotation(float(v)) for v in s])
    scene.add_triads("tool_desired", pose_path.path.positions(s), rotations, length, DESIRED_TOOL_COLORS)
    scene.legend += [(f"desired tool {a}", c) for a, c in zip("xyz", DESIRED_TOOL_COLORS, strict=True)]
    if run is not None and getattr(run, "rotations", None) is not None and len(run.rotations) == len(run.points):
        idx = marked(len(run.points), TRIAD_MARKS)
        scene.add_triads("tool_tracked", run.points[idx], run.rotations[idx], length, TOOL_COLORS)
        scene.legend += [(f"tracked tool {a}", c) for a, c in zip("xyz", TOOL_COLORS, strict=True)]


def replay(
    chain: Chain,
    path: Path,
    q0: ArrayLike,
    generated: Mapping[int, GeneratedPath | ArrayLike],
    run: TrackResult | None = None,
    frenet: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    play: bool = False,
    robot: bool = True,
    progress: Callable[[str], object] | None = None,
    pose_path: PosePath | None = None,
) -> Scene:
    """A scene with the desired path, the generated paths ``generated[order]`` (a
    :class:`~tracker.tracking.generated.GeneratedPath`, or points (N, 3)), the trihedron
    ``frenet = (P, T, N)``, a sphere at P at the start pose, and the run's motion animated
    when ``run`` is given (its poses marked along the path).

    The desired path is drawn over the arc length the generated paths cover (DESIRED_MARGIN of
    it more each way; a quarter of the chain's size each way when nothing is generated) and
    over the run. The camera looks at the paths, within :data:`tracker.viewer.camera.MAX_TILT` of the
    desired path's plane normal, from where the robot hides the least of them
    (:func:`tracker.viewer.camera.path_views`); a second preset frames the whole robot. The page's
    buttons switch the two and play or pause the run; it opens on the start pose, paused
    (``play=True``: playing). ``robot=False``: no meshes at all. ``progress`` (a callable
    taking one line of text) hears what is being done.

    With ``pose_path`` (a :class:`tracker.pose.PosePath` whose position path is ``path``), the
    tool's frame is drawn as triads (:meth:`Scene.add_triads`, :data:`TOOL_COLORS`): R_d(s) at
    :data:`TRIAD_MARKS` evenly spaced s of the drawn desired path (light), and the run's own
    rotations at as many of its poses; their size is :data:`TRIAD` of the framed view's height.
    """
    say = progress or (lambda _line: None)
    scene = open_scene(chain, q0, robot=robot, progress=say)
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

    say("framing the paths")
    drawn = np.vstack([desired, *curves.values(), point[None]] + ([run.points] if run is not None else []))
    path_size = float(np.linalg.norm(np.ptp(drawn, axis=0))) or size
    arrow = TRIHEDRON * min(size, path_size)  # the trihedron sized for the paths it sits on
    if frenet is not None:  # the trihedron's three arrows are framed too
        tip, tangent, normal = (np.asarray(v, dtype=float) for v in frenet)
        drawn = np.vstack([drawn, tip + arrow * np.array([tangent, normal, np.cross(tangent, normal)])])
    moved = chain_links(chain, chain.full_model)
    links = scene.robot_parts(q0, joints=moved) if robot else []
    parts = scene.robot_parts(q0) if robot else []
    views = camera.path_views(desired, drawn, links=links, robot=parts)
    center, eye = views["paths"]
    scene.views = {
        "paths": (-center, eye),
        "whole robot": (-views["robot"][0], views["robot"][1]),
    }
    scene.move_scene(-center)
    view_height = 2 * np.linalg.norm(eye) * np.tan(np.radians(camera.CAMERA_FOV) / 2)  # at the centre [m]
    dot = 0.006 * view_height  # ≈ 4 px on a 750 px page

    scene.add_path("desired", desired, DESIRED_COLOR, size=dot)
    scene.drawn["desired"] = desired
    scene.legend.append(("desired path", DESIRED_COLOR))
    for order, pts in curves.items():
        color = ORDER_COLORS.get(order, 0x808080)
        scene.add_path(f"order_{order}", pts, color, size=dot)
        scene.legend.append((f"generated path, order {order}", color))
    if run is not None:
        poses = run.points[marked(len(run.points), TRACKED_MARKS)]
        scene.add_points("tracked", poses, TRACKED_COLOR, size=TRACKED_SIZE * dot)
        scene.legend.append(("tracked run (dots at its poses)", TRACKED_COLOR))
    if frenet is not None:
        scene.add_trihedron(*frenet, length=arrow, size=0.8 * dot)
        scene.legend += [("tangent T", FRAME_COLORS[0]), ("normal N", FRAME_COLORS[1]), ("binormal B", FRAME_COLORS[2])]
    if pose_path is not None:
        _add_tool_frames(scene, pose_path, run, (max(lo, first), min(hi, last)), TRIAD * view_height)
    scene.add_marker("P", point, radius=1.6 * dot)
    scene.legend.append(("P at the start pose", MARKER_COLOR))
    if run is not None and robot:
        say(f"animating {len(run.q)} poses")
        scene.animate(run.q, play=play)
        scene.playable = True
    scene.look_from(eye)
    scene.publish_legend()
    return scene
