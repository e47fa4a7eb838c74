"""Precomputed static lighting (the lecture's optimisation 8) and baked vertex colours (optimisation 1).

"If the light sources are static with respect to geometry ... the diffuse and ambient lighting can
be precomputed and stored as colors at the vertices. Simple shadows can be captured by direct
visibility tests between lights and vertices. ... Specular (view dependent) contributions can be
added in (no highlights in areas which are in shadow)."

:func:`precompute_static_lighting` evaluates k_a I_a + diffuse at every world vertex once (with the
vertex-visibility shadows of ``localillum.shadows`` when ``settings.shadows == "vertex"``), and
``render(scene, settings, static=...)`` then only interpolates these colours and adds the
view-dependent specular term per frame (per vertex for Gouraud, per pixel for Phong, at the
centroid for flat shading), scaled by the same stored visibility. The camera may move between
frames; lights, geometry and materials may not: :meth:`StaticLighting.check` refuses a scene or
settings that would light the vertices differently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry, build_world
from .frozen import lock_arrays
from .hashing import stable_hash
from .illumination import illuminate
from .lights import expand_lights
from .scene import Light, Scene
from .settings import RenderSettings
from .shadows import ray_visibility

__all__ = ["StaticLighting", "precompute_static_lighting", "static_key"]

# Settings that change the vertices, their normals, the lights or the shadows (not the camera).
_STATIC_SETTINGS = (
    "tessellation",
    "normals",
    "area_light_samples",
    "shadows",
    "prenormalised_normals",
    "light_constants",
    "skip_zero_specular",
)


def static_key(scene: Scene, settings: RenderSettings) -> str:
    """Hash of what static lighting depends on: the scene without its camera, and the settings
    of ``_STATIC_SETTINGS``."""
    content = scene.content()
    del content["camera"]
    return stable_hash({"scene": content, "settings": {k: getattr(settings, k) for k in _STATIC_SETTINGS}})


@dataclass(frozen=True, eq=False)
class StaticLighting:
    """View-independent lighting stored at the vertices of ``world`` (V vertices, L lights).

    front: (V, 3) float64 k_a I_a + sum of diffuse terms [W m^-2 sr^-1] with the stored normal.
    back: (V, 3) float64 the same with the flipped normal (two-sided lighting), or None when no
        material is two-sided.
    visibility: (V, L) float64 in {0, 1} per vertex and expanded light (vertex shadows), or None
        when ``settings.shadows == "none"``.
    lights: the expanded lights it was computed for. key: :func:`static_key` of scene and settings.
    Invariant: rows follow ``world.p_world``; every value is finite and >= 0.
    """

    world: WorldGeometry
    front: np.ndarray
    back: np.ndarray | None
    visibility: np.ndarray | None
    lights: tuple[Light, ...]
    key: str

    def __post_init__(self) -> None:
        lock_arrays(self)

    def check(self, scene: Scene, settings: RenderSettings) -> None:
        """Raise ValueError if ``scene`` / ``settings`` do not match what this was computed for."""
        if static_key(scene, settings) != self.key:
            raise ValueError(
                f"render: static lighting was computed for other lights, geometry, materials "
                f"or settings ({', '.join(_STATIC_SETTINGS)}) than scene {scene.name!r}; "
                "precompute it again (only the camera may change)"
            )


def precompute_static_lighting(
    scene: Scene,
    settings: RenderSettings,
    world: WorldGeometry | None = None,
    vertices: np.ndarray | None = None,
) -> StaticLighting:
    """Ambient + diffuse (+ vertex visibility) at the vertices of ``scene`` under ``settings``.

    world: a prebuilt :func:`~localillum.database.build_world` result (else built here).
    vertices: (K,) int vertex ids to light (the others stay 0); None lights all of them.
    Shadow maps are view-bound render passes, not vertex data: ``settings.shadows == "map"`` is
    refused (use "vertex" or "none").
    """
    if settings.shadows == "map":
        raise ValueError(
            "precompute_static_lighting: settings.shadows = 'map' cannot be stored at the "
            "vertices; use 'vertex' (the lecture's vertex visibility) or 'none'"
        )
    world = world if world is not None else build_world(scene, settings)
    lights = expand_lights(scene, settings)
    count = world.p_world.shape[0]
    ids = np.arange(count) if vertices is None else np.asarray(vertices, dtype=np.int64)
    p, n = world.p_world[ids], world.n_world[ids]
    # A vertex's material: that of any face using it (shapes never share vertices).
    owner = np.zeros(count, dtype=np.int64)
    owner[world.faces.reshape(-1)] = np.repeat(np.arange(world.faces.shape[0]), 3)
    mats = world.face_material[owner[ids]] if world.faces.size else np.zeros(ids.size, np.int32)
    visibility = None
    if settings.shadows == "vertex":
        visibility = np.ones((count, len(lights)))
        for index, light in enumerate(lights):
            visibility[ids, index] = ray_visibility(world, light, p, skip_vertex=ids)
    vis = None if visibility is None else visibility[ids]

    def lit(flip: bool) -> np.ndarray:
        out = np.zeros((count, 3))
        out[ids] = illuminate(
            p,
            n,
            None,
            mats,
            world.materials,
            lights,
            scene.ambient,
            v_constant=np.array([0.0, 0.0, 1.0]),
            check_finite=False,
            two_sided_flip=np.full(ids.size, flip),
            visibility=vis,
            light_constants=settings.light_constants,
            terms="ambient_diffuse",
        )
        return out

    back = lit(True) if world.materials.two_sided.any() else None
    return StaticLighting(world, lit(False), back, visibility, lights, static_key(scene, settings))
