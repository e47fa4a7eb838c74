"""Mirrors on GL: the cube environment maps ``localillum.environment`` renders, rendered by GL.

For each mirror shape (``environment.mirror_shapes``) the six faces of its map are six views
(``view_setup``) of ``environment.face_scene``: the scene without the mirror shapes, no depth
cueing, the environment map (drawn by the sky pass of ``gl_view``) or the ambient intensity as
background, environment mapping off, one sample per pixel, seen by the face cameras of
``environment.face_camera`` at ``environment.mirror_centre`` with the near/far planes of
``environment.render_environment``; each is drawn into one layer of an RGBA32F 2D array texture
(six layers per mirror, in ``mirror_shapes`` order), which the camera pass samples
(``environment_glsl``). The faces' shadows are their own (fitted to what each face sees, on the
mirror-less world), as the NumPy renderer's.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from localillum.database import WorldGeometry, build_world
from localillum.environment import face_camera, face_scene, mirror_centre, mirror_shapes
from localillum.scene import Scene
from localillum.settings import RenderSettings

from .view_setup import ViewSetup, prepare_view

__all__ = ["environment_views"]


def environment_views(
    scene: Scene, settings: RenderSettings, world: WorldGeometry
) -> tuple[list[ViewSetup], dict[int, int]]:
    """(the 6 M face views, mirror shape -> first layer); empty when no map is drawn."""
    if not settings.environment_maps:
        return [], {}
    mirrors = mirror_shapes(scene)
    if not mirrors:
        return [], {}
    base = face_scene(scene, mirrors)
    face_settings = settings.replace(environment_maps=False, samples_per_pixel=1, aovs=False)
    base_world = build_world(base, face_settings)
    n = settings.environment_resolution
    views: list[ViewSetup] = []
    layers: dict[int, int] = {}
    for index in mirrors:
        centre = np.asarray(mirror_centre(scene, index, world), dtype=np.float64)
        reach = (
            float(np.max(np.linalg.norm(base_world.p_world - centre, axis=1)))
            if base_world.p_world.size
            else 1.0
        )
        far = 1.01 * reach + 1e-6
        near = 1e-5 * far
        layers[index] = len(views)
        for k in range(6):
            camera = face_camera(centre, k, n, near, far)
            views.append(
                prepare_view(replace(base, camera=camera), face_settings, camera, base_world, None, None, {})
            )
    return views, layers
