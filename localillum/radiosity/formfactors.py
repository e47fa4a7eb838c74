"""Form factors with visibility: hemicubes rendered by the project's rasterizer (``lightview``).

The hemicube of patch i (Cohen & Greenberg 1985) sits at the patch centroid, its top face at unit
distance along the normal, its four half side faces around it. Each face is rendered with
``lightview.render_view`` (the camera image's clipping and rasterization: exact integer coverage,
top-left rule, bit-for-bit repeatable; no culling, so both sides of every face occlude). A cell
that sees the front of patch j adds its delta form factor to F_ij. Delta form factors of a cell
of area dA = (2 / R)^2 at its centre, in the hemicube frame (z along the normal, unit distance):

    top face  (x, y, 1), x, y in [-1, 1]:   dF = dA / (pi (x^2 + y^2 + 1)^2)
    side face (1, y, z), y in [-1, 1], z in [0, 1]:  dF = z dA / (pi (y^2 + z^2 + 1)^2)

(the cos at the patch times the cos at the cell over pi r^2, with r^2 = x^2 + y^2 + 1). They are
not the midpoint values of that density but its exact integral over each cell
(:func:`polygon_form_factors`, Lambert's contour formula for a differential area to a polygon):
the cells then sum to 1 to rounding (:func:`delta_form_factors` reports the midpoint rule's
O(1/R^2) error beside them, for reference), so a closed, watertight scene gives row sums of 1 and
progressive shooting conserves energy exactly. The remaining error is the hemicube's classic
aliasing (a patch covers a whole number of cells) and the point-at-the-centroid assumption (large
for neighbouring patches at a crease): rows satisfy reciprocity A_i F_ij = A_j F_ji only to that
error (measured in ``tests/test_radiosity_formfactors``).

Cracks: where a refined patch meets a whole one (a T-vertex) or two surfaces meet at an edge
meshed differently on each side, the rasterized edges are not exactly shared, and a cell centre
may fall between them. :func:`fill_cracks` gives an empty cell whose two opposite neighbours
(left and right, or above and below) both see a face the face of one of them: a crack is one
cell wide, a real opening (towards the background) is not.

An emitting patch's hemicube is rendered at the three points of the degree-2 Gauss rule
(``EMITTER_RULE``) and their rows averaged: a light's patches are its largest shooters, and their
light leaves from their whole area rather than from one point (a quarter of the point-at-the-
centroid error of the first shot).

Shots through these rows are made reciprocal by ``reciprocity`` (:class:`~localillum.radiosity.reciprocity.ReciprocalRows`).

A cell that sees the back of a one-sided patch contributes to no patch: its power is absorbed by
that back side (one-sided materials are black behind, as in Mitsuba). :meth:`HemicubeRows.back`
gives that fraction per shooter, so that the solver books it as absorbed; the rest of a row's
deficit (1 - row sum - back) escapes to the background.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..database import WorldGeometry
from ..frozen import lock_arrays
from ..lightview import look_at, render_view
from .patches import Patches, patch_world

__all__ = [
    "HemicubeCells",
    "HemicubeRows",
    "delta_form_factors",
    "fill_cracks",
    "hemicube_frame",
    "polygon_form_factors",
]

# Near plane of a patch's hemicube: 1e-3 of the scene's bounding-box diagonal D, or a tenth of the
# patch's size sqrt(A) when smaller (a surface nearer than that to the centroid is not seen), but
# not below 1e-6 D. The z-test compares float32 NDC depths, which resolve depths d apart by about
# 6e-8 d^2 / near: with near = 1e-6 D two surfaces 1 mm apart half a metre away (the Cornell
# box's light below its ceiling) were a tie that the ceiling won, and no hemicube saw the light.
_NEAR_FRACTION = 1e-3
_NEAR_OF_SIZE = 0.1
_NEAR_MIN_FRACTION = 1e-6

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))

#: Barycentric points of the degree-2 Gauss rule on a triangle (weights 1/3 each): the hemicube
#: origins of an emitting patch.
EMITTER_RULE = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


@dataclass(frozen=True, eq=False)
class HemicubeCells:
    """Delta form factors and directions of the cells of one hemicube face layout.

    top: (R, R) float64 delta form factors of the top face, raster order (row 0 at view +y).
    side: (R // 2, R) float64 of one half side face (row 0 at the far edge z = 1, the last row at
        the horizon z = 0). Exact cell integrals: top.sum() + 4 side.sum() == 1 to rounding.
    raw_error: (top + 4 side sums of the midpoint rule) - 1 (the midpoint rule's error, which
        the exact integrals do not have).
    top_dir, side_dir: (R, R, 3) and (R // 2, R, 3) float64 cell-centre directions in the
        face's view frame (x right, y up, looking down -z), unnormalised.
    """

    resolution: int
    top: np.ndarray
    side: np.ndarray
    raw_error: float
    top_dir: np.ndarray
    side_dir: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def polygon_form_factors(vertices: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(N,) float64 form factors from a differential area at the origin with unit ``normal`` (3,)
    to N convex planar polygons ``vertices`` (N, K, 3) wholly above its plane (Lambert's formula:
    F = |sum_k theta_k n . (R_k x R_k+1) / |R_k x R_k+1|| / (2 pi), R_k the unit vectors to the
    corners, theta_k the angle between consecutive ones)."""
    r = np.asarray(vertices, dtype=np.float64)
    r = r / np.linalg.norm(r, axis=-1, keepdims=True)
    nxt = np.roll(r, -1, axis=1)
    cross = np.cross(r, nxt)
    sine = np.linalg.norm(cross, axis=-1)
    theta = np.arctan2(sine, np.einsum("nkc,nkc->nk", r, nxt))
    g = np.einsum("nkc,c->nk", cross, np.asarray(normal, dtype=np.float64)) / np.where(sine > 0, sine, 1.0)
    factors: np.ndarray = np.abs((theta * g).sum(axis=1)) / (2.0 * np.pi)
    return factors


def _cell_polygons(u: np.ndarray, v: np.ndarray, frame: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """(len(v) - 1, len(u) - 1, 4, 3) rectangles offset + u_i e0 + v_j e1 between grid lines."""
    uu, vv = np.meshgrid(u, v, indexing="xy")
    p = offset + uu[..., None] * frame[0] + vv[..., None] * frame[1]  # (len(v), len(u), 3)
    return np.stack([p[:-1, :-1], p[:-1, 1:], p[1:, 1:], p[1:, :-1]], axis=2)


def delta_form_factors(resolution: int) -> HemicubeCells:
    """The hemicube's cells at ``resolution`` R (even, >= 2) cells per top-face side."""
    if resolution < 2 or resolution % 2:
        raise ValueError(f"hemicube: expected an even resolution >= 2, got {resolution!r}")
    r = resolution
    edges = np.linspace(-1.0, 1.0, r + 1)
    centre = 0.5 * (edges[:-1] + edges[1:])  # x in view frame, left to right
    cell = (2.0 / r) ** 2
    z_axis = np.array([0.0, 0.0, 1.0])
    # Top face z = 1: raster row 0 at +y, so the y grid runs downwards.
    top_cells = _cell_polygons(edges, edges[::-1], np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), z_axis)
    top = polygon_form_factors(top_cells.reshape(-1, 4, 3), z_axis).reshape(r, r)
    # Half side face x = 1, up = the patch normal +z: raster rows from z = 1 (row 0) down to the
    # horizon z = 0; the cells are symmetric in the lateral coordinate, so its sign is immaterial.
    heights = np.linspace(1.0, 0.0, r // 2 + 1)
    side_frame = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    side_cells = _cell_polygons(edges, heights, side_frame, np.array([1.0, 0.0, 0.0]))
    side = polygon_form_factors(side_cells.reshape(-1, 4, 3), z_axis).reshape(r // 2, r)
    x, y = np.meshgrid(centre, centre[::-1], indexing="xy")  # raster row 0 = top (+y)
    midpoint_top = cell / (np.pi * (x * x + y * y + 1.0) ** 2)
    z = ((np.arange(r // 2) + 0.5) / (r // 2))[::-1]
    sx, sz = np.meshgrid(centre, z, indexing="xy")
    midpoint_side = sz * cell / (np.pi * (sx * sx + sz * sz + 1.0) ** 2)
    raw = float(midpoint_top.sum() + 4.0 * midpoint_side.sum())
    top_dir = np.stack([x, y, -np.ones_like(x)], axis=-1)
    side_dir = np.stack([sx, sz, -np.ones_like(sx)], axis=-1)
    return HemicubeCells(r, top, side, raw - 1.0, top_dir, side_dir)


def fill_cracks(ids: np.ndarray) -> np.ndarray:
    """(H, W) int64 face ids with one-cell cracks closed (module docstring); -1 = empty."""
    ids = np.asarray(ids)
    out = ids.copy()
    empty = ids < 0
    if not empty.any():
        return out
    horizontal = np.zeros_like(empty)
    horizontal[:, 1:-1] = empty[:, 1:-1] & (ids[:, :-2] >= 0) & (ids[:, 2:] >= 0)
    vertical = np.zeros_like(empty)
    vertical[1:-1, :] = empty[1:-1, :] & (ids[:-2, :] >= 0) & (ids[2:, :] >= 0)
    rows, cols = np.nonzero(horizontal)
    out[rows, cols] = ids[rows, cols - 1]
    rows, cols = np.nonzero(vertical & ~horizontal)
    out[rows, cols] = ids[rows - 1, cols]
    return out


def hemicube_frame(normal: np.ndarray, turn: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (u, v) with (u, v, normal) right-handed, turned by ``turn`` radians about
    the normal; deterministic in the normal and the turn."""
    n = np.asarray(normal, dtype=np.float64)
    axis = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(axis, n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return math.cos(turn) * u + math.sin(turn) * v, -math.sin(turn) * u + math.cos(turn) * v


def _half_side_clip(near: float, far: float) -> np.ndarray:
    """clip_from_view of a 90-degree face's upper half: x/-z in [-1, 1], y/-z in [0, 1]."""
    matrix = np.zeros((4, 4))
    matrix[0, 0] = 1.0
    matrix[1, 1] = 2.0
    matrix[1, 2] = 1.0  # ndc_y = 2 (y / -z) - 1
    matrix[2, 2] = -far / (far - near)
    matrix[2, 3] = -far * near / (far - near)
    matrix[3, 2] = -1.0
    return matrix


def _full_clip(near: float, far: float) -> np.ndarray:
    matrix = _half_side_clip(near, far)
    matrix[1, 1], matrix[1, 2] = 1.0, 0.0
    return matrix


@dataclass
class HemicubeRows:
    """Form-factor rows F_i. (i -> (P,) float64) of ``patches`` by hemicubes at ``resolution``.

    Calling the object renders the hemicube of patch i (five views; only the faces with a vertex
    in front of the patch plane are drawn) and returns F_ij for all j. ``renders`` counts
    hemicubes drawn (for the cost split); ``seconds`` their wall time.
    """

    patches: Patches
    world: WorldGeometry
    resolution: int
    threads: int = 1
    renders: int = 0
    seconds: float = 0.0
    _mesh: WorldGeometry = field(init=False, repr=False)
    _cells: HemicubeCells = field(init=False, repr=False)
    _diagonal: float = field(init=False, repr=False)
    _far: float = field(init=False, repr=False)
    _back: dict[int, float] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        self._mesh = patch_world(self.patches, self.world)
        self._cells = delta_form_factors(self.resolution)
        p = np.asarray(self.patches.p_world)
        diagonal = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if p.size else 1.0
        self._diagonal = max(diagonal, 1e-300)
        self._far = 1.01 * max(diagonal, 1e-300)

    def __call__(self, i: int) -> np.ndarray:
        start = time.perf_counter()
        patches = self.patches
        row = np.zeros(patches.count)
        n = np.asarray(patches.normal_world[i])
        if not n.any() or patches.area[i] <= 0.0:
            return row  # a degenerate patch shoots nothing
        if patches.emission[i].any():
            # Emitters shoot from the 3 points of the degree-2 Gauss rule (module docstring).
            corners = np.asarray(patches.p_world)[np.asarray(patches.faces[i])]
            origins = EMITTER_RULE @ corners
        else:
            origins = np.asarray(patches.centroid_world[i])[None]
        back = 0.0
        for origin in origins:
            part, part_back = self._hemicube(i, origin, n)
            row += part / origins.shape[0]
            back += part_back / origins.shape[0]
        self._back[i] = back
        self.renders += origins.shape[0]
        self.seconds += time.perf_counter() - start
        return row

    def _hemicube(self, i: int, c: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, float]:
        """(P,) form factors from the point c of patch i (normal n) and the fraction seeing back sides."""
        patches = self.patches
        count = patches.count
        row = np.zeros(count)
        # Faces with at least one vertex strictly in front of the patch plane (others cannot be
        # seen from the hemicube), minus the patch itself.
        height = (np.asarray(patches.p_world) - c) @ n
        near = float(
            np.clip(
                _NEAR_OF_SIZE * np.sqrt(patches.area[i]),
                _NEAR_MIN_FRACTION * self._diagonal,
                _NEAR_FRACTION * self._diagonal,
            )
        )
        in_front = (height[np.asarray(patches.faces)] > near).any(axis=1)
        in_front[i] = False
        faces = np.flatnonzero(in_front)
        if faces.size == 0:
            return row, 0.0
        # Each patch's hemicube turned about its normal by the golden angle times its index: cell
        # rows aligned with the scene's edges (an axis-aligned box) would put whole rows of cell
        # centres on an edge and give one side all of them, a bias; turned, it averages out.
        u, v = hemicube_frame(n, (i * _GOLDEN_ANGLE) % (2.0 * math.pi))
        cells = self._cells
        r = self.resolution
        views = [(n, v, _full_clip(near, self._far), r, cells.top, cells.top_dir)]
        half = _half_side_clip(near, self._far)
        for axis in (u, -u, v, -v):
            views.append((axis, n, half, r // 2, cells.side, cells.side_dir))
        normals = np.asarray(patches.normal_world)
        back = 0.0
        for forward, up, clip, height_px, weights, directions in views:
            view = look_at(c, forward, up)
            seen = render_view(
                self._mesh, view, clip, "perspective", r, height_px, near, self._far, faces, self.threads
            ).face
            seen = fill_cracks(seen)
            hit = seen >= 0
            ids = seen[hit]
            d_world = directions[hit] @ view[:3, :3]  # view-frame direction -> world
            front = np.einsum("kc,kc->k", d_world, normals[ids]) < 0.0
            row += np.bincount(ids[front], weights=weights[hit][front], minlength=count)
            back += float(weights[hit][~front].sum())
        return row, back

    def back(self, i: int) -> float:
        """The fraction of patch i's hemicube that sees back sides (after ``self(i)``; else 0)."""
        return float(self._back.get(i, 0.0))
