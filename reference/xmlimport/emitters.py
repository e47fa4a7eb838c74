"""Imported emitters (other than area emitters on shapes) as the local model's lights.

Units (``localillum.radiometry``): point and spot intensity I [W/sr] -> I_p = I / pi; directional
irradiance E [W/m^2] -> I_p = E / pi; ``to_world`` gives the position (translation) and the axis
(+z, the way light travels).

* ``point``: exact (physical 1/d^2, attenuation (0, 0, 1)).
* ``spot``: Mitsuba's linear falloff (1 inside ``beam_width``, linear in angle to 0 at
  ``cutoff_angle``) is the local ``falloff = "linear"`` spot: exact (a textured spot is refused).
* ``directional``: exact.
* ``constant``: the ambient term I_a = its radiance, and the background (camera rays that miss see
  it): recorded as approximated, since ambient k_a I_a is exact only on convex unoccluded points
  (the unshadowed rung with k_a = k_d); elsewhere the environment is occluded and interreflected.
* ``envmap``: the mean radiance of its pixels as ambient and background, approximated; measured
  size: the pixels' luminance deviates from the mean by the recorded relative standard deviation.
* anything else: refused, naming the plugin.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from localillum.radiometry import REC709_LUMINANCE, empirical_intensity
from reference.mapping import MappingRecorder
from reference.xmlimport.loader import XMLImportError, class_name, matrix_of, param, vector_of

__all__ = ["light_entries"]


def _scalar(value: Any) -> float:
    return float(np.array(value, dtype=np.float64).reshape(-1)[0])


def light_entries(
    mi: Any, emitter: Any, index: int, source: str, record: MappingRecorder
) -> tuple[list[dict[str, Any]], np.ndarray | None]:
    """``(light tables, background radiance or None)`` of one loaded non-area emitter."""
    plugin = class_name(emitter)
    item = f"emitters[{index}] ({plugin})"
    if plugin == "PointLight":
        intensity = vector_of(param(mi, emitter, "intensity.value"))
        position = param(mi, emitter, "position")
        position = (
            vector_of(position) if position is not None else matrix_of(param(mi, emitter, "to_world"))[:3, 3]
        )
        i_p = empirical_intensity(intensity)
        record.add(
            item, "exact", f"point, I = {intensity.tolist()} W/sr -> I_p = I/pi, at {position.tolist()}"
        )
        return [{"type": "point", "intensity": i_p.tolist(), "position": position.tolist()}], None
    if plugin == "SpotLight":
        texture = param(mi, emitter, "texture.value")
        if texture is not None and np.any(np.array(texture, dtype=np.float64) != 1.0):
            raise XMLImportError(
                source, f'<emitter type="spot"> #{index}', "a textured spot has no local counterpart"
            )
        matrix = matrix_of(param(mi, emitter, "to_world"))
        axis = matrix[:3, 2] / np.linalg.norm(matrix[:3, 2])
        intensity = vector_of(param(mi, emitter, "intensity.value"))
        cutoff = _scalar(param(mi, emitter, "cutoff_angle"))
        beam = _scalar(param(mi, emitter, "beam_width"))
        record.add(
            item,
            "exact",
            f"spot, linear falloff: cutoff {cutoff:g} deg, beam width {beam:g} "
            f"deg, I = {intensity.tolist()} W/sr -> I_p = I/pi, at {matrix[:3, 3].tolist()}, "
            f"axis {axis.tolist()}",
        )
        return [
            {
                "type": "spot",
                "intensity": empirical_intensity(intensity).tolist(),
                "position": matrix[:3, 3].tolist(),
                "direction": axis.tolist(),
                "cutoff": cutoff,
                "beam_width": beam,
                "falloff": "linear",
            }
        ], None
    if plugin == "DirectionalEmitter":
        irradiance = vector_of(param(mi, emitter, "irradiance.value"))
        matrix = matrix_of(param(mi, emitter, "to_world"))
        direction = matrix[:3, 2] / np.linalg.norm(matrix[:3, 2])
        record.add(
            item,
            "exact",
            f"directional, E = {irradiance.tolist()} W/m^2 -> I_p = E/pi, direction {direction.tolist()}",
        )
        return [
            {
                "type": "directional",
                "intensity": (irradiance / np.pi).tolist(),
                "direction": direction.tolist(),
            }
        ], None
    if plugin == "ConstantBackgroundEmitter":
        radiance = vector_of(param(mi, emitter, "radiance.value"))
        record.add(
            item,
            "approximated",
            f"constant environment of radiance {radiance.tolist()} -> "
            "ambient I_a and background: exact only for convex unoccluded points (k_a I_a "
            "with k_a = k_d under the unshadowed rung); occluded and interreflected otherwise",
        )
        return [{"type": "ambient", "intensity": radiance.tolist()}], radiance
    if plugin == "EnvironmentMapEmitter":
        data = np.array(param(mi, emitter, "data"), dtype=np.float64)
        pixels = data.reshape(-1, data.shape[-1])[:, :3]
        mean = pixels.mean(axis=0)
        luminance = pixels @ np.asarray(REC709_LUMINANCE)
        spread = float(np.std(luminance) / max(float(np.mean(luminance)), 1e-12))
        record.add(
            item,
            "approximated",
            f"environment map -> its mean pixel radiance {mean.tolist()} "
            f"as ambient and background; measured size: pixel luminance relative standard "
            f"deviation {spread:.3g} (pixels not weighted by solid angle)",
        )
        return [{"type": "ambient", "intensity": mean.tolist()}], mean
    raise XMLImportError(
        source,
        f"<emitter> #{index} ({plugin})",
        f"unsupported emitter plugin {plugin!r}; supported: point, spot, directional, area, constant, envmap",
    )
