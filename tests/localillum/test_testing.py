"""``localillum.testing`` (assert_image_close, compare_images) and ``localillum.ztest``, the one z-test."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.special

import comparison.measures.metrics
from localillum import ztest
from localillum.imageio import read_exr
from localillum.testing import (
    DEFAULT_MAX_RELMSE,
    assert_image_close,
    compare_images,
    heat_map,
    relmse_map,
)

ROOT = Path(__file__).resolve().parents[2]


def _noisy_pair(seed: int = 0, shape: tuple[int, int, int] = (24, 20, 3)) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    truth = rng.uniform(0.2, 1.0, shape)
    variance = np.full(shape, 1e-4)
    reference = truth + rng.normal(0.0, 1e-2, shape)
    image = truth + rng.normal(0.0, 1e-2, shape)
    return truth, reference, image, variance


def test_comparison_metrics_uses_the_one_z_test() -> None:
    assert comparison.measures.metrics.z_test is ztest.z_test
    assert comparison.measures.metrics.ZTestResult is ztest.ZTestResult
    assert comparison.measures.metrics.mitsuba_variance_floor is ztest.mitsuba_variance_floor


def test_numpy_p_values_match_scipy_erfc_into_the_far_tail() -> None:
    z = np.concatenate([np.linspace(0.0, 8.0, 401), [10.0, 20.0, 30.0, 37.0]])
    image = z.reshape(1, -1, 1)
    result = ztest.z_test(
        image_true=np.zeros_like(image),
        image_test=image,
        variance_true=np.ones_like(image),
        min_variance_of_mean=1e-12,
    )
    expected = scipy.special.erfc(z / math.sqrt(2.0))
    np.testing.assert_allclose(result.p_value.ravel(), expected, rtol=1e-13, atol=0.0)


def test_z_critical_is_where_p_equals_the_per_test_alpha() -> None:
    _, reference, image, variance = _noisy_pair()
    result = ztest.z_test(
        image_true=reference, image_test=image, variance_true=2 * variance, min_variance_of_mean=1e-12
    )
    assert scipy.special.erfc(result.z_critical / math.sqrt(2.0)) == pytest.approx(
        result.alpha_per_test, rel=1e-9
    )
    # Every rejected pixel-channel lies above the critical z, every accepted one below it.
    assert (result.z[~result.accepted] > result.z_critical).all()
    assert (result.z[result.accepted] <= result.z_critical + 1e-9).all()


def test_localillum_testing_imports_neither_scipy_nor_comparison() -> None:
    code = (
        "import sys, localillum.testing, localillum.ztest\n"
        "bad = sorted(m for m in ('scipy', 'comparison', 'reference', 'mitsuba', 'matplotlib')"
        " if m in sys.modules)\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == ""


def test_relmse_map_is_comparison_relmse() -> None:
    _, reference, image, _ = _noisy_pair()
    metric = comparison.measures.metrics.relmse(reference, image)
    np.testing.assert_array_equal(metric.error_map, relmse_map(reference, image))
    by_hand = np.mean((image - reference) ** 2 / (reference**2 + 1e-2))
    assert metric.value == pytest.approx(by_hand, rel=1e-12)


def test_noisy_pair_passes_and_a_one_percent_scale_fails_the_z_test() -> None:
    _, reference, image, variance = _noisy_pair()
    same = compare_images(
        reference,
        image,
        variance_of_mean=variance,
        image_variance_of_mean=variance,
        min_variance_of_mean=1e-12,
    )
    assert same.passed, same.summary()
    assert same.z is not None and same.z.accepted_fraction >= 0.9975
    truth = _noisy_pair()[0]
    scaled = compare_images(truth, truth * 1.05, variance_of_mean=variance, min_variance_of_mean=1e-12)
    assert not scaled.passed
    assert scaled.failures[0].startswith("z-test")
    # Worst pixel-channels come by z, largest first, and carry the values they name.
    zs = [p.z for p in scaled.worst]
    assert zs == sorted(zs, reverse=True) and len(zs) == 5
    first = scaled.worst[0]
    assert first.test == pytest.approx(1.05 * first.true)
    assert first.z == pytest.approx(0.05 * first.true / 1e-2)


def test_tolerances_without_variance() -> None:
    truth = np.full((8, 8, 3), 0.5)
    test = truth.copy()
    test[2, 3, 1] = 0.6
    default = compare_images(truth, test)
    assert default.criteria == {"max_relmse": DEFAULT_MAX_RELMSE}
    expected_relmse = (0.1**2 / (0.25 + 1e-2)) / (64 * 3)
    assert default.relmse == pytest.approx(expected_relmse)
    assert not default.passed  # 5.0e-4 > 1e-4
    loose = compare_images(truth, test, max_relmse=1e-3, max_percentile_error=1e-6, percentile=99.0)
    assert loose.passed, loose.summary()  # one pixel-channel of 192 lies above the 99th percentile
    tight = compare_images(truth, test, max_abs_error=0.05)
    assert [f.split(" ")[0] for f in tight.failures] == ["max"]
    assert tight.max_abs_error == pytest.approx(0.1)
    excluded = np.zeros((8, 8), dtype=bool)
    excluded[2, 3] = True
    assert compare_images(truth, test, max_abs_error=0.0, exclude=excluded).passed


def test_non_finite_test_image_fails_and_bad_truth_is_refused() -> None:
    truth = np.full((4, 4, 3), 0.5)
    test = truth.copy()
    test[1, 2, 0] = np.nan
    result = compare_images(truth, test, max_relmse=1.0)
    assert not result.passed and "non-finite" in result.failures[0] and "(1, 2, 0)" in result.failures[0]
    assert (result.worst[0].row, result.worst[0].col, result.worst[0].channel) == (1, 2, 0)
    with pytest.raises(ValueError, match="image_true: 1 non-finite"):
        compare_images(test, truth)
    with pytest.raises(ValueError, match="expected equal shapes"):
        compare_images(truth, truth[:3])
    with pytest.raises(ValueError, match="min_variance_of_mean"):
        compare_images(truth, truth, variance_of_mean=truth)


def test_assert_image_close_names_the_worst_pixel_and_writes_diagnostics(tmp_path: Path) -> None:
    _, reference, image, variance = _noisy_pair(shape=(16, 12, 3))
    bad = image.copy()
    bad[3, 5, 1] += 0.5  # one broken pixel-channel, 35 sigma out
    bad[9, 1, 2] += 0.3
    bad[10, 1, 2] += 0.3
    bad[11, 1, 2] += 0.3
    assert_image_close(
        reference,
        image,
        variance_of_mean=variance,
        image_variance_of_mean=variance,
        min_variance_of_mean=1e-12,
        artifacts_dir=tmp_path,
    )
    assert not any(tmp_path.iterdir())  # nothing written on success
    with pytest.raises(AssertionError) as info:
        assert_image_close(
            reference,
            bad,
            variance_of_mean=variance,
            image_variance_of_mean=variance,
            min_variance_of_mean=1e-12,
            artifacts_dir=tmp_path,
            name="broken",
        )
    message = str(info.value)
    lines = message.splitlines()
    worst_line = lines[lines.index("  worst pixel-channels:") + 1]
    assert worst_line.strip().startswith("(row 3, col 5, G):")
    assert f"true {reference[3, 5, 1]:.6g}" in worst_line and f"test {bad[3, 5, 1]:.6g}" in worst_line
    z_expected = abs(bad[3, 5, 1] - reference[3, 5, 1]) / math.sqrt(2e-4)
    assert f"z {z_expected:.3g}" in worst_line
    directory = tmp_path / "broken"
    for name in ("true.exr", "test.exr", "diff.exr", "z.exr", "diff.png", "zmap.png", "relmse.png"):
        assert (directory / name).is_file(), name
        assert str(directory / name) in message
    channels, header = read_exr(directory / "diff.exr")
    np.testing.assert_allclose(channels["RGB"], np.abs(bad - reference).astype(np.float32))
    assert "images differ" in header["localillum_comparison"]
    z_channels, _ = read_exr(directory / "z.exr")
    assert z_channels["RGB"][3, 5, 1] == pytest.approx(z_expected, rel=1e-6)


def test_default_artifacts_directory_is_named_after_the_test(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("LOCALILLUM_TEST_ARTIFACTS", raising=False)
    truth = np.full((4, 4, 3), 0.5)
    with pytest.raises(AssertionError):
        assert_image_close(truth, truth * 2)
    name = "test_default_artifacts_directory_is_named_after_the_test"
    assert (tmp_path / "test-artifacts" / name / "diff.exr").is_file()


def test_heat_map_ramp() -> None:
    rgb = heat_map(np.array([[0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0, 5.0, np.nan]]), 1.0)
    np.testing.assert_allclose(
        rgb[0], [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 1, 1], [1, 1, 1]], atol=1e-12
    )
