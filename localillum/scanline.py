"""Stage 6.2b (``interpolation = "scanline"``): the lecture's incremental interpolation of a
polygon kept whole, "interpolate intensities along the edges linearly, then along the scan-lines".

For a triangle this equals screen-linear barycentric interpolation (what ``"screen"`` does), so
the rasterizer's orientation covariance hides the lecture's artefact. The artefact comes from
quadrilaterals: here the two triangles of each quad cell are put back together and every pixel
centre of the quad is interpolated edge-then-span over its four corners, in raster space. Rotating
such a quad on screen changes its shading (bilinear when its edges are axis-aligned, a split along
the horizontal diagonal at 45 degrees), which is what the lecture's "orientation dependent" means.

Quads: two faces of the same shape and material that share their longest edge (the diagonal of a
tessellated grid cell: rectangles, boxes, the quads of sphere rings); corners in cyclic order
(p, r1, q, r2) for the shared edge p-q and the opposite vertices r1, r2. Pixels where the
construction does not apply (a corner behind the near plane, a scan-line that does not cross the
quad's outline exactly twice) keep the triangle's weights, so no pixel is ever left undefined.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import project_points
from .database import WorldGeometry
from .frozen import lock_arrays
from .rasterizer import Fragments
from .scene import Camera

__all__ = ["QuadWeights", "find_quads", "scanline_weights"]


@dataclass(frozen=True, eq=False)
class QuadWeights:
    """Scan-line weights of the fragments that lie in a quad (M of them).

    rows: (M,) int64 indices into the fragments. corners: (M, 4) int64 world vertex ids of each
    fragment's quad, cyclic. weights: (M, 4) float64 edge-then-span weights of the pixel centre.
    Invariant: weights >= 0 and each row sums to 1 (up to rounding).
    """

    rows: np.ndarray
    corners: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)


def find_quads(world: WorldGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(quads (Q, 4) int64 cyclic world vertex ids, face_quad (F,) int64 quad of each face or -1)."""
    faces = world.faces
    f_count = faces.shape[0]
    face_quad = np.full(f_count, -1, dtype=np.int64)
    if f_count < 2:
        return np.zeros((0, 4), dtype=np.int64), face_quad
    p = world.p_world[faces]  # (F, 3, 3)
    lengths = np.stack([np.sum((p[:, (k + 1) % 3] - p[:, k]) ** 2, axis=1) for k in range(3)], axis=1)
    longest = np.argmax(lengths, axis=1)  # edge k joins vertex k and k + 1
    rows = np.arange(f_count)
    a, b = faces[rows, longest], faces[rows, (longest + 1) % 3]
    opposite = faces[rows, (longest + 2) % 3]
    low, high = np.minimum(a, b), np.maximum(a, b)
    shape, material = world.face_shape.astype(np.int64), world.face_material.astype(np.int64)
    key = np.stack([low, high, shape, material], axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    paired = counts[inverse] == 2
    order = np.argsort(inverse[paired], kind="stable")
    members = rows[paired][order].reshape(-1, 2)  # (Q, 2) faces sharing one diagonal
    first, second = members[:, 0], members[:, 1]
    quads = np.stack([a[first], opposite[first], b[first], opposite[second]], axis=1).astype(np.int64)
    face_quad[first] = np.arange(first.size)
    face_quad[second] = np.arange(first.size)
    return quads, face_quad


def scanline_weights(fragments: Fragments, world: WorldGeometry, camera: Camera) -> QuadWeights:
    """Edge-then-span weights over the quad corners for every fragment inside a quad (module
    docstring). Pixel centres are (i + 0.5, j + 0.5) in raster coordinates (y down)."""
    quads, face_quad = find_quads(world)
    quad_of = face_quad[fragments.face]
    candidate = np.flatnonzero(quad_of >= 0)
    empty = QuadWeights(np.zeros(0, np.int64), np.zeros((0, 4), np.int64), np.zeros((0, 4)))
    if candidate.size == 0:
        return empty
    xy, depth = project_points(camera, world.p_world)
    corners = quads[quad_of[candidate]]  # (M, 4)
    in_front = np.all(depth[corners] > camera.near, axis=1)
    candidate, corners = candidate[in_front], corners[in_front]
    pixel = fragments.pixel[candidate]
    x = (pixel % fragments.width).astype(np.float64) + 0.5
    y = (pixel // fragments.width).astype(np.float64) + 0.5
    cx, cy = xy[corners, 0], xy[corners, 1]  # (M, 4)
    nx, ny = np.roll(cx, -1, axis=1), np.roll(cy, -1, axis=1)  # edge k: corner k -> k + 1
    y_low, y_high = np.minimum(cy, ny), np.maximum(cy, ny)
    crosses = (y[:, None] >= y_low) & (y[:, None] < y_high)  # half-open: a vertex counts once
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(crosses, (y[:, None] - cy) / np.where(crosses, ny - cy, 1.0), 0.0)
    x_edge = np.where(crosses, cx + t * (nx - cx), np.nan)
    ok = np.count_nonzero(crosses, axis=1) == 2
    candidate, x, t, x_edge, crosses, corners = (v[ok] for v in (candidate, x, t, x_edge, crosses, corners))
    if candidate.size == 0:
        return empty
    left = np.nanargmin(x_edge, axis=1)
    right = np.nanargmax(x_edge, axis=1)
    m = np.arange(candidate.size)
    x_left, x_right = x_edge[m, left], x_edge[m, right]
    span = x_right - x_left
    s = np.clip(np.where(span > 0, (x - x_left) / np.where(span > 0, span, 1.0), 0.5), 0.0, 1.0)
    weights = np.zeros((candidate.size, 4))
    np.add.at(weights, (m, left), (1.0 - s) * (1.0 - t[m, left]))
    np.add.at(weights, (m, (left + 1) % 4), (1.0 - s) * t[m, left])
    np.add.at(weights, (m, right), s * (1.0 - t[m, right]))
    np.add.at(weights, (m, (right + 1) % 4), s * t[m, right])
    return QuadWeights(candidate.astype(np.int64), corners.astype(np.int64), weights)
