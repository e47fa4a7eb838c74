"""Exact shadow rays for the lecture's vertex visibility: is the segment from a point to a light
blocked by a caster triangle?

The Moller-Trumbore test of a ray O + t D against a triangle (A, e1 = B - A, e2 = C - A) needs
det = e1 . (D x e2), u = (O - A) . (D x e2) / det, v = D . ((O - A) x e1) / det and
t = e2 . ((O - A) x e1) / det. All rays to one light share a point (the light) or a direction
(a directional light), so each of these scalar triple products splits into a part per ray and a
part per triangle: every (point, triangle) quantity is one (P, 3) x (3, F) matrix product. The
rays are cast from the light (O = light, D = p - light) for point lights and from the point
(O = p, D = -direction * span) for directional lights; t in (eps, 1 - eps) counts a hit, the
same interval whichever end the ray starts from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry
from .scene import Light

__all__ = ["RAY_EPS", "caster_faces", "ray_visibility"]

#: Fraction of a shadow ray's length ignored at either end: the ray leaves the vertex's own faces
#: and ends on the light.
RAY_EPS = 1e-7

# Determinants below this magnitude are rays parallel to the triangle's plane: no hit.
_PARALLEL = 1e-300


def caster_faces(world: WorldGeometry) -> np.ndarray:
    """(K,) int64 ids of the faces that cast shadows: all faces except emitters."""
    emission = world.materials.emission
    if emission is None:
        return np.arange(world.faces.shape[0])
    return np.flatnonzero(~np.any(emission[world.face_material] > 0, axis=1))


def ray_visibility(
    world: WorldGeometry,
    light: Light,
    p_world: np.ndarray,
    *,
    skip_vertex: np.ndarray | None = None,
    block: int = 1 << 22,
) -> np.ndarray:
    """(N,) bool: True where the segment from p_world (N, 3) [world] to the light (to infinity
    against a directional light's direction) hits no caster triangle (float64, exact up to
    rounding). skip_vertex: (N,) int vertex id of each point, whose own faces are ignored.
    block: (points x triangles) pairs evaluated at once (memory: about 40 bytes each)."""
    p = np.asarray(p_world, dtype=np.float64).reshape(-1, 3)
    casters = caster_faces(world)
    visible = np.ones(p.shape[0], dtype=bool)
    if casters.size == 0 or p.shape[0] == 0:
        return visible
    corners = world.faces[casters]
    tri = world.p_world[corners]  # (F, 3, 3)
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    if light.kind == "directional":
        origin = None
        terms = _directional_terms(world, light, p, a, e1, e2)
    else:
        origin = np.asarray(light.position, dtype=np.float64)
        terms = _point_terms(origin, a, e1, e2)
    # the per-ray vector of the triple products: D = p - light, or the ray origin p
    x = p if origin is None else p - origin
    lifted = np.column_stack([x, -np.ones(x.shape[0])])
    table = _term_table(terms)
    bins = _LightBins.of(world.p_world[corners], p, light)
    counts = bins.counts(bins.point_cell)
    ends = np.cumsum(counts)
    start = 0
    while start < p.shape[0]:
        # points [start, stop) with at most `block` candidate pairs (at least one point)
        stop = max(start + 1, int(np.searchsorted(ends, ends[start] - counts[start] + block, side="right")))
        rows, columns = bins.pairs(np.arange(start, stop))
        # det, u det, v det, t det of each pair: (x, -1) . table row (one gather per pair)
        values = np.einsum("mc,mkc->mk", lifted[rows], table[columns])
        det = values[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(np.abs(det) > _PARALLEL, 1.0 / det, np.nan)  # NaN: no comparison holds
        u, v, t = values[:, 1] * inv, values[:, 2] * inv, values[:, 3] * inv
        hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > RAY_EPS) & (t < 1.0 - RAY_EPS)
        rows, columns = rows[hit], columns[hit]
        if skip_vertex is not None:  # hits are few: test ownership only for them
            own = np.any(corners[columns] == np.asarray(skip_vertex)[rows, None], axis=1)
            rows = rows[~own]
        visible[rows] = False
        start = stop
    return visible


@dataclass(frozen=True)
class _LightBins:
    """Candidate triangles per shadow ray, from a grid in light space (exact culling, no misses).

    A segment from p to the light crosses a triangle only at a point seen from the light in the
    direction of p (point lights: the same cube-map face and cell around the light; directional
    lights: the same cell of a grid on a plane across the light's direction). A triangle is listed
    in every cell its projection's bounding box touches (a whole face where it crosses the plane
    of the light), so the exact test runs only on the pairs of a cell.
    point_cell: (N,) int64 cell of each point. cell_start: (C + 1,) int64 CSR offsets into
    cell_triangles: (E,) int64 caster indices, ascending within a cell.
    """

    point_cell: np.ndarray
    cell_start: np.ndarray
    cell_triangles: np.ndarray

    @staticmethod
    def of(tri: np.ndarray, p: np.ndarray, light: Light) -> _LightBins:
        """Bins for triangles tri (F, 3, 3) and points p (N, 3) [world] of one light."""
        side = int(np.clip(np.sqrt(tri.shape[0]) / 2, 4, 96))  # measured: /1 and /4 slower on the Cornell box
        if light.kind == "directional":
            rect, point_cell, faces = _plane_cells(tri, p, np.asarray(light.direction, float), side)
        else:
            rect, point_cell, faces = _cube_cells(tri, p, np.asarray(light.position, float), side)
        triangle, face, i0, i1, j0, j1 = rect
        width = j1 - j0 + 1
        count = (i1 - i0 + 1) * width
        entry = np.repeat(np.arange(triangle.size), count)
        k = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
        cell = (face[entry] * side + i0[entry] + k // width[entry]) * side + j0[entry] + k % width[entry]
        order = np.argsort(cell, kind="stable")
        cell_start = np.zeros(faces * side * side + 1, dtype=np.int64)
        np.cumsum(np.bincount(cell, minlength=faces * side * side), out=cell_start[1:])
        return _LightBins(point_cell, cell_start, triangle[entry][order])

    def counts(self, cells: np.ndarray) -> np.ndarray:
        """(K,) int64 number of candidate triangles of each cell in ``cells``."""
        out: np.ndarray = self.cell_start[cells + 1] - self.cell_start[cells]
        return out

    def pairs(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point index, caster index) of every candidate pair of the given points, each (M,)."""
        cells = self.point_cell[points]
        counts = self.counts(cells)
        first = np.repeat(self.cell_start[cells], counts)
        k = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
        return np.repeat(points, counts), self.cell_triangles[first + k]


