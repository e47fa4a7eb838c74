"""Storing a radiosity solution for display: colours at the vertices, or light maps.

The lecture's optimisation 8: "the radiosity can also be precomputed and stored as colours at the
vertices or as light maps; specular (view dependent) contributions can be added in".

* Vertex values (``indirect = "vertex"``): the reflected radiance of each patch-mesh vertex is the
  area-weighted mean of the patches that share it (welded per shape and plane, ``patches``),
  except at a T-vertex (a vertex in the middle of the edge of a patch that was not refined, found
  by bisecting every edge the way refinement does): there the value is interpolated along that
  edge from its end points, so that the field is the same on both sides of it and the Gouraud
  field has no seam. The renderer draws the patch mesh and interpolates the vertex values with the
  fragment barycentrics (Gouraud).
* Light maps (``indirect = "lightmap"``): each triangle of the *display* world (the mesh the camera
  image draws; it may refine the radiosity world's polygons, :class:`DisplayMap`) carries an R x R
  texel grid over its barycentric square (s, t) = (b1, b2) in [0, 1]^2; the triangle is the half
  s + t <= 1. Texel (a, b) holds the Gouraud field of the vertex values at its centre
  ((a + 0.5) / R, (b + 0.5) / R), moved onto the hypotenuse when the centre lies outside the
  triangle (so that lookups near that edge read values of this triangle), found in the patch of
  the parent triangle that contains it. Lookup is bilinear between texel centres, clamped at the
  borders.

Both return the *reflected* radiance only; the emission of emitting patches is drawn by the
renderer as for every emitter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..database import WorldGeometry
from ..frozen import lock_arrays
from .patches import Patches, weld_keys, weld_scale

__all__ = [
    "DisplayMap",
    "LightMaps",
    "VertexRadiance",
    "display_map",
    "gouraud_lookup",
    "light_maps",
    "lightmap_lookup",
    "vertex_radiance",
]

# Edge bisection depth searched for T-vertices (refinement splits a patch at most this often
# more than its neighbour in practice; deeper ones would keep the area-weighted mean).
_MAX_DEPTH = 12


@dataclass(frozen=True, eq=False)
class VertexRadiance:
    """values: (V, 3) float64 reflected radiance [W m^-2 sr^-1] at the patch-mesh vertices
    (``patches.p_world``); faces: (P, 3) int64 the patch mesh's faces (a copy of ``patches.faces``)."""

    values: np.ndarray
    faces: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


@dataclass(frozen=True, eq=False)
class LightMaps:
    """texels: (F, R, R, 3) float32 reflected radiance [W m^-2 sr^-1] of display triangle f at texel
    (a, b) = (index along s = b1, index along t = b2); R = resolution."""

    texels: np.ndarray
    resolution: int

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


@dataclass(frozen=True, eq=False)
class DisplayMap:
    """Where the display world's F triangles lie in the radiosity world.

    parent: (F,) int64 the radiosity-world triangle containing display triangle f.
    corners: (F, 3, 3) float64 barycentric coordinates of f's corners in that parent (row k:
        corner k).
    """

    parent: np.ndarray
    corners: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def display_map(display: WorldGeometry, source: WorldGeometry) -> DisplayMap:
    """The :class:`DisplayMap` of ``display`` in ``source``: both built from one scene, ``display``
    refining some shapes' triangles k^2-fold in order (``database.build_world``'s polygon cells),
    so display triangle i of a shape lies in that shape's source triangle i // k^2."""
    f_display, f_source = display.face_shape.astype(np.int64), source.face_shape.astype(np.int64)
    shapes = int(max(f_display.max(initial=-1), f_source.max(initial=-1))) + 1
    count_d = np.bincount(f_display, minlength=shapes)
    count_s = np.bincount(f_source, minlength=shapes)
    if (count_d[count_s == 0] > 0).any() or (count_d % np.maximum(count_s, 1)).any():
        raise ValueError("radiosity: the display world does not refine the radiosity world shape by shape")
    start_d = np.concatenate([[0], np.cumsum(count_d)[:-1]])
    start_s = np.concatenate([[0], np.cumsum(count_s)[:-1]])
    ratio = count_d // np.maximum(count_s, 1)
    local = np.arange(f_display.size) - start_d[f_display]
    parent = start_s[f_display] + local // np.maximum(ratio[f_display], 1)
    corners = _barycentrics(source.p_world[source.faces[parent]], display.p_world[display.faces])
    return DisplayMap(parent.astype(np.int64), corners)


