"""Tests for comparison.gap.chain: the telescoping decomposition adds up, closed cases, the ambient fit.

Independent checks: totals are recomputed with comparison.measures.metrics (relmse, mse), not with the
code under test; closed forms are worked out by hand in each test.
"""

from __future__ import annotations

import numpy as np
import pytest

from comparison.gap.chain import ChainImage, decompose, fit_ambient, relmse_weights
from comparison.measures.metrics import mse, relmse
from comparison.study.variants import physical_scene, with_ambient
from localillum.scenefile import parse_scene


def _chain(images, variances=None):
    variances = variances or [None] * len(images)
    return [
        ChainImage(f"I{k}", f"image {k}", im, var)
        for k, (im, var) in enumerate(zip(images, variances, strict=True))
    ]


def _random_chain(seed=0, shape=(9, 11, 3), n=6):
    rng = np.random.default_rng(seed)
    return [rng.uniform(0.0, 2.0, shape) for _ in range(n)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shares_add_up_to_metrics_totals(seed):
    images = _random_chain(seed)
    gap = decompose(_chain(images))
    expected_relmse = relmse(images[-1], images[0]).value
    expected_mse = mse(images[-1], images[0]).value
    assert gap.total_relmse == pytest.approx(expected_relmse, rel=1e-12)
    assert sum(s.relmse_share for s in gap.steps) == pytest.approx(expected_relmse, rel=1e-10)
    assert sum(s.mse_share for s in gap.steps) == pytest.approx(expected_mse, rel=1e-10)
    assert sum(s.mean_signed for s in gap.steps) == pytest.approx(
        float(np.mean(images[0] - images[-1])), abs=1e-12
    )
    assert sum(s.fraction for s in gap.steps) == pytest.approx(1.0, rel=1e-10)
    per_pixel = sum(s.error_signed for s in gap.steps)
    np.testing.assert_allclose(per_pixel, images[0] - images[-1], rtol=0, atol=1e-13)
    assert gap.adds_up
    assert [s.key for s in gap.steps] == ["interpolation", "brdf", "mapping", "shadows", "indirect"]


def test_float32_images_add_up_within_tolerance():
    images = [im.astype(np.float32) for im in _random_chain(5, shape=(64, 64, 3))]
    gap = decompose(_chain(images), tolerance=1e-9)
    assert gap.adds_up
    assert gap.closure_relmse <= 1e-9 * gap.total_relmse


def test_single_cause_takes_everything():
    base = np.full((4, 5, 3), 0.5)
    images = [base + 0.2, base + 0.2, base + 0.2, base + 0.2, base + 0.2, base]  # only the last step
    gap = decompose(_chain(images))
    fractions = [s.fraction for s in gap.steps]
    assert fractions == pytest.approx([0, 0, 0, 0, 1])
    # w = 1 / (0.25 + 0.01); e = 0.2 everywhere
    assert gap.total_relmse == pytest.approx(0.04 / 0.26)
    assert gap.step("indirect").mean_signed == pytest.approx(0.2)


def test_disjoint_causes_split_by_their_own_error():
    # Two causes in disjoint pixels: cross terms vanish, each share = its stand-alone relMSE.
    truth = np.full((2, 2, 3), 1.0)
    a = np.zeros_like(truth)
    a[0, 0] = 0.3
    b = np.zeros_like(truth)
    b[1, 1] = -0.6
    images = [truth + a + b, truth + a + b, truth + b, truth + b, truth, truth]
    gap = decompose(_chain(images))
    w = 1.0 / 1.01
    assert gap.step("brdf").relmse_share == pytest.approx(w * 0.09 * 3 / 12)
    assert gap.step("shadows").relmse_share == pytest.approx(w * 0.36 * 3 / 12)
    assert gap.step("brdf").relmse_share == pytest.approx(gap.step("brdf").standalone_relmse)
    assert gap.step("brdf").mean_signed == pytest.approx(0.3 / 4)
    assert gap.step("shadows").mean_signed == pytest.approx(-0.6 / 4)
    assert gap.step("interpolation").relmse_share == 0


def test_cancelling_causes_get_opposite_shares():
    truth = np.full((3, 3, 3), 0.5)
    d = np.full_like(truth, 0.1)
    # step 0 adds +2d of error, step 3 removes d: total e = d; c_0 = 2 w d^2, c_3 = -w d^2.
    images = [truth + d, truth - d, truth - d, truth - d, truth, truth]
    gap = decompose(_chain(images))
    w = 1.0 / (0.25 + 0.01)
    assert gap.step("interpolation").relmse_share == pytest.approx(2 * w * 0.01)
    assert gap.step("shadows").relmse_share == pytest.approx(-w * 0.01)
    assert gap.step("interpolation").fraction == pytest.approx(2.0)
    assert gap.adds_up


def test_noise_terms_from_variances():
    images = _random_chain(3, shape=(4, 4, 3))
    var = [None, None, None, np.full((4, 4, 3), 1e-3), np.full((4, 4, 3), 2e-3), np.full((4, 4, 3), 4e-3)]
    gap = decompose(_chain(images, var))
    w = relmse_weights(images[-1])
    assert gap.noise_bias_relmse == pytest.approx(float(np.mean(w * 4e-3)))
    assert gap.step("mapping").noise_relmse == pytest.approx(float(np.mean(w * 1e-3)))
    assert gap.step("indirect").noise_relmse == pytest.approx(float(np.mean(w * 6e-3)))
    assert gap.step("interpolation").noise_relmse == 0


def test_bad_input_is_refused():
    images = _random_chain(0, shape=(3, 3, 3))
    broken = list(images)
    broken[2] = broken[2].copy()
    broken[2][0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        decompose(_chain(broken))
    with pytest.raises(ValueError, match="shape"):
        decompose(_chain([*images[:-1], np.zeros((3, 4, 3))]))
    with pytest.raises(ValueError, match="at least 2"):
        decompose(_chain(images[:1]))


def test_fit_ambient_recovers_a_known_ambient():
    rng = np.random.default_rng(4)
    base = rng.uniform(0, 1, (6, 7, 3))
    basis = rng.uniform(0.1, 0.9, (6, 7, 3))  # k_a per pixel
    truth = base + 0.37 * basis
    fit = fit_ambient(image_true=truth, base=base, basis=basis, scene_ambient=np.zeros(3))
    assert fit.best_ambient == pytest.approx(0.37, rel=1e-12)
    assert fit.relmse_best == pytest.approx(0.0, abs=1e-20)
    assert fit.recovered == pytest.approx(1.0)
    assert fit.relmse_scene == pytest.approx(fit.relmse_without)
    assert fit.relmse_without == pytest.approx(relmse(truth, base).value)


def test_fit_ambient_per_channel_and_clamped_at_zero():
    base = np.full((2, 2, 3), 0.5)
    basis = np.full((2, 2, 3), 0.5)
    truth = base + basis * np.array([0.2, 0.4, -0.3])  # blue would need a negative ambient
    fit = fit_ambient(image_true=truth, base=base, basis=basis, scene_ambient=np.array([0.1, 0.1, 0.1]))
    assert fit.best_ambient_rgb == pytest.approx((0.2, 0.4, 0.0))
    assert fit.best_ambient >= 0
    # the grey optimum in these uniform weights is the weighted mean of the per-channel optima
    w = 1.0 / (truth[0, 0] ** 2 + 1e-2)
    expected = max(0.0, float(np.sum(w * np.array([0.2, 0.4, -0.3])) / np.sum(w)))
    assert fit.best_ambient == pytest.approx(expected)
    assert fit.relmse_best_rgb <= fit.relmse_best <= fit.relmse_without


TINY = {
    "name": "tiny_box",
    "camera": {"origin": [0, 1, 3.2], "target": [0, 1, 0], "fov": 45, "width": 24, "height": 24},
    "materials": {
        "white": {"k_d": 0.7},
        "red": {"k_d": [0.6, 0.05, 0.05]},
        "shiny": {"k_d": 0.4, "k_s": 0.5, "shininess": 20},
    },
    "shapes": [
        {
            "type": "rectangle",
            "material": "white",
            "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}],
        },
        {"type": "rectangle", "material": "white", "transform": [{"translate": [0, 1, -1]}]},
        {
            "type": "rectangle",
            "material": "red",
            "transform": [{"rotate": {"axis": [0, 1, 0], "angle": 90}}, {"translate": [-1, 1, 0]}],
        },
        {"type": "sphere", "material": "shiny", "center": [0.2, 0.4, 0.0], "radius": 0.4},
    ],
    "lights": [
        {"type": "point", "position": [0, 1.8, 0.6], "intensity": 1.0},
        {"type": "ambient", "intensity": 0.05},
    ],
}


def test_physical_variant_uses_the_reference_mapping():
    scene = parse_scene(TINY)
    physical, notes = physical_scene(scene)
    shiny = physical.materials["shiny"]
    assert shiny.normalization == "physical"
    np.testing.assert_allclose(shiny.k_s, 0.5 * 2 / 22)  # k_s' = 2 k_s / (n + 2)
    np.testing.assert_array_equal(shiny.k_d, scene.materials["shiny"].k_d)
    assert len(notes) == 1 and "shiny" in notes[0]
    assert physical.content_hash() != scene.content_hash()
    none = with_ambient(scene, None)
    assert not np.any(none.ambient)
    assert with_ambient(scene, 1.0).ambient.tolist() == [1.0, 1.0, 1.0]


def test_real_tiny_scene_chain_adds_up():
    """A real chain: rasterizer images I0..I2 and Mitsuba references I3..I5 of a tiny box."""
    pytest.importorskip("mitsuba")
    from localillum.render import render
    from localillum.settings import RenderSettings
    from reference.render import render_reference

    scene = parse_scene(TINY)
    physical, _ = physical_scene(scene)
    i0 = render(scene, RenderSettings(shading="gouraud", tessellation=8)).radiance
    i1 = render(scene, RenderSettings(shading="phong", tessellation=64)).radiance
    i2 = render(physical, RenderSettings(shading="phong", tessellation=64)).radiance
    refs = [
        render_reference(scene, integrator, spp=16, seed=0, cache_dir=False, progress=False)
        for integrator in ("unshadowed", "direct", "gi")
    ]
    chain = [ChainImage("empirical", "", i0), ChainImage("fine", "", i1), ChainImage("physical", "", i2)]
    chain += [ChainImage(r.integrator, "", r.radiance, r.variance_of_mean) for r in refs]
    gap = decompose(chain, tolerance=1e-6)
    assert gap.adds_up
    assert sum(s.relmse_share for s in gap.steps) == pytest.approx(
        relmse(refs[-1].radiance, i0).value, rel=1e-6
    )
    # GI adds light in a closed-ish diffuse box: the indirect step makes the empirical image darker.
    assert gap.step("indirect").mean_signed < 0
    # Shadows remove light: the unshadowed image is brighter than the shadowed one.
    assert gap.step("shadows").mean_signed > 0


def test_excluded_pixels_leave_every_mean():
    images = _random_chain(7, shape=(6, 6, 3))
    images[0] = images[0].copy()
    images[0][2, 3] = 1e4  # e.g. a light source seen by the camera on one side only
    exclude = np.zeros((6, 6), dtype=bool)
    exclude[2, 3] = True
    gap = decompose(_chain(images), exclude=exclude)
    assert gap.total_relmse == pytest.approx(relmse(images[-1], images[0], exclude=exclude).value, rel=1e-12)
    assert sum(s.relmse_share for s in gap.steps) == pytest.approx(gap.total_relmse, rel=1e-10)
    assert gap.adds_up
    keep = ~exclude
    assert gap.total_mean_signed == pytest.approx(float(np.mean((images[0] - images[-1])[keep])))
    base = np.full((6, 6, 3), 0.2)
    basis = np.full((6, 6, 3), 0.5)
    truth = base + 0.3 * basis
    truth[2, 3] = 50.0
    fit = fit_ambient(image_true=truth, base=base, basis=basis, scene_ambient=np.zeros(3), exclude=exclude)
    assert fit.best_ambient == pytest.approx(0.3)
    assert fit.relmse_best == pytest.approx(0.0, abs=1e-20)
    # The errors are those of the included pixels alone (mean over them, not over the image).
    assert fit.relmse_without == pytest.approx(relmse(truth, base, exclude=exclude).value, rel=1e-12)
    assert fit.relmse_scene == pytest.approx(fit.relmse_without, rel=1e-12)
