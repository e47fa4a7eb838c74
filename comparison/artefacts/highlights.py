"""Missed highlights: the peak of a highlight, located to sub-pixel accuracy, and its error.

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .common import scalar_image


@dataclass(frozen=True)
class HighlightPeak:
    """Brightest pixel of an image region and its sub-pixel position.

    value: the largest pixel value (the image's unit; luminance for RGB). row, col: its pixel.
    y, x: sub-pixel position in pixel-index coordinates (pixel centres at integers): a 3-point
    fit through the peak and its 4-neighbours (see :func:`highlight_peak`).
    """

    value: float
    row: int
    col: int
    y: float
    x: float


@dataclass(frozen=True)
class HighlightError:
    """Result of :func:`missed_highlight_error` (test against reference)."""

    test: HighlightPeak
    reference: HighlightPeak
    relative_peak_error: float
    offset_px: float
    offset_yx: tuple[float, float]


def _three_point_offset(m: float, c: float, p: float, fit: str) -> float:
    """Vertex offset in (-1/2, 1/2) of the parabola through (-1, m), (0, c), (1, p)."""
    if fit == "gaussian" and m > 0 and c > 0 and p > 0:
        m, c, p = math.log(m), math.log(c), math.log(p)
    denominator = m - 2.0 * c + p
    if denominator >= 0:  # not a strict maximum along this axis (plateau or one-sided)
        return 0.0
    return float(np.clip(0.5 * (m - p) / denominator, -0.5, 0.5))


def highlight_peak(
    image: np.ndarray, mask: np.ndarray | None = None, *, fit: str = "gaussian"
) -> HighlightPeak:
    """The highlight's peak value and position.

    Method: the brightest pixel inside ``mask`` (ties: the first in row-major order); its sub-pixel
    position from a 3-point fit along each axis through the peak and its two neighbours:
    ``fit="gaussian"`` fits a parabola to log values (exact for a sampled Gaussian lobe, the shape
    of a cos^n highlight near its peak: cos^n a ~ exp(-n a^2 / 2)), ``"parabola"`` to the values
    themselves, ``"none"`` keeps the pixel centre. Neighbours outside the image or the mask, or a
    non-strict maximum, give no shift along that axis.

    image: (H, W) or (H, W, 3) (luminance is used), e.g. a render's radiance or its specular part.
    mask: (H, W) bool, e.g. the highlighted object's coverage; None = whole image.
    """
    if fit not in ("gaussian", "parabola", "none"):
        raise ValueError(f"highlight_peak: fit must be gaussian, parabola or none, got {fit!r}")
    a = scalar_image(image, "highlight_peak")
    m = np.ones(a.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if m.shape != a.shape:
        raise ValueError(f"highlight_peak: mask shape {m.shape} != image shape {a.shape}")
    usable = m & np.isfinite(a)
    if not usable.any():
        raise ValueError("highlight_peak: no finite pixel inside the mask")
    masked = np.where(usable, a, -np.inf)
    index = int(np.argmax(masked))
    row, col = divmod(index, a.shape[1])
    value = float(a[row, col])
    offsets = [0.0, 0.0]
    if fit != "none":
        for axis, (dr, dc) in enumerate(((1, 0), (0, 1))):
            r0, c0, r1, c1 = row - dr, col - dc, row + dr, col + dc
            if (
                r0 >= 0
                and c0 >= 0
                and r1 < a.shape[0]
                and c1 < a.shape[1]
                and usable[r0, c0]
                and usable[r1, c1]
            ):
                offsets[axis] = _three_point_offset(a[r0, c0], value, a[r1, c1], fit)
    return HighlightPeak(value, row, col, row + offsets[0], col + offsets[1])


def missed_highlight_error(
    image_true: np.ndarray,
    image_test: np.ndarray,
    mask: np.ndarray | None = None,
    *,
    mask_true: np.ndarray | None = None,
    fit: str = "gaussian",
) -> HighlightError:
    """How far a highlight is missed: relative peak error and position offset.

    relative_peak_error = (peak_test - peak_ref) / peak_ref (negative: the highlight is too dim or
    missed, as Gouraud does when the highlight falls inside a polygon); offset_px = Euclidean
    distance between the sub-pixel peak positions of :func:`highlight_peak` (same ``fit``);
    offset_yx = test - reference. image_true is the reference, image_test the image judged (the
    argument order of every comparison function, as in scikit-image). mask restricts the test
    image (and the reference too unless mask_true is given). Raises ValueError if the reference
    peak is not > 0.
    """
    t = highlight_peak(image_test, mask, fit=fit)
    r = highlight_peak(image_true, mask if mask_true is None else mask_true, fit=fit)
    if not r.value > 0:
        raise ValueError(f"missed_highlight_error: reference peak must be > 0, got {r.value!r}")
    dy, dx = t.y - r.y, t.x - r.x
    return HighlightError(t, r, (t.value - r.value) / r.value, math.hypot(dy, dx), (dy, dx))
