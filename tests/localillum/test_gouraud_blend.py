"""Gouraud's per-pixel blend (component-major tables, ``shading._blend``) against the previous
implementation kept verbatim in tests/support/gouraud_v1.py (a (P, 3, 3) gather and einsum):
the same image bit for bit (every buffer, ``Image`` equality) on scenes that reach each branch:
two-sided faces seen from behind (flipped normals), one-sided lighting, opposite vertex
normals, the scan-line mode's quads, screen-linear interpolation, static lighting, depth
cueing, several lights, with and without the normal buffer. The float32 image hides most
float64 last-bit differences, so the blend itself is also compared with einsum in float64."""

from pathlib import Path

import numpy as np
import pytest
from support.gouraud_v1 import shade_gouraud_v1

from localillum import RenderSettings, load_scene, parse_scene, render
from localillum.shading import SHADING, _blend
from localillum.static_lighting import precompute_static_lighting

SCENES = Path(__file__).resolve().parents[2] / "scenes"

FOLDED = {
    "camera": {"origin": [0.3, 0.4, 3.0], "target": [0, 0, 0], "fov": 45, "width": 40, "height": 32},
    "materials": {
        "two": {"k_d": 0.6, "k_s": 0.4, "shininess": 12, "two_sided": True},
        "one": {"k_a": 0.3, "k_d": 0.5, "k_s": 0.2, "shininess": 5, "specular": "blinn"},
    },
    "shapes": [
        # Opposite vertex normals: the interpolated normal turns over across each face.
        {
            "type": "mesh",
            "material": "one",
            "vertices": [[-1.2, -1, 0], [0, -1, 0], [0, 1, 0], [-1.2, 1, 0]],
            "normals": [[0, 0, 1], [0, 0, -1], [0, 0.2, 1], [0.3, 0, -1]],
            "faces": [[0, 1, 2], [0, 2, 3]],
        },
        # A two-sided sheet turned away from the camera (lit with flipped normals).
        {
            "type": "mesh",
            "material": "two",
            "vertices": [[0, -1, -0.2], [0, 1, -0.2], [1.2, 1, -0.5], [1.2, -1, -0.5]],
            "faces": [[0, 1, 2, 3]],
        },
        {"type": "sphere", "material": "one", "center": [0.4, -0.3, 0.6], "radius": 0.35},
    ],
    "lights": [
        {"type": "point", "position": [1, 2, 3], "intensity": 6.0},
        {"type": "directional", "direction": [0.2, -0.5, -1], "intensity": 0.4},
        {"type": "ambient", "intensity": 0.1},
    ],
}


def both(scene, settings, monkeypatch, **kwargs):
    new = render(scene, settings, **kwargs)
    monkeypatch.setitem(SHADING, "gouraud", shade_gouraud_v1)
    old = render(scene, settings, **kwargs)
    monkeypatch.undo()
    return new, old


CASES = {
    "folded": ("folded", RenderSettings(shading="gouraud", tessellation=12, culling=False)),
    "folded_one_sided": (
        "folded",
        RenderSettings(shading="gouraud", tessellation=12, culling=False, one_sided_lighting=True),
    ),
    "folded_no_aovs": (
        "folded",
        RenderSettings(shading="gouraud", tessellation=12, culling=False, aovs=False),
    ),
    "folded_screen_2_threads": (
        "folded",
        RenderSettings(shading="gouraud", tessellation=12, interpolation="screen", threads=2),
    ),
    "rotated_quad_scanline": (
        "interpolation_rotated_quad",
        RenderSettings(shading="gouraud", interpolation="scanline"),
    ),
    "depth_cueing": ("depth_cueing", RenderSettings(shading="gouraud", tessellation=12)),
    "lights_spot_4spp": (
        "lights_spot",
        RenderSettings(shading="gouraud", tessellation=16, samples_per_pixel=4),
    ),
    "bad_normals": ("interpolation_bad_normals", RenderSettings(shading="gouraud")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_gouraud_is_bit_for_bit_the_previous_implementation(case, monkeypatch):
    name, settings = CASES[case]
    scene = parse_scene(FOLDED) if name == "folded" else load_scene(SCENES / f"{name}.toml")
    scene = scene.with_camera(width=min(scene.camera.width, 48), height=min(scene.camera.height, 40))
    new, old = both(scene, settings, monkeypatch)
    assert new == old
    assert (new.face >= 0).sum() > 200
    if name == "folded":  # every branch is on screen: the flipped sheet, the turning normals
        assert {0, 1, 2} <= set(new.shape_id.ravel().tolist())


def test_blend_is_einsum_bit_for_bit():
    """The float64 blend itself (before the float32 image hides last bits): einsum's order."""
    rng = np.random.default_rng(3)
    table = rng.normal(size=(3, 3, 500)) * np.exp(rng.normal(size=(1, 1, 500)) * 4)
    rows = rng.integers(0, 500, 20000)
    bary = rng.dirichlet([1.0, 1.0, 1.0], rows.size)
    expected = np.einsum("pk,pkc->pc", bary, np.ascontiguousarray(table.transpose(2, 0, 1))[rows])
    np.testing.assert_array_equal(_blend(table, rows, bary), expected)


def test_gouraud_with_static_lighting_is_bit_for_bit_the_previous_implementation(monkeypatch):
    scene = parse_scene(FOLDED)
    settings = RenderSettings(shading="gouraud", tessellation=12, culling=False, shadows="vertex")
    static = precompute_static_lighting(scene, settings)
    new, old = both(scene, settings, monkeypatch, static=static)
    assert new == old
