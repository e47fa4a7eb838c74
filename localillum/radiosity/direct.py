"""The first shot of the point, spot and directional lights: direct irradiance on every patch.

Area lights are emitting patches and shoot through the hemicubes like any patch; the other lights
are points or directions, which a hemicube cannot see, so they shoot first, here. The irradiance
of each light on a patch is the rasterizer's own illumination model (``illumination.illuminate``:
attenuation, spot falloff, n.l, exactly as the camera image computes it) with k_d = 1, k_s = 0 and
no ambient, which is H / pi for the physical units of ``scene`` (``shared/FACTS.md``), times the
light's visibility averaged over ``SAMPLES`` points of the patch (centroid and three points halfway
to the corners), looked up in the light's shadow map (``localillum.shadows``: rendered with
``lightview``, with the render settings' shadow-map resolution, bias and PCF kernel), the very
visibility the camera image uses with ``shadows = "map"``.
"""

from __future__ import annotations

import numpy as np

from ..database import MaterialTable, WorldGeometry
from ..illumination import illuminate
from ..scene import Light
from ..settings import RenderSettings
from ..shadows import build_shadow_map, map_visibility
from .patches import Patches, patch_world

__all__ = ["SAMPLES", "direct_irradiance"]

#: Sample points per patch (barycentric weights): centroid, and halfway from it to each corner.
SAMPLES = np.array(
    [[1 / 3, 1 / 3, 1 / 3], [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]]
)


def _unit_diffuse() -> MaterialTable:
    one = np.ones((1, 3))
    zero = np.zeros((1, 3))
    return MaterialTable(
        ("<irradiance / pi>",),
        zero,
        one,
        zero,
        np.ones(1),
        np.zeros(1, bool),
        np.zeros(1, bool),
        np.zeros(1, bool),
    )


def direct_irradiance(
    patches: Patches,
    world: WorldGeometry,
    lights: tuple[Light, ...],
    settings: RenderSettings,
    *,
    shadows: bool = True,
) -> np.ndarray:
    """(P, 3) float64 irradiance [W m^-2] of ``lights`` (point, spot, directional; others are
    skipped: area lights are patches, ambient light is not transported) on the front of each patch,
    averaged over the patch's sample points. shadows=False drops the visibility (the local model)."""
    count = patches.count
    total = np.zeros((count, 3))
    kinds = [light for light in lights if light.kind in ("point", "spot", "directional")]
    if count == 0 or not kinds:
        return total
    corners = np.asarray(patches.p_world)[np.asarray(patches.faces)]  # (P, 3, 3)
    p = np.einsum("sk,pkc->psc", SAMPLES, corners).reshape(-1, 3)
    n = np.repeat(np.asarray(patches.normal_world), SAMPLES.shape[0], axis=0)
    material = np.zeros(p.shape[0], dtype=np.int64)
    table = _unit_diffuse()
    mesh = patch_world(patches, world)
    for light in kinds:
        # v is irrelevant without a specular term; any unit vector will do.
        e_over_pi = illuminate(
            p, n, None, material, table, (light,), np.zeros(3), v_constant=np.array([0.0, 0.0, 1.0])
        )
        if shadows:
            shadow_map = build_shadow_map(mesh, light, settings.shadow_map_resolution, receivers_world=p)
            visible = map_visibility(
                shadow_map,
                p,
                n,
                bias_constant=settings.shadow_bias_constant,
                bias_slope=settings.shadow_bias_slope,
                kernel=settings.shadow_pcf,
            )
            e_over_pi = e_over_pi * visible[:, None]
        total += np.pi * e_over_pi.reshape(count, SAMPLES.shape[0], 3).mean(axis=1)
    return total
