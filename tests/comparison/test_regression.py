"""Tests for comparison.measures.regression: golden files, tight and z-test comparisons, failure diagnostics.

The goldens here are synthetic closed-form patterns written by the test itself: what is under test
is the comparison machinery, not a renderer, so no golden produced by the code under test is
trusted anywhere in this file.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from comparison.measures.regression import (
    compare_to_golden,
    compare_to_golden_ztest,
    read_golden,
    write_golden,
)
from localillum.imageio import ImageFileError, read_exr

PROVENANCE = "synthetic closed-form gradient (test pattern, no renderer involved)"


def _pattern(h=12, w=16):
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    return np.stack([x / w, y / h, 0.25 + 0.5 * (x * y) / (w * h)], -1).astype(np.float32)


def _written_files(message):
    return [line.strip() for line in message.splitlines() if line.startswith("  /")]


def test_write_golden_stores_provenance_and_round_trips(tmp_path):
    path = tmp_path / "g.exr"
    write_golden(path, _pattern(), PROVENANCE, metadata={"scene": "quad"})
    rgb, var, header = read_golden(path)
    np.testing.assert_array_equal(rgb, _pattern())
    assert var is None
    assert header["golden_provenance"] == PROVENANCE
    assert header["golden_format"] == 1 and header["scene"] == "quad"


def test_write_golden_needs_a_provenance(tmp_path):
    with pytest.raises(ValueError, match="checked against"):
        write_golden(tmp_path / "g.exr", _pattern(), "  ")
    with pytest.raises(ValueError, match="non-finite"):
        write_golden(tmp_path / "g.exr", _pattern() * np.nan, PROVENANCE)


def test_compare_passes_within_tolerance(tmp_path):
    golden = tmp_path / "g.exr"
    write_golden(golden, _pattern(), PROVENANCE)
    out = tmp_path / "out"
    compare_to_golden(golden_path=golden, image_test=_pattern(), atol=0.0, out_dir=out)
    compare_to_golden(golden_path=golden, image_test=_pattern() + 4e-7, atol=1e-6, out_dir=out)
    compare_to_golden(
        golden_path=golden, image_test=_pattern() * (1 + 1e-5), atol=0.0, rtol=2e-5, out_dir=out
    )
    assert not out.exists()  # nothing written on success


def test_failing_comparison_writes_diagnostics_and_raises(tmp_path):
    golden = tmp_path / "g.exr"
    write_golden(golden, _pattern(), PROVENANCE)
    image = _pattern().copy()
    image[3, 5, 1] += 0.125
    image[7, 2, 0] += 1e-3
    out = tmp_path / "failures"
    with pytest.raises(AssertionError) as info:
        compare_to_golden(golden_path=golden, image_test=image, atol=1e-4, out_dir=out)
    message = str(info.value)
    assert "max abs diff 0.125 at (row, col, channel) (3, 5, 1)" in message
    assert "failing pixel-channels 2 of 576" in message
    assert PROVENANCE in message
    files = _written_files(message)
    expected = {f"g.{kind}.{ext}" for kind in ("image", "golden", "diff") for ext in ("exr", "png")}
    assert {p.split("/")[-1] for p in files} == expected
    assert sorted(p.name for p in out.iterdir()) == sorted(expected)
    diff, header = read_exr(out / "g.diff.exr")
    np.testing.assert_allclose(diff["RGB"], np.abs(image.astype(np.float64) - _pattern()), atol=1e-7)
    assert header["atol"] == 1e-4
    np.testing.assert_array_equal(read_exr(out / "g.image.exr")[0]["RGB"], image)


def test_nan_pixel_fails_and_is_reported(tmp_path):
    golden = tmp_path / "g.exr"
    write_golden(golden, _pattern(), PROVENANCE)
    image = _pattern().copy()
    image[0, 0, 0] = np.nan
    with pytest.raises(AssertionError, match="non-finite image values: 1"):
        compare_to_golden(golden_path=golden, image_test=image, atol=1.0, out_dir=tmp_path / "out")
    assert (tmp_path / "out" / "g.image.png").exists()


def test_shape_mismatch_and_missing_golden(tmp_path):
    golden = tmp_path / "g.exr"
    write_golden(golden, _pattern(), PROVENANCE)
    with pytest.raises(AssertionError, match=re.escape("image shape (12, 15, 3) differs")):
        compare_to_golden(
            golden_path=golden, image_test=_pattern()[:, :15], atol=1.0, out_dir=tmp_path / "out"
        )
    with pytest.raises(ImageFileError, match=r"missing\.exr.*does not exist.*write_golden"):
        compare_to_golden(
            golden_path=tmp_path / "missing.exr", image_test=_pattern(), atol=1.0, out_dir=tmp_path / "out"
        )


# ---------------------------------------------------------------------------------------------
# Monte Carlo goldens


def _monte_carlo_golden(tmp_path, spp=256, seed=0):
    """A golden 'reference' = exact pattern + its own noise, with the true variance of its mean."""
    rng = np.random.default_rng(seed)
    exact = _pattern(24, 24).astype(np.float64)
    sample_variance = 0.05 * (0.5 + exact)  # per-sample variance
    variance_of_mean = sample_variance / spp
    golden = exact + rng.standard_normal(exact.shape) * np.sqrt(variance_of_mean)
    path = tmp_path / "ref.exr"
    write_golden(
        path,
        golden,
        "synthetic: exact pattern + simulated noise of known variance",
        variance_of_mean=variance_of_mean,
        spp=spp,
    )
    return path, exact, variance_of_mean, rng


def test_ztest_golden_accepts_a_deterministic_image_equal_to_the_truth(tmp_path):
    path, exact, _, _ = _monte_carlo_golden(tmp_path)
    compare_to_golden_ztest(golden_path=path, image_test=exact, out_dir=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_ztest_golden_accepts_a_fresh_noisy_render_with_its_variance(tmp_path):
    path, exact, variance_of_mean, rng = _monte_carlo_golden(tmp_path)
    fresh = exact + rng.standard_normal(exact.shape) * np.sqrt(variance_of_mean)
    compare_to_golden_ztest(
        golden_path=path, image_test=fresh, variance_test=variance_of_mean, out_dir=tmp_path / "out"
    )


def test_ztest_golden_failure_writes_pvalue_and_raises(tmp_path):
    path, exact, _, _ = _monte_carlo_golden(tmp_path)
    biased = exact * 1.2
    out = tmp_path / "out"
    with pytest.raises(AssertionError) as info:
        compare_to_golden_ztest(golden_path=path, image_test=biased, out_dir=out)
    message = str(info.value)
    assert "z-test FAILED" in message and "failing pixel-channels" in message
    assert "variance floor (of the mean) 3.91e-07" in message  # 1e-4 / 256 from the header's spp
    names = {p.split("/")[-1] for p in _written_files(message)}
    for kind in ("image", "golden", "diff", "var", "pvalue"):
        assert f"ref.{kind}.exr" in names and f"ref.{kind}.png" in names
        assert (out / f"ref.{kind}.exr").exists()
    pvalue = read_exr(out / "ref.pvalue.exr")[0]["RGB"]
    assert pvalue.shape == exact.shape and pvalue.min() < 1e-6


def test_ztest_golden_with_separate_variance_file_and_exclude(tmp_path):
    path, exact, variance_of_mean, _ = _monte_carlo_golden(tmp_path)
    plain = tmp_path / "plain.exr"
    write_golden(plain, read_golden(path)[0], "same golden without its variance layer")
    var_path = tmp_path / "plain_var.exr"
    from localillum.imageio import write_exr

    write_exr(var_path, {"var": variance_of_mean})
    image = exact.copy()
    image[5:9, 5:9] += 1.0
    exclude = np.zeros(exact.shape[:2], bool)
    exclude[5:9, 5:9] = True
    with pytest.raises(ImageFileError, match="no 'var' layer"):
        compare_to_golden_ztest(
            golden_path=plain, image_test=image, out_dir=tmp_path / "out", min_variance_of_mean=1e-9
        )
    with pytest.raises(AssertionError):
        compare_to_golden_ztest(
            golden_path=plain,
            image_test=image,
            golden_var_path=var_path,
            out_dir=tmp_path / "o1",
            min_variance_of_mean=1e-9,
        )
    compare_to_golden_ztest(
        golden_path=plain,
        image_test=image,
        golden_var_path=var_path,
        out_dir=tmp_path / "o2",
        min_variance_of_mean=1e-9,
        exclude=exclude,
    )
    with pytest.raises(ValueError, match="no 'spp'"):
        compare_to_golden_ztest(
            golden_path=plain, image_test=image, golden_var_path=var_path, out_dir=tmp_path / "o3"
        )
