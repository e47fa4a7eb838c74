"""Tests for comparison.measures.metrics: closed forms, library cross-checks, the z-test, silhouette bands."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.stats

from comparison.measures.metrics import (
    METRICS,
    compute_metrics,
    delta_e2000,
    evaluate_metrics,
    flip,
    flip_hdr,
    flip_ldr,
    mitsuba_variance_floor,
    mse,
    psnr,
    relmse,
    silhouette_band,
    ssim,
    z_test,
)


def _smooth_image(h=32, w=40, seed=0):
    """A smooth positive HDR-ish image with some structure (values ~0.05..1.2)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w] / max(h, w)
    base = np.stack([0.6 + 0.5 * np.sin(6 * x + 1), 0.5 + 0.4 * np.cos(5 * y), 0.3 + 0.25 * x * y], -1)
    return np.clip(base + 0.02 * rng.random((h, w, 3)), 0.05, None)


# ---------------------------------------------------------------------------------------------
# identical images


def test_identical_images_give_perfect_scores():
    image = _smooth_image()
    values = compute_metrics(image, image.copy())
    assert set(values) == set(METRICS)
    assert values["mse"] == 0.0
    assert values["relmse"] == 0.0
    assert values["psnr"] == math.inf
    assert values["ssim"] == pytest.approx(1.0, abs=1e-12)
    assert values["delta_e2000"] == pytest.approx(0.0, abs=1e-9)
    assert values["flip_hdr"] == 0.0
    assert values["flip_ldr"] == 0.0
    for name, result in evaluate_metrics(image, image).items():
        assert result.error_map.shape == image.shape[:2], name
        assert result.higher_is_better == (name in ("psnr", "ssim"))


# ---------------------------------------------------------------------------------------------
# closed forms for the pixel-wise metrics


@pytest.mark.parametrize("offset", [0.01, 0.1, 0.5])
def test_constant_offset_closed_forms(offset):
    r = np.full((8, 8, 3), 0.2)
    r[..., 1] = 0.6
    t = r + offset
    assert mse(r, t).value == pytest.approx(offset**2, rel=1e-12)
    assert psnr(r, t).value == pytest.approx(-20 * math.log10(offset), rel=1e-12)
    expected_rel = np.mean([offset**2 / (0.04 + 1e-2), offset**2 / (0.36 + 1e-2), offset**2 / (0.04 + 1e-2)])
    assert relmse(r, t).value == pytest.approx(expected_rel, rel=1e-12)
    # relMSE divides by the reference, not the test image
    assert relmse(t, r).value != pytest.approx(expected_rel, rel=1e-6)


def test_psnr_peak_is_fixed_not_the_image_maximum():
    r = np.full((4, 4, 3), 10.0)  # far above the peak
    t = r + 0.1
    assert psnr(r, t).value == pytest.approx(20.0, rel=1e-12)  # 10 log10(1 / 0.01)
    assert psnr(r, t, peak=10.0).value == pytest.approx(40.0, rel=1e-12)


def test_error_maps_are_per_pixel():
    r = np.zeros((3, 4, 3))
    t = r.copy()
    t[1, 2] = [0.3, 0.0, 0.0]
    expected = np.zeros((3, 4))
    expected[1, 2] = 0.09 / 3
    np.testing.assert_allclose(mse(r, t).error_map, expected, atol=1e-15)
    np.testing.assert_allclose(relmse(r, t).error_map, expected / 1e-2, rtol=1e-12)


# ---------------------------------------------------------------------------------------------
# SSIM


def test_ssim_matches_scikit_image_and_drops_with_noise():
    from skimage.metrics import structural_similarity

    from localillum.imageio import to_display_srgb

    r = _smooth_image()
    rng = np.random.default_rng(5)
    previous = 1.0
    for sigma in (0.01, 0.05, 0.2):
        t = np.clip(r + sigma * rng.standard_normal(r.shape), 0, None)
        value = ssim(r, t).value
        reference = structural_similarity(
            to_display_srgb(r), to_display_srgb(t), data_range=1.0, channel_axis=-1
        )
        assert value == pytest.approx(reference, rel=1e-12)
        assert value < previous
        previous = value


