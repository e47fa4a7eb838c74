"""Per-vertex and per-face tables that the shaders read with ``texelFetch`` (buffer textures).

Values come from the NumPy precomputation, unchanged (float64 rounded to float32):

* vertex table, ``stride`` RGBA32F texels per world vertex, at the offsets of :class:`Layout`:
  ``vis`` the vertex visibility of each light (4 per texel; ``shadows.build_shadowing`` vertex
  mode, or the static lighting's stored visibility), ``static_front`` / ``static_back`` the stored
  k_a I_a + diffuse (``static_lighting``), ``radiosity`` the patch-mesh vertex radiance
  (``radiosity.storage.VertexRadiance``), ``owner`` the unit normal of the face Gouraud lights the
  vertex as (its shadow-map lookup's receiver plane, ``inputs.gouraud_owners``), ``pos_*`` and
  ``nrm_*`` the world position and normal as float32 hi + lo pairs (hi + lo = the float64 value to
  ~1e-14, for ``shading_glsl``'s precise path);
* face table, 2 texels per drawn face (batch order): (unit world face normal, environment-map
  layer or -1), (corner vertex ids, world face id);
* light maps, R x R texels per drawn face (``radiosity.storage.LightMaps``, texel (a, b) at
  a R + b).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localillum.database import WorldGeometry, face_normals

__all__ = ["Layout", "face_table", "hi_lo", "layout", "lightmap_table", "vertex_table"]


@dataclass(frozen=True)
class Layout:
    """Texel offsets of the vertex table's entries (``offsets``) and texels per vertex."""

    offsets: tuple[tuple[str, int], ...]
    stride: int


def layout(
    lights: int, visibility: bool, static: bool, radiosity: bool, owner: bool, precise: bool = False
) -> Layout:
    """The vertex table's layout for the entries asked for."""
    offsets = []
    position = 0
    for name, wanted, size in (
        ("vis", visibility, (lights + 3) // 4),
        ("static_front", static, 1),
        ("static_back", static, 1),
        ("radiosity", radiosity, 1),
        ("owner", owner, 1),
        ("pos_hi", precise, 1),
        ("pos_lo", precise, 1),
        ("nrm_hi", precise, 1),
        ("nrm_lo", precise, 1),
    ):
        if wanted:
            offsets.append((name, position))
            position += max(size, 1)
    return Layout(tuple(offsets), max(position, 1))


def vertex_table(count: int, table_layout: Layout, entries: dict[str, np.ndarray]) -> np.ndarray:
    """(count * stride, 4) float32: ``entries`` name -> (count, C) float64 values, C <= 4 per
    texel (``vis`` may span several texels)."""
    table = np.zeros((count, table_layout.stride, 4), dtype=np.float32)
    offsets = dict(table_layout.offsets)
    for name, values in entries.items():
        data = np.asarray(values, dtype=np.float64).reshape(count, -1)
        texels = (data.shape[1] + 3) // 4
        padded = np.zeros((count, texels * 4))
        padded[:, : data.shape[1]] = data
        table[:, offsets[name] : offsets[name] + texels, :] = padded.reshape(count, texels, 4)
    return table.reshape(-1, 4)


def hi_lo(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(hi, lo) float32 with hi + lo = ``values`` (float64) to about 2^-48 relative."""
    hi = np.asarray(values, dtype=np.float64).astype(np.float32)
    lo = (np.asarray(values, dtype=np.float64) - hi.astype(np.float64)).astype(np.float32)
    return hi, lo


def face_table(world: WorldGeometry, order: np.ndarray, env_layers: dict[int, int]) -> np.ndarray:
    """(2 F, 4) float32 per drawn face (``order``: world face of each drawn face)."""
    faces = world.faces[order]
    n_face, _ = face_normals(world.p_world, faces)
    layer = np.full(order.shape[0], -1.0)
    shapes = world.face_shape[order]
    for shape, first in env_layers.items():
        layer[shapes == shape] = first
    table = np.zeros((order.shape[0], 2, 4))
    table[:, 0, :3] = n_face
    table[:, 0, 3] = layer
    table[:, 1, :3] = faces
    table[:, 1, 3] = order
    return table.astype(np.float32).reshape(-1, 4)


def lightmap_table(texels: np.ndarray, order: np.ndarray) -> np.ndarray:
    """(F R R, 4) float32 light-map texels of the drawn faces; texels (F, R, R, 3) float32."""
    drawn = np.asarray(texels)[order]
    table = np.zeros((*drawn.shape[:3], 4), dtype=np.float32)
    table[..., :3] = drawn
    return table.reshape(-1, 4)
