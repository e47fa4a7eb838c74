"""Clipping in homogeneous coordinates (stage 4 of the lecture's pipeline).

Triangles are clipped against the near plane (z_clip >= 0), the far plane (z_clip <= w) and a
guard band |x|, |y| <= GUARD_BAND * w (Sutherland-Hodgman, one plane at a time, vectorised over
triangles). Only near and far change the image; the guard band only keeps raster coordinates
within the exact integer range of the rasterizer: its new edges lie far outside the viewport.
A triangle that crosses the near plane or lies partly behind the camera is thus cut, never
projected through w <= 0.

Every output vertex carries its barycentric weights with respect to the source face, so
attributes are always interpolated from the original vertices. Intersections are computed from
the inside vertex towards the outside one, so two triangles that share a clipped edge produce
bit-identical new vertices (watertight clipping).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frozen import lock_arrays
from .parallel import take_rows

__all__ = ["CLIP_PLANES", "GUARD_BAND", "ClippedTriangles", "clip_triangles"]

GUARD_BAND = 16.0

#: Plane coefficients c with "inside" meaning c . (x, y, z, w) >= 0.
CLIP_PLANES = np.array(
    [
        [0.0, 0.0, 1.0, 0.0],  # near: z >= 0
        [0.0, 0.0, -1.0, 1.0],  # far: z <= w
        [-1.0, 0.0, 0.0, GUARD_BAND],  # x <= G w
        [1.0, 0.0, 0.0, GUARD_BAND],  # x >= -G w
        [0.0, -1.0, 0.0, GUARD_BAND],  # y <= G w
        [0.0, 1.0, 0.0, GUARD_BAND],  # y >= -G w
    ]
)


@dataclass(frozen=True, eq=False)
class ClippedTriangles:
    """Triangles inside the clip volume (T of them).

    p_clip: (T, 3, 4) float64 clip coordinates. source_face: (T,) int64 world face index.
    weights: (T, 3, 3) float64 barycentric weights of each vertex w.r.t. its source face.
    Invariant: every vertex satisfies all CLIP_PLANES (up to rounding), so w > 0.
    """

    p_clip: np.ndarray
    source_face: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)


def clip_triangles(p_clip: np.ndarray, faces: np.ndarray, face_ids: np.ndarray) -> ClippedTriangles:
    """Clip the faces ``face_ids`` of an indexed mesh.

    p_clip: (V, 4) float64 clip coordinates of the vertices; faces: (F, 3) int vertex ids;
    face_ids: (K,) int ids of the faces to clip (e.g. those that survived culling).
    Faces with a non-finite vertex are dropped (never rasterized as NaN).
    """
    # Classified per vertex, then per face from its corners: bit p of a vertex's code says it
    # is inside CLIP_PLANES[p]. Each plane's distance c . (x, y, z, w) has at most two non-zero
    # terms, so it is the one rounding written out here, whatever the order of the sum.
    x, y, z, w = (p_clip[:, c] for c in range(4))
    with np.errstate(invalid="ignore", over="ignore"):
        distances = (z, w - z, GUARD_BAND * w - x, x + GUARD_BAND * w, GUARD_BAND * w - y, y + GUARD_BAND * w)
        code = np.zeros(p_clip.shape[0], dtype=np.uint8)
        for bit, distance in enumerate(distances):
            code |= (distance >= 0).astype(np.uint8) << bit
    finite = np.isfinite(p_clip).all(axis=1)
    corners = faces[face_ids]  # (K, 3)
    keep = finite[corners[:, 0]] & finite[corners[:, 1]] & finite[corners[:, 2]]
    corners, face_ids = corners[keep], face_ids[keep]
    c0, c1, c2 = code[corners[:, 0]], code[corners[:, 1]], code[corners[:, 2]]
    everything = np.uint8((1 << len(CLIP_PLANES)) - 1)
    all_inside = (c0 & c1 & c2) == everything
    # Entirely outside one plane (no corner has its bit): trivially rejected.
    rejected = (c0 | c1 | c2) != everything
    needs = ~all_inside & ~rejected
    identity = np.broadcast_to(np.eye(3), (int(all_inside.sum()), 3, 3))
    out_p = [take_rows(p_clip, corners[all_inside])]
    out_src = [face_ids[all_inside]]
    out_w = [identity]
    if not np.any(needs):
        # Nothing to cut (the usual case): no concatenation, and the weights stay one
        # broadcast identity (read-only, like every array of the result).
        return ClippedTriangles(out_p[0], out_src[0].astype(np.int64), identity)
    p = p_clip[corners[needs]]
    src = face_ids[needs]
    w = np.broadcast_to(np.eye(3), (p.shape[0], 3, 3)).copy()
    for plane in CLIP_PLANES:
        p, w, src = _clip_one_plane(p, w, src, plane)
        if p.shape[0] == 0:
            break
    out_p.append(p)
    out_src.append(src)
    out_w.append(w)
    return ClippedTriangles(
        np.concatenate(out_p), np.concatenate(out_src).astype(np.int64), np.concatenate(out_w)
    )


def _intersect(
    pa: np.ndarray, wa: np.ndarray, da: np.ndarray, pb: np.ndarray, wb: np.ndarray, db: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Point on segment a -> b where the plane distance is 0; a is the inside vertex."""
    t = (da / (da - db))[:, None]
    return pa + t * (pb - pa), wa + t * (wb - wa)


def _clip_one_plane(
    p: np.ndarray, w: np.ndarray, src: np.ndarray, plane: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    d = p @ plane  # (T, 3)
    inside = d >= 0
    count = inside.sum(axis=1)
    keep_p, keep_w, keep_s = [p[count == 3]], [w[count == 3]], [src[count == 3]]
    rows = np.arange(p.shape[0])
    # One vertex inside: triangle (V_i, I_ij, I_ik).
    one = count == 1
    if np.any(one):
        r = rows[one]
        i = np.argmax(inside[one], axis=1)
        j, k = (i + 1) % 3, (i + 2) % 3
        pi, wi, di = p[r, i], w[r, i], d[r, i]
        pij, wij = _intersect(pi, wi, di, p[r, j], w[r, j], d[r, j])
        pik, wik = _intersect(pi, wi, di, p[r, k], w[r, k], d[r, k])
        keep_p.append(np.stack([pi, pij, pik], axis=1))
        keep_w.append(np.stack([wi, wij, wik], axis=1))
        keep_s.append(src[one])
    # Two vertices inside: quad (V_i, V_j, I_jk, I_ik) -> two triangles.
    two = count == 2
    if np.any(two):
        r = rows[two]
        k = np.argmin(inside[two], axis=1)
        i, j = (k + 1) % 3, (k + 2) % 3
        pi, wi, pj, wj = p[r, i], w[r, i], p[r, j], w[r, j]
        pk, wk, dk = p[r, k], w[r, k], d[r, k]
        pjk, wjk = _intersect(pj, wj, d[r, j], pk, wk, dk)
        pik, wik = _intersect(pi, wi, d[r, i], pk, wk, dk)
        keep_p += [np.stack([pi, pj, pjk], axis=1), np.stack([pi, pjk, pik], axis=1)]
        keep_w += [np.stack([wi, wj, wjk], axis=1), np.stack([wi, wjk, wik], axis=1)]
        keep_s += [src[two], src[two]]
    return np.concatenate(keep_p), np.concatenate(keep_w), np.concatenate(keep_s)
