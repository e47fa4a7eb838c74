"""Perspective dependence: screen-linear against perspective-correct interpolation.

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DifferenceStats:
    """Masked statistics of |test - reference| (channel mean per pixel).

    mean_abs, max_abs, rms: over the masked pixels; relative = mean_abs / mean |reference| (NaN when
    the reference is 0 there); pixels: number of masked pixels.
    """

    mean_abs: float
    max_abs: float
    rms: float
    relative: float
    pixels: int


def perspective_error(
    screen_linear: np.ndarray, perspective_correct: np.ndarray, mask: np.ndarray | None = None
) -> DifferenceStats:
    """Perspective dependence: screen-linear vs perspective-correct interpolation, masked.

    Method: per-pixel |screen_linear - perspective_correct| (mean over channels), summarised over
    ``mask`` (e.g. the coverage of both renders; default all pixels). Along a span whose end points
    are at view depths w0 and w1 = r w0, screen-linear interpolation of an attribute u returns
    u(alpha) where the correct value is u(t), t = alpha / (alpha + r (1 - alpha)) for the screen
    fraction alpha; the largest gap is (sqrt(r) - 1)/(sqrt(r) + 1) of the attribute's range
    (:func:`screen_linear_max_error`) and the mean over alpha is
    1/2 - 1/(1 - r) + r ln(1/r)/(1 - r)^2.

    screen_linear, perspective_correct: (...) arrays of equal shape, e.g. (H, W, 3) renders or a
    (N,) attribute along a scan line. mask: bool of the leading (pixel) shape.
    """
    t = np.asarray(screen_linear, dtype=np.float64)
    r = np.asarray(perspective_correct, dtype=np.float64)
    if t.shape != r.shape:
        raise ValueError(f"perspective_error: shapes differ: {t.shape} vs {r.shape}")
    diff = np.abs(t - r)
    ref = np.abs(r)
    if diff.ndim == 3:
        diff, ref = diff.mean(axis=-1), ref.mean(axis=-1)
    m = np.ones(diff.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if m.shape != diff.shape:
        raise ValueError(f"perspective_error: mask shape {m.shape} != pixel shape {diff.shape}")
    values = diff[m]
    if values.size == 0:
        raise ValueError("perspective_error: empty mask")
    if not np.all(np.isfinite(values)):
        raise ValueError("perspective_error: NaN or Inf inside the mask")
    mean_ref = float(ref[m].mean())
    return DifferenceStats(
        float(values.mean()),
        float(values.max()),
        float(np.sqrt(np.mean(values**2))),
        float(values.mean() / mean_ref) if mean_ref > 0 else float("nan"),
        int(values.size),
    )


def screen_linear_max_error(depth_ratio: float) -> float:
    """Largest error of screen-linear interpolation along a span, as a fraction of the range.

    With end depths w0 and w1 = r w0, the gap alpha - t(alpha), t = alpha/(alpha + r (1 - alpha)),
    equals alpha (1 - alpha)(r - 1)/(alpha + r (1 - alpha)); it peaks at alpha = sqrt(r)/(1 + sqrt(r))
    with value (sqrt(r) - 1)/(sqrt(r) + 1). Symmetric in r <-> 1/r; 0 for r = 1.
    """
    r = float(depth_ratio)
    if not (r > 0 and math.isfinite(r)):
        raise ValueError(f"screen_linear_max_error: depth ratio must be finite and > 0, got {depth_ratio!r}")
    q = math.sqrt(r)
    return abs(q - 1.0) / (q + 1.0)
