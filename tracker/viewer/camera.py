"""Where the camera looks from: a scene framed on the robot and the paths.

meshcat's orbit controls always look at the world origin and its camera target cannot be set
from Python, so the scene is moved instead (:meth:`tracker.viewer.view.Scene.move_scene`): the camera
is put at the nearest eye from which every framed point (the robot's visual geometry, the drawn
paths) projects inside the central part of the view, with equal margins (:func:`frame_camera`,
in closed form). Of a ring of candidate directions (:func:`view_directions`), the one that
shows the robot largest (:func:`robot_share`) with the paths unhidden (:func:`hidden_share`)
is taken (:func:`best_view`). The projection is three.js's PerspectiveCamera, meshcat's
default (:func:`project`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence, Set
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..kinematics.chain import Chain

CAMERA_FOV = 75.0  # [deg] meshcat's default camera: vertical field of view
VIEW_DIRECTION = np.array([1.2, -1.05, 0.7])  # from the scene's centre towards the eye
FILL = 0.945  # framed points project inside this fraction of the half-width and lower half-height
FILL_TOP = 0.88  # ... and of the upper half-height, clear of meshcat's "Open Controls" bar
AZIMUTH_STEP = 10.0  # [deg] between candidate viewing directions around Z
ELEVATIONS = (15.0, 25.0, 35.0, 45.0)  # [deg] of the candidate viewing directions above the horizon
NEAREST = 0.3  # [bounding radii] the eye stays at least this far from the nearest framed point
SEARCH_POINTS = 400  # path points on which best_view checks what the robot hides
SHARE_GRID = (96, 128)  # rows, columns of the page raster on which robot_share counts the robot
PAGE_ASPECT = 4 / 3  # the narrowest page (width / height) the camera is framed for


def camera_axes(eye: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward, right and up unit vectors of a camera at ``eye`` looking at the origin, Z up."""
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


