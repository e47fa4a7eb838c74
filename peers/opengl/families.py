"""The configuration families of the report's sweep, for validating GL against NumPy per family.

``comparison.sweep.points`` explores (``rasterizer_grid``, ``shadowed_grid``, ``radiosity_grid``): flat,
Gouraud and Phong at several tessellations, local and non-local viewer, area-light samples,
supersampling (16 spp), shadow maps (resolution x PCF), vertex visibility with Gouraud and Phong,
radiosity at vertices and in light maps; the optimisations page adds precomputed static lighting,
the mirror scene environment maps, the interpolation scenes screen-linear interpolation. Each
family here is one representative configuration (small tessellation and maps, so that CI can
render every family on every built-in scene); :func:`render_pair` renders it with both engines
from the same precomputed inputs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from localillum.environment import mirror_shapes
from localillum.radiosity.precompute import precompute
from localillum.render import Image, render
from localillum.scene import Scene
from localillum.settings import RenderSettings
from localillum.static_lighting import precompute_static_lighting

from .render import GLImage, render_opengl

__all__ = ["FAMILIES", "Family", "applies", "render_pair", "scaled"]


def _area(scene: Scene) -> bool:
    return any(light.kind == "area" for light in scene.lights)


def _mirror(scene: Scene) -> bool:
    return bool(mirror_shapes(scene))


def _radiosity(scene: Scene) -> bool:
    return bool(dict(scene.study_table or {}).get("radiosity", False))


@dataclass(frozen=True)
class Family:
    """One configuration family: settings over the base, where it applies, what it precomputes."""

    settings: dict[str, Any]
    applies: Callable[[Scene], bool] = lambda scene: True
    precomputed: str = "none"  # "static" or "radiosity"


_MAP = {"shadows": "map", "shadow_map_resolution": 256}
_RADIOSITY = {"radiosity_patches": 64, "hemicube_resolution": 8}

#: name -> family (see the module docstring).
FAMILIES: dict[str, Family] = {
    "flat": Family({"shading": "flat"}),
    "gouraud": Family({"shading": "gouraud"}),
    "phong": Family({"shading": "phong"}),
    "phong non-local": Family({"shading": "phong", "local_viewer": False}),
    "gouraud non-local": Family({"shading": "gouraud", "local_viewer": False}),
    "area 3x3": Family({"shading": "phong", "area_light_samples": 3}, _area),
    "spp16": Family({"shading": "phong", "samples_per_pixel": 16}),
    "map pcf1": Family({"shading": "phong", **_MAP, "shadow_pcf": 1}),
    "map pcf3": Family({"shading": "phong", **_MAP, "shadow_pcf": 3}),
    "gouraud map": Family({"shading": "gouraud", **_MAP}),
    "vertex gouraud": Family({"shading": "gouraud", "shadows": "vertex"}),
    "vertex phong": Family({"shading": "phong", "shadows": "vertex"}),
    "radiosity vertex": Family(
        {"shading": "gouraud", "indirect": "vertex", **_RADIOSITY}, _radiosity, "radiosity"
    ),
    "radiosity lightmap": Family(
        {"shading": "gouraud", "indirect": "lightmap", **_RADIOSITY}, _radiosity, "radiosity"
    ),
    "static gouraud": Family({"shading": "gouraud", "shadows": "vertex"}, precomputed="static"),
    "static phong": Family({"shading": "phong"}, precomputed="static"),
    "mirror local": Family({"shading": "phong", "environment_resolution": 32}, _mirror),
    "mirror non-local": Family(
        {"shading": "phong", "local_viewer": False, "environment_resolution": 32}, _mirror
    ),
    "screen": Family({"shading": "phong", "interpolation": "screen"}),
    "screen gouraud": Family({"shading": "gouraud", "interpolation": "screen"}),
}

#: The base of every family: coarse tessellation and 2 x 2 area samples (CI-sized).
BASE = RenderSettings(tessellation=8, area_light_samples=2)


def applies(name: str, scene: Scene) -> bool:
    return FAMILIES[name].applies(scene)


def scaled(scene: Scene, long_side: int) -> Scene:
    """``scene`` with its camera resized so that its longer side has ``long_side`` pixels."""
    camera = scene.camera
    factor = long_side / max(camera.width, camera.height)
    width = max(1, round(camera.width * factor))
    height = max(1, round(camera.height * factor))
    return dataclasses.replace(scene, camera=dataclasses.replace(camera, width=width, height=height))


def render_pair(
    scene: Scene,
    name: str,
    base: RenderSettings = BASE,
    overrides: dict[str, Any] | None = None,
    **gl_options: Any,
) -> tuple[Image, GLImage, RenderSettings]:
    """(NumPy image, GL image, settings) of family ``name`` on ``scene`` (same precomputed inputs);
    settings: ``base``, then the family's, then those of ``overrides`` that the family sets (e.g. a
    finer shadow map for the shadow-map families)."""
    family = FAMILIES[name]
    settings = base.replace(**family.settings)
    if overrides:
        settings = settings.replace(**{k: v for k, v in overrides.items() if k in family.settings})
    extra: dict[str, Any] = {}
    if family.precomputed == "static":
        extra["static"] = precompute_static_lighting(scene, settings)
    elif family.precomputed == "radiosity":
        extra["radiosity"] = precompute(scene, settings)
    return render(scene, settings, **extra), render_opengl(scene, settings, **extra, **gl_options), settings
