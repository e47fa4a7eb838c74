"""Light preparation: the scene's lights in the form the illumination stage evaluates.

Area lights are the one kind the local model cannot evaluate directly; the lecture's "multiple
point sources ... area" is taken literally: an area light of radiance L_e becomes N x N point
lights at the cell centres of its rectangle, each with I_p = L_e * A_cell / pi and a cosine
emission lobe about the light's normal (a small planar emitter of area A has radiant intensity
I(theta) = L_e A cos(theta); I_p = I / pi by the units of ``scene``: ``localillum.radiometry``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .radiometry import empirical_intensity
from .scene import Light, Scene
from .settings import RenderSettings

__all__ = ["area_light_samples", "expand_lights"]


def area_light_samples(light: Light, n: int) -> tuple[Light, ...]:
    """The N x N point lights approximating one area light (physical 1/d^2 attenuation)."""
    matrix = light.world_from_object
    assert matrix is not None, "an area light has its world_from_object placement"
    centres = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    v, u = np.meshgrid(centres, centres, indexing="ij")
    p_object = np.stack([u.ravel(), v.ravel(), np.zeros(u.size), np.ones(u.size)], axis=1)
    p_world = p_object @ matrix.T
    area = np.linalg.norm(np.cross(matrix[:3, 0], matrix[:3, 1])) * 4.0
    # A cell of area A_cell emits I(theta) = L_e A_cell cos(theta) [W/sr]; the point light's I_p = I / pi.
    intensity = empirical_intensity(light.intensity * (area / (n * n)))
    return tuple(
        Light(kind="point", intensity=intensity, position=p[:3].copy(), normal=light.normal) for p in p_world
    )


def expand_lights(scene: Scene, settings: RenderSettings) -> tuple[Light, ...]:
    """All non-ambient lights, with area lights replaced by their point samples.

    Ambient light is not in the result: it is ``scene.ambient`` (one I_a for the scene).
    """
    lights: list[Light] = []
    for light in scene.lights:
        if light.kind == "ambient":
            continue
        if light.kind == "area":
            lights.extend(area_light_samples(light, settings.area_light_samples))
        else:
            lights.append(replace(light))
    return tuple(lights)
