"""Storing a radiosity solution for display: colours at the vertices, or light maps.

The lecture's optimisation 8: "the radiosity can also be precomputed and stored as colours at the
vertices or as light maps; specular (view dependent) contributions can be added in".

* Vertex values (``indirect = "vertex"``): the reflected radiance of each patch-mesh vertex is the
  area-weighted mean of the patches that share it (welded per shape and plane, ``patches``); the
  renderer draws the patch mesh and interpolates the vertex values with the fragment barycentrics
  (Gouraud).
* Light maps (``indirect = "lightmap"``): each *world* triangle (the mesh the camera image
  draws, coarser than the patch mesh) carries an R x R texel grid over its barycentric square
  (s, t) = (b1, b2) in [0, 1]^2; the triangle is the half s + t <= 1. Texel (a, b) holds the
  Gouraud field of the vertex values at its centre ((a + 0.5) / R, (b + 0.5) / R), moved onto the
  hypotenuse when the centre lies outside the triangle (so that lookups near that edge read
  values of this triangle). Lookup is bilinear between texel centres, clamped at the borders.

Both return the *reflected* radiance only; the emission of emitting patches is drawn by the
renderer as for every emitter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..frozen import lock_arrays
from .patches import Patches

__all__ = [
    "LightMaps",
    "VertexRadiance",
    "gouraud_lookup",
    "light_maps",
    "lightmap_lookup",
    "vertex_radiance",
]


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
    """texels: (F, R, R, 3) float32 reflected radiance [W m^-2 sr^-1] of world triangle f at texel
    (a, b) = (index along s = b1, index along t = b2); R = resolution."""

    texels: np.ndarray
    resolution: int

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def vertex_radiance(patches: Patches, reflected: np.ndarray) -> VertexRadiance:
    """Area-weighted vertex averages of the per-patch ``reflected`` (P, 3) radiance."""
    faces = np.asarray(patches.faces)
    area = np.asarray(patches.area)
    count = patches.p_world.shape[0]
    total = np.zeros((count, 3))
    weight = np.zeros(count)
    for corner in range(3):
        np.add.at(total, faces[:, corner], area[:, None] * reflected)
        np.add.at(weight, faces[:, corner], area)
    values = total / np.where(weight > 0, weight, 1.0)[:, None]
    return VertexRadiance(values, faces.copy())


def gouraud_lookup(stored: VertexRadiance, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(N, 3) float64 interpolated radiance on patch faces ``face`` (N,) at ``bary`` (N, 3)."""
    values: np.ndarray = np.einsum("nk,nkc->nc", bary, stored.values[stored.faces[face]])
    return values


def _lattice_codes(patches: Patches) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per world triangle its split n (F,), and the sorted lattice codes of the patch-mesh corners
    with their vertex ids: code = (parent, i, j) packed, (i, j) = n (b1, b2) of the corner."""
    parent = np.asarray(patches.parent)
    per_parent = np.bincount(parent)
    levels = np.rint(np.sqrt(per_parent)).astype(np.int64)
    n = levels[parent]  # (P,)
    lattice = np.rint(np.asarray(patches.bary)[:, :, 1:] * n[:, None, None]).astype(np.int64)  # (P, 3, 2)
    stride = int(levels.max()) + 1
    code = (parent[:, None] * stride + lattice[..., 0]) * stride + lattice[..., 1]
    order = np.argsort(code.ravel(), kind="stable")
    return levels, code.ravel()[order], np.asarray(patches.faces).ravel()[order]


def light_maps(patches: Patches, stored: VertexRadiance, triangle_count: int, resolution: int) -> LightMaps:
    """Bake the Gouraud field of ``stored`` into R x R texels per world triangle (docstring)."""
    r = resolution
    levels, codes, vertex_of_code = _lattice_codes(patches)
    levels = np.concatenate([levels, np.ones(max(0, triangle_count - levels.size), np.int64)])
    stride = int(levels.max()) + 1 if levels.size else 1
    centre = (np.arange(r) + 0.5) / r
    s, t = np.meshgrid(centre, centre, indexing="ij")  # texel (a, b): s along a, t along b
    outside = s + t > 1.0
    s_in = np.where(outside, (s - t + 1.0) / 2.0, s)  # nearest point on the hypotenuse
    t_in = np.where(outside, 1.0 - s_in, t)
    tri = np.repeat(np.arange(triangle_count), r * r)
    s_all = np.tile(s_in.ravel(), triangle_count)
    t_all = np.tile(t_in.ravel(), triangle_count)
    n = levels[tri]
    x, y = s_all * n, t_all * n
    i = np.minimum(np.floor(x).astype(np.int64), n - 1)
    j = np.minimum(np.floor(y).astype(np.int64), n - 1 - i)
    fx, fy = x - i, y - j
    upper = (fx + fy > 1.0) & (i + j < n - 1)  # the last diagonal row has no upper triangles
    # Corners of the containing lattice triangle and the point's barycentrics in it.
    c0 = np.stack([np.where(upper, i + 1, i), np.where(upper, j + 1, j)], axis=1)
    c1 = np.stack([np.where(upper, i, i + 1), np.where(upper, j + 1, j)], axis=1)
    c2 = np.stack([np.where(upper, i + 1, i), np.where(upper, j, j + 1)], axis=1)
    w1 = np.where(upper, 1.0 - fx, fx)
    w2 = np.where(upper, 1.0 - fy, fy)
    w0 = 1.0 - w1 - w2
    values = np.zeros((tri.size, 3))
    has = tri < np.bincount(np.asarray(patches.parent), minlength=triangle_count).size
    for weight, corner in ((w0, c0), (w1, c1), (w2, c2)):
        code = (tri * stride + corner[:, 0]) * stride + corner[:, 1]
        where = np.clip(np.searchsorted(codes, code), 0, max(codes.size - 1, 0))
        found = has & (codes[where] == code) if codes.size else np.zeros(tri.size, bool)
        values[found] += weight[found, None] * stored.values[vertex_of_code[where[found]]]
    return LightMaps(values.reshape(triangle_count, r, r, 3).astype(np.float32), r)


def lightmap_lookup(maps: LightMaps, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(N, 3) float64 bilinear light-map radiance on world triangles ``face`` (N,) at ``bary``."""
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
