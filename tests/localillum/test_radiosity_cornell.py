"""The Cornell box drawn by the rasterizer with precomputed radiosity, against Mitsuba's path tracer.

A diffuse scene is where radiosity is exact in the limit of fine patches and hemicubes, so the
raster image with ``indirect = "vertex"`` must approach the converged GI reference
(``reference.render.render_reference(scene, "gi")``, 1024 spp, cached under
``~/.cache/localillum``; its own noise contributes ~3e-4 to relMSE, measured from its batch
variance). Stated operating point: tessellation 4 (36 world triangles), 256 target patches (252
drawn), hemicube 32, progressive refinement to an unshot fraction of 1e-3. Measured there:
relMSE 0.0175 (vertex) and 0.019 (light map, 8 x 8 texels per world triangle); the local model
without radiosity (the same rasterizer, no ambient) is at 0.21.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from comparison.measures.metrics import relmse
from localillum import RenderSettings, load_scene, render
from localillum.radiosity.precompute import precompute
from reference.cache import default_cache_dir
from reference.render import render_reference

SCENE = Path(__file__).resolve().parents[2] / "scenes" / "cornell_box.toml"
SETTINGS = RenderSettings(
    shading="gouraud", tessellation=4, radiosity_patches=256, hemicube_resolution=32, radiosity_tolerance=1e-3
)


@pytest.fixture(scope="module")
def cornell():
    scene = load_scene(SCENE)
    reference = render_reference(scene, "gi", spp=1024, seed=0, cache_dir=default_cache_dir(), progress=False)
    return scene, reference, precompute(scene, SETTINGS)


def test_cornell_box_radiosity_approaches_the_path_traced_reference(cornell):
    scene, reference, baked = cornell
    noise = float(np.mean(reference.variance_of_mean / (reference.radiance.astype(np.float64) ** 2 + 1e-2)))
    local = relmse(reference.radiance, render(scene, SETTINGS).radiance).value
    errors = {
        mode: relmse(
            reference.radiance, render(scene, SETTINGS.replace(indirect=mode), radiosity=baked).radiance
        ).value
        for mode in ("vertex", "lightmap")
    }
    print(
        f"\nCornell box 128^2, {baked.patches.count} patches, hemicube 32, "
        f"{baked.stats['iterations']} shots, {baked.stats['seconds']['total']:.1f} s: relMSE vertex "
        f"{errors['vertex']:.4f}, light map {errors['lightmap']:.4f}, local model {local:.4f}, "
        f"reference noise ~{noise:.1e}; energy error {baked.stats['energy_error']:.1e}"
    )
    assert baked.stats["converged"]
    assert errors["vertex"] <= 0.02
    assert errors["lightmap"] <= 0.025
    assert local > 10 * errors["vertex"]  # the comparison has the power to tell the two apart


def test_cornell_box_solution_conserves_energy(cornell):
    _, _, baked = cornell
    stats = baked.stats
    balance = (
        np.array(stats["input_power"])
        - np.array(stats["absorbed_power"])
        - np.array(stats["escaped_power"])
        - np.array(stats["unshot_power"])
    )
    # The box is open towards the camera: part of the light escapes; the rest is absorbed.
    assert (np.array(stats["escaped_power"]) > 0).all()
    np.testing.assert_allclose(balance, 0.0, atol=1e-9 * max(stats["input_power"]))
    assert stats["final_fraction"] < 1e-3
