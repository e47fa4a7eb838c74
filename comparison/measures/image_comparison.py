"""Comparison of two images: every metric, the z-test and a pass/fail verdict (``localillum compare``).

:func:`compare` runs :func:`localillum.testing.compare_images` (relMSE, max and percentile error, the
variance-aware z-test, the worst pixels) and adds the perceptual metrics of :mod:`comparison.measures.metrics`
(PSNR, SSIM, HDR-FLIP, CIEDE2000), each with an optional bound in :class:`Tolerances`. The result, a
frozen :class:`Comparison`, carries the maps for :func:`write_diagnostics` and :meth:`Comparison.to_json`.

Argument order ``(image_true, image_test)``: the reference first.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from comparison.measures import metrics
from comparison.results.files import to_jsonable, write_json
from localillum.imageio import write_png_preview
from localillum.testing import ImageComparison, compare_images, heat_map
from localillum.testing import write_diagnostics as write_core_diagnostics
from localillum.ztest import mitsuba_variance_floor

__all__ = ["Comparison", "Tolerances", "compare", "write_diagnostics"]

_SSIM_MIN_SIZE = 7


@dataclass(frozen=True)
class Tolerances:
    """Pass criteria; a bound of None is not applied.

    max_relmse, max_abs_error, max_percentile_error (of |t - r| at ``percentile``): linear radiance
    [W m^-2 sr^-1] (relMSE unitless). min_psnr [dB], min_ssim, max_flip (mean HDR-FLIP),
    max_delta_e (mean CIEDE2000). z_fraction: the fraction of pixel-channels the z-test must accept
    (applied when a variance is given), alpha: its family-wise level. With no variance and no bound
    at all, relMSE <= ``localillum.testing.DEFAULT_MAX_RELMSE`` applies.
    """

    max_relmse: float | None = None
    max_abs_error: float | None = None
    percentile: float = 99.0
    max_percentile_error: float | None = None
    min_psnr: float | None = None
    min_ssim: float | None = None
    max_flip: float | None = None
    max_delta_e: float | None = None
    z_fraction: float = 0.9975
    alpha: float = 0.01

    def perceptual(self) -> dict[str, tuple[str, float]]:
        """Metric name -> ("min" or "max", bound) of the perceptual bounds that are set."""
        bounds = {
            "psnr": ("min", self.min_psnr),
            "ssim": ("min", self.min_ssim),
            "flip_hdr": ("max", self.max_flip),
            "delta_e2000": ("max", self.max_delta_e),
        }
        return {name: (kind, float(bound)) for name, (kind, bound) in bounds.items() if bound is not None}


@dataclass(frozen=True, eq=False)
class Comparison:
    """The outcome of :func:`compare`. Invariant: ``passed`` iff ``failures`` is empty.

    core: relMSE, errors, z-test, worst pixels and the (H, W, 3) float64 images and |diff| map.
    metrics: name -> value over the included pixels (``relmse``, ``psnr`` [dB], ``ssim``,
    ``flip_hdr``, ``delta_e2000``, ``max_abs_error``, ``percentile_abs_error``); None where a
    metric does not apply (non-finite test image, SSIM below 7x7, FLIP of negative values).
    flip_map: (H, W) float64 per-pixel HDR-FLIP, or None. failures: every violated criterion.
    min_variance_of_mean: the z-test's floor, None without a z-test.
    """

    core: ImageComparison
    metrics: dict[str, float | None]
    flip_map: NDArray[np.float64] | None
    failures: tuple[str, ...]
    tolerances: Tolerances
    min_variance_of_mean: float | None
    notes: tuple[str, ...] = field(default=())

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types (no arrays): verdict, metrics, z-test, worst pixels, criteria."""
        z = self.core.z
        record: dict[str, Any] = {
            "passed": self.passed,
            "failures": list(self.failures),
            "metrics": dict(self.metrics),
            "percentile": self.core.percentile,
            "pixels": {"compared": int(self.core.included.sum()), "total": int(self.core.included.size)},
            "tolerances": asdict(self.tolerances),
            "criteria": dict(self.core.criteria),
            "z_test": None
            if z is None
            else {
                "passed": z.passed,
                "accepted_fraction": z.accepted_fraction,
                "required_fraction": z.required_fraction,
                "n_tests": z.n_tests,
                "n_rejected": z.n_rejected,
                "alpha": z.alpha,
                "alpha_per_test": z.alpha_per_test,
                "z_critical": z.z_critical,
                "max_z": float(z.z.max()),
                "min_variance_of_mean": self.min_variance_of_mean,
            },
            "worst": [asdict(p) for p in self.core.worst],
            "notes": list(self.notes),
        }
        result: dict[str, Any] = to_jsonable(record)
        return result

    def summary(self) -> str:
        """Human-readable lines: the core summary, the perceptual metrics and any failures of theirs."""
        lines = self.core.summary().splitlines()
        lines[0] = "PASS: images agree" if self.passed else f"FAIL: {len(self.failures)} criteria failed"
        core_failures = set(self.core.failures)
        lines[1:1] = [f"  FAILED: {f}" for f in self.failures if f not in core_failures]
        shown = ", ".join(
            f"{name} {_fmt(value)}"
            for name, value in self.metrics.items()
            if name in ("psnr", "ssim", "flip_hdr", "delta_e2000")
        )
        lines.insert(1 + len(self.failures), f"  {shown}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def _perceptual(
    r: NDArray[np.float64],
    t: NDArray[np.float64],
    exclude: NDArray[np.bool_] | None,
    exposure: float,
    tonemap: str,
) -> tuple[dict[str, float | None], NDArray[np.float64] | None, list[str]]:
    values: dict[str, float | None] = {"psnr": None, "ssim": None, "flip_hdr": None, "delta_e2000": None}
    notes: list[str] = []
    flip_map = None
    if not np.isfinite(t).all():
        return values, None, ["perceptual metrics not computed: the test image has non-finite values"]
    values["psnr"] = metrics.psnr(r, t, exclude=exclude).value
    if min(r.shape[:2]) >= _SSIM_MIN_SIZE:
        values["ssim"] = metrics.ssim(r, t, exclude=exclude, exposure=exposure, tonemap=tonemap).value
    else:
        notes.append(f"ssim not computed: images smaller than {_SSIM_MIN_SIZE}x{_SSIM_MIN_SIZE}")
    values["delta_e2000"] = metrics.delta_e2000(
        r, t, exclude=exclude, exposure=exposure, tonemap=tonemap
    ).value
    if (r < 0).any() or (t < 0).any():
        notes.append("flip_hdr not computed: HDR-FLIP needs non-negative radiance")
    else:
        try:
            flip = metrics.flip_hdr(r, t, exclude=exclude)
        except ValueError as error:  # a reference too dark for FLIP's automatic exposure range
            notes.append(f"flip_hdr not computed: {error}")
        else:
            values["flip_hdr"], flip_map = flip.value, flip.error_map
    return values, flip_map, notes


