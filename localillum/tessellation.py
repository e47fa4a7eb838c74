"""Tessellation of the analytic shapes (Mitsuba's canonical forms) into triangle meshes.

The level ``n`` (render setting ``tessellation``) is the number of segments around a full circle
for curved shapes; flat patches get ``max(1, n // 4)`` cells along each edge so that Gouraud
shading of a plane under a point light also refines with ``n``. Vertices lie exactly on the
surface (the polygon is inscribed), and each vertex carries the exact analytic normal, so
"silhouette faceting" and "normal interpolation" errors can be studied separately.
Faces are counter-clockwise seen from the side the normal points to.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .meshio import TriangleMesh

if TYPE_CHECKING:
    from .scene import Shape

__all__ = ["TESSELLATORS", "box", "cylinder", "disk", "rectangle", "sphere", "tessellate"]


def _grid_faces(rows: int, cols: int, offset: int = 0) -> np.ndarray:
    """Two CCW triangles per cell of a (rows+1) x (cols+1) vertex grid laid out row-major."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    v00 = (r * (cols + 1) + c).ravel() + offset
    v01, v10, v11 = v00 + 1, v00 + cols + 1, v00 + cols + 2
    return np.concatenate([np.stack([v00, v01, v11], 1), np.stack([v00, v11, v10], 1)]).astype(np.int64)


def sphere(n: int, center: np.ndarray | None = None, radius: float = 1.0) -> TriangleMesh:
    """UV sphere: n segments in longitude, max(2, n // 2) rings in latitude, one vertex per pole."""
    n = max(3, int(n))
    rings = max(2, n // 2)
    theta = np.linspace(0.0, np.pi, rings + 1)[1:-1]  # interior latitudes (pole excluded)
    phi = np.arange(n) * (2.0 * np.pi / n)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring_normals = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    normals = np.concatenate([[[0.0, 0.0, 1.0]], ring_normals, [[0.0, 0.0, -1.0]]])
    faces = []
    top, bottom = 0, normals.shape[0] - 1

    def ring(k: int, j: np.ndarray) -> np.ndarray:
        return 1 + k * n + (j % n)

    j = np.arange(n)
    faces.append(np.stack([np.full(n, top), ring(0, j), ring(0, j + 1)], 1))
    for k in range(rings - 2):
        a, b = ring(k, j), ring(k, j + 1)
        c, d = ring(k + 1, j), ring(k + 1, j + 1)
        faces.append(np.stack([a, c, d], 1))
        faces.append(np.stack([a, d, b], 1))
    last = rings - 2
    faces.append(np.stack([np.full(n, bottom), ring(last, j + 1), ring(last, j)], 1))
    center = np.zeros(3) if center is None else np.asarray(center, dtype=np.float64)
    return TriangleMesh(center + radius * normals, np.concatenate(faces).astype(np.int64), normals)


def rectangle(n: int) -> TriangleMesh:
    """[-1, 1]^2 at z = 0, normal +z, max(1, n // 4) cells per edge."""
    cells = max(1, int(n) // 4)
    u = np.linspace(-1.0, 1.0, cells + 1)
    y, x = np.meshgrid(u, u, indexing="ij")
    positions = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    normals = np.tile([0.0, 0.0, 1.0], (positions.shape[0], 1))
    return TriangleMesh(positions, _grid_faces(cells, cells), normals)


def box(n: int) -> TriangleMesh:
    """[-1, 1]^3 with outward face normals; each face a rectangle patch (vertices not shared)."""
    patch = rectangle(n)
    rotations = [
        np.eye(3),  # +z
        np.diag([1.0, -1.0, -1.0]),  # -z
        np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),  # +x
        np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),  # -x
        np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),  # +y
        np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # -y
    ]
    positions, normals, faces = [], [], []
    offset = 0
    for rotation in rotations:
        p = patch.positions @ rotation.T
        p = p + rotation @ np.array([0.0, 0.0, 1.0])
        positions.append(p)
        normals.append(patch.normals @ rotation.T)
        faces.append(patch.faces + offset)
        offset += p.shape[0]
    return TriangleMesh(np.concatenate(positions), np.concatenate(faces), np.concatenate(normals))


def disk(n: int) -> TriangleMesh:
    """Unit disk at z = 0, normal +z: n segments, max(1, n // 8) rings, one centre vertex."""
    n = max(3, int(n))
    rings = max(1, n // 8)
    radii = np.arange(1, rings + 1) / rings
    phi = np.arange(n) * (2.0 * np.pi / n)
    r, p = np.meshgrid(radii, phi, indexing="ij")
    positions = np.concatenate(
        [[[0.0, 0.0, 0.0]], np.stack([r * np.cos(p), r * np.sin(p), np.zeros_like(r)], -1).reshape(-1, 3)]
    )
    j = np.arange(n)

    def ring(k: int, jj: np.ndarray) -> np.ndarray:
        return 1 + k * n + (jj % n)

    faces = [np.stack([np.zeros(n, np.int64), ring(0, j), ring(0, j + 1)], 1)]
    for k in range(rings - 1):
        a, b, c, d = ring(k, j), ring(k, j + 1), ring(k + 1, j), ring(k + 1, j + 1)
        faces += [np.stack([a, c, d], 1), np.stack([a, d, b], 1)]
    normals = np.tile([0.0, 0.0, 1.0], (positions.shape[0], 1))
    return TriangleMesh(positions, np.concatenate(faces).astype(np.int64), normals)


def cylinder(
    n: int, p0: np.ndarray | None = None, p1: np.ndarray | None = None, radius: float = 1.0
) -> TriangleMesh:
    """Open cylinder from p0 to p1 (Mitsuba's: no caps), n segments, max(1, n // 8) along."""
    n = max(3, int(n))
    stacks = max(1, n // 8)
    p0 = np.zeros(3) if p0 is None else np.asarray(p0, dtype=np.float64)
    p1 = np.array([0.0, 0.0, 1.0]) if p1 is None else np.asarray(p1, dtype=np.float64)
    axis = p1 - p0
    length = np.linalg.norm(axis)
    w = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(w[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(w, helper)
    u /= np.linalg.norm(u)
    v = np.cross(w, u)
    phi = np.arange(n + 1) * (2.0 * np.pi / n)
    phi[-1] = 0.0  # close the seam on identical coordinates
    h = np.linspace(0.0, 1.0, stacks + 1)
    hh, pp = np.meshgrid(h, phi, indexing="ij")
    radial = np.cos(pp)[..., None] * u + np.sin(pp)[..., None] * v
    positions = (p0 + hh[..., None] * axis + radius * radial).reshape(-1, 3)
    normals = radial.reshape(-1, 3)
    faces = _grid_faces(stacks, n)
    return TriangleMesh(positions, faces, normals)


TESSELLATORS = {
    "sphere": lambda shape, n: sphere(n, shape.center, shape.radius),
    "rectangle": lambda shape, n: rectangle(n),
    "box": lambda shape, n: box(n),
    "disk": lambda shape, n: disk(n),
    "cylinder": lambda shape, n: cylinder(n, shape.p0, shape.p1, shape.radius),
}


def tessellate(shape: Shape, n: int) -> TriangleMesh:
    """Object-frame triangle mesh of an analytic :class:`~localillum.scene.Shape` at level n."""
    return TESSELLATORS[shape.kind](shape, n)
