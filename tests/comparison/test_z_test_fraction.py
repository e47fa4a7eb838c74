"""``comparison.measures.metrics.z_test`` with ``required_fraction = 1.0`` (allowed by its docs: (0, 1]).

Issue 9, item 10 reported that 1.0 "can never pass". On the current code it does pass when every
pixel-channel accepts (the accepted fraction is an exact count ratio, n/n = 1.0, and the comparison
is >=); these tests pin that, and that a single rejected pixel-channel fails 1.0 but not 0.9975.
"""

from __future__ import annotations

import math

import numpy as np

from comparison.measures.metrics import z_test

SHAPE = (64, 64, 3)


def test_identical_images_with_variance_pass_at_fraction_one() -> None:
    rng = np.random.default_rng(3)
    reference = rng.random(SHAPE)
    variance = rng.uniform(1e-4, 1e-2, SHAPE)
    result = z_test(
        image_true=reference,
        image_test=reference.copy(),
        variance_true=variance,
        min_variance_of_mean=1e-8,
        required_fraction=1.0,
    )
    assert result.accepted_fraction == 1.0
    assert result.n_rejected == 0
    assert result.passed


def test_noisy_vs_noisy_with_all_accepted_passes_at_fraction_one() -> None:
    # Two independent estimates of the same image, each with variance of the mean V: the
    # difference has variance 2 V. Deviations are drawn within 3 sigma, far inside the Sidak
    # threshold (z ~ 4.9 for n = 12288, alpha = 0.01), so every pixel-channel accepts.
    rng = np.random.default_rng(4)
    truth = rng.random(SHAPE)
    variance = np.full(SHAPE, 1e-4)
    noise = np.clip(rng.normal(0.0, 1.0, (2, *SHAPE)), -3.0, 3.0) * math.sqrt(1e-4)
    a, b = truth + noise[0], truth + noise[1]
    result = z_test(
        image_true=b,
        image_test=a,
        variance_true=variance,
        variance_test=variance,
        min_variance_of_mean=1e-8,
        required_fraction=1.0,
    )
    # |a - b| <= 6 sqrt(V) and the test divides by sqrt(2 V): z <= 6 / sqrt 2.
    assert float(result.z.max()) <= 6.0 / math.sqrt(2.0) + 1e-9
    assert result.passed and result.accepted_fraction == 1.0


def test_one_rejection_fails_fraction_one_only() -> None:
    reference = np.full(SHAPE, 0.5)
    variance = np.full(SHAPE, 1e-4)
    image = reference.copy()
    image[10, 20, 1] += 10.0 * math.sqrt(1e-4)  # z = 10: p = erfc(10 / sqrt 2) ~ 1.5e-23
    n = SHAPE[0] * SHAPE[1] * SHAPE[2]
    strict = z_test(
        image_true=reference,
        image_test=image,
        variance_true=variance,
        min_variance_of_mean=1e-8,
        required_fraction=1.0,
    )
    assert strict.n_rejected == 1
    assert strict.accepted_fraction == (n - 1) / n
    assert not strict.passed
    loose = z_test(
        image_true=reference,
        image_test=image,
        variance_true=variance,
        min_variance_of_mean=1e-8,
        required_fraction=0.9975,
    )
    assert loose.passed
