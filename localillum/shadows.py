"""Raster shadows: shadow maps and the lecture's vertex-visibility shadows (per-light visibility).

The local model lights every point by every light. Shadows turn that into ``visibility`` in
[0, 1] per (point, light), which ``illumination.illuminate`` multiplies into *both* the diffuse and
the specular term of that light ("no highlights in areas which are in shadow").

* ``"map"``: per light a shadow map rendered by our own rasterizer and looked up with a slope-
  scaled bias and k x k percentage-closer filtering (``localillum.shadow_maps``, which says how).
* ``"vertex"`` (the lecture's optimisation 8): visibility decided per vertex by an exact ray cast
  between the vertex and the light against the world triangles, then interpolated with the
  barycentrics of the shaded point (Gouraud shading therefore interpolates lit colours; Phong
  shading the visibility).

Casters are the world faces that do not emit (an area light's own rectangle never shadows its
samples). Everything is deterministic (no random numbers, fixed evaluation order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry, face_normals
from .frozen import lock_arrays
from .parallel import take_rows
from .raycast import caster_faces, ray_visibility
from .scene import LIGHTING_MODES, Light
from .settings import RenderSettings
from .shadow_lookup import map_visibility
from .shadow_maps import ShadowMap, build_shadow_map

__all__ = [
    "ShadowMap",
    "Shadowing",
    "build_shadow_map",
    "build_shadowing",
    "caster_faces",
    "lights_reach",
    "map_visibility",
    "ray_visibility",
]


@dataclass(frozen=True, eq=False)
class Shadowing:
    """Per-light visibility for the shading stage (L lights, the expanded lights in order).

    mode: "map" or "vertex". maps: L :class:`ShadowMap` (map mode, else empty).
    vertex_visible: (V, L) float64 in {0, 1} per world vertex (vertex mode; 1 for vertices of
    faces that were not seen, which are never shaded), else None.
    bias_constant, bias_slope, kernel: the lookup parameters (map mode).
    face_normal: (F, 3) float64 unit geometric normal of every world face (map mode: the
    receiver planes, ``database.face_normals`` once per face instead of once per point), else None.
    """

    mode: str
    world: WorldGeometry
    maps: tuple[ShadowMap, ...]
    vertex_visible: np.ndarray | None
    bias_constant: float
    bias_slope: float
    kernel: int
    face_normal: np.ndarray | None = None

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    def visibility(self, p_world: np.ndarray, face: np.ndarray) -> np.ndarray:
        """(N, L) float64 visibility in [0, 1] of each light at points p_world (N, 3) lying on
        world faces ``face`` (N,) int."""
        if self.mode == "vertex":
            assert self.vertex_visible is not None
            corners = self.world.faces[face]
            bary = _barycentrics(self.world.p_world[corners], p_world)
            interpolated: np.ndarray = np.einsum("pk,pkl->pl", bary, self.vertex_visible[corners])
            return interpolated
        assert self.face_normal is not None
        n_face = take_rows(self.face_normal, face)
        out = np.empty((p_world.shape[0], len(self.maps)))
        for index, shadow_map in enumerate(self.maps):
            out[:, index] = map_visibility(
                shadow_map,
                p_world,
                n_face,
                bias_constant=self.bias_constant,
                bias_slope=self.bias_slope,
                kernel=self.kernel,
            )
        return out


def _barycentrics(tri: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(N, 3) barycentrics of points p (N, 3) projected into triangles tri (N, 3, 3), clipped to
    [0, 1] and renormalised (a degenerate triangle gives its first vertex)."""
    e1, e2, s = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], p - tri[:, 0]
    d11, d12, d22 = (np.einsum("ij,ij->i", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    s1, s2 = np.einsum("ij,ij->i", s, e1), np.einsum("ij,ij->i", s, e2)
    det = d11 * d22 - d12 * d12
    ok = det > 1e-300 * np.maximum(d11 * d22, 1e-300)
    safe = np.where(ok, det, 1.0)
    v = np.where(ok, (d22 * s1 - d12 * s2) / safe, 0.0)
    w = np.where(ok, (d11 * s2 - d12 * s1) / safe, 0.0)
    bary: np.ndarray = np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, 1.0)
    normalised: np.ndarray = bary / bary.sum(axis=1, keepdims=True)
    return normalised


def build_shadowing(
    world: WorldGeometry, lights: tuple[Light, ...], settings: RenderSettings, visible_faces: np.ndarray
) -> Shadowing | None:
    """The shadows of ``settings.shadows`` for the expanded lights, or None for "none".

    visible_faces: (K,) int ids of the world faces seen by the camera (fits directional maps and
    limits the vertex ray casts to the vertices that will be shaded).
    """
    if settings.shadows == "none":
        return None
    faces = np.asarray(visible_faces, dtype=np.int64)
    used = np.zeros(world.p_world.shape[0], dtype=bool)
    used[world.faces[faces]] = True
    vertices = np.flatnonzero(used)  # np.unique of the corners, without the sort
    if settings.shadows == "vertex":
        table = np.ones((world.p_world.shape[0], len(lights)))
        for index, light in enumerate(lights):
            table[vertices, index] = ray_visibility(
                world, light, world.p_world[vertices], skip_vertex=vertices
            )
        return Shadowing("vertex", world, (), table, 0.0, 0.0, 1)
    receivers = world.p_world[vertices] if vertices.size else None
    margin = settings.shadow_pcf // 2 + 2
    maps = tuple(
        build_shadow_map(
            world,
            light,
            settings.shadow_map_resolution,
            receivers_world=receivers,
            receiver_faces=faces,
            margin_texels=margin,
            threads=settings.threads,
        )
        for light in lights
    )
    return Shadowing(
        "map",
        world,
        maps,
        None,
        settings.shadow_bias_constant,
        settings.shadow_bias_slope,
        settings.shadow_pcf,
        face_normals(world.p_world, world.faces)[0],
    )


def lights_reach(world: WorldGeometry, faces: np.ndarray, diffuse: bool = True) -> bool:
    """Whether light from the lights can reach the image through the world faces ``faces`` (K,)
    int: some of them has a material lit by the lights (lighting "full") with k_s != 0, or
    k_d != 0 when ``diffuse`` (False where radiosity replaces the diffuse term; its world then
    also has k_d = 0). If not, every light term is k * (sum of finite non-negative terms) with
    k = +0, exactly 0 whatever the visibility: a shadow pass could not change one pixel.
    """
    if faces.size == 0:
        return False
    table = world.materials
    materials = np.flatnonzero(np.bincount(world.face_material[faces], minlength=len(table.names)))
    lit = table.lighting_codes()[materials] == LIGHTING_MODES.index("full")
    reflects = np.any(table.k_s[materials] != 0.0, axis=1)
    if diffuse:
        reflects |= np.any(table.k_d[materials] != 0.0, axis=1)
    return bool(np.any(lit & reflects))
