"""Light robot meshes for the viewer: each mesh file's triangles read once, decimated to a
face budget by vertex clustering, and sent to Meshcat as binary arrays (float32 vertices and
normals, uint32 faces) instead of the file's text (a COLLADA file is mostly decimal text).

The chain's own links keep up to CHAIN_FACES triangles per mesh; the rest of the robot, context
only, shares CONTEXT_FACES among its meshes in proportion to their sizes. Vertex clustering
(every vertex snapped to the centre of its cell of a grid, faces that collapse dropped) is
chosen over quadric decimation for its cost: numpy does go1's 351,000-triangle trunk in a tenth
of a second, where a quadric decimator took 6.8 s on this kind of machine, half the budget of a
whole page.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Set
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

CHAIN_FACES = 30_000  # [triangles] at most, per mesh of a link the chain moves
CONTEXT_FACES = 120_000  # [triangles] shared by the meshes of the other links
K = TypeVar("K", bound=Hashable)  # a mesh's key

MIN_FACES = 300  # [triangles] no context mesh is cut below this (a small part stays recognisable)


def read(filename: str, scale: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) [m, scaled] and faces (M, 3) of a mesh file, read by coal (assimp: STL,
    COLLADA, OBJ, ... as Pinocchio reads them)."""
    import coal

    return triangles(coal.MeshLoader(coal.BV_KDOP16).load(filename, np.asarray(scale, dtype=float)))


def triangles(geometry: Any) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, 3) and faces (M, 3) of a coal BVH mesh, in its own frame (scaled as loaded)."""
    vertices = np.asarray(geometry.vertices(), dtype=float)
    get = geometry.tri_indices
    faces = np.empty((geometry.num_tris, 3), dtype=np.int64)
    for k in range(geometry.num_tris):
        tri = get(k)
        faces[k] = tri[0], tri[1], tri[2]
    return vertices, faces


def decimate(vertices: np.ndarray, faces: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``target`` faces (when the mesh has more): the vertices clustered on a grid whose
    cell is chosen by bisection on its size (a dozen trials at most, each a few numpy passes),
    each cluster's vertex the mean of its members, faces that lost a corner dropped, duplicates
    merged. The mesh keeps its outline to about one cell."""
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) <= target:
        return vertices, faces
    lo = vertices.min(axis=0)
    extent = float(np.ptp(vertices, axis=0).max()) or 1.0
    best = None
    small, large = extent / 4096, extent / 2  # cell sizes: too many faces at small, few at large
    for _ in range(12):
        cell = np.sqrt(small * large)
        result = _cluster(vertices, faces, lo, cell)
        if len(result[1]) <= target:
            best, large = result, cell
            if len(result[1]) >= 0.8 * target:
                break
        else:
            small = cell
    return best if best is not None else _cluster(vertices, faces, lo, large)


def _cluster(vertices: np.ndarray, faces: np.ndarray, lo: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    cells = np.floor((vertices - lo) / cell).astype(np.int64)
    span = cells.max(axis=0) + 1
    keys = cells[:, 0] + span[0] * (cells[:, 1] + span[1] * cells[:, 2])  # one integer per cell
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.stack([np.bincount(inverse, weights=vertices[:, i], minlength=len(counts)) for i in range(3)], axis=1)
    merged = sums / counts[:, None]
    f = inverse[faces]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    f = f[keep]
    ordered = np.sort(f, axis=1)
    n = len(counts)
    if n < 2_000_000:  # n**3 fits an int64
        _, first = np.unique((ordered[:, 0] * n + ordered[:, 1]) * n + ordered[:, 2], return_index=True)
    else:
        _, first = np.unique(ordered, axis=0, return_index=True)
    f = f[np.sort(first)]
    used, f = np.unique(f, return_inverse=True)
    return merged[used], f.reshape(-1, 3)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals at the vertices: the area-weighted mean of the normals of their faces."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    face = np.cross(b - a, c - a)
    normals = np.zeros_like(vertices)
    for i in range(3):
        for axis in range(3):
            normals[:, axis] += np.bincount(faces[:, i], weights=face[:, axis], minlength=len(vertices))
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)


def budgets(face_counts: Mapping[K, int], chain_keys: Set[K]) -> dict[K, int]:
    """The face budget per mesh key: CHAIN_FACES for the chain's, CONTEXT_FACES shared by the
    others in proportion to their counts (at least MIN_FACES each, never more than they have)."""
    context = {k: n for k, n in face_counts.items() if k not in chain_keys}
    total = sum(context.values())
    out = {k: min(n, CHAIN_FACES) for k, n in face_counts.items() if k in chain_keys}
    for k, n in context.items():
        share = CONTEXT_FACES * n / total if total > CONTEXT_FACES else n
        out[k] = int(min(n, max(MIN_FACES, share)))
    return out


def mesh_geometry(vertices: np.ndarray, faces: np.ndarray) -> Any:
    """A Meshcat geometry of the mesh with its vertex normals (so it is shaded smoothly), in
    binary arrays."""
    import meshcat.geometry as g

    class _MeshWithNormals(g.TriangularMeshGeometry):
        def __init__(self, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> None:
            super().__init__(vertices, faces)
            self.normals = normals

        def lower(self, object_data: Any) -> dict[str, Any]:
            data = super().lower(object_data)
            data["data"]["attributes"]["normal"] = g.pack_numpy_array(self.normals.T)
            return data

    vertices32 = np.asarray(vertices, dtype=np.float32)
    normals = vertex_normals(np.asarray(vertices, dtype=float), faces).astype(np.float32)
    return _MeshWithNormals(vertices32, np.asarray(faces, dtype=np.uint32), normals)
