"""Regression against golden EXRs (tests/goldens/, written by ``python tests/regenerate_goldens.py``):
the rasterizer's, each checked against OpenGL when written, compared with a tight tolerance; and
Mitsuba references, each checked against a closed form when written, compared with the
variance-aware z-test. The header's golden_provenance says how closely each was checked. A
failure writes image / golden / difference (and p-value) EXRs and PNGs into
test-artifacts/goldens/ and names them."""

from pathlib import Path

import pytest
from support.golden_cases import (
    CASES,
    GOLDEN_DIR,
    REFERENCE_CASES,
    REFERENCE_TEST_SPP,
    case_scene,
    reference_case_scene,
)

from comparison.measures.regression import compare_to_golden, compare_to_golden_ztest, read_golden
from localillum import render

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts" / "goldens"


@pytest.mark.parametrize("name", sorted(CASES))
def test_rasterizer_matches_golden(name):
    scene_name, settings = CASES[name]
    path = GOLDEN_DIR / f"{name}.exr"
    _, _, header = read_golden(path)
    assert "OpenGL" in header["golden_provenance"]
    image = render(case_scene(scene_name), settings)
    # Tight: the rasterizer is deterministic; the slack only absorbs last-bit differences of
    # NumPy builds (transcendental functions, summation order of einsum).
    compare_to_golden(
        golden_path=path, image_test=image.radiance, atol=1e-6, rtol=1e-5, out_dir=ARTIFACTS, name=name
    )


@pytest.mark.parametrize("name", sorted(REFERENCE_CASES))
def test_reference_matches_golden_under_the_z_test(name):
    from reference.render import render_reference
    from reference.variant import select_variant

    if select_variant() == "scalar_rgb":
        pytest.skip("only Mitsuba's scalar variant works here: the Python plugins are too slow")
    scene_name, integrator = REFERENCE_CASES[name]
    path = GOLDEN_DIR / f"{name}.exr"
    _, variance, header = read_golden(path)
    assert "closed form" in header["golden_provenance"] and variance is not None
    reference = render_reference(
        reference_case_scene(scene_name),
        integrator,
        spp=REFERENCE_TEST_SPP,
        seed=11,
        cache_dir=None,
        progress=False,
    )
    # Noisy against noisy: the z-test sums both variances of the mean.
    compare_to_golden_ztest(
        golden_path=path,
        image_test=reference.radiance,
        out_dir=ARTIFACTS,
        name=name,
        variance_test=reference.variance_of_mean,
    )
