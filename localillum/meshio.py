"""Triangle meshes from OBJ and PLY files (the scene database's mesh records).

Only what a renderer needs is read: vertex positions, optional vertex normals and polygonal faces
(fan-triangulated). Texture coordinates, materials and groups are ignored. Every error names the
file and, where it applies, the line or element and what was expected.
"""

from __future__ import annotations

import functools
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from .frozen import lock_arrays

__all__ = ["MeshError", "TriangleMesh", "check_mesh", "read_mesh", "read_obj", "read_ply"]


#: Largest object-space coordinate of a mesh vertex (see ``localillum.transforms.MAX_SCALE``).
MAX_COORDINATE = 1e15


class MeshError(ValueError):
    """A mesh file is missing, malformed, empty or not a manifold triangle mesh."""


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """Indexed triangle mesh in its object frame.

    positions: (V, 3) float64, object frame, scene units.
    faces: (F, 3) int64 vertex indices, counter-clockwise seen from the front (outward) side.
    normals: (V, 3) float64 unit vertex normals from the file, or None.
    """

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None

    def __post_init__(self) -> None:
        lock_arrays(self)


def read_mesh(path: str | os.PathLike[str]) -> TriangleMesh:
    """Read and check an OBJ or PLY mesh (cached per path and modification time)."""
    path = Path(path)
    if not path.exists():
        raise MeshError(f"{path}: mesh file not found")
    return _read_any(str(path))


@functools.lru_cache(maxsize=32)
def _read_cached(path: str, stamp: int) -> TriangleMesh:
    suffix = Path(path).suffix.lower()
    if suffix == ".obj":
        mesh = read_obj(path)
    elif suffix == ".ply":
        mesh = read_ply(path)
    else:
        raise MeshError(f"{path}: expected an .obj or .ply file")
    check_mesh(mesh, path)
    return mesh


def _read_any(path: str) -> TriangleMesh:
    """:func:`_read_cached` with every parsing failure turned into a :class:`MeshError`."""
    try:
        return _read_cached(path, Path(path).stat().st_mtime_ns)
    except MeshError:
        raise
    except IsADirectoryError:
        raise MeshError(f"{path}: is a directory; expected a mesh file") from None
    except OSError as error:
        raise MeshError(f"{path}: cannot read: {error.strerror or error}") from None
    except (ValueError, IndexError, KeyError, OverflowError, struct.error, UnicodeError) as error:
        raise MeshError(f"{path}: malformed mesh file: {type(error).__name__}: {error}") from None
    except MemoryError:
        raise MeshError(
            f"{path}: malformed mesh file: its header asks for more memory than there is"
        ) from None