_Rectangles = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _cell_range(
    low: np.ndarray, high: np.ndarray, lo: float, hi: float, side: int
) -> tuple[np.ndarray, np.ndarray]:
    """Cell indices [first, last] of intervals [low, high] on a grid of ``side`` cells over [lo, hi]
    (widened by a relative 1e-9 so that rounding never drops a touching cell)."""
    scale = side / max(hi - lo, 1e-300)
    pad = 1e-9 * max(abs(lo), abs(hi), hi - lo)
    first = np.clip(np.floor((low - pad - lo) * scale), 0, side - 1).astype(np.int64)
    last = np.clip(np.floor((high + pad - lo) * scale), 0, side - 1).astype(np.int64)
    return first, last


def _cube_cells(
    tri: np.ndarray, p: np.ndarray, light: np.ndarray, side: int
) -> tuple[_Rectangles, np.ndarray, int]:
    """Rectangles of cube-map cells around a point light (face = 2 axis + negative) per triangle,
    the cell of each point, and the number of faces (6)."""
    w = p - light
    axis = np.argmax(np.abs(w), axis=1)
    rows = np.arange(p.shape[0])
    major = np.abs(w[rows, axis])
    point_face = 2 * axis + (w[rows, axis] < 0)
    others = np.array([[1, 2], [0, 2], [0, 1]])[axis]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.where(major[:, None] > 0, w[rows[:, None], others] / major[:, None], 0.0)
    iu, _ = _cell_range(uv[:, 0], uv[:, 0], -1.0, 1.0, side)
    iv, _ = _cell_range(uv[:, 1], uv[:, 1], -1.0, 1.0, side)
    point_cell = (point_face * side + iu) * side + iv
    corners = tri - light  # (F, 3, 3) directions of the triangle's corners from the light
    parts = []
    for face in range(6):
        a, sign = face // 2, (-1.0 if face % 2 else 1.0)
        depth = sign * corners[:, :, a]  # (F, 3)
        ahead = depth > 0
        some, whole = ahead.any(axis=1), ahead.all(axis=1)
        b, c = [k for k in range(3) if k != a]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(ahead, corners[:, :, b] / depth, 0.0)
            v = np.where(ahead, corners[:, :, c] / depth, 0.0)
        # corners behind the light's plane: the projection is unbounded, take the whole face
        low_u = np.where(whole, u.min(axis=1), -1.0)
        high_u = np.where(whole, u.max(axis=1), 1.0)
        low_v = np.where(whole, v.min(axis=1), -1.0)
        high_v = np.where(whole, v.max(axis=1), 1.0)
        seen = some & (low_u <= 1) & (high_u >= -1) & (low_v <= 1) & (high_v >= -1)
        on_face = point_face == face
        if not on_face.any():
            continue  # no shadow ray leaves the light through this face
        f = np.flatnonzero(seen)
        i0, i1 = _cell_range(low_u[f], high_u[f], -1.0, 1.0, side)
        j0, j1 = _cell_range(low_v[f], high_v[f], -1.0, 1.0, side)
        # only the cells some ray passes through: clip to the bounding box of the points' cells
        i0, i1 = np.maximum(i0, iu[on_face].min()), np.minimum(i1, iu[on_face].max())
        j0, j1 = np.maximum(j0, iv[on_face].min()), np.minimum(j1, iv[on_face].max())
        keep = (i0 <= i1) & (j0 <= j1)
        parts.append((f[keep], np.full(int(keep.sum()), face), i0[keep], i1[keep], j0[keep], j1[keep]))
    if not parts:
        empty = np.zeros(0, dtype=np.int64)
        return (empty, empty, empty, empty, empty, empty), point_cell, 6
    joined = [np.concatenate([part[k] for part in parts]) for k in range(6)]
    return (joined[0], joined[1], joined[2], joined[3], joined[4], joined[5]), point_cell, 6