def _barycentrics(tri: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(F, K, 3) barycentrics of points (F, K, 3) in triangles tri (F, 3, 3) (least squares in
    the triangle's plane)."""
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    d = points - tri[:, None, 0]
    g11, g12, g22 = (np.einsum("fc,fc->f", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    r1, r2 = np.einsum("fkc,fc->fk", d, e1), np.einsum("fkc,fc->fk", d, e2)
    det = g11 * g22 - g12 * g12
    det = np.where(np.abs(det) > 0, det, 1.0)[:, None]
    b1 = (g22[:, None] * r1 - g12[:, None] * r2) / det
    b2 = (g11[:, None] * r2 - g12[:, None] * r1) / det
    return np.stack([1.0 - b1 - b2, b1, b2], axis=-1)


def vertex_radiance(
    patches: Patches, reflected: np.ndarray, world: WorldGeometry | None = None
) -> VertexRadiance:
    """Vertex values of the per-patch ``reflected`` (P, 3) radiance (module docstring); with
    ``world`` (the patches' parent triangles) T-vertices are interpolated along their edge."""
    faces = np.asarray(patches.faces)
    area = np.asarray(patches.area)
    count = patches.p_world.shape[0]
    total = np.zeros((count, 3))
    weight = np.zeros(count)
    for corner in range(3):
        np.add.at(total, faces[:, corner], area[:, None] * reflected)
        np.add.at(weight, faces[:, corner], area)
    values = total / np.where(weight > 0, weight, 1.0)[:, None]
    if world is not None and patches.count:
        for vertex, a, b, t in _t_vertices(patches, world):
            values[vertex] = (1.0 - t) * values[a] + t * values[b]
    return VertexRadiance(values, faces.copy())


def _t_vertices(patches: Patches, world: WorldGeometry) -> list[tuple[int, int, int, float]]:
    """(vertex, a, b, t): vertex lies at parameter t on the edge a-b of a patch, coarse edges first."""
    faces = np.asarray(patches.faces)
    bary = np.asarray(patches.bary)
    parent = np.asarray(patches.parent)
    normal = np.asarray(patches.normal_world)
    shape = np.asarray(patches.face_shape)
    scale = weld_scale(np.asarray(patches.p_world))
    vertex_keys = weld_keys(
        np.asarray(patches.p_world)[faces].reshape(-1, 3),
        np.repeat(shape, 3),
        np.repeat(normal, 3, axis=0),
        scale,
    )
    vertex_ids = faces.ravel()
    table = {row.tobytes(): int(v) for row, v in zip(vertex_keys, vertex_ids, strict=True)}
    corners = world.p_world[world.faces[parent]]  # (P, 3, 3) parent corners
    # Edges k -> k+1 of every patch, as (patch, bary at the ends, parameter at the ends).
    patch = np.repeat(np.arange(patches.count), 3)
    ends_a = bary[:, [0, 1, 2]].reshape(-1, 3)
    ends_b = bary[:, [1, 2, 0]].reshape(-1, 3)
    id_a, id_b = faces[:, [0, 1, 2]].ravel(), faces[:, [1, 2, 0]].ravel()
    length = np.linalg.norm(np.asarray(patches.p_world)[id_a] - np.asarray(patches.p_world)[id_b], axis=1)
    found: list[tuple[float, int, int, int, float]] = []
    lo, hi = ends_a, ends_b
    t_lo, t_hi = np.zeros(patch.size), np.ones(patch.size)
    edge = np.arange(patch.size)
    for _ in range(_MAX_DEPTH):
        if edge.size == 0:
            break
        mid = 0.5 * (lo + hi)  # the very operation refinement uses for its new corners
        p = np.einsum("ev,evc->ec", mid, corners[patch[edge]])
        keys = weld_keys(p, shape[patch[edge]], normal[patch[edge]], scale)
        hit = np.array([table.get(row.tobytes(), -1) for row in keys], dtype=np.int64)
        ok = hit >= 0
        t_mid = 0.5 * (t_lo + t_hi)
        for e, v, t in zip(edge[ok], hit[ok], t_mid[ok], strict=True):
            found.append((-float(length[e]), int(v), int(id_a[e]), int(id_b[e]), float(t)))
        # Recurse into both halves of the edges whose midpoint is a vertex.
        edge = np.concatenate([edge[ok], edge[ok]])
        lo = np.concatenate([lo[ok], mid[ok]])
        hi = np.concatenate([mid[ok], hi[ok]])
        t_lo, t_hi = np.concatenate([t_lo[ok], t_mid[ok]]), np.concatenate([t_mid[ok], t_hi[ok]])
    found.sort()
    return [(v, a, b, t) for _, v, a, b, t in found]


def gouraud_lookup(stored: VertexRadiance, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(N, 3) float64 interpolated radiance on patch faces ``face`` (N,) at ``bary`` (N, 3)."""
    values: np.ndarray = np.einsum("nk,nkc->nc", bary, stored.values[stored.faces[face]])
    return values


def _locate(patches: Patches, parent: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For points given by barycentrics ``point`` (N, 3) in parents ``parent`` (N,): the patch
    containing each (N,) int64 and the point's barycentrics in it (N, 3); -1 where the parent has
    no patch."""
    order = np.asarray(patches.parent)
    start = np.searchsorted(order, parent, side="left")
    stop = np.searchsorted(order, parent, side="right")
    inverse = np.linalg.inv(np.asarray(patches.bary))  # lattice triangles: never singular
    best = np.full(parent.size, -1, dtype=np.int64)
    best_w = np.zeros((parent.size, 3))
    counts = stop - start
    chunk = 1 << 21
    index = 0
    while index < parent.size:
        # Points [index, end) and every candidate patch of their parent, at most ~chunk pairs.
        cumulative = np.cumsum(counts[index:])
        end = index + max(1, int(np.searchsorted(cumulative, chunk)))
        n = counts[index:end]
        point_of = np.repeat(np.arange(index, end), n)
        first = np.repeat(start[index:end], n)
        offset = np.arange(point_of.size) - np.repeat(np.cumsum(n) - n, n)
        candidate = first + offset
        w = np.einsum("nk,nkc->nc", point[point_of], inverse[candidate])
        score = w.min(axis=1)
        # The candidate with the largest smallest weight: inside (>= 0) wins, else the nearest.
        order_key = np.lexsort((-score, point_of))
        leader = np.concatenate([[True], point_of[order_key][1:] != point_of[order_key][:-1]])
        chosen = order_key[leader]
        best[point_of[chosen]] = candidate[chosen]
        best_w[point_of[chosen]] = w[chosen]
        index = end
    return best, best_w


def light_maps(patches: Patches, stored: VertexRadiance, mapping: DisplayMap, resolution: int) -> LightMaps:
    """Bake the Gouraud field of ``stored`` into R x R texels per display triangle (docstring)."""
    r = resolution
    count = mapping.parent.size
    centre = (np.arange(r) + 0.5) / r
    s, t = np.meshgrid(centre, centre, indexing="ij")  # texel (a, b): s along a, t along b
    outside = s + t > 1.0
    s_in = np.where(outside, (s - t + 1.0) / 2.0, s)  # nearest point on the hypotenuse
    t_in = np.where(outside, 1.0 - s_in, t)
    local = np.stack([1.0 - s_in - t_in, s_in, t_in], axis=-1).reshape(-1, 3)  # (R^2, 3)
    values = np.zeros((count * r * r, 3))
    if count and patches.count:
        tri = np.repeat(np.arange(count), r * r)
        point = np.einsum("nk,nkc->nc", np.tile(local, (count, 1)), np.asarray(mapping.corners)[tri])
        patch, w = _locate(patches, np.asarray(mapping.parent)[tri], point)
        found = patch >= 0
        values[found] = gouraud_lookup(stored, patch[found], w[found])
    return LightMaps(values.reshape(count, r, r, 3).astype(np.float32), r)


def lightmap_lookup(maps: LightMaps, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(N, 3) float64 bilinear light-map radiance on display triangles ``face`` (N,) at ``bary``."""
    r = maps.resolution
    x = np.clip(bary[:, 1] * r - 0.5, 0.0, r - 1.0)
    y = np.clip(bary[:, 2] * r - 0.5, 0.0, r - 1.0)
    a = np.minimum(np.floor(x).astype(np.int64), max(r - 2, 0))
    b = np.minimum(np.floor(y).astype(np.int64), max(r - 2, 0))
    fa, fb = (x - a)[:, None], (y - b)[:, None]
    a1, b1 = np.minimum(a + 1, r - 1), np.minimum(b + 1, r - 1)
    t = maps.texels
    out: np.ndarray = (
        (1 - fa) * (1 - fb) * t[face, a, b]
        + fa * (1 - fb) * t[face, a1, b]
        + (1 - fa) * fb * t[face, a, b1]
        + fa * fb * t[face, a1, b1]
    ).astype(np.float64)
    return out
