"""The Cornell box drawn by the rasterizer with precomputed radiosity, against Mitsuba's path tracer.

A diffuse scene is where radiosity is exact in the limit of fine patches and hemicubes, so the
raster image with ``indirect = "vertex"`` must approach the converged GI reference
(``reference.render.render_reference(scene, "gi")``, 1024 spp, in the session's temporary cache;
its own noise contributes ~3e-4 to relMSE, measured from its batch variance). Stated operating
point (issue 24): at most 300 patches (target 300: 284 drawn), hemicube 64, progressive shooting
with reciprocal rows to an unshot fraction of 1e-3. Two boxes: the published one and a variant
with other wall colours (blue and yellow instead of green and red). The pixels where the camera
sees the light (dilated by one pixel) are left out, as on the report's pages
(``comparison.analysis.emitter_mask``).

Measured (2 shared cores): relMSE 0.0156 (published) and 0.0170 (variant) with vertex values;
image means 0.991 and 0.993 of the reference's (the reference's own per-pixel RMS relative noise
is ~0.017; the noise of its image mean ~1e-4, which the bias does exceed: it is discretisation,
and it falls with the patch count, 0.996 at 1020 patches).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from comparison.analysis.scene import emitter_mask
from comparison.measures.metrics import relmse
from localillum import RenderSettings, load_scene, render
from localillum.radiosity.precompute import precompute
from localillum.scenefile import parse_scene
from reference.cache import default_cache_dir
from reference.render import relative_noise, render_reference

SCENE = Path(__file__).resolve().parents[2] / "scenes" / "cornell_box.toml"
SETTINGS = RenderSettings(
    shading="gouraud", tessellation=4, radiosity_patches=300, hemicube_resolution=64, radiosity_tolerance=1e-3
)
# The variant: blue instead of green, yellow instead of red (the white walls and the light as published).
VARIANT = {"green": [0.08, 0.12, 0.6], "red": [0.75, 0.65, 0.08]}


def _variant():
    raw = tomllib.loads(SCENE.read_text())
    for name, k_d in VARIANT.items():
        raw["materials"][name]["k_d"] = k_d
    raw["name"] = "cornell_variant"
    return parse_scene(raw, source=str(SCENE), base_dir=SCENE.parent)


@pytest.fixture(scope="module", params=["published", "variant"])
def cornell(request):
    scene = load_scene(SCENE) if request.param == "published" else _variant()
    reference = render_reference(scene, "gi", spp=1024, seed=0, cache_dir=default_cache_dir(), progress=False)
    return request.param, scene, reference, precompute(scene, SETTINGS)


@pytest.mark.slow  # ~20 s per box: the GI reference (1024 spp) and the precomputation
def test_cornell_box_radiosity_approaches_the_path_traced_reference(cornell):
    name, scene, reference, baked = cornell
    truth = reference.radiance.astype(np.float64)
    images = {
        mode: render(scene, SETTINGS.replace(indirect=mode), radiosity=baked)
        for mode in ("vertex", "lightmap")
    }
    exclude = emitter_mask(images["vertex"], scene)
    errors = {mode: relmse(truth, image.radiance, exclude=exclude).value for mode, image in images.items()}
    local = relmse(truth, render(scene, SETTINGS).radiance, exclude=exclude).value
    keep = ~exclude
    bias = float(images["vertex"].radiance[keep].astype(np.float64).mean() / truth[keep].mean() - 1.0)
    noise = relative_noise(reference, exclude=exclude)
    print(
        f"\nCornell box ({name}) 128^2, {baked.patches.count} patches, hemicube 64, "
        f"{baked.stats['iterations']} shots, {baked.stats['seconds']['total']:.1f} s: relMSE vertex "
        f"{errors['vertex']:.4f}, light map {errors['lightmap']:.4f}, local model {local:.4f}; image "
        f"mean bias {bias:+.2%} (reference RMS relative noise {noise:.3f}); energy error "
        f"{baked.stats['energy_error']:.1e}"
    )
    assert baked.stats["converged"] and baked.patches.count <= 300
    assert errors["vertex"] <= 0.02
    assert errors["lightmap"] <= 0.025
    assert abs(bias) < noise  # no mean bias beyond the reference's per-pixel noise
    assert local > 10 * errors["vertex"]  # the comparison has the power to tell the two apart


@pytest.mark.slow
def test_cornell_box_solution_conserves_energy(cornell):
    _, _, _, baked = cornell
    stats = baked.stats
    balance = (
        np.array(stats["input_power"])
        - np.array(stats["absorbed_power"])
        - np.array(stats["escaped_power"])
        - np.array(stats["unshot_power"])
    )
    # The box is open towards the camera: part of the light escapes; the rest is absorbed.
    assert (np.array(stats["escaped_power"]) > 0).all()
    np.testing.assert_allclose(balance, 0.0, atol=1e-12 * max(stats["input_power"]))
    assert stats["final_fraction"] < 1e-3
