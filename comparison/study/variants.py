"""Modified copies of a scene, built by editing the scene's table and re-validating it.

The table is :func:`localillum.scenefile.scene_table` (the scene written back as a fresh dict,
mesh files by absolute path, so the variant does not depend on the working directory). Every
variant goes through :func:`localillum.scenefile.parse_scene`, so it is validated like a file and
its ``content_hash`` describes what is actually rendered (the reference cache keys on it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from localillum.radiometry import physical_k_s
from localillum.scene import Scene
from localillum.scenefile import parse_scene, scene_table

__all__ = ["has_area_light", "physical_scene", "resized_scene", "scene_variant", "with_ambient"]


def scene_variant(scene: Scene, label: str, edit: Callable[[dict[str, Any]], None]) -> Scene:
    """``edit(table)`` (in place) on a fresh copy of the scene's table, then parse it again.

    label: appended to ``scene.source`` so that an error in the edited scene names the variant.
    """
    table = scene_table(scene)
    edit(table)
    return parse_scene(table, source=f"{scene.source} [{label}]")


def physical_scene(scene: Scene) -> tuple[Scene, list[str]]:
    """Every material switched to ``normalization = "physical"``, as the reference maps it.

    The mapping is the one of ``reference.translate``, both calling
    ``localillum.radiometry.physical_k_s`` (so that I2 of the gap chain is what the unshadowed
    reference renders): a classic lobe k_s (.)^n becomes the physical lobe of the same
    shape and the same peak at normal incidence, k_s' = 2 k_s / (n + 2) (Phong) or
    8 k_s / (n + 8) (Blinn-Phong), lowered where needed so that k_d + k_s' <= 1; k_a, k_d and n
    are kept. Materials that are already physical are unchanged. Returns the scene and one note per
    converted material.
    """
    notes: list[str] = []

    def edit(raw: dict) -> None:
        for name, table in raw.get("materials", {}).items():
            material = scene.materials[name]
            if material.normalization == "physical":
                continue
            table["normalization"] = "physical"
            if not np.any(material.k_s > 0):
                continue
            n = float(material.shininess)
            k_s, lowered = physical_k_s(material.k_s, material.k_d, material.specular, n)
            table["k_s"] = [float(v) for v in k_s]
            notes.append(
                f"material {name!r}: classic k_s {material.k_s.tolist()} -> physical "
                f"k_s' = {[round(float(v), 6) for v in k_s]} "
                f"({'2/(n+2)' if material.specular == 'phong' else '8/(n+8)'} k_s, n = {n:g}"
                f"{', lowered to 1 - k_d' if lowered else ''})"
            )

    return scene_variant(scene, "physical", edit), notes


def with_ambient(scene: Scene, intensity: float | None) -> Scene:
    """The scene's ambient lights replaced by one grey ambient light of ``intensity`` (None: none)."""

    def edit(raw: dict) -> None:
        lights = [light for light in raw.get("lights", []) if light.get("type") != "ambient"]
        if intensity is not None:
            lights.append({"type": "ambient", "intensity": float(intensity)})
        raw["lights"] = lights

    return scene_variant(scene, "ambient" if intensity is None else f"ambient={intensity}", edit)


def resized_scene(scene: Scene, size: int) -> Scene:
    """The scene with about ``size``^2 pixels, aspect ratio kept (>= 1 px per side).

    Equal pixel counts keep the cost per scene even; a wide scene (320 x 96) gets 234 x 70 at
    size 128 rather than 128 x 38.
    """
    width, height = scene.camera.width, scene.camera.height
    scale = size / (width * height) ** 0.5
    new_width, new_height = max(1, round(width * scale)), max(1, round(height * scale))
    if (new_width, new_height) == (width, height):
        return scene
    return scene.with_camera(width=new_width, height=new_height)


def has_area_light(scene: Scene) -> bool:
    return any(light.kind == "area" for light in scene.lights)