def check_mesh(mesh: TriangleMesh, source: str = "<mesh>") -> None:
    """Raise :class:`MeshError` for empty, non-finite, out-of-range or non-manifold meshes.

    Non-manifold here means an edge shared by more than two faces (boundary edges are allowed:
    open meshes such as the teapot are legitimate). Degenerate (zero-area) faces are allowed:
    the rasterizer drops them.
    """
    if mesh.positions.shape[0] == 0 or mesh.faces.shape[0] == 0:
        raise MeshError(
            f"{source}: empty mesh ({mesh.positions.shape[0]} vertices, "
            f"{mesh.faces.shape[0]} faces); expected at least one triangle"
        )
    if not np.all(np.isfinite(mesh.positions)):
        bad = int(np.argwhere(~np.isfinite(mesh.positions))[0, 0])
        raise MeshError(f"{source}: vertex {bad} has a non-finite coordinate")
    if np.abs(mesh.positions).max() > MAX_COORDINATE:
        bad = int(np.argwhere(np.abs(mesh.positions) > MAX_COORDINATE)[0, 0])
        raise MeshError(
            f"{source}: vertex {bad}: expected coordinates within {MAX_COORDINATE:g} "
            "(float32 world coordinates after the transform)"
        )
    if mesh.faces.min() < 0 or mesh.faces.max() >= mesh.positions.shape[0]:
        bad = int(np.argwhere((mesh.faces < 0) | (mesh.faces >= mesh.positions.shape[0]))[0, 0])
        raise MeshError(f"{source}: face {bad} refers to a vertex outside 0..{mesh.positions.shape[0] - 1}")
    edges = np.sort(mesh.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    nondegenerate = edges[:, 0] != edges[:, 1]
    _, counts = np.unique(edges[nondegenerate], axis=0, return_counts=True)
    if counts.size and counts.max() > 2:
        raise MeshError(
            f"{source}: non-manifold mesh: {int(np.sum(counts > 2))} edges are shared "
            "by more than two faces; expected each edge in at most two faces"
        )


def _fan(polygons: list[list[int]]) -> np.ndarray:
    triangles = [(poly[0], poly[i], poly[i + 1]) for poly in polygons for i in range(1, len(poly) - 1)]
    return np.asarray(triangles, dtype=np.int64).reshape(-1, 3)


def read_obj(path: str | os.PathLike[str]) -> TriangleMesh:
    """Read a Wavefront OBJ file (``v``, ``vn``, ``f``; negative indices allowed)."""
    positions: list[list[float]] = []
    normals: list[list[float]] = []
    polygons: list[list[int]] = []
    polygon_normals: list[list[int]] = []
    try:
        lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as error:
        raise MeshError(f"{path}: cannot read: {error}") from None
    for number, line in enumerate(lines, start=1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        tag = parts[0]
        try:
            if tag == "v":
                positions.append([float(x) for x in parts[1:4]])
                if len(positions[-1]) != 3:
                    raise ValueError("expected 3 coordinates")
            elif tag == "vn":
                normals.append([float(x) for x in parts[1:4]])
                if len(normals[-1]) != 3:
                    raise ValueError("expected 3 components")
            elif tag == "f":
                if len(parts) < 4:
                    raise ValueError("expected at least 3 vertices")
                vertex_ids, normal_ids = [], []
                for token in parts[1:]:
                    fields = token.split("/")
                    index = int(fields[0])
                    vertex_ids.append(index - 1 if index > 0 else len(positions) + index)
                    if len(fields) >= 3 and fields[2]:
                        n_index = int(fields[2])
                        normal_ids.append(n_index - 1 if n_index > 0 else len(normals) + n_index)
                polygons.append(vertex_ids)
                polygon_normals.append(normal_ids if len(normal_ids) == len(vertex_ids) else [])
        except ValueError as error:
            raise MeshError(f"{path}: line {number}: cannot parse {line.strip()!r}: {error}") from None
    faces = _fan(polygons)
    positions_array = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    vertex_normals = None
    if normals:
        _finite_normals(np.asarray(normals, dtype=np.float64), path)
    if normals and all(polygon_normals):
        # OBJ normals are indexed per corner; keep them only when each vertex has one normal.
        corner_normals = _fan(polygon_normals)
        normals_array = np.asarray(normals, dtype=np.float64)
        if corner_normals.size and corner_normals.max() < len(normals):
            per_vertex = np.full((positions_array.shape[0], 3), np.nan)
            per_vertex[faces.ravel()] = normals_array[corner_normals.ravel()]
            consistent = np.allclose(per_vertex[faces.ravel()], normals_array[corner_normals.ravel()])
            if consistent and np.all(np.isfinite(per_vertex[np.unique(faces)])):
                vertex_normals = _normalize_rows(np.nan_to_num(per_vertex))
    return TriangleMesh(positions_array, faces, vertex_normals)


_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


def read_ply(path: str | os.PathLike[str]) -> TriangleMesh:
    """Read a PLY file (ascii, binary little or big endian): vertex x, y, z [, nx, ny, nz], faces."""
    try:
        data = Path(path).read_bytes()
    except OSError as error:
        raise MeshError(f"{path}: cannot read: {error}") from None
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshError(f"{path}: not a PLY file (expected 'ply' ... 'end_header')")
    header = data[:end].decode("ascii", errors="replace").splitlines()
    body_start = data.index(b"\n", end) + 1
    fmt = None
    elements: list[tuple[str, int, list[tuple[str | None, ...]]]] = []
    for line in header[1:]:
        parts = line.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format":
            fmt = parts[1]
        elif parts[0] == "element":
            count = int(parts[2])
            if not 0 <= count <= len(data):  # every element takes at least one byte of the body
                raise MeshError(f"{path}: element {parts[1]!r}: count {count} does not fit the file")
            elements.append((parts[1], count, []))
        elif parts[0] == "property":
            if not elements:
                raise MeshError(f"{path}: property before any element in the header")
            if parts[1] == "list":
                elements[-1][2].append(("list", parts[4], _PLY_TYPES.get(parts[2]), _PLY_TYPES.get(parts[3])))
            else:
                elements[-1][2].append(("scalar", parts[2], _PLY_TYPES.get(parts[1])))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshError(f"{path}: unsupported PLY format {fmt!r}")
    for name, _, props in elements:
        for prop in props:
            if None in prop[2:]:
                raise MeshError(f"{path}: element {name!r}: unknown property type in {prop}")
    checked = cast(_PlyElements, elements)  # no None left: every property type is known
    try:
        if fmt == "ascii":
            columns = _read_ply_ascii(data[body_start:], checked)
        else:
            columns = _read_ply_binary(
                data[body_start:], checked, "<" if fmt.endswith("little_endian") else ">"
            )
    except (ValueError, IndexError, struct.error) as error:
        raise MeshError(f"{path}: truncated or malformed PLY body: {error}") from None
    vertex = columns.get("vertex", {})
    if not all(k in vertex for k in "xyz"):
        raise MeshError(f"{path}: expected vertex properties x, y, z")
    positions = np.stack([vertex[k] for k in "xyz"], axis=1).astype(np.float64)
    normals = None
    if all(k in vertex for k in ("nx", "ny", "nz")):
        normals = _finite_normals(np.stack([vertex[k] for k in ("nx", "ny", "nz")], axis=1), path)
    face = columns.get("face", {})
    polygons = face.get("vertex_indices", face.get("vertex_index"))
    if polygons is None:
        raise MeshError(f"{path}: expected a face element with a vertex_indices list")
    if isinstance(polygons, np.ndarray) and polygons.ndim == 2 and polygons.shape[1] == 3:
        faces = polygons.astype(np.int64)
    else:
        faces = _fan([list(map(int, p)) for p in polygons])
    return TriangleMesh(positions, faces, normals)


# PLY header: per element (name, count, properties); a property is ("scalar", name, type) or
# ("list", name, count type, item type), types as NumPy dtype codes without byte order.
_PlyElements = list[tuple[str, int, list[tuple[str, ...]]]]
# Per element, per property: a 1-D array (scalar properties) or a list of index lists.
_PlyColumns = dict[str, dict[str, Any]]


def _read_ply_ascii(body: bytes, elements: _PlyElements) -> _PlyColumns:
    tokens = body.split()
    position = 0
    columns: _PlyColumns = {}
    for name, count, props in elements:
        table: dict[str, list[Any]] = {prop[1]: [] for prop in props}
        for _ in range(count):
            for prop in props:
                if prop[0] == "list":
                    n = int(tokens[position])
                    table[prop[1]].append([int(t) for t in tokens[position + 1 : position + 1 + n]])
                    if len(table[prop[1]][-1]) != n:
                        raise ValueError(f"element {name!r} ends early")
                    position += 1 + n
                else:
                    table[prop[1]].append(float(tokens[position]))
                    position += 1
        columns[name] = {
            k: (np.asarray(v) if props and v and not isinstance(v[0], list) else v) for k, v in table.items()
        }
    return columns


def _read_ply_binary(body: bytes, elements: _PlyElements, order: str) -> _PlyColumns:
    columns: _PlyColumns = {}
    offset = 0
    for name, count, props in elements:
        if all(prop[0] == "scalar" for prop in props):
            dtype = np.dtype([(prop[1], order + prop[2]) for prop in props])
            needed = dtype.itemsize * count
            if offset + needed > len(body):
                raise ValueError(f"element {name!r} needs {needed} bytes, {len(body) - offset} left")
            records = np.frombuffer(body, dtype=dtype, count=count, offset=offset)
            offset += needed
            columns[name] = {prop[1]: records[prop[1]] for prop in props}
            continue
        if len(props) == 1 and props[0][0] == "list":
            _, prop_name, count_type, item_type = props[0]
            count_dtype, item_dtype = np.dtype(order + count_type), np.dtype(order + item_type)
            first = int(np.frombuffer(body, count_dtype, 1, offset)[0]) if count else 0
            stride = count_dtype.itemsize + first * item_dtype.itemsize
            # Fast path: every polygon has the same size (all triangles).
            if count and offset + stride * count <= len(body):
                block = np.frombuffer(body, np.uint8, stride * count, offset).reshape(count, stride)
                sizes = block[:, : count_dtype.itemsize].copy().view(count_dtype).ravel()
                if np.all(sizes == first):
                    items = block[:, count_dtype.itemsize :].copy().view(item_dtype).reshape(count, first)
                    columns[name] = {prop_name: items.astype(np.int64)}
                    offset += stride * count
                    continue
        table: dict[str, list[Any]] = {prop[1]: [] for prop in props}
        for _ in range(count):
            for prop in props:
                if prop[0] == "list":
                    cdt, idt = np.dtype(order + prop[2]), np.dtype(order + prop[3])
                    n = int(np.frombuffer(body, cdt, 1, offset)[0])
                    offset += cdt.itemsize
                    table[prop[1]].append(np.frombuffer(body, idt, n, offset).tolist())
                    offset += n * idt.itemsize
                else:
                    dt = np.dtype(order + prop[2])
                    table[prop[1]].append(float(np.frombuffer(body, dt, 1, offset)[0]))
                    offset += dt.itemsize
        columns[name] = table
    return columns


def _finite_normals(normals: np.ndarray, path: str | os.PathLike[str]) -> np.ndarray:
    """Unit rows of a file's normals; MeshError naming the file for a non-finite one."""
    normals = np.asarray(normals, dtype=np.float64)
    if not np.all(np.isfinite(normals)):
        bad = int(np.argwhere(~np.isfinite(normals))[0, 0])
        raise MeshError(f"{path}: vertex normal {bad} has a non-finite component")
    return _normalize_rows(normals)


def _normalize_rows(vectors: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=1, keepdims=True)
    return np.where(length > 0, vectors / np.where(length > 0, length, 1.0), 0.0)
