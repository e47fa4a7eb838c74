"""Form factors with visibility: hemicubes rendered by the project's rasterizer (``lightview``).

The hemicube of patch i (Cohen & Greenberg 1985) sits at the patch centroid, its top face at unit
distance along the normal, its four half side faces around it. Each face is rendered with
``lightview.render_view`` (the camera image's clipping and rasterization: exact integer coverage,
top-left rule, bit-for-bit repeatable; no culling, so both sides of every face occlude). A cell
that sees the front of patch j adds its delta form factor to F_ij. Delta form factors of a cell
of area dA = (2 / R)^2 at its centre, in the hemicube frame (z along the normal, unit distance):

    top face  (x, y, 1), x, y in [-1, 1]:   dF = dA / (pi (x^2 + y^2 + 1)^2)
    side face (1, y, z), y in [-1, 1], z in [0, 1]:  dF = z dA / (pi (y^2 + z^2 + 1)^2)

(the cos at the patch times the cos at the cell over pi r^2, with r^2 = x^2 + y^2 + 1). At
resolution R the raw cell sums differ from 1 by the midpoint rule's O(1/R^2) error
(:func:`delta_form_factors` reports it); the cells are then scaled to sum to exactly 1, so a
closed, watertight scene gives row sums of 1 and progressive shooting conserves energy exactly.
The remaining error is the hemicube's classic aliasing (a patch covers a whole number of cells)
and the point-at-the-centroid assumption (large for neighbouring patches at a crease): rows satisfy
reciprocity A_i F_ij = A_j F_ji only to that error (measured in ``tests/test_radiosity_formfactors``).

A cell that sees the back of a one-sided patch contributes to no patch: its power is absorbed by
that back side (one-sided materials are black behind, as in Mitsuba). :meth:`HemicubeRows.back`
gives that fraction per shooter, so that the solver books it as absorbed; the rest of a row's
deficit (1 - row sum - back) escapes to the background.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..database import WorldGeometry
from ..frozen import lock_arrays
from ..lightview import look_at, render_view
from .patches import Patches, patch_world

__all__ = ["HemicubeCells", "HemicubeRows", "delta_form_factors", "hemicube_frame"]

# Near plane of the hemicube faces as a fraction of the scene's bounding-box diagonal: surfaces
# closer than this to a patch centroid are not seen (they would be at NDC depth 0 anyway).
_NEAR_FRACTION = 1e-6


@dataclass(frozen=True, eq=False)
class HemicubeCells:
    """Delta form factors and directions of the cells of one hemicube face layout.

    top: (R, R) float64 delta form factors of the top face, raster order (row 0 at view +y).
    side: (R // 2, R) float64 of one half side face (row 0 at the far edge z = 1, the last row at
        the horizon z = 0). Normalised so that top.sum() + 4 side.sum() == 1.
    raw_error: (raw top + 4 raw side sums) - 1 before normalisation (the midpoint rule's error).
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


def delta_form_factors(resolution: int) -> HemicubeCells:
    """The hemicube's cells at ``resolution`` R (even, >= 2) cells per top-face side."""
    if resolution < 2 or resolution % 2:
        raise ValueError(f"hemicube: expected an even resolution >= 2, got {resolution!r}")
    r = resolution
    centre = (np.arange(r) + 0.5) / r * 2.0 - 1.0  # x in view frame, left to right
    cell = (2.0 / r) ** 2
    x, y = np.meshgrid(centre, centre[::-1], indexing="xy")  # raster row 0 = top (+y)
    top = cell / (np.pi * (x * x + y * y + 1.0) ** 2)
    # Half side face: view frame looks along the hemicube's side axis with up = the patch normal;
    # raster rows cover view y (= height z above the patch plane) from 1 (row 0) down to 0.
    z = ((np.arange(r // 2) + 0.5) / (r // 2))[::-1]
    sx, sz = np.meshgrid(centre, z, indexing="xy")
    side = sz * cell / (np.pi * (sx * sx + sz * sz + 1.0) ** 2)
    raw = float(top.sum() + 4.0 * side.sum())
    top_dir = np.stack([x, y, -np.ones_like(x)], axis=-1)
    side_dir = np.stack([sx, sz, -np.ones_like(sx)], axis=-1)
    return HemicubeCells(r, top / raw, side / raw, raw - 1.0, top_dir, side_dir)


def hemicube_frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents (u, v) with (u, v, normal) right-handed; deterministic in the normal."""
    n = np.asarray(normal, dtype=np.float64)
    axis = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(axis, n)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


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
    _near: float = field(init=False, repr=False)
    _far: float = field(init=False, repr=False)
    _back: dict[int, float] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        self._mesh = patch_world(self.patches, self.world)
        self._cells = delta_form_factors(self.resolution)
        p = np.asarray(self.patches.p_world)
        diagonal = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if p.size else 1.0
        self._near = _NEAR_FRACTION * max(diagonal, 1e-300)
        self._far = 1.01 * max(diagonal, 1e-300)

    def __call__(self, i: int) -> np.ndarray:
        start = time.perf_counter()
        patches = self.patches
        count = patches.count
        row = np.zeros(count)
        n = np.asarray(patches.normal_world[i])
        if not n.any() or patches.area[i] <= 0.0:
            return row  # a degenerate patch shoots nothing
        c = np.asarray(patches.centroid_world[i])
        # Faces with at least one vertex strictly in front of the patch plane (others cannot be
        # seen from the hemicube), minus the patch itself.
        height = (np.asarray(patches.p_world) - c) @ n
        in_front = (height[np.asarray(patches.faces)] > self._near).any(axis=1)
        in_front[i] = False
        faces = np.flatnonzero(in_front)
        if faces.size == 0:
            return row
        u, v = hemicube_frame(n)
        cells = self._cells
        r = self.resolution
        views = [(n, v, _full_clip(self._near, self._far), r, cells.top, cells.top_dir)]
        half = _half_side_clip(self._near, self._far)
        for axis in (u, -u, v, -v):
            views.append((axis, n, half, r // 2, cells.side, cells.side_dir))
        normals = np.asarray(patches.normal_world)
        back = 0.0
        for forward, up, clip, height_px, weights, directions in views:
            view = look_at(c, forward, up)
            seen = render_view(
                self._mesh,
                view,
                clip,
                "perspective",
                r,
                height_px,
                self._near,
                self._far,
                faces,
                self.threads,
            ).face
            hit = seen >= 0
            ids = seen[hit]
            d_world = directions[hit] @ view[:3, :3]  # view-frame direction -> world
            front = np.einsum("kc,kc->k", d_world, normals[ids]) < 0.0
            row += np.bincount(ids[front], weights=weights[hit][front], minlength=count)
            back += float(weights[hit][~front].sum())
        self._back[i] = back
        self.renders += 1
        self.seconds += time.perf_counter() - start
        return row

    def back(self, i: int) -> float:
        """The fraction of patch i's hemicube that sees back sides (after ``self(i)``; else 0)."""
        return float(self._back.get(i, 0.0))
