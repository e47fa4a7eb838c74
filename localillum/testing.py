"""Image assertions for tests, NumPy only: relMSE, max/percentile error and the variance-aware z-test.

``from localillum.testing import assert_image_close`` in a pytest test::

    assert_image_close(
        reference.radiance,
        image.radiance,
        variance_of_mean=reference.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(reference.spp),
    )

:func:`compare_images` returns the :class:`ImageComparison` without raising. Argument order is
``(image_true, image_test)`` as everywhere in the project: the reference first.

Criteria (a comparison passes when every criterion that applies holds):

- the z-test (:func:`z_test`) when ``variance_of_mean`` (the reference's variance of the mean) is
  given: at least ``required_fraction`` of the pixel-channels accept;
- ``max_relmse``: relMSE = mean((t - r)^2 / (r^2 + 1e-2)) <= max_relmse (the definition of
  ``comparison.measures.metrics.relmse``, whose map is :func:`relmse_map`);
- ``max_abs_error``: max |t - r| <= max_abs_error;
- ``max_percentile_error``: the ``percentile``-th percentile of |t - r| <= max_percentile_error;
- with no variance and no tolerance, ``max_relmse = DEFAULT_MAX_RELMSE`` (deterministic images).

A non-finite value in ``image_test`` fails the comparison (it is what a regression looks like); a
non-finite or ill-shaped ``image_true`` or variance is bad input (``ValueError``).

The z-test itself lives in :mod:`localillum.ztest` (re-exported here); ``comparison.measures.metrics.z_test``
is the same function. This module is NumPy-only because ``localillum`` imports nothing but NumPy and
the standard library (OpenEXR and Pillow lazily, for the diagnostic files).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .imageio import write_exr, write_png_preview
from .ztest import ZTestResult, mitsuba_variance_floor, tested_mask, z_test

__all__ = [
    "ARTIFACTS_ENV",
    "DEFAULT_ARTIFACTS_DIR",
    "DEFAULT_MAX_RELMSE",
    "RELMSE_EPSILON",
    "ImageComparison",
    "PixelError",
    "ZTestResult",
    "assert_image_close",
    "compare_images",
    "heat_map",
    "mitsuba_variance_floor",
    "relmse_map",
    "write_diagnostics",
    "z_test",
]

#: relMSE's epsilon [(W m^-2 sr^-1)^2]: keeps black reference pixels finite.
RELMSE_EPSILON = 1e-2
#: The relMSE bound when neither a variance nor a tolerance is given (1 % RMS relative error).
DEFAULT_MAX_RELMSE = 1e-4
#: Where :func:`assert_image_close` writes its diagnostics unless told (relative to the cwd).
DEFAULT_ARTIFACTS_DIR = Path("test-artifacts")
#: Environment variable overriding :data:`DEFAULT_ARTIFACTS_DIR`.
ARTIFACTS_ENV = "LOCALILLUM_TEST_ARTIFACTS"
_CHANNEL_NAMES = ("R", "G", "B")

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


# ----------------------------------------------------------------------------------------------
# relMSE


def relmse_map(image_true: ArrayLike, image_test: ArrayLike, epsilon: float = RELMSE_EPSILON) -> FloatArray:
    """(H, W) float64 per-pixel relMSE: mean over channels of (t - r)^2 / (r^2 + epsilon).

    image_true, image_test: (H, W, C) linear radiance of the same shape (not validated here).
    """
    r = np.asarray(image_true, dtype=np.float64)
    t = np.asarray(image_test, dtype=np.float64)
    result: FloatArray = np.mean((t - r) ** 2 / (r * r + epsilon), axis=-1)
    return result


# ----------------------------------------------------------------------------------------------
# comparison of two images


@dataclass(frozen=True)
class PixelError:
    """One pixel-channel: (row, col) from the top left, channel 0..C-1, its values and its z."""

    row: int
    col: int
    channel: int
    true: float
    test: float
    abs_error: float
    z: float | None

    def describe(self) -> str:
        name = _CHANNEL_NAMES[self.channel] if self.channel < len(_CHANNEL_NAMES) else str(self.channel)
        z = "" if self.z is None else f", z {self.z:.3g}"
        return (
            f"(row {self.row}, col {self.col}, {name}): true {self.true:.6g}, test {self.test:.6g}, "
            f"|diff| {self.abs_error:.3g}{z}"
        )


@dataclass(frozen=True, eq=False)
class ImageComparison:
    """What :func:`compare_images` found. Invariant: ``passed`` iff ``failures`` is empty.

    image_true, image_test: (H, W, C) float64 linear radiance as given. abs_error: (H, W, C)
    float64 |t - r| (NaN where the test image is not finite). included: (H, W) bool pixels counted.
    relmse, max_abs_error, percentile_abs_error: over the included pixels (NaN when the test image
    has non-finite values there). z: the z-test when a variance was given. worst: the worst
    pixel-channels, largest z first (largest |diff| without a z-test). failures: one line per
    violated criterion. criteria: the criteria applied, name -> bound.
    """

    image_true: FloatArray
    image_test: FloatArray
    abs_error: FloatArray
    included: BoolArray
    relmse: float
    max_abs_error: float
    percentile: float
    percentile_abs_error: float
    z: ZTestResult | None
    worst: tuple[PixelError, ...]
    failures: tuple[str, ...]
    criteria: dict[str, float]

    @property
    def passed(self) -> bool:
        return not self.failures

    def summary(self) -> str:
        """Several lines: verdict, every failure, the numbers and the worst pixels."""
        verdict = "images agree" if self.passed else f"images differ ({len(self.failures)} criteria failed)"
        lines = [verdict]
        lines += [f"  FAILED: {f}" for f in self.failures]
        lines.append(
            f"  relMSE {self.relmse:.4g}, max |diff| {self.max_abs_error:.4g}, "
            f"p{self.percentile:g} |diff| {self.percentile_abs_error:.4g} over "
            f"{int(self.included.sum())} of {self.included.size} pixels"
        )
        if self.z is not None:
            lines.append(f"  {self.z.summary()} (|z| > {self.z.z_critical:.3g} rejects)")
        if self.worst:
            lines.append("  worst pixel-channels:")
            lines += [f"    {p.describe()}" for p in self.worst]
        return "\n".join(lines)


def _check_rgb(image: ArrayLike, what: str, *, finite: bool) -> FloatArray:
    a = np.asarray(image)
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{what}: dtype {a.dtype}; expected a real-valued (H, W, C) array")
    if a.ndim != 3 or 0 in a.shape:
        raise ValueError(f"{what}: shape {a.shape}; expected (H, W, C) linear radiance")
    out = a.astype(np.float64)
    if finite and not np.isfinite(out).all():
        first = tuple(int(i) for i in np.argwhere(~np.isfinite(out))[0])
        raise ValueError(f"{what}: {int((~np.isfinite(out)).sum())} non-finite values, first at {first}")
    return out


def _worst(
    abs_error: FloatArray,
    image_true: FloatArray,
    image_test: FloatArray,
    z: FloatArray | None,
    included: BoolArray,
    count: int,
) -> tuple[PixelError, ...]:
    key = z if z is not None else abs_error
    # Non-finite test values rank first: they are the worst kind of difference.
    score = np.where(np.isfinite(key), key, np.inf)
    score = np.where(included[..., None], score, -np.inf)
    order = np.argsort(-score, axis=None, kind="stable")[:count]
    found = []
    for flat in order:
        row, col, channel = (int(i) for i in np.unravel_index(int(flat), score.shape))
        if score[row, col, channel] == -np.inf:
            break
        found.append(
            PixelError(
                row,
                col,
                channel,
                float(image_true[row, col, channel]),
                float(image_test[row, col, channel]),
                float(abs_error[row, col, channel]),
                None if z is None else float(z[row, col, channel]),
            )
        )
    return tuple(found)


def compare_images(
    image_true: ArrayLike,
    image_test: ArrayLike,
    *,
    variance_of_mean: ArrayLike | None = None,
    image_variance_of_mean: ArrayLike | None = None,
    min_variance_of_mean: float | None = None,
    alpha: float = 0.01,
    required_fraction: float = 0.9975,
    max_relmse: float | None = None,
    max_abs_error: float | None = None,
    percentile: float = 99.0,
    max_percentile_error: float | None = None,
    exclude: ArrayLike | None = None,
    worst_count: int = 5,
) -> ImageComparison:
    """Compare ``image_test`` with ``image_true`` under the criteria of the module docstring.

    image_true, image_test: (H, W, C) linear radiance, same shape. variance_of_mean: (H, W, C) the
    reference's variance of the mean (enables the z-test; then ``min_variance_of_mean`` is required,
    e.g. :func:`mitsuba_variance_floor` of the reference's spp). image_variance_of_mean: the test
    image's own, for noisy-vs-noisy. exclude: (H, W) bool, True = pixel left out of every criterion.
    """
    r = _check_rgb(image_true, "image_true", finite=True)
    t = _check_rgb(image_test, "image_test", finite=False)
    if r.shape != t.shape:
        raise ValueError(f"image_true has shape {r.shape} but image_test {t.shape}; expected equal shapes")
    if not 0 <= percentile <= 100:
        raise ValueError(f"percentile {percentile!r} must lie in [0, 100]")
    included = tested_mask(exclude, (r.shape[0], r.shape[1]))
    criteria: dict[str, float] = {}
    for name, bound in (
        ("max_relmse", max_relmse),
        ("max_abs_error", max_abs_error),
        ("max_percentile_error", max_percentile_error),
    ):
        if bound is not None:
            if not (bound >= 0 and math.isfinite(bound)):
                raise ValueError(f"{name} {bound!r} must be a finite number >= 0")
            criteria[name] = float(bound)
    if variance_of_mean is None and image_variance_of_mean is not None:
        raise ValueError("image_variance_of_mean needs variance_of_mean (the reference's) as well")
    if variance_of_mean is None and not criteria:
        criteria["max_relmse"] = DEFAULT_MAX_RELMSE
    if variance_of_mean is not None and min_variance_of_mean is None:
        raise ValueError("a z-test needs min_variance_of_mean, e.g. mitsuba_variance_floor(spp)")

    abs_error = np.abs(t - r)
    finite = bool(np.isfinite(t[included]).all())
    failures: list[str] = []
    if not finite:
        bad = ~np.isfinite(t) & included[..., None]
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        failures.append(
            f"image_test has {int(bad.sum())} non-finite values, first at (row, col, channel) {first}"
        )
    relmse = float(np.mean(relmse_map(r, t)[included])) if finite else math.nan
    errors = abs_error[included]
    max_abs = float(errors.max()) if finite else math.nan
    pct = float(np.percentile(errors, percentile)) if finite else math.nan
    z_result = None
    if variance_of_mean is not None and finite:
        assert min_variance_of_mean is not None
        z_result = z_test(
            image_true=r,
            image_test=t,
            variance_true=variance_of_mean,
            variance_test=image_variance_of_mean,
            min_variance_of_mean=min_variance_of_mean,
            alpha=alpha,
            required_fraction=required_fraction,
            exclude=exclude,
        )
        criteria["z_fraction"] = required_fraction
        if not z_result.passed:
            failures.append(
                f"z-test: {z_result.accepted_fraction:.4%} of {z_result.n_tests} pixel-channels "
                f"accept, need >= {required_fraction:.4%}"
            )
    if finite:
        for name, value, label in (
            ("max_relmse", relmse, "relMSE"),
            ("max_abs_error", max_abs, "max |diff|"),
            ("max_percentile_error", pct, f"p{percentile:g} |diff|"),
        ):
            if name in criteria and not value <= criteria[name]:
                failures.append(f"{label} {value:.4g} > {criteria[name]:.4g} ({name})")
    worst = _worst(abs_error, r, t, None if z_result is None else z_result.z, included, worst_count)
    return ImageComparison(
        r,
        t,
        abs_error,
        included,
        relmse,
        max_abs,
        float(percentile),
        pct,
        z_result,
        worst,
        tuple(failures),
        criteria,
    )


# ----------------------------------------------------------------------------------------------
# diagnostics


#: Heat-map ramp, linear RGB: black -> red -> yellow -> white at 0, 1/3, 2/3, 1.
_RAMP = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])


def heat_map(values: ArrayLike, vmax: float) -> FloatArray:
    """(H, W, 3) float64 linear RGB in [0, 1] of (H, W) ``values`` / ``vmax`` on a black-red-yellow-white
    ramp (clipped at 1; non-finite values are shown white, the top of the scale)."""
    v = np.asarray(values, dtype=np.float64)
    scale = vmax if vmax > 0 and math.isfinite(vmax) else 1.0
    x = np.clip(np.where(np.isfinite(v), v / scale, 1.0), 0.0, 1.0) * (len(_RAMP) - 1)
    low = np.minimum(np.floor(x).astype(np.int64), len(_RAMP) - 2)
    frac = (x - low)[..., None]
    result: FloatArray = _RAMP[low] * (1.0 - frac) + _RAMP[low + 1] * frac
    return result


def _finite(a: FloatArray) -> FloatArray:
    # Diagnostics must be written even for a broken image: non-finite values become 0 in the files.
    return np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)


def write_diagnostics(comparison: ImageComparison, directory: str | os.PathLike[str]) -> list[Path]:
    """Write the comparison's images into ``directory`` (created); returns the files written.

    ``true.exr/.png``, ``test.exr/.png`` (linear radiance, PNG tone-mapped by clipping),
    ``diff.exr`` (|t - r|) with ``diff.png`` (heat map of the per-pixel max over channels, white =
    the largest difference), ``relmse.png`` (heat map of the per-pixel relMSE, white = its max) and,
    with a z-test, ``z.exr`` (z per channel) and ``zmap.png`` (heat map of max-channel z, white =
    the rejection threshold or above). EXRs carry the header key ``localillum_comparison`` (summary).
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    header = {"localillum_comparison": comparison.summary()}
    written: list[Path] = []
    for name, rgb in (("true", comparison.image_true), ("test", comparison.image_test)):
        written.append(write_exr(out / f"{name}.exr", {"RGB": _finite(rgb)}, header))
        written.append(write_png_preview(out / f"{name}.png", _finite(rgb)))
    diff = comparison.abs_error
    written.append(write_exr(out / "diff.exr", {"RGB": _finite(diff)}, header))
    diff_max = np.max(np.where(np.isfinite(diff), diff, -np.inf), axis=-1)
    diff_max = np.where(np.isneginf(diff_max), np.inf, diff_max)
    top = float(np.max(diff_max, where=np.isfinite(diff_max), initial=0.0))
    written.append(write_png_preview(out / "diff.png", heat_map(diff_max, top)))
    rel = relmse_map(comparison.image_true, comparison.image_test)
    written.append(
        write_png_preview(
            out / "relmse.png", heat_map(rel, float(np.max(rel, where=np.isfinite(rel), initial=0.0)))
        )
    )
    if comparison.z is not None:
        written.append(write_exr(out / "z.exr", {"RGB": comparison.z.z}, header))
        written.append(
            write_png_preview(
                out / "zmap.png", heat_map(comparison.z.z.max(axis=-1), comparison.z.z_critical)
            )
        )
    return written


