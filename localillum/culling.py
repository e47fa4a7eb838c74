"""Backface culling (stage 3 of the lecture's pipeline).

A face is back-facing when the eye lies on or behind the plane of the face (its geometric normal,
from the counter-clockwise winding, points away from the eye). The test is done in the world
frame against the eye position, before projection, so it is exact for triangles that cross the
near plane too, where a screen-space winding test would be meaningless.
"""

from __future__ import annotations

import numpy as np

from .parallel import take_rows

__all__ = ["cull_mask", "facing"]


def facing(p_world: np.ndarray, faces: np.ndarray, eye_world: np.ndarray) -> np.ndarray:
    """(F,) bool: True where the front side of the face is seen from the eye.

    p_world: (V, 3) float64 world positions; faces: (F, 3) int vertex ids (CCW = front);
    eye_world: (3,) float64. Degenerate faces (zero normal) count as back-facing.
    """
    p_world = np.ascontiguousarray(p_world, dtype=np.float64)
    p0 = take_rows(p_world, faces[:, 0])
    a = take_rows(p_world, faces[:, 1]) - p0
    b = take_rows(p_world, faces[:, 2]) - p0
    # np.cross's products and differences, written out (it also copies both operands first).
    n_geometric = np.empty(a.shape)
    for c, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        np.multiply(a[:, i], b[:, j], out=n_geometric[:, c])
        n_geometric[:, c] -= a[:, j] * b[:, i]
    front: np.ndarray = np.einsum("ij,ij->i", n_geometric, eye_world - p0) > 0
    return front


def cull_mask(front_facing: np.ndarray, two_sided: np.ndarray, enabled: bool) -> np.ndarray:
    """(F,) bool faces to keep: all of them when culling is off, else front faces and the faces of
    two-sided materials (which are lit from both sides and must never be culled).

    front_facing: (F,) bool from :func:`facing`; two_sided: (F,) bool per face.
    """
    if not enabled:
        return np.ones(front_facing.shape, dtype=bool)
    keep: np.ndarray = front_facing | two_sided
    return keep
