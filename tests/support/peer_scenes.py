"""A scene for the OpenGL peer tests from its parts (shapes, lights, materials; a 64 x 48 camera
looking down -z from z = 5 unless told), through ``localillum.scenefile.parse_scene``."""

from __future__ import annotations

from localillum.scenefile import parse_scene


def scene_from_parts(
    shapes,
    lights,
    materials=None,
    *,
    width=64,
    height=48,
    origin=(0.0, 0.0, 5.0),
    target=(0.0, 0.0, 0.0),
    fov=45.0,
    **extra,
):
    raw = {
        "camera": {
            "origin": list(origin),
            "target": list(target),
            "fov": fov,
            "width": width,
            "height": height,
            "near": 0.1,
            "far": 100.0,
        },
        "materials": materials
        or {
            "m": {
                "k_d": [0.6, 0.5, 0.4],
                "k_a": [0.3, 0.3, 0.3],
                "k_s": [0.4, 0.4, 0.4],
                "shininess": 20.0,
                "specular": "blinn",
            }
        },
        "shapes": shapes,
        "lights": lights,
    }
    raw.update(extra)
    return parse_scene(raw)
