"""World-space triangle buffers of imported meshes written as binary PLY files.

The buffers are Mitsuba's float32 arrays as loaded (world frame, scene units); they are written as
float32, so the rasterizer reads back exactly the numbers Mitsuba renders. A mesh without vertex
normals is shaded by Mitsuba with its face normals: it is written unwelded (three vertices per
face), each vertex carrying its face's normal, so that the local side shades it the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["MeshBuffers", "face_normal_mesh", "write_ply"]


@dataclass(frozen=True, eq=False)
class MeshBuffers:
    """positions: (V, 3) float32 world frame; faces: (F, 3) uint32; normals: (V, 3) float32 or None."""

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None


def face_normal_mesh(mesh: MeshBuffers) -> MeshBuffers:
    """The same triangles unwelded, each corner carrying its face's unit normal (float32).

    Degenerate faces (zero area) get the normal (0, 0, 1): they cover no pixel on either side."""
    corners = mesh.positions[mesh.faces.astype(np.int64)]  # (F, 3, 3)
    p = corners.astype(np.float64)
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(cross, axis=1, keepdims=True)
    unit = np.where(length > 0, cross / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])
    count = mesh.faces.shape[0]
    return MeshBuffers(
        corners.reshape(-1, 3).astype(np.float32),
        np.arange(3 * count, dtype=np.uint32).reshape(-1, 3),
        np.repeat(unit, 3, axis=0).astype(np.float32),
    )


def write_ply(path: Path, mesh: MeshBuffers) -> None:
    """Binary little-endian PLY: float x, y, z [, nx, ny, nz]; uchar/uint vertex_indices."""
    has_normals = mesh.normals is not None
    header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment written by localillum import",
        f"element vertex {mesh.positions.shape[0]}",
        "property float x",
        "property float y",
        "property float z",
    ]
    if has_normals:
        header += ["property float nx", "property float ny", "property float nz"]
    header += [f"element face {mesh.faces.shape[0]}", "property list uchar uint vertex_indices", "end_header"]
    columns = [mesh.positions.astype("<f4")]
    if mesh.normals is not None:
        columns.append(mesh.normals.astype("<f4"))
    vertices = np.ascontiguousarray(np.concatenate(columns, axis=1))
    face_dtype = np.dtype([("n", "u1"), ("v", "<u4", (3,))])
    faces = np.empty(mesh.faces.shape[0], dtype=face_dtype)
    faces["n"] = 3
    faces["v"] = mesh.faces.astype("<u4")
    path.write_bytes(("\n".join(header) + "\n").encode("ascii") + vertices.tobytes() + faces.tobytes())