def compare(
    image_true: ArrayLike | Any,
    image_test: ArrayLike | Any,
    *,
    variance: ArrayLike | None = None,
    image_variance: ArrayLike | None = None,
    spp: int | None = None,
    min_variance_of_mean: float | None = None,
    exclude: ArrayLike | None = None,
    tolerances: Tolerances | None = None,
    exposure: float = 0.0,
    tonemap: str = "clip",
    worst_count: int = 5,
) -> Comparison:
    """Compare ``image_test`` with the reference ``image_true`` (both (H, W, 3) linear radiance).

    Either may also be an object with a ``radiance`` array (``localillum.render.Image``,
    ``reference.result.Reference``); a reference object given as ``image_true`` supplies
    ``variance`` (its ``variance_of_mean``) and ``spp`` unless they are passed, and as
    ``image_test`` its ``image_variance`` likewise (noisy against noisy).

    variance: (H, W, 3) the reference's variance of the mean: enables the z-test, whose floor is
    ``min_variance_of_mean`` or else Mitsuba's 1e-4 / ``spp`` (one of the two is then required).
    image_variance: the test image's own variance of the mean (noisy against noisy). exclude: (H, W)
    bool, True = pixel left out of every metric and criterion. exposure, tonemap: the display
    mapping of SSIM and CIEDE2000 (``localillum.imageio``).
    """
    tol = tolerances or Tolerances()
    if hasattr(image_true, "radiance"):
        variance = getattr(image_true, "variance_of_mean", None) if variance is None else variance
        spp = getattr(image_true, "spp", None) if spp is None else spp
        image_true = image_true.radiance
    if hasattr(image_test, "radiance"):
        if image_variance is None and variance is not None:
            image_variance = getattr(image_test, "variance_of_mean", None)
        image_test = image_test.radiance
    floor = min_variance_of_mean
    if variance is not None and floor is None:
        if spp is None:
            raise ValueError(
                "a z-test needs the reference's spp (for Mitsuba's floor 1e-4 / spp) or min_variance_of_mean"
            )
        floor = mitsuba_variance_floor(spp)
    exclude_mask = None if exclude is None else np.asarray(exclude)
    core = compare_images(
        image_true,
        image_test,
        variance_of_mean=variance,
        image_variance_of_mean=image_variance,
        min_variance_of_mean=floor,
        alpha=tol.alpha,
        required_fraction=tol.z_fraction,
        max_relmse=tol.max_relmse,
        max_abs_error=tol.max_abs_error,
        percentile=tol.percentile,
        max_percentile_error=tol.max_percentile_error,
        exclude=exclude_mask,
        worst_count=worst_count,
    )
    values, flip_map, notes = _perceptual(core.image_true, core.image_test, exclude_mask, exposure, tonemap)
    failures = list(core.failures)
    for name, (kind, bound) in tol.perceptual().items():
        value = values[name]
        if value is None:
            failures.append(f"{name} has no value to check against its bound {bound:g}")
        elif (kind == "min" and not value >= bound) or (kind == "max" and not value <= bound):
            failures.append(f"{name} {value:.4g} {'<' if kind == 'min' else '>'} {bound:g} ({kind}_{name})")
    all_values: dict[str, float | None] = {
        "relmse": core.relmse,
        **values,
        "max_abs_error": core.max_abs_error,
        "percentile_abs_error": core.percentile_abs_error,
    }
    cleaned = {k: (None if v is not None and math.isnan(v) else v) for k, v in all_values.items()}
    return Comparison(
        core, cleaned, flip_map, tuple(failures), tol, floor if variance is not None else None, tuple(notes)
    )


def write_diagnostics(comparison: Comparison, directory: str | os.PathLike[str]) -> list[Path]:
    """Write the images of :func:`localillum.testing.write_diagnostics`, ``flip.png`` (heat map of
    the per-pixel HDR-FLIP, white = 1) and ``summary.json`` (:meth:`Comparison.to_json`)."""
    written = write_core_diagnostics(comparison.core, directory)
    out = Path(directory)
    if comparison.flip_map is not None:
        written.append(write_png_preview(out / "flip.png", heat_map(comparison.flip_map, 1.0)))
    written.append(Path(write_json(out / "summary.json", comparison.to_json())))
    return written