def _default_name() -> str:
    # pytest sets PYTEST_CURRENT_TEST to "path::test_name[param] (call)": one directory per test.
    current = os.environ.get("PYTEST_CURRENT_TEST", "")
    name = current.split(" ")[0].split("::")[-1] if current else "image"
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.") or "image"


def assert_image_close(
    image_true: ArrayLike,
    image_test: ArrayLike,
    *,
    artifacts_dir: str | os.PathLike[str] | None = None,
    name: str | None = None,
    variance_of_mean: ArrayLike | None = None,
    image_variance_of_mean: ArrayLike | None = None,
    min_variance_of_mean: float | None = None,
    alpha: float = 0.01,
    required_fraction: float = 0.9975,
    max_relmse: float | None = None,
    max_abs_error: float | None = None,
    percentile: float = 99.0,
    max_percentile_error: float | None = None,
    exclude: ArrayLike | None = None,
    worst_count: int = 5,
) -> ImageComparison:
    """:func:`compare_images`, raising ``AssertionError`` when it fails; returns the comparison.

    The message lists every failed criterion, the numbers and the worst pixel-channels (row, col,
    channel, both values, |diff|, z), and the diagnostic files (:func:`write_diagnostics`) written
    into ``artifacts_dir / name``: ``artifacts_dir`` defaults to ``$LOCALILLUM_TEST_ARTIFACTS`` or
    ``test-artifacts/``, ``name`` to the running pytest test's name.
    """
    result = compare_images(
        image_true,
        image_test,
        variance_of_mean=variance_of_mean,
        image_variance_of_mean=image_variance_of_mean,
        min_variance_of_mean=min_variance_of_mean,
        alpha=alpha,
        required_fraction=required_fraction,
        max_relmse=max_relmse,
        max_abs_error=max_abs_error,
        percentile=percentile,
        max_percentile_error=max_percentile_error,
        exclude=exclude,
        worst_count=worst_count,
    )
    if result.passed:
        return result
    base = (
        Path(artifacts_dir)
        if artifacts_dir is not None
        else Path(os.environ.get(ARTIFACTS_ENV) or DEFAULT_ARTIFACTS_DIR)
    )
    directory = base / (name or _default_name())
    files = write_diagnostics(result, directory)
    listing = "\n".join(f"    {f}" for f in files)
    raise AssertionError(f"{result.summary()}\n  diagnostics written to {directory}/:\n{listing}")
