"""The per-frame shadow pass runs only where a lit term can change (issue 20): with radiosity the
lights add only the specular term (the stored radiosity holds the diffuse light, shadowed), so a
scene whose visible materials all have k_s = 0 (the Cornell box) gets no shadow pass at all, and
the image is bit for bit the one drawn with the pass."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from localillum import RenderSettings, load_scene, render
from localillum.radiosity.precompute import precompute

SCENE = Path(__file__).resolve().parents[2] / "scenes" / "cornell_box.toml"
SETTINGS = RenderSettings(
    shading="gouraud",
    tessellation=4,
    radiosity_patches=48,
    hemicube_resolution=8,
    shadows="map",
    shadow_map_resolution=32,
    area_light_samples=2,
)
render_module = sys.modules["localillum.render"]


def cornell(k_s=0.0):
    scene = load_scene(SCENE).with_camera(width=20, height=20)
    if k_s:
        white = dataclasses.replace(scene.materials["white"], k_s=np.full(3, k_s), shininess=20.0)
        scene = dataclasses.replace(scene, materials={**scene.materials, "white": white})
    return scene, precompute(scene, SETTINGS)


@pytest.mark.parametrize("spp", [1, 4])
@pytest.mark.parametrize("indirect", ["vertex", "lightmap"])
def test_radiosity_frame_without_specular_skips_the_shadow_pass_bit_for_bit(indirect, spp, monkeypatch):
    scene, baked = cornell()
    settings = SETTINGS.replace(indirect=indirect, samples_per_pixel=spp)
    skipped = render(scene, settings, radiosity=baked)
    assert "shadows" not in skipped.timings
    monkeypatch.setattr(render_module, "lights_reach", lambda *args, **kwargs: True)
    forced = render(scene, settings, radiosity=baked)
    assert "shadows" in forced.timings  # the pass ran and was multiplied in
    assert forced == skipped  # every array bit for bit (Image equality)


def test_a_specular_material_keeps_the_shadow_pass():
    """k_s > 0 on the white walls: the lights' highlights are shadowed, so the pass runs and the
    image differs from the unshadowed one (under the blocks)."""
    scene, baked = cornell(k_s=0.3)
    settings = SETTINGS.replace(indirect="vertex")
    shadowed = render(scene, settings, radiosity=baked)
    assert "shadows" in shadowed.timings
    plain = render(scene, settings.replace(shadows="none"), radiosity=baked)
    differs = np.any(shadowed.radiance != plain.radiance, axis=2)
    assert differs.sum() >= 5
    assert np.all(shadowed.radiance <= plain.radiance + 1e-6)  # shadows only take light away


def test_the_local_model_keeps_the_shadow_pass():
    """Without radiosity the lights' diffuse term (k_d > 0) is shadowed: the pass runs."""
    scene, _ = cornell()
    shadowed = render(scene, SETTINGS)
    assert "shadows" in shadowed.timings
    assert np.any(shadowed.radiance != render(scene, SETTINGS.replace(shadows="none")).radiance)
