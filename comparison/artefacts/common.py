"""Shared by the artefact measures: the Rec. 709 luminance and the reduction of an image to one
value per pixel (see :mod:`comparison.artefacts` for the image conventions)."""

from __future__ import annotations

import numpy as np

from localillum.radiometry import REC709_LUMINANCE

__all__ = ["REC709", "luminance", "scalar_image"]

REC709 = np.asarray(REC709_LUMINANCE)


def luminance(image: np.ndarray) -> np.ndarray:
    """Rec. 709 / sRGB luminance Y of linear RGB.

    image: (..., 3) linear RGB (any unit) -> (...) float64 in the same unit.
    """
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"luminance: expected (..., 3) linear RGB, got shape {a.shape}")
    return a @ REC709


def scalar_image(image: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 3:
        if a.shape[-1] == 1:
            return a[..., 0]
        if a.shape[-1] == 3:
            return luminance(a)
    if a.ndim != 2:
        raise ValueError(f"{what}: expected an (H, W), (H, W, 1) or (H, W, 3) image, got shape {a.shape}")
    return a
