"""Radiosity patches: the scene's world triangles, uniformly subdivided.

Every world triangle (``localillum.database.build_world``) is cut into n^2 congruent sub-triangles
by splitting each edge into n equal parts (n >= 1 per triangle). The patches keep the parent's
winding, material and shape, so a patch is one-sided like its parent and emits like it (the
rectangles of area lights are in the world geometry with their emission: they become emitting
patches). The meshing setting is either a maximum edge length (n = ceil(longest edge / h)) or a
target patch count (the same rule with the h found by bisection so that sum n^2 is the closest
count not above the target, or the smallest possible mesh when the target is below one patch per
triangle).

Patch vertices are welded within one shape and one plane (same shape id, same position, same
face normal to 1e-6): the vertex values of ``storage`` are then averaged over patches of one flat
surface only, never across a crease (a floor and a wall meeting at a corner keep their own
values) nor between two shapes that touch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..database import WorldGeometry, face_normals
from ..frozen import lock_arrays

__all__ = ["Patches", "build_patches", "patch_world", "subdivision_levels"]


@dataclass(frozen=True, eq=False)
class Patches:
    """P triangular patches in the world frame (arrays read-only).

    p_world: (V, 3) float64 patch-mesh vertex positions [scene units], welded per shape and plane.
    n_vertex_world: (V, 3) float64 unit shading normals at the patch vertices, interpolated from
        the parent triangle's vertex normals (for rendering the patch mesh).
    faces: (P, 3) int64 vertex indices, counter-clockwise seen from the front (the parent's
        winding).
    area: (P,) float64 patch areas [scene units^2], > 0 for every patch of a non-degenerate parent.
    centroid_world: (P, 3) float64. normal_world: (P, 3) float64 unit geometric normals of the
        front side (zero for a degenerate parent).
    rho: (P, 3) float64 diffuse reflectance k_d (linear RGB, in [0, 1) for physical energy
        conservation; not enforced here).
    emission: (P, 3) float64 emitted radiance L_e of the front side [W m^-2 sr^-1].
    parent: (P,) int64 index of the world triangle the patch comes from.
    bary: (P, 3, 3) float64 barycentric coordinates of the patch corners in the parent triangle.
    face_material, face_shape: (P,) int32, copied from the parent.
    Invariant: all arrays finite; indices in range; the patches of a parent tile it exactly.
    """

    p_world: np.ndarray
    n_vertex_world: np.ndarray
    faces: np.ndarray
    area: np.ndarray
    centroid_world: np.ndarray
    normal_world: np.ndarray
    rho: np.ndarray
    emission: np.ndarray
    parent: np.ndarray
    bary: np.ndarray
    face_material: np.ndarray
    face_shape: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    @property
    def count(self) -> int:
        return int(self.faces.shape[0])


def _longest_edges(world: WorldGeometry) -> np.ndarray:
    p = world.p_world[world.faces]
    edges = p - np.roll(p, -1, axis=1)
    longest: np.ndarray = np.sqrt(np.einsum("fkc,fkc->fk", edges, edges)).max(axis=1)
    return longest


def subdivision_levels(world: WorldGeometry, *, max_edge: float = 0.0, patches: int = 1024) -> np.ndarray:
    """(F,) int64 edge splits n per world triangle (each triangle becomes n^2 patches).

    max_edge > 0: n = ceil(longest edge / max_edge). Otherwise the largest mesh with at most
    ``patches`` patches from the same rule (bisection on the edge length), at least n = 1 each.
    """
    longest = _longest_edges(world)
    if longest.size == 0:
        return np.zeros(0, dtype=np.int64)

    def levels(h: float) -> np.ndarray:
        return np.maximum(1, np.ceil(longest / h - 1e-9)).astype(np.int64)

    if max_edge > 0.0:
        return levels(max_edge)
    hi = float(longest.max())  # every triangle unsplit
    if int(levels(hi).__pow__(2).sum()) >= patches:
        return levels(hi)
    lo = hi / math.sqrt(patches)  # sum n^2 >= sum (longest / lo)^2 >= patches at this h
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if int((levels(mid) ** 2).sum()) > patches:
            lo = mid
        else:
            hi = mid
    return levels(hi)


def _triangle_grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric lattice of one triangle split n ways: (K, 3) points, (n^2, 3) CCW faces."""
    index: dict[tuple[int, int], int] = {}
    points: list[tuple[int, int, int]] = []
    for i in range(n + 1):
        for j in range(n + 1 - i):
            index[(i, j)] = len(points)
            points.append((n - i - j, i, j))
    faces: list[tuple[int, int, int]] = []
    for i in range(n):
        for j in range(n - i):
            faces.append((index[(i, j)], index[(i + 1, j)], index[(i, j + 1)]))
            if i + j < n - 1:
                faces.append((index[(i + 1, j)], index[(i + 1, j + 1)], index[(i, j + 1)]))
    return np.array(points, dtype=np.float64) / n, np.array(faces, dtype=np.int64)


