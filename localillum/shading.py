"""Shading (stage 6.3): flat, Gouraud and Phong shading over the rasterizer's fragments.

* flat: one colour per triangle, lit once with the face's geometric normal at its centroid
  (``flat_at = "centroid"``), or with the vertex normal at its first/last vertex (OpenGL's
  provoking vertex is the last one).
* gouraud: the illumination model is evaluated at the vertices (vertex normals), the colours are
  interpolated with the fragment barycentrics (perspective-correct like OpenGL, or screen-linear
  like a scan-line shader).
* phong: the vertex normals are interpolated and renormalised, the model is evaluated per pixel.

Faces of two-sided materials seen from behind are lit with the flipped normal (OpenGL's two-sided
lighting); one-sided faces seen from behind (only visible with culling off) keep their normal.
All shaders return the radiance of covered pixels only; empty pixels are filled by ``render``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry, face_normals
from .illumination import illuminate
from .parallel import for_chunks
from .rasterizer import Fragments
from .scene import Light
from .settings import RenderSettings
from .shadows import Shadowing

__all__ = ["ShadingContext", "Shaded", "SHADING", "shade"]


@dataclass(frozen=True)
class ShadingContext:
    """What every shader needs besides the fragments.

    world: the world geometry that was rasterized. lights: expanded lights (no ambient, no area).
    ambient: (3,) float64 I_a. eye_world: (3,) float64 camera position. to_camera: (3,) float64
    unit vector from the scene towards the camera (the non-local viewer's constant v).
    front_facing: (F,) bool per world face. settings: the render settings.
    world_from_raster: (3, 3) float64 map of a raster position (x, y, 1) [pixels] to the world
        direction of its camera ray, scaled so that its component along the view axis is 1: the
        surface point of a pixel is eye + depth * direction (exact for perspective-correct
        interpolation, cheaper than interpolating positions).
    width: image width in pixels (to turn flat pixel indices into raster positions).
    shadowing: per-light visibility (``settings.shadows``), or None: no shadows.
    """

    world: WorldGeometry
    lights: tuple[Light, ...]
    ambient: np.ndarray
    eye_world: np.ndarray
    to_camera: np.ndarray
    front_facing: np.ndarray
    settings: RenderSettings
    world_from_raster: np.ndarray
    width: int
    shadowing: Shadowing | None = None


@dataclass(frozen=True)
class Shaded:
    """Radiance of the covered pixels.

    pixel: (P,) int64 flat indices (row-major) of covered pixels; L: (P, 3) float64 radiance
    [W m^-2 sr^-1]; n_world: (P, 3) float64 unit shading normals (after the two-sided flip) for
    the normal AOV, or None when ``settings.aovs`` is off (Phong shading always has them).
    """

    pixel: np.ndarray
    L: np.ndarray
    n_world: np.ndarray | None


def _normalize(vectors: np.ndarray) -> np.ndarray:
    length = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
    ok = length > 1e-300
    out = vectors / np.where(ok, length, 1.0)[:, None]
    out[~ok] = 0.0
    return out


def _view_vectors(p_world: np.ndarray, context: ShadingContext) -> tuple[np.ndarray | None, np.ndarray | None]:
    """v for each point (local viewer) or the one constant v (non-local viewer)."""
    if context.settings.local_viewer:
        return _normalize(context.eye_world - p_world), None
    return None, context.to_camera


def _flip(faces: np.ndarray, context: ShadingContext) -> np.ndarray:
    if not context.world.materials.two_sided.any():
        return np.zeros(faces.shape, dtype=bool)
    mats = context.world.face_material[faces]
    return context.world.materials.two_sided[mats] & ~context.front_facing[faces]


def _light(p, n, face, context, flip):
    v, v_constant = _view_vectors(p, context)
    mats = context.world.face_material[face]
    shadowing = context.shadowing
    visibility = None if shadowing is None else shadowing.visibility(p, face)
    return illuminate(p, n, v, mats, context.world.materials, context.lights, context.ambient,
                      two_sided_flip=flip, v_constant=v_constant, check_finite=False,
                      visibility=visibility)


def _covered(fragments: Fragments) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return fragments.pixel, fragments.face, fragments.bary


def _interpolate(values: np.ndarray, corners: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Sum_k bary[:, k] * values[corners[:, k]] for (P, 3) corners and (P, 3) bary."""
    return np.einsum("pk,pkc->pc", bary, np.take(values, corners, axis=0))


def _unique(ids: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(ids, return_inverse=True) for ids in range(size), in O(len(ids) + size), no sort."""
    used = np.zeros(size, dtype=bool)
    used[ids] = True
    unique = np.flatnonzero(used)
    remap = np.empty(size, dtype=np.int64)
    remap[unique] = np.arange(unique.size)
    return unique, remap[ids]


def _surface_points(pixel: np.ndarray, depth: np.ndarray, context: ShadingContext) -> np.ndarray:
    """(P, 3) world points seen at pixel centres ``pixel`` (flat indices) at view depth ``depth``."""
    x = (pixel % context.width) + 0.5
    y = (pixel // context.width) + 0.5
    m = context.world_from_raster
    p = np.empty((pixel.size, 3))
    for c in range(3):
        p[:, c] = context.eye_world[c] + depth * (m[c, 0] * x + m[c, 1] * y + m[c, 2])
    return p


def _pixel_normals(corners, bary, face, context) -> np.ndarray:
    """Interpolated, renormalised vertex normals; the face normal where they cancel."""
    world = context.world
    n = _normalize(_interpolate(world.n_world, corners, bary))
    degenerate = ~np.any(n, axis=1)
    if np.any(degenerate):
        n_face, _ = face_normals(world.p_world, world.faces[face[degenerate]])
        n[degenerate] = n_face
    return n


def _outputs(count: int) -> tuple[np.ndarray, np.ndarray]:
    return np.empty((count, 3)), np.empty((count, 3))


def shade_flat(fragments: Fragments, context: ShadingContext) -> Shaded:
    pixel, face, bary = _covered(fragments)
    world = context.world
    unique_faces, inverse = _unique(face, world.faces.shape[0])
    corners = world.faces[unique_faces]
    where = context.settings.flat_at
    if where == "centroid":
        p = world.p_world[corners].mean(axis=1)
        n, _ = face_normals(world.p_world, corners)
    else:
        vertex = corners[:, 0 if where == "first" else 2]
        p, n = world.p_world[vertex], world.n_world[vertex]
    flip = _flip(unique_faces, context)
    colour = _light(p, n, unique_faces, context, flip)
    n_face = np.where(flip[:, None], -n, n)
    aovs = context.settings.aovs
    return Shaded(pixel, colour[inverse], n_face[inverse] if aovs else None)


def shade_gouraud(fragments: Fragments, context: ShadingContext) -> Shaded:
    pixel, face, bary = _covered(fragments)
    world = context.world
    unique_faces, inverse = _unique(face, world.faces.shape[0])
    corners = world.faces[unique_faces]  # (Fu, 3)
    # Light each vertex once; corners of back-facing two-sided faces again with flipped normals.
    vertices, vertex_inverse = _unique(corners.reshape(-1), world.p_world.shape[0])
    vertex_inverse = vertex_inverse.reshape(corners.shape)
    owner = np.zeros(vertices.shape[0], dtype=np.int64)
    owner[vertex_inverse.ravel()] = np.repeat(unique_faces, 3)
    vertex_colour = _light(world.p_world[vertices], world.n_world[vertices], owner, context,
                           np.zeros(vertices.shape[0], dtype=bool))
    corner_colour = vertex_colour[vertex_inverse]  # (Fu, 3, 3)
    flip = _flip(unique_faces, context)
    if np.any(flip):
        flipped_corners = corners[flip].reshape(-1)
        flipped_faces = np.repeat(unique_faces[flip], 3)
        corner_colour[flip] = _light(world.p_world[flipped_corners], world.n_world[flipped_corners],
                                     flipped_faces, context,
                                     np.ones(flipped_corners.size, dtype=bool)).reshape(-1, 3, 3)
    L, n_out = _outputs(pixel.size)
    aovs = context.settings.aovs

    def work(part: slice) -> None:
        b = bary[part]
        L[part] = np.einsum("pk,pkc->pc", b, corner_colour[inverse[part]])
        if aovs:
            n = _pixel_normals(world.faces[face[part]], b, face[part], context)
            n_out[part] = np.where(flip[inverse[part]][:, None], -n, n)

    for_chunks(pixel.size, work, context.settings.threads)
    return Shaded(pixel, L, n_out if aovs else None)


def shade_phong(fragments: Fragments, context: ShadingContext) -> Shaded:
    pixel, face, bary = _covered(fragments)
    world = context.world
    L, n_out = _outputs(pixel.size)

    perspective = context.settings.interpolation == "perspective"

    def work(part: slice) -> None:
        f, b = face[part], bary[part]
        corners = world.faces[f]
        if perspective:
            p = _surface_points(pixel[part], fragments.depth[part], context)
        else:  # the scan-line artefact interpolates positions screen-linearly too
            p = _interpolate(world.p_world, corners, b)
        n = _pixel_normals(corners, b, f, context)
        flip = _flip(f, context)
        L[part] = _light(p, n, f, context, flip)
        n_out[part] = np.where(flip[:, None], -n, n)

    for_chunks(pixel.size, work, context.settings.threads)
    return Shaded(pixel, L, n_out)


SHADING = {"flat": shade_flat, "gouraud": shade_gouraud, "phong": shade_phong}


def shade(fragments: Fragments, context: ShadingContext) -> Shaded:
    """Dispatch on ``context.settings.shading``."""
    return SHADING[context.settings.shading](fragments, context)
