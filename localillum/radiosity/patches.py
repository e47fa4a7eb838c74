"""Radiosity patches: triangles cut from the radiosity world's triangles, meshed by rule and by error.

The radiosity world (:func:`radiosity_world`) is the scene's world geometry with inline polygon
meshes kept as their exact polygons (``database.build_world(..., polygon_cells=1)``): the
rasterizer refines polygons for its vertex lighting, the radiosity meshes them itself, so a patch
target below the display's triangle count still means something. Analytic shapes and mesh files
are tessellated as for the camera image (their geometry depends on it).

Every patch is a triangle inside one world triangle (its *parent*), given by the barycentric
coordinates of its corners in the parent (``bary``); it keeps the parent's winding, material and
shape, so it is one-sided like its parent and emits like it (the rectangles of area lights are in
the world geometry with their emission: they become emitting patches).

* The initial mesh (:func:`build_patches`) cuts each world triangle into n^2 congruent triangles
  (each edge split into n equal parts). Receivers: n = ceil(longest edge / h), with the h found by
  bisection so that their patches come closest to the receivers' share of the target without
  passing it (at least n = 1 each), or from ``max_edge``. Emitters are meshed by their own rule,
  not by the budget: an emitting triangle gets n = ceil(longest edge / (ratio d)), d its distance
  to the nearest receiving triangle in front of it, so a patch shooting from its centroid is
  small against the distance its light travels (the point-at-the-centroid error of a shot falls
  as (size / distance)^2); their total is capped at a quarter of the target.
* Refinement (:func:`split_patches`, driven by ``refinement``) cuts chosen patches into four at
  their edge midpoints. Neighbours left whole get a vertex in the middle of their edge (a
  T-vertex); ``storage`` interpolates such a vertex along the whole edge, so the displayed field
  stays continuous.

Patch vertices are welded within one shape and one plane (same shape id, same position, same
face normal to 1e-6): the vertex values of ``storage`` are then averaged over patches of one flat
surface only, never across a crease (a floor and a wall meeting at a corner keep their own
values) nor between two shapes that touch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..database import WorldGeometry, build_world, face_normals
from ..frozen import lock_arrays
from ..scene import Scene
from ..settings import RenderSettings

__all__ = [
    "Patches",
    "build_patches",
    "emitter_levels",
    "patch_world",
    "patches_from",
    "radiosity_world",
    "split_patches",
    "subdivision_levels",
]

#: The emitters' share of the patch target at most (their meshing follows distance, not budget).
EMITTER_SHARE = 0.25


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
    parent: (P,) int64 index of the world triangle the patch lies in (sorted).
    bary: (P, 3, 3) float64 barycentric coordinates of the patch corners in the parent triangle
        (row k: corner k).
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

    @property
    def emitting(self) -> np.ndarray:
        """(P,) bool: patches with a non-zero emission."""
        emitting: np.ndarray = np.any(np.asarray(self.emission), axis=1)
        return emitting


def radiosity_world(scene: Scene, settings: RenderSettings) -> WorldGeometry:
    """The world triangles the patches are cut from (module docstring)."""
    return build_world(scene, settings, polygon_cells=1)


def _corners(world: WorldGeometry) -> np.ndarray:
    p: np.ndarray = world.p_world[world.faces]
    return p


def _longest_edges(world: WorldGeometry) -> np.ndarray:
    p = _corners(world)
    edges = p - np.roll(p, -1, axis=1)
    longest: np.ndarray = np.sqrt(np.einsum("fkc,fkc->fk", edges, edges)).max(axis=1)
    return longest


def _emitting_triangles(world: WorldGeometry) -> np.ndarray:
    emission = world.materials.emission
    if emission is None or world.triangle_count == 0:
        return np.zeros(world.triangle_count, dtype=bool)
    emitting: np.ndarray = np.any(np.asarray(emission)[world.face_material], axis=1)
    return emitting


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (...,) from points p to segments a-b (broadcast (..., 3))."""
    ab = b - a
    t = np.clip(
        np.einsum("...c,...c->...", p - a, ab) / np.maximum(np.einsum("...c,...c->...", ab, ab), 1e-300), 0, 1
    )
    closest = a + t[..., None] * ab
    distance: np.ndarray = np.linalg.norm(p - closest, axis=-1)
    return distance


