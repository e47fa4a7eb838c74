"""Scene shapes as Mitsuba shapes, and the shape ids both sides share.

:func:`shape_entry` translates one :class:`localillum.scene.Shape` for
:func:`reference.translate.scene_dict` (whose module docstring says what maps to what): Mitsuba's
exact ``sphere``, ``rectangle``, ``cube``, ``disk`` and ``cylinder`` with the shape's
``world_from_object``; meshes built from the very world arrays the rasterizer uses
(``localillum.database.build_world`` of that one shape), never re-read by Mitsuba's loaders; and
the fallback meshes where Mitsuba's exact shape cannot carry the transform (a sphere or cylinder
under a non-uniform scale or shear, tessellated at :data:`FALLBACK_TESSELLATION`; a box under a
mirroring transform, the exact 12-triangle mesh). Each records its status in the mapping.

:func:`shape_key`, :func:`area_light_key` and :func:`shape_index_from_key` name the Mitsuba shapes
so that a hit's shape id maps back to the rasterizer's surface id (``docs/CONVENTIONS.md``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from localillum.database import build_world
from localillum.meshio import TriangleMesh
from localillum.scene import Scene, Shape
from localillum.settings import RenderSettings
from localillum.tessellation import box as tessellate_box
from localillum.tessellation import tessellate
from reference.mapping import MappingRecorder

__all__ = [
    "FALLBACK_TESSELLATION",
    "area_light_key",
    "float_list",
    "mitsuba_transform",
    "shape_entry",
    "shape_index_from_key",
    "shape_key",
]

#: Tessellation level of the mesh that replaces a sphere/cylinder Mitsuba cannot represent exactly.
FALLBACK_TESSELLATION = 512

# Similarity test tolerance on M^T M = s^2 I (relative).
_SIMILARITY_TOL = 1e-9


def float_list(value: Any) -> list[float]:
    """A vector (array-like, e.g. a (3,) array) as a list of Python floats, as Mitsuba dictionaries take."""
    return [float(c) for c in np.asarray(value, dtype=np.float64)]


def _similarity_scale(matrix: np.ndarray) -> float | None:
    """s if the linear part of ``matrix`` is s times a rotation (or reflection), else None."""
    linear = matrix[:3, :3]
    gram = linear.T @ linear
    s2 = float(np.trace(gram)) / 3.0
    if s2 <= 0 or np.max(np.abs(gram - s2 * np.eye(3))) > _SIMILARITY_TOL * s2:
        return None
    return math.sqrt(s2)


# ------------------------------------------------------------------------------------ shape ids


def shape_key(index: int) -> str:
    """Dictionary key (and Mitsuba id) of scene shape ``index``."""
    return f"{_SHAPE_PREFIX}{index:04d}"


_SHAPE_PREFIX = "shape_"
_AREA_PREFIX = "arealight_"


def area_light_key(k: int) -> str:
    """Dictionary key (and Mitsuba id) of the rectangle of area light ``k`` (0-based among the
    scene's area lights, in scene order)."""
    return f"{_AREA_PREFIX}{k:04d}"


def shape_index_from_key(key: str, shape_count: int) -> int:
    """Surface id of a Mitsuba shape id, as the rasterizer numbers surfaces (docs/CONVENTIONS.md).

    ``shape_NNNN`` (:func:`shape_key`) -> the scene shape index NNNN; ``arealight_KKKK``
    (:func:`area_light_key`) -> ``shape_count + KKKK`` (shape_count = ``len(scene.shapes)``), the id
    ``localillum.database.build_world`` gives area light K's rectangle; anything else -> -1.
    """
    for prefix, base in ((_SHAPE_PREFIX, 0), (_AREA_PREFIX, shape_count)):
        if key.startswith(prefix):
            digits = key[len(prefix) :]
            return base + int(digits) if digits.isdigit() else -1
    return -1


# ------------------------------------------------------------------------------------- shapes


def mitsuba_transform(mi: Any, matrix: np.ndarray) -> Any:
    """A Mitsuba ``ScalarTransform4f`` of a (4, 4) matrix (target-from-source, as given)."""
    return mi.ScalarTransform4f(np.asarray(matrix, dtype=np.float64).tolist())


def _mesh_object(mi: Any, key: str, mesh: TriangleMesh, bsdf: Any) -> object:
    """A Mitsuba mesh holding exactly these world-frame arrays (cast to float32/uint32)."""
    positions = np.ascontiguousarray(mesh.positions, dtype=np.float32)
    faces = np.ascontiguousarray(mesh.faces, dtype=np.uint32)
    normals = mesh.normals
    has_normals = normals is not None and bool(np.all(np.linalg.norm(normals, axis=1) > 0.5))
    props = mi.Properties()
    props["bsdf"] = bsdf
    shape = mi.Mesh(key, positions.shape[0], faces.shape[0], props=props, has_vertex_normals=has_normals)
    params = mi.traverse(shape)
    params["vertex_positions"] = mi.Float(positions.ravel())
    params["faces"] = mi.UInt32(faces.ravel())
    if has_normals:
        params["vertex_normals"] = mi.Float(np.ascontiguousarray(normals, dtype=np.float32).ravel())
    params.update()
    return shape


def _world_mesh(scene: Scene, shape: Shape, settings: RenderSettings) -> TriangleMesh:
    """The rasterizer's world arrays of one shape (``build_world`` of a scene holding only it; no
    lights, since build_world appends the rectangles of area lights to the triangles)."""
    world = build_world(dataclasses.replace(scene, shapes=(shape,), lights=()), settings)
    return TriangleMesh(world.p_world, world.faces, world.n_world)


def _fallback_mesh(scene: Scene, shape: Shape, mesh: TriangleMesh) -> TriangleMesh:
    """World arrays of an object-frame mesh placed like ``shape`` (build_world's transform rules)."""
    matrix = shape.world_from_object
    p = mesh.positions @ matrix[:3, :3].T + matrix[:3, 3]
    n = mesh.normals @ np.linalg.inv(matrix[:3, :3])
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    faces = mesh.faces
    if (np.linalg.det(matrix[:3, :3]) < 0) != shape.flip_normals:
        faces = faces[:, ::-1]
    if shape.flip_normals:
        n = -n
    return TriangleMesh(p, np.ascontiguousarray(faces), n)


def shape_entry(
    mi: Any,
    scene: Scene,
    index: int,
    shape: Shape,
    bsdf: Any,
    settings: RenderSettings,
    record: MappingRecorder,
) -> Any:
    """Shape ``index`` as a Mitsuba dictionary entry or mesh object (``bsdf`` its material),
    recording how it is represented in ``record``."""
    key = shape_key(index)
    item = f"shapes[{index}] ({shape.kind} {shape.name!r})"
    matrix = np.asarray(shape.world_from_object, dtype=np.float64)
    common = {"bsdf": bsdf, "flip_normals": bool(shape.flip_normals), "id": key}
    if shape.kind == "mesh":
        mesh = _world_mesh(scene, shape, settings)
        obj = _mesh_object(mi, key, mesh, bsdf)
        normals = "file normals" if settings.normals == "analytic" else f"{settings.normals} normals"
        record.add(
            item,
            "exact",
            f"mesh from the rasterizer's arrays ({mesh.faces.shape[0]} triangles, {normals}, world frame)",
        )
        return obj
    scale = _similarity_scale(matrix)
    if shape.kind in ("sphere", "cylinder") and scale is None:
        mesh = _fallback_mesh(scene, shape, tessellate(shape, FALLBACK_TESSELLATION))
        record.add(
            item,
            "approximated",
            f"non-uniform scale or shear: Mitsuba's {shape.kind} cannot "
            f"carry it; tessellated at level {FALLBACK_TESSELLATION} "
            f"({mesh.faces.shape[0]} triangles, analytic normals)",
        )
        return _mesh_object(mi, key, mesh, bsdf)
    if shape.kind == "box" and np.linalg.det(matrix[:3, :3]) < 0:
        mesh = _fallback_mesh(scene, shape, tessellate_box(4))
        record.add(
            item, "exact", "box under a mirroring transform: the exact 12-triangle mesh with face normals"
        )
        return _mesh_object(mi, key, mesh, bsdf)
    entry = dict(common, to_world=mitsuba_transform(mi, matrix))
    if shape.kind == "sphere":
        entry.update(type="sphere", center=float_list(shape.center), radius=float(shape.radius))
    elif shape.kind == "cylinder":
        entry.update(
            type="cylinder", p0=float_list(shape.p0), p1=float_list(shape.p1), radius=float(shape.radius)
        )
    elif shape.kind == "box":
        entry.update(type="cube")
    elif shape.kind in ("rectangle", "disk"):
        entry.update(type=shape.kind)
    else:  # pragma: no cover - the scene parser allows no other kinds
        raise ValueError(f"scene_dict: {item}: unknown shape kind {shape.kind!r}")
    mitsuba_name = {"box": "cube"}.get(shape.kind, shape.kind)
    record.add(
        item,
        "exact",
        f"Mitsuba {mitsuba_name} with the same world_from_object"
        + ("; flip_normals" if shape.flip_normals else ""),
    )
    return entry
