"""The variance-aware z-test of an image against a Monte Carlo reference (NumPy only).

The one home of the test: ``comparison.measures.metrics.z_test`` and ``localillum.testing`` use this
module. p-values use ``math.erfc`` elementwise, since ``localillum`` imports nothing but NumPy and
the standard library (SciPy would give the same values to the last bit or two).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ZTestResult", "mitsuba_variance_floor", "tested_mask", "z_test"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


# ----------------------------------------------------------------------------------------------
# variance-aware z-test


_erfc_elementwise = np.frompyfunc(math.erfc, 1, 1)


def _erfc(x: FloatArray) -> FloatArray:
    """Elementwise complementary error function (``math.erfc``: NumPy has none)."""
    return np.asarray(_erfc_elementwise(x), dtype=np.float64)


def _z_for_p(p: float) -> float:
    """The z with erfc(z / sqrt 2) = p, by bisection on ``math.erfc`` (monotone decreasing)."""
    low, high = 0.0, 40.0
    for _ in range(200):
        mid = 0.5 * (low + high)
        if math.erfc(mid / math.sqrt(2.0)) > p:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


@dataclass(frozen=True, eq=False)
class ZTestResult:
    """Outcome of :func:`z_test`. Arrays have the images' (H, W, C) shape; excluded pixels have
    z = 0, p = 1, accepted = True and are not counted; ``tested`` is (H, W) bool."""

    passed: bool
    accepted_fraction: float
    required_fraction: float
    alpha: float
    alpha_per_test: float
    n_tests: int
    z: FloatArray
    p_value: FloatArray
    accepted: BoolArray
    tested: BoolArray

    @property
    def n_rejected(self) -> int:
        return int(self.n_tests - np.count_nonzero(self.accepted[self.tested]))

    @property
    def z_critical(self) -> float:
        """The |z| above which a pixel-channel rejects (p = alpha_per_test)."""
        return _z_for_p(self.alpha_per_test)

    def summary(self) -> str:
        verdict = "passed" if self.passed else "FAILED"
        return (
            f"z-test {verdict}: {self.accepted_fraction:.4%} of {self.n_tests} pixel-channels accept "
            f"(need >= {self.required_fraction:.2%}); {self.n_rejected} rejected at per-test "
            f"alpha {self.alpha_per_test:.3g} (family alpha {self.alpha}); max z {float(self.z.max()):.3g}"
        )


def mitsuba_variance_floor(spp: int, sample_variance_floor: float = 1e-4) -> float:
    """The floor Mitsuba's render regression test puts on the variance, as a variance *of the mean*.

    Mitsuba computes z = |img - ref| * sqrt(spp / max(var, 1e-4)) with ``var`` the per-sample
    variance, i.e. it floors the variance of the mean at 1e-4 / spp.
    """
    if int(spp) != spp or spp < 1:
        raise ValueError(f"spp {spp!r} must be a positive integer")
    return float(sample_variance_floor) / int(spp)


def tested_mask(exclude: ArrayLike | None, shape_hw: tuple[int, int]) -> BoolArray:
    """(H, W) bool, True = pixel counted. Refuses masks that leave nothing to measure."""
    if exclude is None:
        return np.ones(shape_hw, dtype=bool)
    e = np.asarray(exclude)
    if e.dtype != bool:
        raise ValueError(f"exclude has dtype {e.dtype}; expected a bool (H, W) array (True = leave out)")
    if e.shape != tuple(shape_hw):
        raise ValueError(f"exclude has shape {e.shape}; expected {tuple(shape_hw)}")
    include: BoolArray = ~e
    if not include.any():
        raise ValueError("exclude leaves out every pixel; nothing to measure")
    return include


def z_test(
    image_true: ArrayLike,
    image_test: ArrayLike,
    variance_true: ArrayLike,
    variance_test: ArrayLike | None = None,
    *,
    min_variance_of_mean: float,
    alpha: float = 0.01,
    required_fraction: float = 0.9975,
    sidak: bool = True,
    exclude: ArrayLike | None = None,
) -> ZTestResult:
    """Per-pixel-channel two-sided z-test of ``image_test`` against a Monte Carlo ``image_true``.

    Argument order ``(image_true, image_test)`` as every comparison function of the project (and
    scikit-image): the reference first. Call it with keywords where the order is not obvious.

    z = |image_test - image_true| / sqrt(max(V, min_variance_of_mean)),
    V = variance_true (the reference's variance of the mean) + variance_test (the test image's own
    variance of the mean for noisy-vs-noisy; None = 0, a deterministic image such as the
    rasterizer's). The statistic is symmetric in the two images and in the two variances; what is
    not is the contract: ``variance_true`` is required, ``variance_test`` optional, and every error
    names the argument it is about.
    p = erfc(z / sqrt 2). A pixel-channel accepts when p > alpha_per_test, with the Sidak correction
    alpha_per_test = 1 - (1 - alpha)^(1/n), n = number of tested pixel-channels (``sidak=False``
    uses alpha itself). The test passes when the accepted fraction >= ``required_fraction``.

    The floor is on the variance *of the mean* because that is what is passed in; Mitsuba's
    per-sample floor 1e-4 corresponds to ``mitsuba_variance_floor(spp) = 1e-4 / spp``. It is a
    required keyword: pixels whose estimated variance is zero (every sample equal) would otherwise
    reject any difference, even float rounding.

    Arrays: image_true, image_test, variance_true, variance_test: (H, W, C) float, finite,
    variances >= 0, linear radiance (variances in radiance squared). exclude: (H, W) bool,
    True = pixel not tested.
    """
    truth = np.asarray(image_true, dtype=np.float64)
    test = np.asarray(image_test, dtype=np.float64)
    var = np.asarray(variance_true, dtype=np.float64)
    if truth.ndim != 3 or truth.shape[0] == 0 or truth.shape[1] == 0:
        raise ValueError(f"z_test: image_true has shape {truth.shape}; expected (H, W, C)")
    arrays = {"image_true": truth, "image_test": test, "variance_true": var}
    if variance_test is not None:
        arrays["variance_test"] = np.asarray(variance_test, dtype=np.float64)
    for what, a in arrays.items():
        if a.shape != truth.shape:
            raise ValueError(f"z_test: {what} has shape {a.shape}; expected {truth.shape} like image_true")
        if not np.isfinite(a).all():
            raise ValueError(f"z_test: {what} has {int((~np.isfinite(a)).sum())} non-finite values")
    for what in ("variance_true", "variance_test"):
        if what in arrays and (arrays[what] < 0).any():
            raise ValueError(f"z_test: {what} has negative values; expected variances >= 0")
    if not (min_variance_of_mean > 0 and math.isfinite(min_variance_of_mean)):
        raise ValueError(f"z_test: min_variance_of_mean {min_variance_of_mean!r} must be positive and finite")
    if not 0 < alpha < 1:
        raise ValueError(f"z_test: alpha {alpha!r} must lie in (0, 1)")
    if not 0 < required_fraction <= 1:
        raise ValueError(f"z_test: required_fraction {required_fraction!r} must lie in (0, 1]")

    tested = tested_mask(exclude, (truth.shape[0], truth.shape[1]))
    total_var = var + arrays["variance_test"] if "variance_test" in arrays else var
    z = np.abs(test - truth) / np.sqrt(np.maximum(total_var, min_variance_of_mean))
    p_value = _erfc(z / math.sqrt(2.0))
    n_tests = int(np.count_nonzero(tested)) * truth.shape[2]
    # log1p/expm1 keep 1 - (1 - alpha)^(1/n) accurate for large n.
    alpha_per_test = -math.expm1(math.log1p(-alpha) / n_tests) if sidak else alpha
    accepted = p_value > alpha_per_test
    z = np.where(tested[..., None], z, 0.0)
    p_value = np.where(tested[..., None], p_value, 1.0)
    accepted = accepted | ~tested[..., None]
    accepted_fraction = float(np.count_nonzero(accepted[tested])) / n_tests
    return ZTestResult(
        passed=accepted_fraction >= required_fraction,
        accepted_fraction=accepted_fraction,
        required_fraction=required_fraction,
        alpha=alpha,
        alpha_per_test=alpha_per_test,
        n_tests=n_tests,
        z=z,
        p_value=p_value,
        accepted=accepted,
        tested=tested,
    )
