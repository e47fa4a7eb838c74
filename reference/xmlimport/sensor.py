"""The imported camera: Mitsuba's perspective sensor as the scene model's look-at camera.

Mitsuba's ``to_world`` of a perspective sensor is ``look_at(origin, target, up)``: columns x =
left, y = up', z = forward, translation = origin (``docs/CONVENTIONS.md``). The camera keeps it
exactly: origin = translation, target = origin + z, up = y; the field of view is Mitsuba's
``x_fov`` with ``fov_axis = "x"`` (Mitsuba has already resolved the XML's fov_axis into x_fov),
near/far clips and the film size 1:1. The film's reconstruction filter is recorded: a box is what
the project's references use; any other filter (e.g. Gaussian) weights samples beyond the pixel,
while the rasterizer samples the pixel centre.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from reference.mapping import MappingRecorder
from reference.xmlimport.loader import XMLImportError, class_name, matrix_of

__all__ = ["camera_table"]


def camera_table(mi: Any, scene: Any, source: str, record: MappingRecorder) -> tuple[dict[str, Any], str]:
    """``(camera table, filter description)`` of the scene's first sensor."""
    sensors = scene.sensors()
    if not sensors:
        raise XMLImportError(source, "<sensor>", "the scene has no sensor; expected a perspective sensor")
    sensor = sensors[0]
    kind = class_name(sensor)
    if kind != "PerspectiveCamera":
        raise XMLImportError(
            source,
            f"<sensor> ({kind})",
            "unsupported sensor plugin; expected 'perspective' (the local model is a pinhole camera)",
        )
    params = mi.traverse(sensor)
    matrix = matrix_of(params["to_world"])
    linear = matrix[:3, :3]
    scales = np.linalg.norm(linear, axis=0)
    left, up, forward = (linear[:, i] / scales[i] for i in range(3))
    if np.max(np.abs(linear.T @ linear - np.diag(scales**2))) > 1e-5 * float(np.max(scales)) ** 2:
        raise XMLImportError(
            source, "<sensor> to_world", "expected a look-at (rigid) camera transform, got a shear"
        )
    if np.dot(np.cross(up, forward), left) < 0.0:
        raise XMLImportError(
            source,
            "<sensor> to_world",
            "mirrored camera transform (x is not "
            "Mitsuba's left = up x forward): the look-at camera cannot represent it",
        )
    width, height = (int(c) for c in np.array(sensor.film().size()).reshape(-1)[:2])
    crop = [int(c) for c in np.array(sensor.film().crop_size()).reshape(-1)[:2]]
    if crop != [width, height]:
        raise XMLImportError(
            source,
            "<film>",
            f"a crop window {crop} of a {width}x{height} film is not supported; expected the full film",
        )
    fov = float(np.array(params["x_fov"]).reshape(-1)[0])
    near = float(np.array(params["near_clip"]).reshape(-1)[0])
    far = float(np.array(params["far_clip"]).reshape(-1)[0])
    origin = matrix[:3, 3]
    table = {
        "origin": [float(c) for c in origin],
        "target": [float(c) for c in origin + forward],
        "up": [float(c) for c in up],
        "fov": fov,
        "fov_axis": "x",
        "width": width,
        "height": height,
        "near": near,
        "far": far,
    }
    scale_note = (
        "" if np.allclose(scales, 1.0, rtol=1e-6) else f"; to_world scale {scales} dropped (no effect)"
    )
    record.add(
        "camera",
        "exact",
        f"perspective, x_fov {fov:.6g} deg, {width}x{height}, near {near:g}, "
        f"far {far:g}, origin {origin.tolist()}, forward {forward.tolist()}{scale_note}",
    )
    rfilter = str(sensor.film().rfilter()).strip()
    if class_name(sensor.film().rfilter()) == "BoxFilter":
        record.add(
            "film.rfilter",
            "exact",
            "box filter: a pixel is the area average of its samples, "
            "as in the project's references (the rasterizer takes the centre value)",
        )
    else:
        record.add(
            "film.rfilter",
            "approximated",
            f"{rfilter}: Mitsuba weights samples beyond the "
            "pixel (a blur of about the filter's radius); the rasterizer samples pixel "
            "centres and the project's references use a box filter",
        )
    return table, rfilter
