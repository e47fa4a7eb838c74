"""Scenes of the radiosity closed-form tests: the unit cube's faces as inline quads (fronts inside),
the open cube under a ceiling-sized area light, and a floor under one light."""

from __future__ import annotations

import numpy as np

from tests.support.radiosity_closed_forms import CUBE_FACES

CAMERA = {"origin": [0.5, 0.5, 0.5], "target": [0.5, 0.5, 0.0], "fov": 60.0, "width": 8, "height": 8}

WALLS = ["floor", "x0", "x1", "z0", "z1"]


def cube_faces_mesh(names: list[str]) -> dict:
    """Inline quads of the unit cube's faces ``names``, fronts inside."""
    vertices, faces = [], []
    for name in names:
        o, u, v, n = (np.asarray(x, dtype=np.float64) for x in CUBE_FACES[name])
        quad = [o, o + u, o + u + v, o + v]
        if np.cross(u, v) @ n < 0:
            quad = quad[::-1]
        faces.append(list(range(len(vertices), len(vertices) + 4)))
        vertices += [[float(c) for c in q] for q in quad]
    return {"type": "mesh", "material": "wall", "vertices": vertices, "faces": faces}


def area_cube(rho: float) -> dict:
    return {
        "camera": CAMERA,
        "materials": {"wall": {"k_d": rho}},
        "shapes": [cube_faces_mesh(WALLS)],
        # The light is the whole ceiling: a unit square at y = 1 facing down.
        "lights": [
            {
                "type": "area",
                "radiance": 1.0,
                "transform": [
                    {"scale": 0.5},
                    {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                    {"translate": [0.5, 1.0, 0.5]},
                ],
            }
        ],
    }


def floor_scene(light: dict) -> dict:
    return {
        "camera": {
            "origin": [0.0, 3.0, 3.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 50.0,
            "width": 8,
            "height": 8,
        },
        "materials": {"floor": {"k_d": [0.6, 0.4, 0.2]}},
        "shapes": [
            {
                "type": "rectangle",
                "material": "floor",
                "transform": [{"scale": 1.0}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
            }
        ],
        "lights": [light],
    }
