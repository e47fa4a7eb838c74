"""Scene database -> world: one world-space triangle soup with vertex normals and material ids.

This is stage 1-2 of the lecture's polygon pipeline ("extract polygons from the database,
transform to WC"). Analytic shapes are tessellated here at ``settings.tessellation``; meshes come
from their files. The result is shared by the rasterizer, the OpenGL peer and the Mitsuba
translation of meshes, so all three see the very same arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frozen import lock_arrays
from .meshio import TriangleMesh, read_mesh
from .polygons import subdivide
from .scene import LIGHTING_MODES, Scene, Shape
from .settings import RenderSettings
from .tessellation import tessellate

__all__ = [
    "MaterialTable",
    "WorldGeometry",
    "build_world",
    "face_normals",
    "material_table",
    "object_mesh",
    "shape_mesh",
    "vertex_normals",
]


@dataclass(frozen=True, eq=False)
class MaterialTable:
    """Materials as arrays, indexed by material id (M materials).

    k_a, k_d, k_s: (M, 3) float64 linear RGB. shininess: (M,) float64. blinn: (M,) bool (N.H
    instead of R.V). physical: (M,) bool (energy-normalised lobe times cos(theta_i)).
    two_sided: (M,) bool. names: tuple of M material names. emission: (M, 3) float64 emitted
    radiance [W m^-2 sr^-1] of the front side (area-light rectangles), or None when nothing emits.
    lighting: (M,) int8 index into ``scene.LIGHTING_MODES`` (0 = "full"), or None: all "full".
    k_m: (M, 3) float64 linear RGB mirror reflectance (0 for materials without ``k_m``), or None
        when no material is a mirror.
    """

    names: tuple[str, ...]
    k_a: np.ndarray
    k_d: np.ndarray
    k_s: np.ndarray
    shininess: np.ndarray
    blinn: np.ndarray
    physical: np.ndarray
    two_sided: np.ndarray
    emission: np.ndarray | None = None
    lighting: np.ndarray | None = None
    k_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        lock_arrays(self)

    def mirror(self) -> np.ndarray:
        """(M,) bool: materials with a non-zero mirror reflectance k_m."""
        if self.k_m is None:
            return np.zeros(len(self.names), dtype=bool)
        mirror: np.ndarray = np.any(self.k_m > 0.0, axis=1)
        return mirror

    def lighting_codes(self) -> np.ndarray:
        """(M,) int8 lighting mode per material (index into ``LIGHTING_MODES``)."""
        if self.lighting is None:
            return np.zeros(len(self.names), dtype=np.int8)
        return self.lighting


@dataclass(frozen=True, eq=False)
class WorldGeometry:
    """All triangles of a scene in the world frame.

    p_world: (V, 3) float64 vertex positions, scene units.
    n_world: (V, 3) float64 unit vertex normals (a zero row where no normal can be defined).
    faces: (F, 3) int64 vertex indices, counter-clockwise seen from the front side.
    face_material: (F,) int32 index into ``materials``. face_shape: (F,) int32 index into
    ``scene.shapes``; the rectangles of area lights come last, with face_shape =
    len(scene.shapes) + (index of the light among the scene's area lights).
    Invariant: every index is in range; all coordinates are finite.
    """

    p_world: np.ndarray
    n_world: np.ndarray
    faces: np.ndarray
    face_material: np.ndarray
    face_shape: np.ndarray
    materials: MaterialTable

    def __post_init__(self) -> None:
        lock_arrays(self)

    @property
    def triangle_count(self) -> int:
        return int(self.faces.shape[0])


def material_table(scene: Scene) -> MaterialTable:
    """The scene's materials as a :class:`MaterialTable` (in the scene's order)."""
    mats = list(scene.materials.values())
    if not mats:
        return MaterialTable((), *(np.zeros((0, 3)),) * 3, np.zeros(0), *(np.zeros(0, bool),) * 3)
    return MaterialTable(
        names=tuple(m.name for m in mats),
        k_a=np.array([m.k_a for m in mats]),
        k_d=np.array([m.k_d for m in mats]),
        k_s=np.array([m.k_s for m in mats]),
        shininess=np.array([m.shininess for m in mats], dtype=np.float64),
        blinn=np.array([m.specular == "blinn" for m in mats]),
        physical=np.array([m.normalization == "physical" for m in mats]),
        two_sided=np.array([m.two_sided for m in mats]),
        lighting=np.array([LIGHTING_MODES.index(m.lighting) for m in mats], dtype=np.int8),
        k_m=(
            np.array([m.k_m if m.k_m is not None else np.zeros(3) for m in mats])
            if any(m.k_m is not None for m in mats)
            else None
        ),
    )


def _with_emitters(materials: MaterialTable, radiance: np.ndarray) -> MaterialTable:
    """Append one black, one-sided, emitting material per row of ``radiance`` (K, 3)."""
    k = radiance.shape[0]
    zeros = np.zeros((k, 3))
    old_emission = (
        materials.emission if materials.emission is not None else np.zeros((len(materials.names), 3))
    )
    return MaterialTable(
        names=materials.names + tuple(f"<area light {i}>" for i in range(k)),
        k_a=np.concatenate([materials.k_a, zeros]),
        k_d=np.concatenate([materials.k_d, zeros]),
        k_s=np.concatenate([materials.k_s, zeros]),
        shininess=np.concatenate([materials.shininess, np.ones(k)]),
        blinn=np.concatenate([materials.blinn, np.zeros(k, bool)]),
        physical=np.concatenate([materials.physical, np.zeros(k, bool)]),
        two_sided=np.concatenate([materials.two_sided, np.zeros(k, bool)]),
        emission=np.concatenate([old_emission, radiance]),
        lighting=np.concatenate([materials.lighting_codes(), np.zeros(k, np.int8)]),
        k_m=None if materials.k_m is None else np.concatenate([materials.k_m, zeros]),
    )


def face_normals(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (F, 3) and face areas (F,) of a mesh; zero normal for degenerate faces."""
    p0, p1, p2 = (positions[faces[:, i]] for i in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    length = np.linalg.norm(cross, axis=1)
    safe = np.where(length > 0, length, 1.0)
    return np.where(length[:, None] > 0, cross / safe[:, None], 0.0), 0.5 * length


def vertex_normals(positions: np.ndarray, faces: np.ndarray, weighting: str) -> np.ndarray:
    """(V, 3) unit vertex normals averaged from the adjacent faces.

    weighting: "average" (each face counts 1), "area" (by face area) or "angle" (by the corner
    angle, Thürmer & Wüthrich). Vertices at the same position are welded first, so seams and the
    corners of a box get one shared (averaged) normal. A vertex whose weighted sum cancels gets a
    zero normal.
    """
    _, weld, inverse = np.unique(positions, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    welded_faces = inverse[faces]
    n_face, area = face_normals(positions, faces)
    if weighting == "average":
        weights = np.repeat((area > 0).astype(np.float64)[:, None], 3, axis=1)
    elif weighting == "area":
        weights = np.repeat(area[:, None], 3, axis=1)
    elif weighting == "angle":
        weights = np.empty(faces.shape)
        for corner in range(3):
            a = positions[faces[:, corner]]
            e1 = positions[faces[:, (corner + 1) % 3]] - a
            e2 = positions[faces[:, (corner + 2) % 3]] - a
            cos = np.einsum("ij,ij->i", e1, e2)
            sin = np.linalg.norm(np.cross(e1, e2), axis=1)
            weights[:, corner] = np.arctan2(sin, cos)
    else:
        raise ValueError(f"vertex_normals: unknown weighting {weighting!r}")
    accumulated = np.zeros((weld.shape[0], 3))
    for corner in range(3):
        np.add.at(accumulated, welded_faces[:, corner], n_face * weights[:, corner : corner + 1])
    return _normalize(accumulated)[inverse]


def _normalize(vectors: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.where(length > 1e-300, vectors / np.where(length > 1e-300, length, 1.0), 0.0)


def object_mesh(shape: Shape, tessellation: int, polygon_cells: int | None = None) -> TriangleMesh:
    """Object-frame mesh of a ``mesh`` shape: its file, or its inline polygons (exact geometry)
    refined into k^2 triangles each (``localillum.polygons.subdivide``), k = ``polygon_cells`` or
    max(1, tessellation // 4) when None."""
    if shape.file is not None:
        return read_mesh(shape.file)
    assert shape.vertices is not None, "a mesh shape has file or arrays"
    assert shape.faces is not None, "a mesh shape has file or arrays"
    cells = max(1, tessellation // 4) if polygon_cells is None else polygon_cells
    return subdivide(TriangleMesh(shape.vertices, shape.faces, shape.normals), cells)


def shape_mesh(shape: Shape, settings: RenderSettings, polygon_cells: int | None = None) -> TriangleMesh:
    """Object-frame mesh of one shape with vertex normals chosen by ``settings.normals``
    (``polygon_cells``: as :func:`object_mesh`)."""
    mesh = (
        object_mesh(shape, settings.tessellation, polygon_cells)
        if shape.kind == "mesh"
        else tessellate(shape, settings.tessellation)
    )
    mode = settings.normals
    if mode == "analytic":
        if mesh.normals is not None:
            return mesh
        # An inline polygon mesh is exact geometry: its exact normal is the face's plane normal.
        mode = "face" if shape.kind == "mesh" and shape.file is None else "angle"
    if mode == "face":
        corners = mesh.faces.reshape(-1)
        positions = mesh.positions[corners]
        faces = np.arange(corners.size, dtype=np.int64).reshape(-1, 3)
        n_face, _ = face_normals(mesh.positions, mesh.faces)
        return TriangleMesh(positions, faces, np.repeat(n_face, 3, axis=0))
    return TriangleMesh(mesh.positions, mesh.faces, vertex_normals(mesh.positions, mesh.faces, mode))


def build_world(scene: Scene, settings: RenderSettings, *, polygon_cells: int | None = None) -> WorldGeometry:
    """Stage "database -> world": tessellate, transform and concatenate every shape.

    polygon_cells: refinement k of inline polygon meshes (default from ``settings.tessellation``,
    :func:`object_mesh`); the radiosity mesh uses 1, the exact polygons (it meshes them itself)."""
    materials = material_table(scene)
    index_of = {name: i for i, name in enumerate(materials.names)}
    positions, normals, faces, face_material, face_shape = [], [], [], [], []
    offset = 0
    for shape_index, shape in enumerate(scene.shapes):
        mesh = shape_mesh(shape, settings, polygon_cells)
        matrix = shape.world_from_object
        p = mesh.positions @ matrix[:3, :3].T + matrix[:3, 3]
        # Normals transform with the inverse transpose; a mirroring transform flips the winding.
        normal_matrix = np.linalg.inv(matrix[:3, :3]).T
        n = mesh.normals @ normal_matrix.T
        if not settings.prenormalised_normals:
            # The lecture's optimisation 4 skips this: unit object normals stay unit under a rigid
            # transform, but not under a (non-uniform) scale.
            n = _normalize(n)
        f = mesh.faces
        if (np.linalg.det(matrix[:3, :3]) < 0) != shape.flip_normals:
            f = f[:, ::-1]
        if shape.flip_normals:
            n = -n
        positions.append(p)
        normals.append(n)
        faces.append(f + offset)
        face_material.append(np.full(f.shape[0], index_of[shape.material], np.int32))
        face_shape.append(np.full(f.shape[0], shape_index, np.int32))
        offset += p.shape[0]
    area_lights = [light for light in scene.lights if light.kind == "area"]
    if area_lights:
        # The lecture's pipeline draws no light sources, but the physical side sees an area light
        # as a surface: draw it as a one-sided black rectangle emitting L_e from its front side.
        from .tessellation import rectangle

        patch = rectangle(4)
        emitting = []
        for k, light in enumerate(area_lights):
            assert light.world_from_object is not None, "an area light is placed"
            assert light.normal is not None, "an area light has a normal"
            matrix = light.world_from_object
            p = patch.positions @ matrix[:3, :3].T + matrix[:3, 3]
            f = patch.faces[:, ::-1] if np.linalg.det(matrix[:3, :3]) < 0 else patch.faces
            positions.append(p)
            normals.append(np.broadcast_to(light.normal, p.shape).copy())
            faces.append(f + offset)
            face_material.append(np.full(f.shape[0], len(materials.names) + k, np.int32))
            face_shape.append(np.full(f.shape[0], len(scene.shapes) + k, np.int32))
            offset += p.shape[0]
            emitting.append(light.intensity)
        materials = _with_emitters(materials, np.array(emitting))
    if not positions:
        empty = np.zeros((0, 3))
        return WorldGeometry(
            empty, empty, np.zeros((0, 3), np.int64), np.zeros(0, np.int32), np.zeros(0, np.int32), materials
        )
    return WorldGeometry(
        np.concatenate(positions),
        np.concatenate(normals),
        np.concatenate(faces).astype(np.int64),
        np.concatenate(face_material),
        np.concatenate(face_shape),
        materials,
    )