def _point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(E, F) distances from points p (E, 3) to triangles tri (F, 3, 3)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    length = np.linalg.norm(n, axis=1)
    n = n / np.where(length > 0, length, 1.0)[:, None]
    q = p[:, None, :]  # (E, 1, 3)
    height = np.einsum("efc,fc->ef", q - a[None], n)
    foot = q - height[..., None] * n[None]
    inside = np.ones(height.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("efc,fc->ef", np.cross(v - u, foot - u[None]), n) >= 0
    edge = np.minimum(
        np.minimum(_segment_distance(q, a[None], b[None]), _segment_distance(q, b[None], c[None])),
        _segment_distance(q, c[None], a[None]),
    )
    distance: np.ndarray = np.where(inside & (length[None] > 0), np.abs(height), edge)
    return distance


def emitter_levels(world: WorldGeometry, ratio: float, cap: int) -> np.ndarray:
    """(F,) int64 splits of the emitting triangles by the distance rule (module docstring); 0 for
    the others. The total sum n^2 is kept at most max(emitting triangles, ``cap``)."""
    emitting = _emitting_triangles(world)
    levels = np.zeros(world.triangle_count, dtype=np.int64)
    if not emitting.any():
        return levels
    corners = _corners(world)
    longest = _longest_edges(world)
    normals, _ = face_normals(world.p_world, world.faces)
    centre = corners[emitting].mean(axis=1)
    receivers = np.flatnonzero(~emitting)
    distance = np.full(centre.shape[0], np.inf)
    if receivers.size:
        # Only what lies (partly) in front of the emitter receives its light.
        height = (
            np.einsum("fkc,ec->efk", corners[receivers], normals[emitting])
            - np.einsum("ec,ec->e", centre, normals[emitting])[:, None, None]
        )
        near = _point_triangle_distance(centre, corners[receivers])
        in_front = height.max(axis=2) > 1e-9 * longest[emitting][:, None]
        distance = np.where(in_front, near, np.inf).min(axis=1)
    size = longest[emitting]
    finite = np.isfinite(distance)
    if not finite.any():
        levels[emitting] = 1
        return levels
    # An emitter touching a receiver (distance 0) wants an infinite mesh: the cap decides.
    wanted = np.where(finite, size / np.maximum(ratio * distance, 1e-12 * size), 1.0)

    def at(scale: float) -> np.ndarray:
        return np.maximum(1, np.ceil(np.minimum(wanted * scale, 1 << 12) - 1e-9)).astype(np.int64)

    limit = max(int(emitting.sum()), int(cap))
    scale = 1.0
    if int((at(1.0) ** 2).sum()) > limit:
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if int((at(mid) ** 2).sum()) > limit:
                hi = mid
            else:
                lo = mid
        scale = lo
    levels[emitting] = at(scale)
    return levels


def subdivision_levels(
    world: WorldGeometry,
    *,
    max_edge: float = 0.0,
    patches: int = 1024,
    emitter_ratio: float = 0.0,
    emitter_cap: int | None = None,
) -> np.ndarray:
    """(F,) int64 edge splits n per world triangle (each triangle becomes n^2 patches).

    emitter_ratio > 0: emitting triangles by the distance rule (:func:`emitter_levels`, capped at
    ``emitter_cap``, default ``EMITTER_SHARE`` of ``patches``), the receivers share the rest of the
    target; 0: emitters are
    meshed like receivers. max_edge > 0: receivers n = ceil(longest edge / max_edge). Otherwise the
    largest mesh with at most their share of ``patches`` patches from the same rule (bisection on
    the edge length), at least n = 1 each.
    """
    longest = _longest_edges(world)
    if longest.size == 0:
        return np.zeros(0, dtype=np.int64)
    emitters = (
        emitter_levels(
            world, emitter_ratio, int(EMITTER_SHARE * patches) if emitter_cap is None else emitter_cap
        )
        if emitter_ratio > 0
        else np.zeros(longest.size, dtype=np.int64)
    )
    fixed = emitters > 0
    rest = longest[~fixed]
    budget = patches - int((emitters**2).sum())
    out = emitters.copy()
    if rest.size == 0:
        return out

    def levels(h: float) -> np.ndarray:
        return np.maximum(1, np.ceil(rest / h - 1e-9)).astype(np.int64)

    if max_edge > 0.0:
        out[~fixed] = levels(max_edge)
        return out
    hi = float(rest.max())  # every triangle unsplit
    if int((levels(hi) ** 2).sum()) >= budget:
        out[~fixed] = levels(hi)
        return out
    lo = hi / math.sqrt(budget)  # sum n^2 >= sum (longest / lo)^2 >= budget at this h
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if int((levels(mid) ** 2).sum()) > budget:
            lo = mid
        else:
            hi = mid
    out[~fixed] = levels(hi)
    return out


def _triangle_grid(n: int) -> np.ndarray:
    """(n^2, 3, 3) barycentric corners of the congruent triangles of one triangle split n ways
    (counter-clockwise like the triangle)."""
    faces: list[tuple[tuple[int, int], ...]] = []
    for i in range(n):
        for j in range(n - i):
            faces.append(((i, j), (i + 1, j), (i, j + 1)))
            if i + j < n - 1:
                faces.append(((i + 1, j), (i + 1, j + 1), (i, j + 1)))
    lattice = np.array(faces, dtype=np.float64)  # (n^2, 3, 2): (b1, b2) * n per corner
    b12 = lattice / n
    return np.concatenate([1.0 - b12.sum(axis=2, keepdims=True), b12], axis=2)


def build_patches(
    world: WorldGeometry,
    *,
    max_edge: float = 0.0,
    patches: int = 1024,
    emitter_ratio: float = 0.0,
    emitter_cap: int | None = None,
) -> Patches:
    """The initial mesh (module docstring; arguments as :func:`subdivision_levels`)."""
    levels = subdivision_levels(
        world, max_edge=max_edge, patches=patches, emitter_ratio=emitter_ratio, emitter_cap=emitter_cap
    )
    parents, barys = [], []
    for n in np.unique(levels):
        grid = _triangle_grid(int(n))
        members = np.flatnonzero(levels == n)
        parents.append(np.repeat(members, grid.shape[0]))
        barys.append(np.broadcast_to(grid, (members.size, *grid.shape)).reshape(-1, 3, 3))
    if not parents:
        return patches_from(world, np.zeros(0, np.int64), np.zeros((0, 3, 3)))
    parent = np.concatenate(parents)
    order = np.argsort(parent, kind="stable")  # patches of one parent together, parents in order
    return patches_from(world, parent[order], np.concatenate(barys)[order])


def split_patches(patches: Patches, world: WorldGeometry, which: np.ndarray) -> Patches:
    """``patches`` with the patches ``which`` ((P,) bool) cut into four at their edge midpoints."""
    which = np.asarray(which, dtype=bool)
    bary = np.asarray(patches.bary)
    parent = np.asarray(patches.parent)
    mid = 0.5 * (bary[:, [0, 1, 2]] + bary[:, [1, 2, 0]])  # midpoints of edges 01, 12, 20
    c0, c1, c2 = bary[:, 0], bary[:, 1], bary[:, 2]
    m01, m12, m20 = mid[:, 0], mid[:, 1], mid[:, 2]
    children = np.stack(
        [
            np.stack([c0, m01, m20], axis=1),
            np.stack([m01, c1, m12], axis=1),
            np.stack([m20, m12, c2], axis=1),
            np.stack([m01, m12, m20], axis=1),
        ],
        axis=1,
    )  # (P, 4, 3, 3), counter-clockwise like the patch
    counts = np.where(which, 4, 1)
    new_parent = np.repeat(parent, counts)
    pieces = np.where(which[:, None, None, None], children, bary[:, None])  # (P, 4, 3, 3)
    keep = np.arange(4)[None, :] < counts[:, None]
    return patches_from(world, new_parent, pieces[keep])


def patches_from(world: WorldGeometry, parent: np.ndarray, bary: np.ndarray) -> Patches:
    """The patches of ``world`` given by their parents (P,) and corner barycentrics (P, 3, 3)."""
    parent = np.asarray(parent, dtype=np.int64)
    bary = np.asarray(bary, dtype=np.float64).reshape(-1, 3, 3)
    count = parent.size
    if count == 0:
        empty3 = np.zeros((0, 3))
        return Patches(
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
    tri = world.faces[parent]  # (P, 3)
    corners = np.einsum("pkv,pvc->pkc", bary, world.p_world[tri])
    corner_n = np.einsum("pkv,pvc->pkc", bary, world.n_world[tri])
    flat_corners = corners.reshape(-1, 3)
    normal, area = face_normals(flat_corners, np.arange(3 * count, dtype=np.int64).reshape(-1, 3))
    shape = world.face_shape[parent]
    p_world, faces, n_vertex = _weld(flat_corners, corner_n.reshape(-1, 3), shape, normal)
    materials = world.materials
    material = world.face_material[parent]
    emission = (
        np.zeros((count, 3))
        if materials.emission is None
        else np.asarray(materials.emission, dtype=np.float64)[material]
    )
    return Patches(
        p_world=p_world,
        n_vertex_world=n_vertex,
        faces=faces,
        area=area,
        centroid_world=corners.mean(axis=1),
        normal_world=normal,
        rho=np.asarray(materials.k_d, dtype=np.float64)[material],
        emission=emission,
        parent=parent,
        bary=bary.copy(),
        face_material=material.astype(np.int32),
        face_shape=shape.astype(np.int32),
    )


def weld_keys(p_world: np.ndarray, shape: np.ndarray, normal: np.ndarray, scale: float) -> np.ndarray:
    """(N, 7) int64 weld keys of points p_world (N, 3) on shapes (N,) with plane normals (N, 3):
    equal keys = one vertex (module docstring). scale: the mesh's coordinate scale."""
    q_p = np.round(p_world / (scale * 1e-9)).astype(np.int64)
    q_n = np.round(normal * 1e6).astype(np.int64)
    keys: np.ndarray = np.concatenate([shape[:, None].astype(np.int64), q_p, q_n], axis=1)
    return keys


def weld_scale(p_world: np.ndarray) -> float:
    """The coordinate scale of :func:`weld_keys` for a mesh with vertices p_world (V, 3)."""
    return max(float(np.abs(p_world).max()), 1e-300) if p_world.size else 1.0


def _weld(
    corners: np.ndarray, corner_normals: np.ndarray, shape: np.ndarray, face_normal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge corners of one shape and plane at the same position (module docstring)."""
    key = weld_keys(corners, np.repeat(shape, 3), np.repeat(face_normal, 3, axis=0), weld_scale(corners))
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
