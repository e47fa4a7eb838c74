"""Imported shapes: meshes from Mitsuba's loaded buffers, analytic shapes kept analytic, and the
area emitters attached to shapes.

* Meshes (``obj``, ``ply``, ``serialized``, ``cube`` and any other ``Mesh``): the world-space
  float32 buffers exactly as loaded (``vertex_positions_buffer``, ``faces_buffer``,
  ``vertex_normals_buffer`` when the mesh has normals), written as a PLY file beside the TOML
  (``reference.xmlimport.meshfiles``). Without normals Mitsuba shades with face normals; the
  file then carries them per corner. Exact.
* ``sphere``, ``rectangle``, ``disk``, ``cylinder``: the same canonical shape with Mitsuba's
  ``to_world`` (the scene model's canonical forms are Mitsuba's). Exact.
  A sphere whose ``to_world`` mirrors (e.g. ``radius="-1"``, an invalid value Mitsuba accepts:
  its normals then point inward, so a one-sided BSDF is black from outside) is imported as the
  sphere of radius |r| and recorded as approximated, with the radius-|r| sphere as its stand-in.
* An ``area`` emitter on a planar parallelogram (a ``rectangle``, or a mesh of two triangles
  forming one) becomes the local area light of the same corners and emitting side, exact; the
  shape's BSDF is dropped there (the local area light is black): approximated unless the BSDF is
  black, its stand-in a black BSDF. The project's area lights are rectangles (drawn with N x N
  point lights): an area emitter on any other shape (a sphere, another mesh) raises
  :class:`~reference.xmlimport.loader.Unsupported`, as does any other unsupported shape.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from reference.mapping import MappingRecorder
from reference.xmlimport.loader import Unsupported, class_name, matrix_of, param, vector_of
from reference.xmlimport.meshfiles import MeshBuffers, face_normal_mesh
from reference.xmlimport.standins import StandIn

__all__ = ["ANALYTIC", "area_light_entry", "mesh_buffers", "shape_entry"]

#: Mitsuba class -> the scene model's analytic kind.
ANALYTIC = {"Sphere": "sphere", "Rectangle": "rectangle", "Disk": "disk", "Cylinder": "cylinder"}


def _matrix_ops(matrix: np.ndarray) -> list[dict[str, Any]]:
    return [{"matrix": [[float(c) for c in row] for row in matrix]}]


def mesh_buffers(shape: Any) -> MeshBuffers:
    """The loaded world-space buffers of a Mitsuba mesh (float32 / uint32)."""
    positions = np.array(shape.vertex_positions_buffer(), dtype=np.float32).reshape(-1, 3)
    faces = np.array(shape.faces_buffer(), dtype=np.uint32).reshape(-1, 3)
    normals = None
    if shape.has_vertex_normals():
        normals = np.array(shape.vertex_normals_buffer(), dtype=np.float32).reshape(-1, 3)
    return MeshBuffers(positions, faces, normals)


def shape_entry(
    mi: Any, shape: Any, index: int, material: str, mesh_file: str, item: str, record: MappingRecorder
) -> tuple[dict[str, Any], MeshBuffers | None, StandIn | None]:
    """``(shape table, mesh to write or None, stand-in or None)`` of loaded shape ``index``,
    recorded as ``item``; raises :class:`Unsupported` for a shape without a local counterpart."""
    plugin = class_name(shape)
    name = shape.id() or f"{plugin.lower()}_{index}"
    entry: dict[str, Any] = {"name": name, "material": material}
    if shape.is_mesh():
        mesh = mesh_buffers(shape)
        if mesh.faces.shape[0] == 0:
            raise Unsupported("the mesh has no faces")
        if not np.isfinite(mesh.positions).all():
            raise Unsupported("the mesh has non-finite vertex positions")
        normals = "vertex normals as loaded"
        if mesh.normals is None:
            mesh = face_normal_mesh(mesh)
            normals = "no vertex normals: face normals (Mitsuba's shading), written per corner"
        entry.update(type="mesh", file=mesh_file)
        record.add(
            item,
            "exact",
            f"mesh, {mesh.faces.shape[0]} triangles, Mitsuba's world-space "
            f"float32 buffers as loaded, {normals}; written to {mesh_file}",
        )
        return entry, mesh, None
    if plugin not in ANALYTIC:
        raise Unsupported(
            f"a {plugin} shape",
            f"no local counterpart; expected a mesh or one of {', '.join(ANALYTIC)} (Mitsuba classes)",
        )
    to_world = matrix_of(param(mi, shape, "to_world"))
    if not np.isfinite(to_world).all():
        raise Unsupported("its to_world transform is not finite")
    standin = None
    note = f"analytic {ANALYTIC[plugin]}, Mitsuba's canonical form under its to_world"
    status = "exact"
    if plugin == "Sphere":
        # Mitsuba keeps a sphere's centre and one radius (its bounding box shows them) and
        # ignores the rest of to_world (a non-uniform scale, a rotation): import that sphere.
        box = shape.bbox()
        centre = np.array(box.center(), dtype=np.float64).reshape(-1)[:3]
        radius = 0.5 * float(np.array(box.extents(), dtype=np.float64).reshape(-1)[0])
        linear = to_world[:3, :3]
        similar = np.allclose(linear.T @ linear, np.eye(3) * radius * radius, rtol=1e-5, atol=1e-12 * radius)
        if not similar:
            note += f" (its non-uniform to_world is ignored by Mitsuba: the sphere of radius {radius:g})"
        mirrored = np.linalg.det(linear) < 0
        to_world = np.eye(4)
        to_world[:3, :3] *= radius
        to_world[:3, 3] = centre
        if mirrored:
            status = "approximated"
            note = (
                f"invalid sphere (a negative radius or a mirroring to_world; expected a radius > 0): "
                "Mitsuba renders it with inward normals, so a one-sided BSDF is black from outside; "
                f"imported as the sphere of radius {radius:g} at {np.round(centre, 6).tolist()} with "
                "outward normals"
            )
            standin = StandIn(
                item, "shape", index, {"type": "sphere", "to_world": mi.ScalarTransform4f(to_world.tolist())}
            )
    entry.update(type=ANALYTIC[plugin], transform=_matrix_ops(to_world))
    if plugin == "Sphere":
        entry.update(center=[0.0, 0.0, 0.0], radius=1.0)
    if plugin == "Cylinder":
        entry.update(p0=[0.0, 0.0, 0.0], p1=[0.0, 0.0, 1.0], radius=1.0)
    record.add(item, status, note)
    return entry, None, standin


def _parallelogram(mesh: MeshBuffers) -> np.ndarray | None:
    """world_from_object (4, 4) mapping [-1, 1]^2 onto a two-triangle planar parallelogram mesh,
    with cross(M x, M y) along its face normal; None when the mesh is not one."""
    if mesh.faces.shape[0] != 2:
        return None
    p = mesh.positions.astype(np.float64)
    corners = np.unique(p[mesh.faces.reshape(-1)], axis=0)
    if corners.shape[0] != 4:
        return None
    centre = corners.mean(axis=0)
    a, b, c = (p[i] for i in mesh.faces[0])
    size = float(np.max(np.linalg.norm(corners - centre, axis=1)))
    for first, second, third in ((a, b, c), (b, c, a), (c, a, b)):
        # The corner whose opposite edge is the diagonal (the edge's midpoint is the centre).
        if np.linalg.norm(0.5 * (second + third) - centre) <= 1e-6 * size:
            x, y = 0.5 * (second - first), 0.5 * (third - first)
            normal = np.cross(x, y)
            area = 4.0 * float(np.linalg.norm(normal))
            tri = [
                0.5 * float(np.linalg.norm(np.cross(p[f[1]] - p[f[0]], p[f[2]] - p[f[0]])))
                for f in mesh.faces
            ]
            n2 = np.cross(
                p[mesh.faces[1][1]] - p[mesh.faces[1][0]], p[mesh.faces[1][2]] - p[mesh.faces[1][0]]
            )
            if abs(sum(tri) - area) > 1e-5 * area or float(np.dot(n2, normal)) <= 0:
                return None
            matrix = np.eye(4)
            matrix[:3, 0], matrix[:3, 1] = x, y
            matrix[:3, 2] = normal / np.linalg.norm(normal)
            matrix[:3, 3] = centre
            return matrix
    return None


def _describe(mi: Any, shape: Any) -> str:
    plugin = class_name(shape)
    box = shape.bbox()
    centre = np.array(box.center(), dtype=np.float64).reshape(-1)[:3]
    extent = np.array(box.extents(), dtype=np.float64).reshape(-1)[:3]
    if plugin == "Sphere":
        return f"a sphere of radius {0.5 * float(extent[0]):.4g} at {np.round(centre, 4).tolist()}"
    return f"a {plugin} around {np.round(centre, 4).tolist()} (extent {np.round(extent, 4).tolist()})"


def area_light_entry(
    mi: Any, shape: Any, index: int, item: str, record: MappingRecorder
) -> tuple[dict[str, Any], StandIn | None]:
    """``(the [[lights]] entry, stand-in or None)`` of the area emitter on loaded shape
    ``index``, recorded as ``item``; raises :class:`Unsupported` where the project has no such
    area light (anything but a parallelogram, or a textured radiance)."""
    emitter = shape.emitter()
    plugin = class_name(shape)
    radiance = param(mi, emitter, "radiance.value")
    if radiance is None:
        raise Unsupported(f"an area emitter with a textured radiance on {_describe(mi, shape)}")
    radiance = vector_of(radiance)
    matrix = None
    if plugin == "Rectangle":
        matrix = matrix_of(param(mi, shape, "to_world"))
        if np.linalg.det(matrix[:3, :3]) < 0:
            # Mitsuba's rectangle normal is M^-T z = cross(M x, M y) / det(M): keep its side.
            matrix[:3, 1] = -matrix[:3, 1]
    elif shape.is_mesh():
        matrix = _parallelogram(mesh_buffers(shape))
    if matrix is None:
        raise Unsupported(
            f"an area emitter of radiance {np.round(radiance, 4).tolist()} on {_describe(mi, shape)}",
            "the project's area lights are rectangles (N x N point lights); expected a rectangle or "
            "a planar parallelogram mesh",
        )
    note = (
        f"area light of radiance {radiance.tolist()} on the shape's parallelogram (same "
        "corners, same emitting side, front only); the shape is drawn as the local area light"
    )
    reflectance = param(mi, shape.bsdf(), "reflectance.value")
    standin = None
    if (
        class_name(shape.bsdf()) == "SmoothDiffuse"
        and reflectance is not None
        and not np.any(vector_of(reflectance))
    ):
        record.add(item, "exact", note + " (black BSDF, as the local area light)")
    else:
        record.add(
            item,
            "approximated",
            note + f"; its BSDF ({class_name(shape.bsdf())} "
            f"{shape.bsdf().id()!r}) is dropped: the local area light is black, so the light "
            "the luminaire itself reflects is missing (the gi rung only: nothing lights it "
            "directly)",
        )
        black = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0, 0.0, 0.0]}}
        standin = StandIn(item, "bsdf", replacement=black, shapes=(index,))
    light = {"type": "area", "radiance": [float(c) for c in radiance], "transform": _matrix_ops(matrix)}
    return light, standin
