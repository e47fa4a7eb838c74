"""Imported emitters (other than area emitters on shapes) as the local model's lights.

Units (``localillum.radiometry``): point and spot intensity I [W/sr] -> I_p = I / pi; directional
irradiance E [W/m^2] -> I_p = E / pi; ``to_world`` gives the position (translation) and the axis
(+z, the way light travels).

* ``point``: exact (physical 1/d^2, attenuation (0, 0, 1)).
* ``spot``: Mitsuba's linear falloff (1 inside ``beam_width``, linear in angle to 0 at
  ``cutoff_angle``) is the local ``falloff = "linear"`` spot: exact (a textured spot is refused).
* ``directional``: exact.
* ``constant``: the ambient light I_a = its radiance, and the background (camera rays that miss
  see it): exact, since the imported scene's reference renders the same constant environment (the
  local ambient term k_a I_a is exact only on convex unoccluded points: the gap chain's later
  causes measure that, as for any scene).
* ``envmap`` (:func:`environment_table`): the scene's ``[environment]``, the map file referenced
  (not copied), its ``scale``, the rotation of its ``to_world`` (its translation means nothing for
  a light at infinity), visible to the camera as in the XML: exact (the imported scene's reference
  renders an ``envmap`` of the same texels). The rasterizer uses the map itself for mirrors and
  the background and, for the lecture's ambient term, only its solid-angle mean: that is recorded
  as a second, approximated item whose size the caller measures (the XML with the constant in
  place of the map, ``reference.xmlimport.standins``). Where the map cannot be the scene's (not
  an OpenEXR file of R, G, B, a ``to_world`` that is not a rotation, a second map): as before, its
  mean radiance over all directions with its ``scale`` (:func:`environment_mean`: the solid-angle
  mean of what Mitsuba evaluates) as the ambient light and the background, approximated and
  measured.
* anything else: :class:`Unsupported` (the caller drops it or refuses, naming the element).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from localillum.latlong import MapError, read_map, solid_angle_mean
from localillum.radiometry import empirical_intensity
from localillum.scenefile import MAX_INTENSITY
from reference.mapping import MappingRecorder
from reference.xmlimport.loader import Unsupported, class_name, matrix_of, param, vector_of

__all__ = ["Unsupported", "ambient_note", "environment_mean", "environment_table", "light_entries"]


def _scalar(value: Any) -> float:
    return float(np.array(value, dtype=np.float64).reshape(-1)[0])


def light_entries(
    mi: Any, emitter: Any, item: str, record: MappingRecorder, why_not_map: str = ""
) -> tuple[list[dict[str, Any]], np.ndarray | None]:
    """``(light tables, background radiance or None)`` of one loaded non-area emitter, recorded
    as ``item``; raises :class:`Unsupported` for one without a local counterpart. why_not_map:
    for an ``envmap``, why it is not the scene's environment (:func:`environment_table`)."""
    plugin = class_name(emitter)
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
            raise Unsupported("a textured spot (its texture) has no local counterpart")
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
            "exact",
            f"constant environment of radiance {radiance.tolist()} -> the ambient light I_a and the "
            "background: the imported scene's reference renders the same constant environment; the "
            "local ambient term k_a I_a is exact only on convex unoccluded points (the gap chain "
            "measures the rest)",
        )
        return [{"type": "ambient", "intensity": radiance.tolist()}], radiance
    if plugin == "EnvironmentMapEmitter":
        mean, scale, size = environment_mean(mi, emitter)
        record.add(
            item,
            "approximated",
            f"environment map ({size[0]}x{size[1]}, scale {scale:g}) -> its solid-angle mean "
            f"radiance {_fmt(mean)} (the solid-angle mean of the map Mitsuba renders, scale included) as the ambient "
            "light I_a and the background. What the constant stands for: the uniform environment "
            "with the map's irradiance averaged over all normal directions (pi I_a = the mean of "
            "E(n) over n); the map's directional variation is lost"
            + (f" (not the scene's environment map: {why_not_map})" if why_not_map else ""),
        )
        return [{"type": "ambient", "intensity": mean.tolist()}], mean
    raise Unsupported(
        f"emitter plugin {plugin!r} has no local counterpart; supported: point, spot, directional, "
        "area (on a rectangle or a planar parallelogram mesh), constant, envmap"
    )


#: How far a loaded ``to_world``'s linear part may be from a rotation (float32 and 6-digit XML
#: matrices are ~1e-6 off); the nearest rotation is written.
_ROTATION_TOLERANCE = 1e-4