def project(points: np.ndarray, eye: np.ndarray, aspect: float) -> np.ndarray:
    r"""Normalized device coordinates of ``points`` for a perspective camera at ``eye`` looking
    at the origin, Z up, vertical field of view CAMERA_FOV (three.js's PerspectiveCamera):

    .. math:: x_{ndc} = \frac{(p - e)\cdot r}{((p - e)\cdot f)\,\tan(\phi/2)\,a}, \quad
              y_{ndc} = \frac{(p - e)\cdot u}{((p - e)\cdot f)\,\tan(\phi/2)}

    with f, r, u the camera's forward, right and up axes, φ the field of view, a the aspect."""
    forward, right, up = camera_axes(eye)
    rel = points - eye
    depth = rel @ forward
    half = np.tan(np.radians(CAMERA_FOV) / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = np.stack([(rel @ right) / (depth * half * aspect), (rel @ up) / (depth * half)], axis=-1)
    ndc[depth <= 1e-9] = np.nan
    return ndc


def frame_camera(
    points: np.ndarray,
    direction: ArrayLike = VIEW_DIRECTION,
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
    :math:`k_\pm = F_\pm \tan(\phi/2)\,a` (F the fills, φ the field of view, a the aspect;
    upwards without a), so the eye may come forward to

    .. math:: e_f \le \min\left(A + \frac{e_r}{k_+},\; B - \frac{e_r}{k_-}\right),\quad
              A = \min_p \left(p_f - \frac{p_r}{k_+}\right),\; B = \min_p \left(p_f + \frac{p_r}{k_-}\right),

    largest at :math:`e_r = (B - A) / (1/k_+ + 1/k_-)`, where the extreme points touch both
    edges. The eye takes the smaller reach of the two axes, and stays NEAREST times the points'
    bounding radius behind the nearest of them (no close-up whose perspective blows one part
    up); on an axis with room to spare it is moved sideways (by bisection) until the margins
    each side are equal. The target is the point of the line of sight at the depth of the
    points' bounding-box centre."""
    points = np.asarray(points, dtype=float)
    unit = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    forward, right, up = camera_axes(unit)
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


def _silhouettes(
    parts: Iterable[ArrayLike], target: np.ndarray, eye: np.ndarray, aspect: float
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """Per part (world points (N, 3)) seen from ``eye`` looking at ``target``: the facet
    equations (n, b) of the convex hull of its projected points (inside: n·c + b ≤ 0), their
    lower and upper corners, and the depth of its nearest point. Parts seen edge-on are left
    out."""
    from scipy.spatial import ConvexHull, QhullError

    forward = camera_axes(eye)[0]
    out = []
    for part in parts:
        rel = np.asarray(part, dtype=float) - target
        ndc = project(rel, eye, aspect)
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


def robot_share(parts: Iterable[ArrayLike], target: np.ndarray, eye: np.ndarray, aspect: float = PAGE_ASPECT) -> float:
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


def hidden_share(
    points: ArrayLike, parts: Iterable[ArrayLike], target: np.ndarray, eye: np.ndarray, aspect: float = PAGE_ASPECT
) -> float:
    """The share of ``points`` (N, 3) the robot may hide, seen from ``eye`` looking at
    ``target``: those inside a part's silhouette and farther than that part's nearest point
    (a conservative test: a point beside a part but in front of its far side counts)."""
    points = np.asarray(points, dtype=float)
    if len(points) == 0:
        return 0.0
    rel = points - target
    ndc = project(rel, eye, aspect)
    depth = (rel - eye) @ camera_axes(eye)[0]
    hidden = np.zeros(len(points), dtype=bool)
    for equations, _, _, nearest in _silhouettes(parts, target, eye, aspect):
        behind = ~hidden & (depth > nearest)
        if behind.any():
            hidden[behind] = _inside(equations, ndc[behind, 0], ndc[behind, 1])
    return float(hidden.mean())


def _hull_points(points: ArrayLike) -> np.ndarray:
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


def best_view(
    parts: Iterable[ArrayLike], framed: ArrayLike, paths: ArrayLike | None = None, aspect: float = PAGE_ASPECT
) -> tuple[np.ndarray, np.ndarray]:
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


def robot_points(chain: Chain, q: ArrayLike, visual: Any = None) -> np.ndarray:
    """Points on the robot's visual geometry at chain coordinates ``q`` (N, 3) [m], world
    frame: its extent, for framing (:func:`robot_parts`, stacked)."""
    return np.vstack(robot_parts(chain, q, visual))


def robot_parts(
    chain: Chain,
    q: ArrayLike,
    visual: Any = None,
    mesh_points: Mapping[str, np.ndarray] | None = None,
    joints: Set[int] | None = None,
) -> list[np.ndarray]:
    """Points on each of the robot's visual geometries at chain coordinates ``q``, world frame
    [m], one (N, 3) array per geometry. ``visual`` is its Pinocchio visual GeometryModel
    (built from the URDF when not given); without one, the origins of the robot's frames.

    A mesh gives its vertices (every ``MESH_STRIDE``-th, enough for an outline) in MESH_SLABS
    slabs, a cylinder its two rims, a sphere three great circles, anything else the corners of
    its bounding box. ``mesh_points`` ({geometry name: points (N, 3) in its frame}) stand for
    the geometries they name (the viewer's meshes, when ``visual`` holds stand-ins); with
    ``joints`` (ids of the full model), only the geometries those joints carry."""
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
    parts: list[np.ndarray] = []
    mesh_points = mesh_points or {}
    for obj, placement in zip(visual.geometryObjects, geometry_data.oMg, strict=True):
        if joints is not None and obj.parentJoint not in joints:
            continue
        local = mesh_points[obj.name][::MESH_STRIDE] if obj.name in mesh_points else _surface_points(obj.geometry)
        points = local @ placement.rotation.T + placement.translation
        parts += _slabs(points) if obj.name in mesh_points or hasattr(obj.geometry, "vertices") else [points]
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


def _surface_points(geometry: Any) -> np.ndarray:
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


# -- framed on the paths (tracker.viewer.view.replay) ------------------------------------------------

PATH_SHARE = 0.5  # with the chain's links framed too, the paths must span this share of the smaller side
PATHS_ALONE = 0.7  # ... else the paths are framed alone, spanning about this share of it
MAX_TILT = 15.0  # [deg] the view's largest angle to the desired path's plane normal (the issue: 30)
MAX_ELEVATION = 72.0  # [deg] no view from higher above (the camera's up is Z: straight down has none)
NEAR_LINK_POINTS = 12  # the links' points nearest the paths framed with them in a close-up
LINE_FLATNESS = 1e-3  # a path whose second spread is below this share of its first is a line


def plane_normal(points: ArrayLike) -> np.ndarray | None:
    """The unit normal of the best-fit plane of ``points`` (N, 3) (the least principal axis), or
    None when they lie on a line (no plane to face)."""
    points = np.asarray(points, dtype=float)
    centred = points - points.mean(axis=0)
    _, spread, axes = np.linalg.svd(centred, full_matrices=False)
    if len(spread) < 3 or spread[0] <= 0 or spread[1] < LINE_FLATNESS * spread[0]:
        return None
    return axes[2] / np.linalg.norm(axes[2])


def principal_axis(points: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    centred = np.asarray(points, dtype=float) - np.mean(points, axis=0)
    return np.linalg.svd(centred, full_matrices=False)[2][0]


def path_directions(desired: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """Candidate viewing directions (unit, from the scene towards the eye) for the desired
    path: its plane normal, either way, and directions tilted from it by MAX_TILT / 2 and
    MAX_TILT at eight azimuths; for a line, the directions perpendicular to it. None higher
    than MAX_ELEVATION above the horizon: a level path (a horizontal circle, its normal
    vertical) is seen from MAX_ELEVATION, 90° − MAX_ELEVATION from face-on, at eight azimuths."""
    normal = plane_normal(desired)
    out = []
    if normal is None:
        axis = principal_axis(desired)
        helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = np.cross(axis, helper)
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        for angle in np.radians(np.arange(0.0, 360.0, 15.0)):
            out.append(np.cos(angle) * u + np.sin(angle) * v)
    else:
        helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = np.cross(normal, helper)
        u /= np.linalg.norm(u)
        v = np.cross(normal, u)
        for sign in (1.0, -1.0):
            out.append(sign * normal)
            for tilt in np.radians([MAX_TILT / 2, MAX_TILT]):
                for angle in np.radians(np.arange(0.0, 360.0, 45.0)):
                    side = np.cos(angle) * u + np.sin(angle) * v
                    out.append(sign * np.cos(tilt) * normal + np.sin(tilt) * side)
    views = np.array(out)
    views /= np.linalg.norm(views, axis=1, keepdims=True)
    keep = np.abs(views[:, 2]) <= np.sin(np.radians(MAX_ELEVATION))  # nor from straight below
    if not np.any(keep):  # a level path: every view within MAX_TILT of its normal is higher than that
        elevation = np.radians(MAX_ELEVATION)  # the views nearest face-on that are left: from above, at the cap
        azimuths = np.radians(np.arange(0.0, 360.0, 45.0))
        return np.column_stack(
            [np.cos(elevation) * np.cos(azimuths), np.cos(elevation) * np.sin(azimuths), np.full(8, np.sin(elevation))]
        )
    return views[keep]


def extent_share(points: ArrayLike, target: np.ndarray, eye: np.ndarray, aspect: float = PAGE_ASPECT) -> float:
    """The larger of the width and height the ``points`` span in the view, as a share of the
    page's smaller side (its height when ``aspect`` >= 1)."""
    ndc = project(np.asarray(points, dtype=float) - target, eye, aspect)
    ndc = ndc[np.all(np.isfinite(ndc), axis=1)]
    if len(ndc) == 0:
        return 0.0
    width, height = np.ptp(ndc[:, 0]) * aspect / 2, np.ptp(ndc[:, 1]) / 2  # in page heights
    return float(max(width, height) / min(1.0, aspect))


def _links_in_view(links: Sequence[ArrayLike], target: np.ndarray, eye: np.ndarray, aspect: float) -> float:
    """The share of the chain's links (points (N, 3) each) with a point inside the view (in
    front of the eye): a view from inside the robot, its hip behind the camera, scores low."""
    if not links:
        return 1.0
    seen = []
    for part in links:
        ndc = project(part - target, eye, aspect)
        seen.append(bool(np.any(np.all(np.abs(ndc) < 1.0, axis=1))))
    return float(np.mean(seen))


def path_views(
    desired: ArrayLike,
    paths: ArrayLike,
    links: Iterable[ArrayLike] = (),
    robot: Iterable[ArrayLike] = (),
    aspect: float = PAGE_ASPECT,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The camera presets of the replay, ``{"paths": (target, eye), "robot": (target, eye)}``,
    both from one direction: the candidate of :func:`path_directions` (within MAX_TILT of the
    desired path's plane normal) from which the robot's parts hide the least of the paths and
    the most of the chain's links are in view, the face-on one among equals, then a view from
    above the horizon.

    "paths" frames the ``paths`` (every drawn point, (N, 3)) with the chain's ``links`` (its
    parts, points (N, 3) each) when the paths then span PATH_SHARE of the page's smaller side at
    least; else the paths alone, on about PATHS_ALONE of it (a 0.1 m path on a 1.5 m robot).
    "robot" frames the whole robot and the paths."""
    desired = np.asarray(desired, dtype=float)
    paths = np.asarray(paths, dtype=float)
    links = [np.asarray(p, dtype=float) for p in links]
    robot = [np.asarray(p, dtype=float) for p in robot]
    normal = plane_normal(desired)
    sample = paths[:: max(1, len(paths) // SEARCH_POINTS)]
    hull_paths = _hull_points(paths)
    occluders = [_hull_points(p) for p in (robot or links)]
    directions = path_directions(desired)
    best, best_score = directions[0], -np.inf  # the first when no score is a number
    for direction in directions:
        target, eye = frame_camera(hull_paths, direction, aspect=aspect)
        visible = 1.0 - hidden_share(sample, occluders, target, eye, aspect) if occluders else 1.0
        face_on = 1.0 if normal is None else abs(float(direction @ normal))
        score = visible + _links_in_view(links, target, eye, aspect) + 0.02 * face_on + 0.01 * (direction[2] >= 0.0)
        if score > best_score:
            best, best_score = direction, score
    with_links = _hull_points(np.vstack([paths, *links])) if links else hull_paths
    target, eye = frame_camera(with_links, best, aspect=aspect)
    if extent_share(paths, target, eye, aspect) < PATH_SHARE:
        centre = 0.5 * (paths.min(axis=0) + paths.max(axis=0))
        inflated = centre + (hull_paths - centre) * (FILL / PATHS_ALONE)
        if links:  # and the links' points nearest the paths (the tracked link's end at P)
            every = np.vstack(links)
            nearest = every[np.argsort(np.linalg.norm(every - centre, axis=1))[:NEAR_LINK_POINTS]]
            inflated = np.vstack([inflated, nearest])
        target, eye = frame_camera(inflated, best, aspect=aspect)
    whole = _hull_points(np.vstack([paths, *robot])) if robot else with_links
    return {"paths": (target, eye), "robot": frame_camera(whole, best, aspect=aspect)}