def _plane_cells(
    tri: np.ndarray, p: np.ndarray, direction: np.ndarray, side: int
) -> tuple[_Rectangles, np.ndarray, int]:
    """Rectangles of cells on a plane across a directional light per triangle (a grid over the
    points' projections), the cell of each point, and the number of faces (1)."""
    d = direction / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(d)))]
    e_u = np.cross(d, helper)
    e_u /= np.linalg.norm(e_u)
    e_v = np.cross(d, e_u)
    pu, pv = p @ e_u, p @ e_v
    lo_u, hi_u, lo_v, hi_v = pu.min(), pu.max(), pv.min(), pv.max()
    iu, _ = _cell_range(pu, pu, lo_u, hi_u, side)
    iv, _ = _cell_range(pv, pv, lo_v, hi_v, side)
    tu, tv = tri @ e_u, tri @ e_v  # (F, 3)
    seen = (
        (tu.min(axis=1) <= hi_u)
        & (tu.max(axis=1) >= lo_u)
        & (tv.min(axis=1) <= hi_v)
        & (tv.max(axis=1) >= lo_v)
    )
    f = np.flatnonzero(seen)
    i0, i1 = _cell_range(tu[f].min(axis=1), tu[f].max(axis=1), lo_u, hi_u, side)
    j0, j1 = _cell_range(tv[f].min(axis=1), tv[f].max(axis=1), lo_v, hi_v, side)
    return (f, np.zeros(f.size, dtype=np.int64), i0, i1, j0, j1), iu * side + iv, 1


# One triple product per (ray, triangle): x . M[f] - offset[f], M (F, 3) or None (no ray part).
_Term = tuple[np.ndarray | None, np.ndarray]


def _term_table(terms: tuple[_Term, ...]) -> np.ndarray:
    """(F, 4, 4) float64: row k of triangle f is (M_k[f], offset_k[f]), so that term k of a pair is
    (x, -1) . row k (a missing ray part M is zero)."""
    size = terms[0][1].size
    table = np.zeros((size, len(terms), 4))
    for k, (matrix, offset) in enumerate(terms):
        if matrix is not None:
            table[:, k, :3] = matrix
        table[:, k, 3] = offset
    return table


def _point_terms(origin: np.ndarray, a: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> tuple[_Term, ...]:
    """det, u det, v det, t det of rays cast from a point light at ``origin`` (O - A = s per
    triangle): det = r . (e2 x e1), u det = r . (e2 x s), v det = r . (s x e1), t det = e2 . (s x e1)."""
    s = origin - a
    q = np.cross(s, e1)
    zero = np.zeros(a.shape[0])
    return (
        (np.cross(e2, e1), zero),
        (np.cross(e2, s), zero),
        (q, zero),
        (None, -np.einsum("fc,fc->f", e2, q)),
    )


def _directional_terms(
    world: WorldGeometry, light: Light, p: np.ndarray, a: np.ndarray, e1: np.ndarray, e2: np.ndarray
) -> tuple[_Term, ...]:
    """det, u det, v det, t det of rays cast from the points along D = -direction * span (span:
    past every triangle of the world): det = e1 . (D x e2) per triangle, u det = p . h - A . h,
    v det = p . (e1 x D) - D . (A x e1), t det = p . (e1 x e2) - e2 . (A x e1)."""
    extent = float(np.ptp(world.p_world, axis=0).max()) if world.p_world.size else 1.0
    span = 4.0 * extent + float(np.abs(p).max(initial=0.0))
    direction = np.asarray(light.direction, dtype=np.float64)
    d = -direction / np.linalg.norm(direction) * span
    h = np.cross(d, e2)  # (F, 3)
    a_cross_e1 = np.cross(a, e1)
    return (
        (None, -np.einsum("fc,fc->f", e1, h)),
        (h, np.einsum("fc,fc->f", a, h)),
        (np.cross(e1, d), a_cross_e1 @ d),
        (np.cross(e1, e2), np.einsum("fc,fc->f", e2, a_cross_e1)),
    )
