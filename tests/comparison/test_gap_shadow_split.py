"""The gap chain's shadow step split into what the raster's shadows recover and the residual:
the split telescopes exactly, its two shares add up to the unsplit chain's shadow share, the other
steps do not move; the sweep's shadowed configurations are valid settings."""

from __future__ import annotations

import numpy as np
import pytest

from comparison.gap.chain import (
    SHADOW_SPLIT_CHAIN_NAMES,
    SHADOW_SPLIT_STEPS,
    ChainImage,
    decompose,
    raster_shadowed_image,
)
from comparison.measures.metrics import relmse
from comparison.study.config import default_config, quick_config
from comparison.sweep.points import rasterizer_grid, shadowed_grid
from localillum import RenderSettings, load_scene


def _images(seed: int, shape=(7, 9, 3)):
    rng = np.random.default_rng(seed)
    i0, i1, i2, i3, i4, i5 = (rng.uniform(0.0, 2.0, shape) for _ in range(6))
    i2s = i2 * rng.uniform(0.0, 1.0, shape)  # the raster's shadows only darken
    return i0, i1, i2, i2s, i3, i4, i5


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_split_telescopes_and_refines_the_unsplit_shadow_step(seed):
    i0, i1, i2, i2s, i3, i4, i5 = _images(seed)
    i3s = raster_shadowed_image(i3, i2, i2s)
    np.testing.assert_allclose(i3s, i3 - i2 + i2s, rtol=0, atol=1e-15)
    split = decompose(
        [
            ChainImage(n, label, a)
            for (n, label), a in zip(SHADOW_SPLIT_CHAIN_NAMES, (i0, i1, i2, i3, i3s, i4, i5), strict=True)
        ]
    )
    plain = decompose([ChainImage(f"I{k}", "", a) for k, a in enumerate((i0, i1, i2, i3, i4, i5))])
    assert [s.key for s in split.steps] == [k for k, _ in SHADOW_SPLIT_STEPS]
    assert split.adds_up
    assert sum(s.relmse_share for s in split.steps) == pytest.approx(relmse(i5, i0).value, rel=1e-10)
    # What the raster recovers is exactly its own darkening of I2; the residual the rest.
    np.testing.assert_allclose(split.step("shadows_raster").error_signed, i2 - i2s, atol=1e-14)
    np.testing.assert_allclose(
        split.step("shadows_residual").error_signed, (i3 - i4) - (i2 - i2s), atol=1e-14
    )
    both = split.step("shadows_raster").relmse_share + split.step("shadows_residual").relmse_share
    assert both == pytest.approx(plain.step("shadows").relmse_share, rel=1e-10, abs=1e-14)
    for key in ("interpolation", "brdf", "mapping", "indirect"):
        assert split.step(key).relmse_share == pytest.approx(plain.step(key).relmse_share, rel=1e-12)


def test_perfect_raster_shadows_leave_no_residual():
    # I2s darkens I2 by exactly what the reference's shadows take (I3 - I4): the residual is 0.
    i0, i1, i2, _, i3, i4, i5 = _images(4)
    i2s = i2 - (i3 - i4)
    split = decompose(
        [
            ChainImage(n, "", a)
            for (n, _), a in zip(
                SHADOW_SPLIT_CHAIN_NAMES,
                (i0, i1, i2, i3, raster_shadowed_image(i3, i2, i2s), i4, i5),
                strict=True,
            )
        ]
    )
    assert np.abs(split.step("shadows_residual").error_signed).max() < 1e-14
    assert split.step("shadows_residual").relmse_share == pytest.approx(0.0, abs=1e-14)
    assert split.step("shadows_raster").mean_signed == pytest.approx(float(np.mean(i3 - i4)))


def test_raster_shadowed_image_checks_shapes():
    with pytest.raises(ValueError, match="shapes"):
        raster_shadowed_image(np.zeros((2, 2, 3)), np.zeros((2, 2, 3)), np.zeros((2, 3, 3)))


@pytest.mark.parametrize("config", [default_config(), quick_config()])
def test_sweep_has_valid_shadowed_raster_configurations(root_dir, config):
    scene = load_scene(root_dir / "scenes" / "lights_point.toml")
    shadowed = shadowed_grid(config, scene)
    grid = rasterizer_grid(config, scene)
    assert not any(item in grid for item in shadowed)  # the plain grid stays unshadowed
    labels = [label for label, _ in grid + shadowed]
    assert len(set(labels)) == len(labels)
    maps = [p for _, p in shadowed if p["shadows"] == "map"]
    vertex = [p for _, p in shadowed if p["shadows"] == "vertex"]
    levels = config.sweep_levels(scene)
    assert {(p["shadow_map_resolution"], p["shadow_pcf"]) for p in maps} == set(config.sweep_shadow_maps)
    assert {p["tessellation"] for p in maps} == set(levels[-2:])
    assert vertex and all(p["tessellation"] <= config.max_vertex_level for p in vertex)
    for _, params in shadowed:
        settings = config.fine.replace(**params)  # validated by RenderSettings
        assert isinstance(settings, RenderSettings) and settings.shadows in ("map", "vertex")


def test_shadowed_configurations_of_an_area_light_use_their_own_sample_count(root_dir):
    """Each area-light sample casts its own shadow (a hemicube or rays): the shadowed sweep points
    use ``sweep_shadow_area_samples`` (the unshadowed grid keeps ``sweep_area_samples``)."""
    config = default_config()
    scene = load_scene(root_dir / "scenes" / "cornell_box.toml")
    shadowed = shadowed_grid(config, scene)
    n = config.sweep_shadow_area_samples
    assert shadowed and all(p["area_light_samples"] == n for _, p in shadowed)
    assert all(label.endswith(f"area{n}x{n}") for label, _ in shadowed)
    plain = {p.get("area_light_samples") for _, p in rasterizer_grid(config, scene)}
    assert plain == set(config.sweep_area_samples)
