"""Inline polygon meshes: vertices and polygonal faces given in the scene file itself.

A ``type = "mesh"`` shape may give its geometry inline instead of a ``file``: ``vertices``
(V x 3 numbers, object frame, scene units), ``faces`` (polygons of >= 3 vertex indices, 0-based,
counter-clockwise seen from the front side) and optional ``normals`` (V x 3, one per vertex).
Each polygon must be planar, convex and non-degenerate, so that its fan triangulation
``(v0, v_i, v_i+1)`` covers exactly the polygon the file describes: the published Cornell box
quads and blocks are written this way, verbatim. A non-planar quad (the Cornell box's red wall is
3.2 mm out of plane) must be given as the two triangles the data means.

The rasterizer refines each triangle into ``cells^2`` smaller ones (:func:`subdivide`, ``cells`` =
``max(1, tessellation // 4)`` as for the analytic flat patches), so that Gouraud shading of a big
wall under a point light refines with the tessellation level as the analytic rectangle does; the
sub-triangles lie in the triangle's plane, so the geometry stays exactly the given one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .meshio import TriangleMesh

__all__ = ["PLANARITY_TOLERANCE", "PolygonError", "subdivide", "triangulate_polygons"]

#: Largest spread of a polygon's vertices across its (Newell) plane, relative to its diameter.
PLANARITY_TOLERANCE = 1e-9


class PolygonError(ValueError):
    """An inline mesh is invalid; ``key`` is the key below the shape (``faces[2]``)."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(message)


def _polygon_normal(points: np.ndarray) -> np.ndarray:
    """Newell's normal of a polygon (N, 3): twice its area vector, exact for planar polygons."""
    following = np.roll(points, -1, axis=0)
    normal: np.ndarray = np.sum(np.cross(points, following), axis=0)
    return normal


def _check_polygon(index: int, face: Sequence[int], positions: np.ndarray) -> None:
    points = positions[np.asarray(face, dtype=np.int64)]
    key = f"faces[{index}]"
    if len(set(face)) != len(face):
        raise PolygonError(key, f"expected distinct vertex indices, got {list(face)} (a degenerate face)")
    normal = _polygon_normal(points)
    length = float(np.linalg.norm(normal))
    diameter = float(np.max(np.linalg.norm(points[:, None] - points[None], axis=2)))
    if length <= 1e-12 * diameter * diameter:
        raise PolygonError(
            key,
            f"degenerate face {list(face)}: zero area (collinear or coincident "
            "vertices); expected a polygon of non-zero area",
        )
    unit = normal / length
    offsets = (points - points[0]) @ unit
    span = float(np.max(offsets) - np.min(offsets))
    if span > PLANARITY_TOLERANCE * diameter:
        raise PolygonError(
            key,
            f"non-planar face {list(face)}: its vertices are {span:.6g} scene units "
            f"apart across its plane (tolerance {PLANARITY_TOLERANCE:g} x diameter); "
            "give it as triangles",
        )
    if len(face) > 3:
        edges = np.roll(points, -1, axis=0) - points
        turns = np.cross(edges, np.roll(edges, -1, axis=0)) @ unit
        if np.any(turns <= 0.0):
            raise PolygonError(
                key,
                f"non-convex face {list(face)} (or a straight corner): expected a "
                "convex polygon, counter-clockwise seen from its front; give it as triangles",
            )


