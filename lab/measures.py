"""The numbers the lab shows between its two images, each with the reference's current noise.

Every measure is one of the report's (``comparison.measures.metrics``, ``comparison.measures.convergence``,
``comparison.artefacts``), applied to the raster image (the test) against the Mitsuba image at its
current refinement (the truth); pixels where the camera sees an area light are left out as in the
report (``comparison.analysis.scene.emitter_mask``). What the lab adds is the noise of each number:

- relMSE: the reference's noise level ``comparison.measures.convergence.noise_level`` = mean(Var[mean] /
  (I^2 + 0.01)), the relMSE its Monte Carlo noise alone adds to any image measured against it; the
  difference is called *real* when relMSE >= 10 x that level (the report's noise target fraction
  0.1), otherwise *still noise*.
- peak highlight error (``missed_highlight_error`` inside the selected glossy shape): the relative
  standard error of the reference's peak pixel, sqrt(Var[Y]) / Y with Y its luminance.
- Mach-band strength (``mach_band_overshoot`` of the raster's scan line against the reference's,
  where the scene's study lists ``mach_bands``): the standard deviation of the centre-surround
  response that the reference's noise alone gives at the band's sample (the response is linear,
  so its variance is the luminance variance filtered with the squared kernel taps).

With a single refinement pass the reference has no variance estimate yet: the noise is None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
import scipy.ndimage

from comparison import artefacts as art
from comparison.analysis.scene import emitter_mask
from comparison.measures.convergence import noise_level
from comparison.measures.metrics import delta_e2000, relmse
from comparison.study.table import study_of
from localillum.radiometry import REC709_LUMINANCE
from localillum.scene import Scene

__all__ = ["REAL_FACTOR", "Measures", "measure"]

#: relMSE >= REAL_FACTOR x the reference's noise level: the difference is real (the report's
#: noise target fraction, 0.1, inverted).
REAL_FACTOR = 10.0

_Y = np.asarray(REC709_LUMINANCE)


@dataclass(frozen=True)
class Measures:
    """The measures of one (raster, reference) pair.

    relmse: relMSE(reference, raster) over the measured pixels; noise: the reference's noise level
    (None with one pass); real: relmse >= REAL_FACTOR x noise (None without noise).
    error_map: (H, W) float32 per-pixel relMSE (mean over channels) or CIEDE2000, ``error_kind``.
    delta_e: mean CIEDE2000 when that map is shown, else None. highlight, mach: dicts of the
    artefact measures (value, noise, where) or None where they do not apply. excluded: pixels
    left out (seen area lights).
    """

    relmse: float
    noise: float | None
    real: bool | None
    error_map: np.ndarray
    error_kind: str
    delta_e: float | None
    highlight: dict[str, Any] | None
    mach: dict[str, Any] | None
    excluded: int

    def to_json(self) -> dict[str, Any]:
        return {
            "relmse": self.relmse,
            "noise": self.noise,
            "real": self.real,
            "error_kind": self.error_kind,
            "delta_e": self.delta_e,
            "highlight": self.highlight,
            "mach": self.mach,
            "excluded": self.excluded,
        }


def _highlight(
    scene: Scene, material: str, test: np.ndarray, truth: np.ndarray, variance, shape_id: np.ndarray
) -> dict[str, Any] | None:
    glossy = [i for i, s in enumerate(scene.shapes) if np.any(scene.materials[s.material].k_s > 0)]
    chosen = [i for i in glossy if scene.shapes[i].material == material] or glossy
    for index in chosen:
        mask = scipy.ndimage.binary_erosion(shape_id == index, iterations=1)
        if not mask.any() or not (art.luminance(truth)[mask] > 0).any():
            continue
        result = art.missed_highlight_error(image_true=truth, image_test=test, mask=mask)
        peak = result.reference
        noise = None
        if variance is not None:
            var_y = float(np.asarray(variance[peak.row, peak.col], np.float64) @ (_Y * _Y))
            noise = math.sqrt(var_y) / peak.value
        return {
            "shape": scene.shapes[index].name or f"shape {index}",
            "relative_peak_error": result.relative_peak_error,
            "offset_px": result.offset_px,
            "noise": noise,
        }
    return None


def _mach(scene: Scene, test: np.ndarray, truth: np.ndarray, variance, shape_id: np.ndarray) -> dict | None:
    study = study_of(scene)
    if "mach_bands" not in study.measures:
        return None
    row = study.scan_row if 0 <= study.scan_row < scene.camera.height else scene.camera.height // 2
    covered = shape_id[row] >= 0
    valid = scipy.ndimage.binary_erosion(covered, iterations=3)
    if not valid.any():
        return None
    truth_profile = art.luminance(truth)[row]
    bands = art.mach_band_overshoot(art.luminance(test)[row], reference=truth_profile, valid=valid)
    index = bands.overshoot_index if bands.overshoot >= bands.undershoot else bands.undershoot_index
    peak = float(np.max(truth_profile)) or 1.0
    noise = None
    if variance is not None:
        kernel = art.dog_kernel(1.0)
        surround = art.dog_kernel(3.0)
        taps = -surround.copy()
        centre = (surround.size - kernel.size) // 2
        taps[centre : centre + kernel.size] += kernel
        var_y = np.asarray(variance[row], np.float64) @ (_Y * _Y)
        spread = scipy.ndimage.correlate1d(var_y, taps * taps, mode="nearest")
        noise = math.sqrt(float(spread[index])) / peak
    return {
        "row": int(row),
        "magnitude": bands.magnitude,
        "relative": bands.magnitude / peak,
        "column": int(index),
        "noise": noise,
    }


def measure(
    scene: Scene,
    raster: np.ndarray,
    shape_id: np.ndarray,
    truth: np.ndarray,
    variance: np.ndarray | None,
    *,
    material: str,
    error_kind: str = "relmse",
) -> Measures:
    """The measures of ``raster`` ((H, W, 3) linear radiance, ``shape_id`` (H, W) its surface ids)
    against the reference ``truth`` ((H, W, 3), ``variance`` its variance of the mean or None)."""
    exclude = emitter_mask(SimpleNamespace(shape_id=shape_id), scene)  # it reads an image's ids
    result = relmse(truth, raster, exclude=exclude)
    noise = None
    if variance is not None:
        noise = noise_level(np.asarray(truth, np.float64), np.asarray(variance, np.float64), exclude)
    delta_e = None
    error_map = result.error_map
    if error_kind == "ciede2000":
        ciede = delta_e2000(truth, raster, exclude=exclude)
        delta_e, error_map = ciede.value, ciede.error_map
    glossy_truth = np.asarray(truth, np.float64)
    return Measures(
        relmse=result.value,
        noise=noise,
        real=None if noise is None else bool(result.value >= REAL_FACTOR * noise),
        error_map=np.asarray(error_map, dtype=np.float32),
        error_kind=error_kind,
        delta_e=delta_e,
        highlight=_highlight(scene, material, raster, glossy_truth, variance, shape_id),
        mach=_mach(scene, raster, glossy_truth, variance, shape_id),
        excluded=0 if exclude is None else int(exclude.sum()),
    )
