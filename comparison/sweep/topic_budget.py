"""Budgets that see the artefact a page teaches (issue 21, item 2).

Whole-image relMSE cannot see a missed highlight: on ``phong_highlights`` Gouraud at tessellation 8
met relMSE 0.02 while its highlight peaks were 63-68 % too dim. A scene's ``[study]`` may name a
topic measure and a limit (``budget_measure``, ``budget_limit``); a sweep point then meets the
budget only when its relMSE is within ``error_budget`` **and** its topic error is within the limit
(:func:`comparison.sweep.budget.pick_within_budget`). Every sweep point, raster or reference, is measured
the same way, against the same converged GI image the relMSE uses.

Measures (:data:`TOPIC_MEASURES`; each returns a magnitude >= 0, smaller is better):

- ``"highlight_peak"``: the largest |relative peak error| of the highlights, over the glossy shapes
  in view (k_s > 0; each shape's coverage in the fine image, eroded by 1 px): the peak of the
  image's luminance averaged over 3 x 3 pixels inside the mask against the reference's
  (:func:`comparison.artefacts.missed_highlight_error`; the 3 x 3 average keeps a sub-pixel peak's
  sampling, centre sample vs pixel average, and a noisy rung's brightest sample from counting as
  the artefact).
- ``"mach_bands"``: Mach-band strength on the study's scan row, the DoG response of the image's
  luminance profile minus the reference's (:func:`comparison.artefacts.mach_band_overshoot`),
  relative to the reference row's peak luminance, over pixels 3 px inside the surfaces.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.ndimage

from localillum.render import render

from .. import artefacts as art
from ..study.table import study_of

__all__ = ["TOPIC_MEASURES", "TopicMasks", "topic_errors", "topic_masks"]


@dataclass(frozen=True, eq=False)
class TopicMasks:
    """What the topic measures need of a scene: (H, W) bool masks of its glossy shapes (eroded
    coverage in the fine image) and the (W,) bool interior of the scan row, with its index."""

    glossy: tuple[np.ndarray, ...]
    row: int
    row_interior: np.ndarray


def topic_masks(scene: Any, config: Any) -> TopicMasks:
    """The masks of ``scene`` from one render at ``config.fine``."""
    fine = render(scene, config.fine)
    glossy = []
    for index, shape in enumerate(scene.shapes):
        if not np.any(scene.materials[shape.material].k_s > 0):
            continue
        mask = scipy.ndimage.binary_erosion(fine.shape_id == index, iterations=1)
        if mask.any():
            glossy.append(mask)
    row = study_of(scene).scan_row
    height = scene.camera.height
    row = height // 2 if row < 0 else min(height - 1, row)
    interior = scipy.ndimage.binary_erosion(fine.coverage[row], iterations=3)
    return TopicMasks(tuple(glossy), int(row), interior)


def _smoothed_luminance(image: np.ndarray) -> np.ndarray:
    """(H, W) luminance averaged over 3 x 3 pixels: the peak of a 3 x 3 neighbourhood, so that a
    sub-pixel highlight sampled at one pixel centre (the raster) and averaged over the pixel
    (Mitsuba's box filter), or a noisy reference rung's brightest sample, are not mistaken for the
    artefact; a missed highlight spans many pixels and stays as dim."""
    return scipy.ndimage.uniform_filter(art.luminance(image), size=3, mode="nearest")


def highlight_peak_error(image_true: np.ndarray, image_test: np.ndarray, masks: TopicMasks) -> float | None:
    """Largest |relative peak error| over the glossy shapes (module docstring); None without a
    glossy shape whose reference peak is lit."""
    truth = _smoothed_luminance(image_true)
    test = _smoothed_luminance(image_test)
    errors = []
    for mask in masks.glossy:
        if not (truth[mask] > 0).any():
            continue
        result = art.missed_highlight_error(image_true=truth, image_test=test, mask=mask)
        errors.append(abs(result.relative_peak_error))
    return max(errors) if errors else None


def mach_band_strength(image_true: np.ndarray, image_test: np.ndarray, masks: TopicMasks) -> float | None:
    """Relative Mach-band strength on the scan row (module docstring); None without interior."""
    if not masks.row_interior.any():
        return None
    truth = art.luminance(image_true)[masks.row]
    peak = float(np.max(truth))
    if not peak > 0:
        return None
    profile = art.luminance(image_test)[masks.row]
    bands = art.mach_band_overshoot(profile, reference=truth, valid=masks.row_interior)
    return float(bands.magnitude / peak)


#: Topic measure name -> (image_true, image_test, masks) -> magnitude or None.
TOPIC_MEASURES: dict[str, Callable[[np.ndarray, np.ndarray, TopicMasks], float | None]] = {
    "highlight_peak": highlight_peak_error,
    "mach_bands": mach_band_strength,
}


def topic_errors(
    scene: Any, config: Any, images: Sequence[np.ndarray], image_true: np.ndarray
) -> list[float | None] | None:
    """The study's topic measure of every image against ``image_true`` ((H, W, 3) linear), or None
    when the scene's study names no topic budget."""
    study = study_of(scene)
    if study.budget_measure is None:
        return None
    masks = topic_masks(scene, config)
    measure = TOPIC_MEASURES[study.budget_measure]
    truth = np.asarray(image_true, dtype=np.float64)
    return [measure(truth, np.asarray(image, dtype=np.float64), masks) for image in images]