def test_ssim_refuses_tiny_images():
    with pytest.raises(ValueError, match="at least 7x7"):
        ssim(np.zeros((5, 9, 3)), np.zeros((5, 9, 3)))


# ---------------------------------------------------------------------------------------------
# CIEDE2000


# Sharma, Wu & Dalal (2005), "The CIEDE2000 color-difference formula: implementation notes,
# supplementary test data and mathematical observations", Table 1, pairs 1, 7, 17 and 25.
SHARMA_PAIRS = [
    ((50.0000, 2.6772, -79.7751), (50.0000, 0.0000, -82.7485), 2.0425),
    ((50.0000, 0.0000, 0.0000), (50.0000, -1.0000, 2.0000), 2.3669),
    ((50.0000, 2.5000, 0.0000), (73.0000, 25.0000, -18.0000), 27.1492),
    ((60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
]


@pytest.mark.parametrize(("lab_1", "lab_2", "expected"), SHARMA_PAIRS)
def test_colour_delta_e_2000_reproduces_sharma_table(lab_1, lab_2, expected):
    import colour

    value = colour.delta_E(np.array(lab_1), np.array(lab_2), method="CIE 2000")
    assert float(value) == pytest.approx(expected, abs=5e-5)


def test_delta_e2000_pipeline_against_published_srgb_primaries():
    import colour

    # CIELAB (D65) of the sRGB primaries, as tabulated by B. Lindbloom's RGB/XYZ matrices page:
    # white (100, 0, 0), red (53.2408, 80.0925, 67.2032), green (87.7347, -86.1827, 83.1793).
    white = np.ones((7, 7, 3))
    red = np.zeros((7, 7, 3))
    red[..., 0] = 1.0
    green = np.zeros((7, 7, 3))
    green[..., 1] = 1.0
    for image, lab in ((red, (53.2408, 80.0925, 67.2032)), (green, (87.7347, -86.1827, 83.1793))):
        expected = float(colour.delta_E(np.array([100.0, 0, 0]), np.array(lab), method="CIE 2000"))
        result = delta_e2000(white, image)
        assert result.value == pytest.approx(expected, abs=0.05)
        np.testing.assert_allclose(result.error_map, result.value, rtol=1e-12)


def test_delta_e2000_uses_the_display_tone_map():
    a = np.full((7, 7, 3), 2.0)
    b = np.full((7, 7, 3), 3.0)
    assert delta_e2000(a, b).value == pytest.approx(0.0, abs=1e-9)  # both clip to white
    assert delta_e2000(a, b, tonemap="reinhard").value > 1.0
    assert delta_e2000(a, b, exposure=-2.0).value > 1.0  # 0.5 vs 0.75 after -2 stops


# ---------------------------------------------------------------------------------------------
# FLIP


@pytest.mark.parametrize("metric", [flip_hdr, flip_ldr])
def test_flip_is_zero_for_identical_and_grows_with_perturbation(metric):
    r = _smooth_image()
    rng = np.random.default_rng(6)
    direction = rng.standard_normal(r.shape)
    values = []
    for amplitude in (0.0, 0.01, 0.03, 0.1, 0.3):
        t = np.clip(r + amplitude * direction, 0, None)
        values.append(metric(r, t).value)
    assert values[0] == 0.0
    assert all(b > a for a, b in itertools.pairwise(values)), values


def test_flip_mean_equals_flip_evaluators_own_mean():
    import flip_evaluator

    r = _smooth_image().astype(np.float32)
    t = (r * 1.15).astype(np.float32)
    _, mean_hdr, _ = flip_evaluator.evaluate(r, t, "HDR")
    assert flip_hdr(r, t).value == pytest.approx(mean_hdr, rel=1e-5)


def test_flip_guards_instead_of_letting_flip_evaluator_exit():
    black = np.zeros((16, 16, 3))
    # flip-evaluator would exit() the process on this reference; we raise first.
    with pytest.raises(ValueError, match="peak luminance"):
        flip_hdr(black, black + 0.1)
    with pytest.raises(ValueError, match="both start_exposure and stop_exposure"):
        flip_hdr(black, black, start_exposure=0.0)
    with pytest.raises(ValueError, match="start <= stop"):
        flip_hdr(black, black, start_exposure=1.0, stop_exposure=0.0)
    with pytest.raises(ValueError, match="negative"):
        flip_hdr(black + 0.5, black - 0.1)
    with pytest.raises(ValueError, match="'HDR' or 'LDR'"):
        flip(black, black, mode="SDR")
    # an explicit exposure bracket makes an all-black reference measurable
    assert flip_hdr(black, black + 0.1, start_exposure=0.0, stop_exposure=1.0).value > 0


# ---------------------------------------------------------------------------------------------
# exclusion mask, registry and bad input


def test_exclude_removes_pixels_from_every_summary():
    r = _smooth_image(24, 24)
    t = r.copy()
    t[8:12, 10:16] += 5.0  # a broken block
    exclude = np.zeros(r.shape[:2], bool)
    exclude[6:14, 8:18] = True  # covers the block and the SSIM/FLIP filter support around it
    masked = compute_metrics(r, t, exclude=exclude)
    unmasked = compute_metrics(r, t)
    assert masked["mse"] == 0.0 and masked["relmse"] == 0.0 and masked["psnr"] == math.inf
    assert masked["delta_e2000"] == pytest.approx(0.0, abs=1e-9)
    assert unmasked["mse"] > 0.1 and unmasked["delta_e2000"] > 0.1
    assert masked["ssim"] > unmasked["ssim"]
    assert masked["flip_hdr"] < unmasked["flip_hdr"]
    with pytest.raises(ValueError, match="every pixel"):
        mse(r, t, exclude=np.ones(r.shape[:2], bool))
    with pytest.raises(ValueError, match="bool"):
        mse(r, t, exclude=np.zeros(r.shape[:2], int))


def test_compute_metrics_selects_names_and_refuses_unknown():
    r = _smooth_image(8, 8)
    assert set(compute_metrics(r, r, names=["mse", "psnr"])) == {"mse", "psnr"}
    with pytest.raises(ValueError, match=r"unknown metric.*'lpips'"):
        compute_metrics(r, r, names=["lpips"])


@pytest.mark.parametrize("name", sorted(METRICS))
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_inputs_raise(name, bad):
    r = _smooth_image(8, 8)
    t = r.copy()
    t[2, 3, 1] = bad
    with pytest.raises(ValueError, match="image_test: 1 non-finite"):
        METRICS[name](r, t)


def test_shape_errors():
    with pytest.raises(ValueError, match="expected \\(H, W, 3\\)"):
        mse(np.zeros((4, 4)), np.zeros((4, 4)))
    with pytest.raises(ValueError, match="equal shapes"):
        mse(np.zeros((4, 4, 3)), np.zeros((4, 5, 3)))


# ---------------------------------------------------------------------------------------------
# z-test


def _noisy_pair(h=64, w=64, seed=7, sigma=0.02):
    rng = np.random.default_rng(seed)
    reference = _smooth_image(h, w, seed)
    variance = np.full(reference.shape, sigma**2) * (0.5 + rng.random(reference.shape))
    return rng, reference, variance


def test_z_test_accepts_image_drawn_from_the_reference_noise_model():
    rng, reference, variance = _noisy_pair()
    image = reference + rng.standard_normal(reference.shape) * np.sqrt(variance)
    result = z_test(
        image_true=reference, image_test=image, variance_true=variance, min_variance_of_mean=1e-12
    )
    assert result.passed
    # Sidak: under the null, P(any rejection) = alpha = 1 %, so this seeded draw has none.
    assert result.accepted_fraction == 1.0
    assert result.n_tests == reference.size
    assert result.alpha_per_test == pytest.approx(1 - 0.99 ** (1 / reference.size), rel=1e-9)
    # p-values of a correct noise model are uniform on [0, 1]
    assert scipy.stats.kstest(result.p_value.ravel(), "uniform").pvalue > 1e-3
    # without the correction, the rejection rate is alpha (binomial bound: 5 sigma)
    plain = z_test(
        image_true=reference,
        image_test=image,
        variance_true=variance,
        min_variance_of_mean=1e-12,
        sidak=False,
    )
    n, rate = plain.n_tests, 1 - plain.accepted_fraction
    assert abs(rate - 0.01) < 5 * math.sqrt(0.01 * 0.99 / n)


def test_z_test_rejects_a_biased_image():
    rng, reference, variance = _noisy_pair()
    image = reference + rng.standard_normal(reference.shape) * np.sqrt(variance) + 0.15
    result = z_test(
        image_true=reference, image_test=image, variance_true=variance, min_variance_of_mean=1e-12
    )
    assert not result.passed
    assert result.accepted_fraction < 0.5
    assert "FAILED" in result.summary()


def test_z_test_noisy_vs_noisy_adds_the_variances():
    rng, reference_mean, variance = _noisy_pair(100, 100, seed=8)
    reference = reference_mean + rng.standard_normal(variance.shape) * np.sqrt(variance)
    image = reference_mean + rng.standard_normal(variance.shape) * np.sqrt(variance)
    both = z_test(
        image_true=reference,
        image_test=image,
        variance_true=variance,
        variance_test=variance,
        min_variance_of_mean=1e-12,
        sidak=False,
    )
    one = z_test(
        image_true=reference,
        image_test=image,
        variance_true=variance,
        min_variance_of_mean=1e-12,
        sidak=False,
    )
    n = both.n_tests
    assert abs((1 - both.accepted_fraction) - 0.01) < 5 * math.sqrt(0.01 * 0.99 / n)
    # ignoring the image's own noise understates the variance by 2: rate = P(|Z| > 2.576 / sqrt 2)
    expected = 2 * scipy.stats.norm.sf(scipy.stats.norm.isf(0.005) / math.sqrt(2))
    assert abs((1 - one.accepted_fraction) - expected) < 5 * math.sqrt(expected * (1 - expected) / n)


def test_z_test_matches_mitsubas_formula_and_floor():
    rng = np.random.default_rng(9)
    spp = 64
    reference = rng.random((16, 16, 3))
    sample_variance = rng.random((16, 16, 3)) * 1e-3
    sample_variance[:4] = 0.0  # pixels whose samples were all equal
    image = reference + rng.standard_normal(reference.shape) * 0.003
    result = z_test(
        image_true=reference,
        image_test=image,
        variance_true=sample_variance / spp,
        min_variance_of_mean=mitsuba_variance_floor(spp),
    )
    # Mitsuba's form, per-sample variance with the 1e-4 floor
    z_mitsuba = np.abs(image - reference) * np.sqrt(spp / np.maximum(sample_variance, 1e-4))
    np.testing.assert_allclose(result.z, z_mitsuba, rtol=1e-12)
    np.testing.assert_allclose(result.p_value, 2 * scipy.stats.norm.sf(z_mitsuba), rtol=1e-9, atol=1e-300)
    assert mitsuba_variance_floor(spp) == 1e-4 / 64


def test_z_test_floor_decides_zero_variance_pixels():
    reference = np.full((8, 8, 3), 0.5)
    image = reference + 1e-5  # e.g. float rounding between two renderers
    zero = np.zeros_like(reference)
    assert z_test(
        image_true=reference, image_test=image, variance_true=zero, min_variance_of_mean=1e-8
    ).passed
    assert not z_test(
        image_true=reference, image_test=image, variance_true=zero, min_variance_of_mean=1e-14
    ).passed


def test_z_test_exclude_removes_pixels():
    rng, reference, variance = _noisy_pair(32, 32)
    image = reference + rng.standard_normal(reference.shape) * np.sqrt(variance)
    image[10:20, 5:9] += 1.0  # a silhouette the two sides place differently
    exclude = np.zeros(reference.shape[:2], bool)
    exclude[10:20, 5:9] = True
    assert not z_test(
        image_true=reference, image_test=image, variance_true=variance, min_variance_of_mean=1e-12
    ).passed
    result = z_test(
        image_true=reference,
        image_test=image,
        variance_true=variance,
        min_variance_of_mean=1e-12,
        exclude=exclude,
    )
    assert result.passed
    assert result.n_tests == (32 * 32 - 40) * 3
    assert (result.p_value[exclude] == 1.0).all() and (result.z[exclude] == 0.0).all()
    assert not result.tested[exclude].any()


def test_z_test_bad_input():
    a = np.zeros((4, 4, 3))
    with pytest.raises(ValueError, match="negative"):
        z_test(image_true=a, image_test=a, variance_true=a - 1, min_variance_of_mean=1e-8)
    with pytest.raises(ValueError, match="non-finite"):
        z_test(image_true=a, image_test=a + np.nan, variance_true=a, min_variance_of_mean=1e-8)
    with pytest.raises(ValueError, match="shape"):
        z_test(image_true=a[:2], image_test=a, variance_true=a, min_variance_of_mean=1e-8)
    with pytest.raises(ValueError, match="min_variance_of_mean"):
        z_test(image_true=a, image_test=a, variance_true=a, min_variance_of_mean=0.0)
    with pytest.raises(TypeError):
        z_test(image_true=a, image_test=a, variance_true=a)  # the floor must be chosen by the caller


# ---------------------------------------------------------------------------------------------
# silhouette band


def test_silhouette_band_on_a_hand_drawn_grid():
    ids = np.zeros((9, 9), int)
    ids[3:6, 3:6] = 5  # a 3x3 object in the middle
    band_1 = np.array(
        [
            [0, 0, 0, 0, 0, 0, 0, 0, 0],
            [0, 0, 0, 0, 0, 0, 0, 0, 0],
            [0, 0, 1, 1, 1, 1, 1, 0, 0],
            [0, 0, 1, 1, 1, 1, 1, 0, 0],
            [0, 0, 1, 1, 0, 1, 1, 0, 0],
            [0, 0, 1, 1, 1, 1, 1, 0, 0],
            [0, 0, 1, 1, 1, 1, 1, 0, 0],
            [0, 0, 0, 0, 0, 0, 0, 0, 0],
            [0, 0, 0, 0, 0, 0, 0, 0, 0],
        ],
        dtype=bool,
    )
    np.testing.assert_array_equal(silhouette_band(ids, 1), band_1)
    # width 2: the centre is 2 px from the background, the diagonal corner (1, 1) 2 px from (3, 3)
    band_2 = np.array(
        [
            [0, 0, 0, 0, 0, 0, 0, 0, 0],
            [0, 1, 1, 1, 1, 1, 1, 1, 0],
            [0, 1, 1, 1, 1, 1, 1, 1, 0],
            [0, 1, 1, 1, 1, 1, 1, 1, 0],
            [0, 1, 1, 1, 1, 1, 1, 1, 0],
            [0, 1, 1, 1, 1, 1, 1, 1, 0],
            [0, 1, 1, 1, 1, 1, 1, 1, 0],
            [0, 1, 1, 1, 1, 1, 1, 1, 0],
            [0, 0, 0, 0, 0, 0, 0, 0, 0],
        ],
        dtype=bool,
    )
    np.testing.assert_array_equal(silhouette_band(ids, 2), band_2)
    assert not silhouette_band(ids, 0).any()
    assert not silhouette_band(np.full((5, 5), 3), 2).any()  # the border is no id change


def test_silhouette_band_between_two_objects_and_bool_masks():
    ids = np.zeros((3, 6), int)
    ids[:, 3:] = 1
    expected = np.zeros((3, 6), bool)
    expected[:, 2:4] = True
    np.testing.assert_array_equal(silhouette_band(ids, 1), expected)
    np.testing.assert_array_equal(silhouette_band(ids.astype(bool), 1), expected)
    with pytest.raises(ValueError, match="integer or bool"):
        silhouette_band(ids.astype(float), 1)
    with pytest.raises(ValueError, match="width_px"):
        silhouette_band(ids, -1)


def test_flip_records_the_display_settings_of_ldr_only():
    """LDR-FLIP compares display images: its info states the exposure and tone map it used (the
    defaults: 0 stops, clip); HDR-FLIP works on linear radiance and has none."""
    rng = np.random.default_rng(5)
    a = rng.uniform(0.0, 1.0, (16, 16, 3))
    b = a * 1.1
    ldr = flip_ldr(a, b)
    assert (ldr.info["exposure"], ldr.info["tonemap"]) == (0.0, "clip")
    assert flip_ldr(a, b, exposure=1.0).info["exposure"] == 1.0
    assert "tonemap" not in flip_hdr(a, b).info and "exposure" not in flip_hdr(a, b).info