def build_patches(world: WorldGeometry, *, max_edge: float = 0.0, patches: int = 1024) -> Patches:
    """Subdivide ``world`` into patches (module docstring; meshing arguments as
    :func:`subdivision_levels`)."""
    levels = subdivision_levels(world, max_edge=max_edge, patches=patches)
    grids = {int(n): _triangle_grid(int(n)) for n in np.unique(levels)}
    corner_positions, corner_normals, parents, barys = [], [], [], []
    for n, (points, faces) in grids.items():
        members = np.flatnonzero(levels == n)
        if members.size == 0:
            continue
        tri = world.faces[members]  # (M, 3)
        # (M, K, 3) positions and normals of the lattice points of each member triangle
        p = np.einsum("kv,mvc->mkc", points, world.p_world[tri])
        nrm = np.einsum("kv,mvc->mkc", points, world.n_world[tri])
        corner_positions.append(p[:, faces].reshape(-1, 3, 3))
        corner_normals.append(nrm[:, faces].reshape(-1, 3, 3))
        parents.append(np.repeat(members, faces.shape[0]))
        barys.append(np.broadcast_to(points[faces], (members.size, *faces.shape, 3)).reshape(-1, 3, 3))
    if not parents:
        empty3 = np.zeros((0, 3))
        return _freeze(
            Patches(
                empty3,
                empty3,
                np.zeros((0, 3), np.int64),
                np.zeros(0),
                empty3,
                empty3,
                empty3,
                empty3,
                np.zeros(0, np.int64),
                np.zeros((0, 3, 3)),
                np.zeros(0, np.int32),
                np.zeros(0, np.int32),
            )
        )
    parent = np.concatenate(parents)
    order = np.argsort(parent, kind="stable")  # patches of one parent together, parents in order
    parent = parent[order]
    corners = np.concatenate(corner_positions)[order]
    corner_n = np.concatenate(corner_normals)[order]
    bary = np.concatenate(barys)[order]
    count = parent.size
    flat_corners = corners.reshape(-1, 3)
    flat_faces = np.arange(3 * count, dtype=np.int64).reshape(-1, 3)
    normal, area = face_normals(flat_corners, flat_faces)
    shape = world.face_shape[parent]
    p_world, faces, n_vertex = _weld(flat_corners, corner_n.reshape(-1, 3), shape, normal)
    materials = world.materials
    material = world.face_material[parent]
    emission = (
        np.zeros((count, 3))
        if materials.emission is None
        else np.asarray(materials.emission, dtype=np.float64)[material]
    )
    return _freeze(
        Patches(
            p_world=p_world,
            n_vertex_world=n_vertex,
            faces=faces,
            area=area,
            centroid_world=corners.mean(axis=1),
            normal_world=normal,
            rho=np.asarray(materials.k_d, dtype=np.float64)[material],
            emission=emission,
            parent=parent.astype(np.int64),
            bary=bary,
            face_material=material.astype(np.int32),
            face_shape=shape.astype(np.int32),
        )
    )


def _weld(
    corners: np.ndarray, corner_normals: np.ndarray, shape: np.ndarray, face_normal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge corners of one shape and plane at the same position (module docstring)."""
    scale = max(float(np.abs(corners).max()), 1e-300) if corners.size else 1.0
    q_p = np.round(corners / (scale * 1e-9)).astype(np.int64)
    q_n = np.round(np.repeat(face_normal, 3, axis=0) * 1e6).astype(np.int64)
    key = np.concatenate([np.repeat(shape, 3)[:, None].astype(np.int64), q_p, q_n], axis=1)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first, kind="stable")  # vertices numbered by first appearance: deterministic
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    faces = rank[inverse].reshape(-1, 3).astype(np.int64)
    normals = np.zeros((order.size, 3))
    np.add.at(normals, rank[inverse], corner_normals)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 1e-300, normals / np.where(length > 1e-300, length, 1.0), 0.0)
    return corners[first[order]], faces, normals


def _freeze(patches: Patches) -> Patches:
    for value in vars(patches).values():
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return patches


def patch_world(patches: Patches, world: WorldGeometry) -> WorldGeometry:
    """The patch mesh as a :class:`WorldGeometry` (face i = patch i; materials of ``world``), for
    rendering it from any viewpoint (hemicubes) or from the camera (vertex radiosity)."""
    return WorldGeometry(
        np.asarray(patches.p_world),
        np.asarray(patches.n_vertex_world),
        np.asarray(patches.faces),
        np.asarray(patches.face_material),
        np.asarray(patches.face_shape),
        world.materials,
    )
