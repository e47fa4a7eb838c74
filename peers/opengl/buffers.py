"""Geometry upload: the rasterizer's world arrays as GL vertex and index buffers, batched by material.

The vertices are exactly ``localillum.database.build_world``'s (world frame, scene units): GL
transforms them with the same view and clip matrices as the rasterizer, so both draw the same
triangles.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass

import numpy as np

from localillum.database import WorldGeometry, face_normals
from localillum.settings import RenderSettings

from .context import GL

__all__ = [
    "SOUP_ATTRIBUTES",
    "SOUP_STRIDE",
    "Batches",
    "bind_arrays",
    "material_batches",
    "point_arrays",
    "unbind_arrays",
    "vertex_data",
]


@dataclass(frozen=True)
class Batches:
    """Faces sorted by material; per material a contiguous range of the index buffer.

    order: (F,) int64 world face index of each drawn triangle. ranges: (material, first, count).
    """

    order: np.ndarray
    ranges: tuple[tuple[int, int, int], ...]


def material_batches(world: WorldGeometry) -> Batches:
    """The world's faces sorted by material (stable, so each batch keeps the face order)."""
    order = np.argsort(world.face_material, kind="stable")
    materials = world.face_material[order]
    ranges = []
    for m in np.unique(materials):
        where = np.flatnonzero(materials == m)
        ranges.append((int(m), int(where[0]), int(where.size)))
    return Batches(order, tuple(ranges))


def vertex_data(
    world: WorldGeometry, settings: RenderSettings, batches: Batches, soup: bool
) -> tuple[np.ndarray, np.ndarray, int]:
    """(vertices, indices, stride): interleaved float32 world-frame vertices and uint32 indices.

    vertices: (V, stride) float32 position, normal [scene units, world frame].
    indices: (3 F,) uint32 in batch order, so batch (m, first, count) is indices[3 first:].

    soup: a triangle soup (3 vertices per drawn face, index = 3 * drawn face + corner) whose
    corners also carry the point and normal at which a flat-shaded face is lit
    (``settings.flat_at``; attribute 6 and 7), their barycentric corner (8) and world vertex id (9).
    """
    faces = world.faces[batches.order]
    if not soup:
        vertices = np.concatenate([world.p_world, world.n_world], axis=1)
        return (
            np.ascontiguousarray(vertices, dtype=np.float32),
            np.ascontiguousarray(faces.reshape(-1), dtype=np.uint32),
            6,
        )
    corners = world.p_world[faces]  # (F, 3, 3)
    if settings.flat_at == "centroid":
        lit_p = corners.mean(axis=1)
        lit_n, _ = face_normals(world.p_world, faces)
    else:
        vertex = faces[:, 0 if settings.flat_at == "first" else 2]
        lit_p, lit_n = world.p_world[vertex], world.n_world[vertex]
    count = faces.shape[0]
    vertices = np.empty((count, 3, SOUP_STRIDE))
    vertices[:, :, 0:3] = corners
    vertices[:, :, 3:6] = world.n_world[faces]
    vertices[:, :, 6:9] = lit_p[:, None, :]
    vertices[:, :, 9:12] = lit_n[:, None, :]
    vertices[:, :, 12:15] = np.eye(3)[None, :, :]
    vertices[:, :, 15] = faces
    return (
        np.ascontiguousarray(vertices.reshape(-1, SOUP_STRIDE), dtype=np.float32),
        np.arange(3 * count, dtype=np.uint32),
        SOUP_STRIDE,
    )


#: Floats per soup vertex: position, normal, lit point, lit normal, barycentric corner, vertex id.
SOUP_STRIDE = 16
#: Generic attribute locations of the soup's corner attributes (``glsl`` binds these names).
SOUP_ATTRIBUTES = (("a_lit_p", 6, 3, 24), ("a_lit_n", 7, 3, 36), ("a_bary", 8, 3, 48), ("a_vertex", 9, 1, 60))


def bind_arrays(vertices: np.ndarray, indices: np.ndarray, stride_floats: int) -> list[int]:
    """Upload to new VBO/IBO, point position, normal (and the soup's attributes) at them."""
    buffers = [int(b) for b in GL.glGenBuffers(2)]
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers[0])
    GL.glBufferData(GL.GL_ARRAY_BUFFER, vertices.nbytes, vertices, GL.GL_STATIC_DRAW)
    GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, buffers[1])
    GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, indices.nbytes, indices, GL.GL_STATIC_DRAW)
    point_arrays(buffers, stride_floats)
    return buffers


def point_arrays(buffers: list[int], stride_floats: int) -> None:
    """Make ``buffers`` (VBO, IBO) the current vertex arrays."""
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers[0])
    GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, buffers[1])
    stride = 4 * stride_floats
    GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
    GL.glVertexPointer(3, GL.GL_FLOAT, stride, ctypes.c_void_p(0))
    GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
    GL.glNormalPointer(GL.GL_FLOAT, stride, ctypes.c_void_p(12))
    for _, location, size, offset in SOUP_ATTRIBUTES:
        if stride_floats == SOUP_STRIDE:
            GL.glEnableVertexAttribArray(location)
            GL.glVertexAttribPointer(
                location, size, GL.GL_FLOAT, GL.GL_FALSE, stride, ctypes.c_void_p(offset)
            )
        else:
            GL.glDisableVertexAttribArray(location)


def unbind_arrays(buffers: list[int]) -> None:
    """Disable the vertex arrays and delete ``buffers`` (the names :func:`bind_arrays` returned)."""
    GL.glDisableClientState(GL.GL_VERTEX_ARRAY)
    GL.glDisableClientState(GL.GL_NORMAL_ARRAY)
    for _, location, _, _ in SOUP_ATTRIBUTES:
        GL.glDisableVertexAttribArray(location)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
    GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, 0)
    GL.glDeleteBuffers(len(buffers), buffers)
