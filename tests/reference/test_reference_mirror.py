"""Mirrors on the physical side: a pure k_m material is Mitsuba's ideal conductor (exact), k_m mixed
with k_d or k_s is refused naming the material, and a delta BSDF gives finite images on every rung."""

from __future__ import annotations

import numpy as np
import pytest

import reference
from localillum import scenes
from localillum.scene import Material, SceneError
from localillum.scenefile import load_scene
from reference.mapping import MappingRecorder
from reference.translate import _material_bsdf


def _material(k_d: float, k_s: float, k_m: tuple[float, float, float] | None) -> Material:
    return Material("chrome", np.full(3, k_d), np.full(3, k_d), np.full(3, k_s), 10.0, k_m=k_m)


def test_pure_mirror_is_an_exact_conductor() -> None:
    record = MappingRecorder()
    bsdf = _material_bsdf(_material(0.0, 0.0, (0.9, 0.8, 0.7)), record)
    assert bsdf["type"] == "conductor" and bsdf["material"] == "none"
    assert bsdf["specular_reflectance"] == {"type": "rgb", "value": [0.9, 0.8, 0.7]}
    (entry,) = record.mapping().entries
    assert entry.item == "materials.chrome" and entry.status == "exact"


@pytest.mark.parametrize(("k_d", "k_s"), [(0.5, 0.0), (0.0, 0.3)])
def test_mirror_mixed_with_diffuse_or_specular_is_refused(k_d: float, k_s: float) -> None:
    with pytest.raises(SceneError, match=r"scene\.toml: materials\.chrome\.k_m: material 'chrome'"):
        _material_bsdf(_material(k_d, k_s, (0.9, 0.9, 0.9)), MappingRecorder(), "scene.toml")


def test_no_k_m_keeps_the_diffuse_translation() -> None:
    assert _material_bsdf(_material(0.5, 0.0, None), MappingRecorder())["type"] == "diffuse"


@pytest.mark.parametrize("rung", ["unshadowed", "direct", "gi"])
def test_delta_bsdf_renders_finite_on_every_rung(rung: str) -> None:
    scene = load_scene(scenes.path("reflection_mirror")).with_camera(width=32, height=24)
    result = reference.render(scene, rung, spp=8, seed=0, cache=False)
    radiance = np.asarray(result.radiance)
    assert np.all(np.isfinite(radiance)) and np.all(np.isfinite(np.asarray(result.variance_of_mean)))
    assert radiance.max() > 0
