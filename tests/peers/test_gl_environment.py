"""The OpenGL peer with a scene environment map (``[environment]``): the validation gate passes.

GL uploads the lat-long map as a texture and draws it behind everything with its own lookup
(``peers.opengl.glsl.SKY_FRAGMENT``): in the camera pass where the map is visible, and in every
face of each mirror's cube map (so mirrors see it). A scene with a mirror sphere, a glossy
sphere, a floor and a point light under a rotated, scaled, smooth map is rendered by both engines
for every configuration family that applies; the background pixels (both engines see no surface)
are part of the gate's interior and are checked on their own too. A scene without mirrors keeps
fixed function (the sky pass is GLSL drawn before the fixed-function geometry).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from localillum.imageio import write_exr
from localillum.scenefile import parse_scene
from peers import opengl
from peers.opengl.families import FAMILIES, render_pair
from peers.opengl.validation import agreement

REASON = opengl.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"OpenGL peer unavailable: {REASON}")

FAMILY_NAMES = [
    "flat",
    "gouraud",
    "phong non-local",
    "spp16",
    "map pcf1",
    "vertex phong",
    "static phong",
    "mirror local",
    "mirror non-local",
    "screen",
]


def _scene(folder: Path, mirror: bool = True, visible: bool = True):
    height, width = 12, 24
    theta = np.arange(height)[:, None] / (height - 1) * np.pi
    phi = (np.arange(width)[None, :] + 0.5) / width * 2.0 * np.pi
    texels = np.stack(
        [
            1.0 + 0.8 * np.cos(phi) * np.sin(theta),
            1.0 + 0.5 * np.cos(theta) + 0 * phi,
            1.0 + 0.6 * np.sin(phi) * np.sin(theta),
        ],
        axis=-1,
    )
    write_exr(folder / "sky.exr", {"RGB": texels.astype(np.float32)})
    spheres = [{"type": "sphere", "material": "glossy", "radius": 0.4, "center": [1.0, 0.3, 0.0]}]
    if mirror:
        spheres.append({"type": "sphere", "material": "chrome", "radius": 0.7})
    table = {
        "camera": {
            "origin": [0.3, 0.4, 3.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 50.0,
            "width": 48,
            "height": 40,
        },
        "materials": {
            "chrome": {"k_d": 0.0, "k_m": [0.9, 0.8, 0.7]},
            "glossy": {"k_d": [0.6, 0.5, 0.4], "k_s": 0.3, "shininess": 20.0, "specular": "blinn"},
        },
        "shapes": [
            *spheres,
            {
                "type": "rectangle",
                "material": "glossy",
                "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}, {"translate": [0, -0.8, 0]}],
            },
        ],
        "lights": [{"type": "point", "position": [1.0, 2.0, 2.0], "intensity": 2.0}],
        "environment": {
            "map": "sky.exr",
            "scale": 1.5,
            "visible": visible,
            "transform": [{"rotate": {"axis": [1, 1, 0], "angle": 30}}],
        },
    }
    if not visible:
        table["background"] = [0.2, 0.1, 0.05]
    return parse_scene(table, str(folder / "scene.toml"), folder)


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory):
    return _scene(tmp_path_factory.mktemp("envmap"))


@pytest.mark.parametrize("family", FAMILY_NAMES)
def test_gl_agrees_with_numpy_under_an_environment_map(scene, family: str) -> None:
    assert family in FAMILIES
    ours, gl, _ = render_pair(scene, family)
    result = agreement(gl, ours)
    assert result.passed, f"{family}: {result.to_dict()}"
    background = (ours.face < 0) & (gl.face < 0)
    assert background.sum() > 300
    difference = np.abs(gl.radiance[background] - ours.radiance[background]) / np.maximum(
        1.0, ours.radiance[background]
    )
    assert float(difference.max()) <= 1e-4
    mirror = ours.shape_id == 1
    assert mirror.sum() > 100 and float(np.ptp(ours.radiance[mirror][:, 0])) > 0.3  # the map is reflected


@pytest.mark.parametrize("visible", [True, False])
def test_without_mirrors_fixed_function_draws_over_the_sky(tmp_path: Path, visible: bool) -> None:
    scene = _scene(tmp_path, mirror=False, visible=visible)
    ours, gl, _ = render_pair(scene, "gouraud")
    assert gl.pipeline == "fixed"
    result = agreement(gl, ours)
    assert result.passed, result.to_dict()
    corner = ours.radiance[0, 0]
    if visible:
        assert not np.allclose(corner, [0.2, 0.1, 0.05]) and np.abs(gl.radiance[0, 0] - corner).max() < 1e-4
    else:
        np.testing.assert_allclose(gl.radiance[0, 0], [0.2, 0.1, 0.05], rtol=1e-6)
