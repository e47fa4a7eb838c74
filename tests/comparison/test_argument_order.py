"""Argument order ``(image_true, image_test)`` of the comparison functions: a swap must show.

The z statistic itself is symmetric (|test - true| over the root of the summed variances), so a
swap of the two images or of the two variances cannot change a z-test verdict; what is asymmetric,
and checked here, is (1) the contract of :func:`z_test` (every error names the argument it is
about, ``variance_true`` is required), (2) relMSE, whose denominator is the reference's, (3) a
non-finite test image (a failed comparison) against a non-finite reference (bad input), and (4) the
golden's relative tolerance ``rtol * |golden|``. A call site or signature with the images swapped
fails one of these.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from comparison.measures.metrics import z_test
from comparison.measures.regression import compare_to_golden, write_golden
from localillum.testing import compare_images

SHAPE = (4, 5, 3)


def _ones() -> np.ndarray:
    return np.ones(SHAPE)


@pytest.mark.parametrize(
    ("position", "name"), [(0, "image_true"), (1, "image_test"), (2, "variance_true"), (3, "variance_test")]
)
def test_z_test_errors_name_the_positional_argument(position: int, name: str) -> None:
    args = [_ones(), _ones(), _ones(), _ones()]
    args[position] = np.full(SHAPE, np.nan)
    with pytest.raises(ValueError, match=f"z_test: {name} has 60 non-finite values"):
        z_test(*args, min_variance_of_mean=1e-8)
    args[position] = [_ones()[..., 0], _ones()[:2], -_ones(), -_ones()][position]
    with pytest.raises(ValueError, match=f"z_test: {name} has (negative values|shape)"):
        z_test(*args, min_variance_of_mean=1e-8)


def test_z_test_needs_the_reference_variance_not_the_test_one() -> None:
    with pytest.raises(TypeError, match="variance_true"):
        z_test(
            image_true=_ones(),
            image_test=_ones(),
            variance_test=_ones(),  # type: ignore[call-arg]
            min_variance_of_mean=1e-8,
        )


def test_z_test_statistic_is_symmetric_in_the_images_and_in_the_variances() -> None:
    rng = np.random.default_rng(5)
    a, b = rng.random(SHAPE), rng.random(SHAPE)
    va, vb = rng.uniform(1e-3, 1e-2, SHAPE), rng.uniform(1e-3, 1e-2, SHAPE)
    one = z_test(image_true=a, image_test=b, variance_true=va, variance_test=vb, min_variance_of_mean=1e-8)
    two = z_test(image_true=b, image_test=a, variance_true=vb, variance_test=va, min_variance_of_mean=1e-8)
    np.testing.assert_array_equal(one.z, two.z)
    np.testing.assert_allclose(one.z, np.abs(a - b) / np.sqrt(va + vb), rtol=1e-15)


def test_relmse_verdict_changes_when_the_images_are_swapped() -> None:
    # relMSE = (t - r)^2 / (r^2 + 1e-2): with r = 0.1, t = 0.2 it is 0.01 / 0.02 = 0.5; swapped it is
    # 0.01 / 0.05 = 0.2. A bound of 0.3 separates the two orders.
    dim, bright = np.full(SHAPE, 0.1), np.full(SHAPE, 0.2)
    right = compare_images(image_true=dim, image_test=bright, max_relmse=0.3)
    swapped = compare_images(image_true=bright, image_test=dim, max_relmse=0.3)
    assert right.relmse == pytest.approx(0.5) and not right.passed
    assert swapped.relmse == pytest.approx(0.2) and swapped.passed


def test_non_finite_test_image_fails_but_a_non_finite_reference_is_bad_input() -> None:
    broken = _ones()
    broken[1, 2, 0] = math.nan
    variance = np.full(SHAPE, 1e-4)
    result = compare_images(
        image_true=_ones(), image_test=broken, variance_of_mean=variance, min_variance_of_mean=1e-8
    )
    assert not result.passed and "image_test has 1 non-finite values" in result.failures[0]
    with pytest.raises(ValueError, match="image_true"):
        compare_images(
            image_true=broken, image_test=_ones(), variance_of_mean=variance, min_variance_of_mean=1e-8
        )


def test_golden_relative_tolerance_is_relative_to_the_golden(tmp_path: Path) -> None:
    # |test - golden| <= rtol |golden|: golden 1, test 1.5 fails at rtol 0.4 (0.5 > 0.4); the
    # swapped pair (golden 1.5, test 1) would pass (0.5 <= 0.6).
    low, high = np.ones(SHAPE), np.full(SHAPE, 1.5)
    low_path, high_path = tmp_path / "low.exr", tmp_path / "high.exr"
    write_golden(low_path, low, "constant 1 (test pattern, no renderer involved)")
    write_golden(high_path, high, "constant 1.5 (test pattern, no renderer involved)")
    with pytest.raises(AssertionError, match="differs from the golden"):
        compare_to_golden(golden_path=low_path, image_test=high, atol=0.0, rtol=0.4, out_dir=tmp_path / "a")
    compare_to_golden(golden_path=high_path, image_test=low, atol=0.0, rtol=0.4, out_dir=tmp_path / "b")
