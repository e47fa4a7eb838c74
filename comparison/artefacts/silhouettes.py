"""Silhouette faceting: the error in a band around the surface-id boundaries.

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from comparison.measures.metrics import silhouette_band


@dataclass(frozen=True)
class SilhouetteError:
    """Result of :func:`silhouette_band_error`.

    mean_abs, rms: mean and root-mean-square of |test - reference| (channel mean) over the band.
    sum_abs: the sum over the band (pixel-units x image unit): for binary coverage images it is the
    number of pixels whose coverage differs, i.e. the area error in pixels.
    mismatched: band pixels whose coverage (id) differs between test and reference.
    band_pixels: pixels in the band. outside_mean_abs: mean |test - reference| over pixels outside
    the band (NaN when there are none), for contrast with the interior error.
    """

    mean_abs: float
    rms: float
    sum_abs: float
    mismatched: int
    band_pixels: int
    outside_mean_abs: float


def _ids(ids: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(ids)
    if a.ndim != 2 or a.dtype.kind not in "biu":
        raise ValueError(
            f"silhouette_band_error: {what} must be an (H, W) bool or integer array, "
            f"got shape {a.shape} dtype {a.dtype}"
        )
    return a.astype(np.int64)


def silhouette_band_error(
    image_true: np.ndarray,
    image_test: np.ndarray,
    ids_test: np.ndarray,
    ids_true: np.ndarray | None = None,
    width: int = 2,
) -> SilhouetteError:
    """Error in a band around the silhouettes (the lecture's "polygon silhouette").

    Method: the band is the union of :func:`comparison.measures.metrics.silhouette_band` of both id maps
    (every pixel within ``width`` pixels, Chebyshev, of a pixel carrying another id) and of every
    pixel whose id differs between test and reference, so both outlines and the whole region
    between them count however far the silhouette moved. Ids are coverage masks (bool) or
    per-object ids with -1 for background, such as ``Image.shape_id``; do not pass ``Image.face``,
    whose ids change at every triangle edge. Against tessellation level n, an inscribed polygon's
    area deficit falls as n^-2 (:func:`fit_convergence_order`).

    image_true (the reference), image_test: (H, W) or (H, W, C) images of the same shape.
    ids_test: (H, W) ids of image_test; ids_true (of the reference) defaults to ids_test (a
    reference without its own ids, e.g. one path-traced image).
    """
    t = np.asarray(image_test, dtype=np.float64)
    r = np.asarray(image_true, dtype=np.float64)
    if t.shape != r.shape or t.ndim not in (2, 3):
        raise ValueError(
            f"silhouette_band_error: image_test {t.shape} and image_true {r.shape} must be "
            "equal (H, W) or (H, W, C) images"
        )
    a = _ids(ids_test, "ids_test")
    b = a if ids_true is None else _ids(ids_true, "ids_true")
    if a.shape != t.shape[:2] or b.shape != t.shape[:2]:
        raise ValueError(
            f"silhouette_band_error: id maps {a.shape}, {b.shape} must match the image {t.shape[:2]}"
        )
    band = silhouette_band(a, width) | silhouette_band(b, width) | (a != b)
    diff = np.abs(t - r)
    if diff.ndim == 3:
        diff = diff.mean(axis=-1)
    if not np.all(np.isfinite(diff)):
        raise ValueError("silhouette_band_error: the images have NaN or Inf values")
    count = int(band.sum())
    inside = diff[band]
    outside = diff[~band]
    return SilhouetteError(
        mean_abs=float(inside.mean()) if count else 0.0,
        rms=float(np.sqrt(np.mean(inside**2))) if count else 0.0,
        sum_abs=float(inside.sum()),
        mismatched=int(np.sum((a != b) & band)),
        band_pixels=count,
        outside_mean_abs=float(outside.mean()) if outside.size else float("nan"),
    )