def environment_table(
    mi: Any, emitter: Any, item: str, record: MappingRecorder, map_file: Path | None
) -> tuple[dict[str, Any] | None, np.ndarray, str]:
    """(the ``[environment]`` table or None, I_a = scale x the map's solid-angle mean (3,), why
    not) of a loaded ``envmap`` whose ``filename`` resolved to ``map_file``. The table is made
    (and ``item`` recorded exact) when the project reads the file to the very texels Mitsuba
    loaded and ``to_world`` is a rotation; otherwise None and the reason."""
    scale = _scalar(param(mi, emitter, "scale"))
    if map_file is None:
        return None, np.zeros(3), "its file is not known (a map built in memory)"
    try:
        texels, _ = read_map(map_file, MAX_INTENSITY)
    except MapError as error:
        return None, np.zeros(3), f"the project reads OpenEXR maps of R, G, B only ({error})"
    loaded = np.array(param(mi, emitter, "data"), dtype=np.float32)
    height, width = texels.shape[:2]
    # Mitsuba pads the columns for the periodic seam (3.9.1: one on each side; others: one after).
    same = loaded.shape[0] == height and any(
        np.array_equal(loaded[:, start : start + width], texels)
        for start in range(max(0, loaded.shape[1] - width + 1))
    )
    if not same:
        return None, np.zeros(3), "Mitsuba loaded other texels than the file holds"
    matrix = matrix_of(param(mi, emitter, "to_world"))
    u, singular, vt = np.linalg.svd(matrix[:3, :3])
    if np.max(np.abs(singular - 1.0)) > _ROTATION_TOLERANCE:
        return None, np.zeros(3), f"its to_world scales or shears (singular values {singular.tolist()})"
    rotation = np.eye(4)
    rotation[:3, :3] = u @ vt  # the nearest rotation (orthogonal to rounding)
    mean = scale * solid_angle_mean(texels)
    shift = np.linalg.norm(matrix[:3, 3])
    record.add(
        item,
        "exact",
        f"environment map {map_file} ({width}x{height}, scale {scale:g}) -> the scene's [environment] "
        "(the file referenced, not copied; to_world's rotation"
        + (f", its translation ({shift:g}) dropped: a light at infinity has no position" if shift else "")
        + "; seen by the camera as in the XML): the imported scene's reference renders an envmap of "
        "the same texels, scale and rotation",
    )
    return (
        {
            "map": str(map_file),
            "scale": scale,
            "transform": [{"matrix": rotation.tolist()}],
            "visible": True,
        },
        mean,
        "",
    )


def ambient_note(mean: np.ndarray) -> str:
    """The mapping note of what the rasterizer makes of an imported environment map."""
    return (
        "the rasterizer uses the map itself for mirror rays and the visible background (through "
        "each mirror's cube map), and for the lecture's ambient term k_a I_a only its solid-angle "
        f"mean radiance I_a = {_fmt(mean)} (scale included): the uniform environment with the map's "
        "irradiance averaged over all normal directions (pi I_a = the mean of E(n) over n); the map's "
        "directional variation is lost there (the stand-in: the XML with this constant in place of "
        "the map)"
    )


def environment_mean(mi: Any, emitter: Any) -> tuple[np.ndarray, float, tuple[int, int]]:
    """(mean radiance (3,), scale, (width, height)) of an ``envmap`` emitter: the mean over all
    directions of what Mitsuba's own ``eval`` returns (its ``scale`` included, its bilinear
    interpolation of the texels too), by a midpoint quadrature in (theta, phi) with sin(theta)
    weights, 4 cells per texel row (256..1024 rows). For a fine map this is the texel mean with
    row i weighted by sin(theta_i); for a coarse one with steep rows the interpolation moves it
    (the test's 8-row map: 15 %)."""
    import drjit as dr  # lazy: Mitsuba (and Dr.Jit) are optional

    scale = _scalar(param(mi, emitter, "scale"))
    match = re.search(r"res\s*=\s*\"?\[(\d+),\s*(\d+)\]", str(emitter))
    data_shape = np.array(param(mi, emitter, "data"), dtype=np.float32).shape
    width, height = (int(match.group(1)), int(match.group(2))) if match else (data_shape[1], data_shape[0])
    rows = int(min(max(4 * height, 256), 1024))
    theta = (np.arange(rows) + 0.5) * np.pi / rows
    phi = (np.arange(2 * rows) + 0.5) * np.pi / rows
    t, p = np.meshgrid(theta, phi, indexing="ij")
    weights = np.sin(t).reshape(-1)
    direction = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    si = dr.zeros(mi.SurfaceInteraction3f, direction.shape[0])
    si.wi = mi.Vector3f(-direction[:, 0], -direction[:, 1], -direction[:, 2])  # wi points away
    values = np.array(emitter.eval(si), dtype=np.float64).reshape(3, -1)
    mean = values @ weights / weights.sum()
    return mean, scale, (width, height)


def _fmt(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(c):.6g}" for c in values) + ")"