def triangulate_polygons(vertices: object, faces: object, normals: object = None) -> TriangleMesh:
    """Validate an inline mesh and fan-triangulate its polygons.

    vertices: V rows of 3 finite numbers; faces: lists of >= 3 indices in 0..V-1; normals: None or
    V rows of 3 numbers, non-zero (normalised here). Returns positions (V, 3) float64, faces
    (F, 3) int64 (polygon k's fan triangles in order) and normals (V, 3) float64 or None.
    Raises :class:`PolygonError` naming the key (``vertices[3]``, ``faces[2]``, ``normals``).
    """
    positions = _rows("vertices", vertices)
    if positions.shape[0] < 3:
        raise PolygonError("vertices", f"expected at least 3 vertices, got {positions.shape[0]}")
    if not isinstance(faces, (list, tuple)) or not faces:
        raise PolygonError("faces", "expected a non-empty list of faces (lists of vertex indices)")
    triangles: list[tuple[int, int, int]] = []
    count = positions.shape[0]
    for index, face in enumerate(faces):
        key = f"faces[{index}]"
        if not isinstance(face, (list, tuple)) or len(face) < 3:
            raise PolygonError(key, "expected a list of at least 3 vertex indices")
        for item in face:
            if isinstance(item, bool) or not isinstance(item, (int, np.integer)):
                raise PolygonError(key, f"expected integer vertex indices, got {item!r}")
            if not 0 <= int(item) < count:
                raise PolygonError(
                    key,
                    f"vertex index {item} out of range: expected 0..{count - 1} "
                    f"(there are {count} vertices; indices are 0-based)",
                )
        polygon = [int(item) for item in face]
        _check_polygon(index, polygon, positions)
        triangles.extend((polygon[0], polygon[i], polygon[i + 1]) for i in range(1, len(polygon) - 1))
    vertex_normals = None
    if normals is not None:
        vertex_normals = _rows("normals", normals)
        if vertex_normals.shape[0] != count:
            raise PolygonError(
                "normals", f"expected one normal per vertex ({count}), got {vertex_normals.shape[0]}"
            )
        length = np.linalg.norm(vertex_normals, axis=1)
        if np.any(length == 0):
            raise PolygonError(f"normals[{int(np.argmax(length == 0))}]", "expected a non-zero normal")
        vertex_normals = vertex_normals / length[:, None]
    return TriangleMesh(positions, np.asarray(triangles, dtype=np.int64).reshape(-1, 3), vertex_normals)


def _rows(key: str, value: object) -> np.ndarray:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) == 0:
        raise PolygonError(key, "expected a non-empty list of [x, y, z] rows")
    for index, row in enumerate(value):
        if (
            not isinstance(row, (list, tuple, np.ndarray))
            or len(row) != 3
            or any(isinstance(c, bool) or not isinstance(c, (int, float, np.number)) for c in row)
        ):
            raise PolygonError(f"{key}[{index}]", "expected a list of 3 numbers")
        if not all(np.isfinite(float(c)) for c in row):
            raise PolygonError(f"{key}[{index}]", "expected finite numbers")
    return np.asarray(value, dtype=np.float64).reshape(-1, 3)


def subdivide(mesh: TriangleMesh, cells: int) -> TriangleMesh:
    """Each triangle split into ``cells^2`` triangles on the grid of barycentrics (i/cells, j/cells).

    Positions are affine combinations of the triangle's corners (on its plane, corners exact);
    normals, when given, are interpolated linearly and renormalised (as a renderer interpolates
    them across the triangle). Vertices are not shared between input triangles. ``cells == 1``
    returns ``mesh`` itself.
    """
    if cells <= 1:
        return mesh
    k = int(cells)
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    keep = (i + j) <= k
    u, v = (i[keep] / k), (j[keep] / k)  # barycentrics of corners 1 and 2, (P,)
    index = -np.ones((k + 1, k + 1), dtype=np.int64)
    index[keep] = np.arange(int(keep.sum()))
    local: list[tuple[int, int, int]] = []
    for a in range(k):
        for b in range(k - a):
            local.append((index[a, b], index[a + 1, b], index[a, b + 1]))
            if a + b + 1 < k:
                local.append((index[a + 1, b], index[a + 1, b + 1], index[a, b + 1]))
    local_faces = np.asarray(local, dtype=np.int64)
    weights = np.stack([1.0 - u - v, u, v], axis=1)  # (P, 3)
    corners = mesh.positions[mesh.faces]  # (F, 3, 3)
    positions = np.einsum("pc,fcx->fpx", weights, corners)
    count = weights.shape[0]
    # Corners exactly as given (the affine combination is exact there up to rounding of 1 - 0 - 0).
    positions[:, index[0, 0]] = corners[:, 0]
    positions[:, index[k, 0]] = corners[:, 1]
    positions[:, index[0, k]] = corners[:, 2]
    faces = (local_faces[None] + count * np.arange(mesh.faces.shape[0])[:, None, None]).reshape(-1, 3)
    normals = None
    if mesh.normals is not None:
        blended = np.einsum("pc,fcx->fpx", weights, mesh.normals[mesh.faces]).reshape(-1, 3)
        length = np.linalg.norm(blended, axis=1, keepdims=True)
        normals = blended / np.where(length > 0, length, 1.0)
    return TriangleMesh(positions.reshape(-1, 3), faces, normals)
