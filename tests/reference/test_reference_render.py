"""Tests of reference.render (and the ``localillum reference`` command) against Mitsuba itself."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum.imageio import read_exr
from localillum.scenefile import parse_scene
from localillum_cli.main import main
from reference.mapping import Mapping
from reference.render import DEFAULT_BATCHES, batch_plan, converge, relative_noise, render_reference
from reference.result import Reference

ROOT = Path(__file__).resolve().parents[2]


def noisy_scene(width=32, height=32) -> dict:
    """A sphere on a floor under a small area light and an ambient environment: Monte Carlo
    noise in every covered pixel for the direct and GI integrators."""
    return {
        "camera": {"origin": [0, 1.0, 4.0], "target": [0, 0, 0], "fov": 45, "width": width, "height": height},
        "materials": {"d": {"k_d": [0.7, 0.5, 0.3]}, "f": {"k_d": 0.5}},
        "shapes": [
            {"type": "sphere", "material": "d", "radius": 0.7, "center": [0, 0.2, 0]},
            {
                "type": "rectangle",
                "material": "f",
                "transform": [
                    {"scale": 3},
                    {"rotate": {"axis": [1, 0, 0], "angle": -90}},
                    {"translate": [0, -0.5, 0]},
                ],
            },
        ],
        "lights": [
            {
                "type": "area",
                "radiance": 5.0,
                "transform": [{"scale": 0.4}, {"look_at": {"origin": [1, 2, 1], "target": [0, 0, 0]}}],
            },
            {"type": "ambient", "intensity": 0.2},
        ],
    }


@pytest.fixture(scope="module")
def scene():
    return parse_scene(noisy_scene())


def test_same_seed_is_bitwise_identical_and_another_seed_differs(scene):
    a = render_reference(scene, "gi", spp=32, seed=7, progress=False)
    b = render_reference(scene, "gi", spp=32, seed=7, progress=False)
    c = render_reference(scene, "gi", spp=32, seed=8, progress=False)
    assert a.radiance.tobytes() == b.radiance.tobytes()
    assert a.variance_of_mean.tobytes() == b.variance_of_mean.tobytes()
    assert a.key == b.key != c.key
    covered = a.coverage > 0
    assert (a.radiance[covered] != c.radiance[covered]).mean() > 0.9


def test_reference_fields(scene):
    ref = render_reference(scene, "direct", spp=20, seed=1, progress=False)
    assert isinstance(ref, Reference) and not ref.cache_hit
    assert ref.radiance.shape == (32, 32, 3) and ref.radiance.dtype == np.float32
    assert ref.variance_of_mean.shape == (32, 32, 3) and ref.variance_of_mean.dtype == np.float32
    assert ref.coverage.shape == (32, 32) and ref.coverage.dtype == np.float32
    assert ref.spp == 20 and ref.batches == 16 and ref.seed == 1 and ref.integrator == "direct"
    assert ref.variant.endswith("_rgb") and ref.mitsuba_version.startswith("3.")
    assert ref.scene_hash == scene.content_hash() and ref.seconds > 0
    assert isinstance(ref.mapping, Mapping)
    assert np.isfinite(ref.radiance).all() and (ref.variance_of_mean >= 0).all()
    assert ref.coverage.min() >= 0 and ref.coverage.max() <= 1


def test_variance_of_mean_predicts_the_spread_between_independent_references(scene):
    # a - b has variance var_a + var_b: its squared size must match the estimate on average.
    # Each estimate has K - 1 = 15 degrees of freedom, so z = (a - b) / sqrt(v_a + v_b) is close
    # to Student t with ~30: E[z^2] ~ 1.07, P(|z| > 4) ~ 4e-4.
    for integrator in ("direct", "gi"):
        a = render_reference(scene, integrator, spp=64, seed=0, progress=False)
        b = render_reference(scene, integrator, spp=64, seed=1, progress=False)
        d2 = (a.radiance.astype(np.float64) - b.radiance) ** 2
        v = a.variance_of_mean.astype(np.float64) + b.variance_of_mean
        noisy = v > 0
        assert noisy.mean() > 0.5
        ratio = d2[noisy].sum() / v[noisy].sum()
        z2 = d2[noisy] / v[noisy]
        print(
            f"{integrator}: sum (a - b)^2 / sum (v_a + v_b) = {ratio:.3f}, mean z^2 = {z2.mean():.3f}, "
            f"P(|z| > 4) = {(z2 > 16).mean():.4f}"
        )
        assert 0.75 < ratio < 1.33
        assert 0.85 < z2.mean() < 1.4
        assert (z2 > 16).mean() < 0.01
        # Pixels nothing is random in (the background) have exactly zero variance.
        background = a.coverage == 0
        assert (a.variance_of_mean[background] == 0).all()


def test_batch_plan():
    assert batch_plan(256) == [16] * 16
    assert batch_plan(20) == [2] * 4 + [1] * 12 and sum(batch_plan(1000)) == 1000
    assert batch_plan(5) == [1] * 5
    assert batch_plan(64, batches=8) == [8] * 8
    assert len(batch_plan(10**6)) == DEFAULT_BATCHES
    for bad in (1, 0, -4, 2.5, True):
        with pytest.raises(ValueError, match="spp"):
            batch_plan(bad)
    with pytest.raises(ValueError, match="batches"):
        batch_plan(64, batches=1)


def test_bad_arguments_are_refused(scene):
    with pytest.raises(ValueError, match="integrator must be one of"):
        render_reference(scene, "bdpt", spp=4)
    with pytest.raises(ValueError, match="seed"):
        render_reference(scene, "gi", spp=4, seed=-1)
    with pytest.raises(ValueError, match="spp"):
        render_reference(scene, "gi", spp=1)
    with pytest.raises(TypeError, match="Scene"):
        render_reference(noisy_scene(), "gi", spp=4)


def test_relative_noise_closed_form():
    radiance = np.full((2, 2, 3), 0.3, np.float32)
    variance = np.full((2, 2, 3), 1e-4, np.float32)
    ref = Reference(
        radiance,
        variance,
        np.ones((2, 2), np.float32),
        4,
        0,
        2,
        "gi",
        "scalar_rgb",
        "3",
        "h",
        "k",
        1.0,
        Mapping(()),
    )
    expected = math.sqrt(1e-4 / (0.09 + 1e-2))
    assert relative_noise(ref) == pytest.approx(expected, rel=1e-6)
    exclude = np.zeros((2, 2), bool)
    exclude[0, 0] = True
    assert relative_noise(ref, exclude=exclude) == pytest.approx(expected, rel=1e-6)
    with pytest.raises(ValueError):
        relative_noise(ref, exclude=np.ones((2, 2), bool))


def test_converge_stops_at_the_first_spp_that_meets_the_target(scene):
    target = 0.02
    reference, spp = converge(scene, "direct", target, start_spp=16, max_spp=4096, progress=False)
    noise = relative_noise(reference)
    half = render_reference(scene, "direct", spp=spp // 2, seed=0, progress=False)
    print(
        f"converged at {spp} spp: noise {noise:.4f}; at {spp // 2} spp: {relative_noise(half):.4f} "
        f"(target {target})"
    )
    assert reference.spp == spp and noise <= target
    assert relative_noise(half) > target  # "no further": half the samples would not have done
    with pytest.raises(ValueError):
        converge(scene, "direct", 0.0)


def test_cli_writes_exr_with_variance_and_a_preview(tmp_path, capsys):
    out = tmp_path / "ref.exr"
    argv = [
        "reference",
        str(ROOT / "scenes" / "lambert_sphere.toml"),
        "--integrator",
        "unshadowed",
        "--spp",
        "8",
        "--seed",
        "2",
        "--width",
        "24",
        "--height",
        "16",
        "--cache",
        str(tmp_path / "cache"),
        "-o",
        str(out),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "unshadowed, 8 spp" in printed and "mapping: exact" in printed
    channels, header = read_exr(out)
    assert channels["RGB"].shape == (16, 24, 3) and channels["var"].shape == (16, 24, 3)
    meta = header["localillum_reference"]
    assert meta["spp"] == 8 and meta["seed"] == 2 and meta["integrator"] == "unshadowed"
    assert out.with_suffix(".png").is_file()
    assert main(argv) == 0
    assert "cache hit" in capsys.readouterr().out


def test_cli_reports_the_mapping_notes_and_bad_arguments(tmp_path, capsys):
    out = tmp_path / "ref.exr"
    base = [
        "reference",
        str(ROOT / "scenes" / "attenuation_empirical.toml"),
        "--width",
        "16",
        "--height",
        "16",
        "--cache",
        str(tmp_path / "cache"),
        "-o",
        str(out),
    ]
    assert main([*base, "--integrator", "direct", "--spp", "4"]) == 0
    assert "not represented" in capsys.readouterr().out
    assert main([*base, "--spp", "1"]) == 2
    assert "spp must be an integer >= 2" in capsys.readouterr().err


def test_reference_ladder_inside_a_closed_diffuse_sphere():
    # rho = 0.5, I = pi I_p = pi at the centre of a unit sphere seen from inside: the direct
    # radiance is (rho / pi) I / r^2 = 0.5 everywhere and GI sums the geometric series
    # 0.5 / (1 - rho) = 1 (docs/FACTS.md, "Analytic checks").
    from comparison.measures.metrics import mitsuba_variance_floor, z_test

    scene = parse_scene(
        {
            "camera": {
                "origin": [0, 0, 0.3],
                "target": [0, 0, -1],
                "fov": 60,
                "width": 16,
                "height": 16,
                "near": 0.001,
            },
            "materials": {"d": {"k_d": 0.5}},
            "shapes": [{"type": "sphere", "material": "d", "flip_normals": True}],
            "lights": [{"type": "point", "position": [0, 0, 0], "intensity": 1.0}],
        }
    )
    for integrator, expected in (("unshadowed", 0.5), ("direct", 0.5), ("gi", 1.0)):
        ref = render_reference(scene, integrator, spp=256, seed=0, progress=False)
        result = z_test(
            image_true=ref.radiance,
            image_test=np.full(ref.radiance.shape, expected),
            variance_true=ref.variance_of_mean,
            min_variance_of_mean=mitsuba_variance_floor(ref.spp),
        )
        mean_error = abs(float(ref.radiance.mean()) - expected)
        standard_error = math.sqrt(ref.variance_of_mean[..., 0].mean() / ref.variance_of_mean[..., 0].size)
        print(
            f"{integrator}: mean {ref.radiance.mean():.5f} (expected {expected}, standard error "
            f"{standard_error:.2g}); {result.summary()}"
        )
        assert mean_error < 5 * standard_error + 1e-6, integrator
        if integrator == "gi":
            # Russian roulette makes a pixel's 256-sample mean skewed, not normal: most samples
            # stop early at ~0.977, a few carry boosted weights. Pixels that drew none of those
            # sit ~2 % low with a small estimated variance, so the per-pixel z-test is not valid
            # here (see the report); the image mean above is, and each pixel is within 5 %.
            assert np.abs(ref.radiance - expected).max() < 0.05
        else:
            assert result.passed, integrator


def test_area_light_is_seen_by_the_camera_with_its_radiance_like_the_rasterizer():
    from localillum import RenderSettings, render

    def scene(camera_z):
        return parse_scene(
            {
                "camera": {
                    "origin": [0, 0, camera_z],
                    "target": [0, 0, 0],
                    "fov": 40,
                    "width": 16,
                    "height": 16,
                },
                "lights": [{"type": "area", "radiance": [3.0, 2.0, 1.0], "transform": [{"scale": 0.5}]}],
            }
        )

    front = render_reference(scene(3.0), "gi", spp=16, seed=1, cache_dir=None, progress=False)
    raster = render(scene(3.0), RenderSettings())
    inside = (
        raster.coverage
        & (np.abs(np.arange(16) - 7.5)[:, None] < 3)
        & (np.abs(np.arange(16) - 7.5)[None, :] < 3)
    )
    np.testing.assert_allclose(front.radiance[inside], raster.radiance[inside], rtol=1e-6)
    back = render_reference(scene(-3.0), "gi", spp=16, seed=1, cache_dir=None, progress=False)
    assert np.all(back.radiance == 0.0)  # one-sided emitter, black rectangle


def test_area_light_surface_ids_agree_with_the_rasterizer():
    """One id scheme on both sides (docs/CONVENTIONS.md): area light k (0-based among the scene's
    area lights, in scene order) has surface id len(scene.shapes) + k, here 2 and 3 although the
    area lights are lights[1] and lights[3] (a point and an ambient light sit between them)."""
    from comparison.measures.metrics import silhouette_band
    from localillum import RenderSettings, render
    from reference.render import render_aovs

    scene = parse_scene(
        {
            "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 50, "width": 48, "height": 32},
            "materials": {"d": {"k_d": 0.5}},
            "shapes": [
                {"type": "sphere", "material": "d", "radius": 0.6, "center": [0, 0, 0]},
                {
                    "type": "rectangle",
                    "material": "d",
                    "transform": [{"scale": [4.0, 3.0, 1.0]}, {"translate": [0, 0, -1.5]}],
                },
            ],
            "lights": [
                {"type": "point", "intensity": 1.0, "position": [0, 3, 3]},
                {
                    "type": "area",
                    "radiance": 2.0,
                    "transform": [{"scale": 0.4}, {"translate": [-1.4, 0.6, 0.5]}],
                },
                {"type": "ambient", "intensity": 0.1},
                {
                    "type": "area",
                    "radiance": 3.0,
                    "transform": [{"scale": 0.4}, {"translate": [1.4, -0.6, 0.5]}],
                },
            ],
        }
    )
    settings = RenderSettings()
    image = render(scene, settings)
    aovs = render_aovs(scene, settings)
    assert aovs.shape_id.dtype == np.int32 and aovs.shape_id.shape == (32, 48)
    seen = set(np.unique(aovs.shape_id).tolist())
    assert {0, 1, 2, 3} <= seen and -2 not in seen
    assert set(np.unique(image.shape_id).tolist()) == seen
    # Away from silhouettes (the sphere is tessellated on one side only) the ids are the same.
    keep = ~(silhouette_band(image.shape_id, 1) | silhouette_band(aovs.shape_id, 1))
    assert keep.sum() > 0.6 * keep.size
    np.testing.assert_array_equal(aovs.shape_id[keep], image.shape_id[keep])
    for k in (2, 3):
        assert (keep & (aovs.shape_id == k)).sum() >= 9  # each rectangle covers a 3 x 3 core or more
    # Area-light rectangles are exact Mitsuba rectangles: no rasterizer triangle numbers.
    assert (aovs.face[aovs.shape_id >= 2] == -1).all()
