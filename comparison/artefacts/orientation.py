"""Orientation dependence: images rotated in the screen plane, rolled cameras, split quads.

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.ndimage
import scipy.special


def _center(shape: tuple[int, ...], center: tuple[float, float] | None) -> tuple[float, float]:
    # The optical axis passes through raster (W/2, H/2) = index ((H-1)/2, (W-1)/2).
    return (
        ((shape[0] - 1) / 2.0, (shape[1] - 1) / 2.0)
        if center is None
        else (float(center[0]), float(center[1]))
    )


def rotate_image(
    image: np.ndarray,
    angle_deg: float,
    center: tuple[float, float] | None = None,
    *,
    order: int = 1,
    cval: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Rotate an image's content counter-clockwise on screen by ``angle_deg`` about ``center``.

    center: (row, col) in pixel-index coordinates (pixel centres at integers); default the image
    centre ((H-1)/2, (W-1)/2), where a centred pinhole's optical axis meets the image.
    order: spline order of :func:`scipy.ndimage.map_coordinates` (1 = bilinear).
    Returns (rotated, valid): valid (H, W) bool marks output pixels whose source point lies inside
    the image (others get ``cval``). Works on (H, W) and (H, W, C).
    """
    a = np.asarray(image, dtype=np.float64)
    if a.ndim not in (2, 3):
        raise ValueError(f"rotate_image: expected (H, W) or (H, W, C), got shape {a.shape}")
    cy, cx = _center(a.shape, center)
    theta = math.radians(angle_deg)
    c, s = math.cos(theta), math.sin(theta)
    rows, cols = np.meshgrid(
        np.arange(a.shape[0], dtype=np.float64), np.arange(a.shape[1], dtype=np.float64), indexing="ij"
    )
    # Screen axes: x right, y up (y = -(row - cy)). Output point q samples the source at R(-theta) q.
    x, y = cols - cx, cy - rows
    xs, ys = c * x + s * y, -s * x + c * y
    src_rows, src_cols = cy - ys, cx + xs
    eps = 1e-9
    valid = (
        (src_rows >= -eps)
        & (src_rows <= a.shape[0] - 1 + eps)
        & (src_cols >= -eps)
        & (src_cols <= a.shape[1] - 1 + eps)
    )
    coords = np.stack([src_rows, src_cols])
    if a.ndim == 2:
        out = scipy.ndimage.map_coordinates(a, coords, order=order, mode="constant", cval=cval)
    else:
        out = np.stack(
            [
                scipy.ndimage.map_coordinates(a[..., k], coords, order=order, mode="constant", cval=cval)
                for k in range(a.shape[2])
            ],
            axis=-1,
        )
    return out, valid


def rotate_image_back(
    image: np.ndarray, angle_deg: float, center: tuple[float, float] | None = None, *, order: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Undo a counter-clockwise screen rotation by ``angle_deg``: :func:`rotate_image` by -angle.

    Use it on an image rendered with the scene rotated by +angle about the view axis (CCW as seen
    by the viewer), e.g. with the camera rolled by :func:`roll_up_vector`. Returns (image, valid).
    """
    return rotate_image(image, -angle_deg, center, order=order)


def roll_up_vector(origin: np.ndarray, target: np.ndarray, up: np.ndarray, angle_deg: float) -> np.ndarray:
    """Camera up vector that makes the rendered content turn counter-clockwise by ``angle_deg``.

    Rotating the scene CCW about the view axis (as seen by the viewer) is the same image as rolling
    the camera clockwise: the new up is the old one rotated by -angle about the forward axis
    (Rodrigues). origin, target, up: (3,) world frame. Returns (3,) unit up, world frame.
    """
    forward = np.asarray(target, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    f = forward / np.linalg.norm(forward)
    u = np.asarray(up, dtype=np.float64)
    u = u - f * (u @ f)  # the part of up that the camera uses
    u = u / np.linalg.norm(u)
    # Seen by the viewer (looking along f), CCW screen rotation is a rotation about -f.
    theta = math.radians(-angle_deg)
    axis = -f
    rotated = (
        u * math.cos(theta) + np.cross(axis, u) * math.sin(theta) + axis * (axis @ u) * (1 - math.cos(theta))
    )
    return rotated / np.linalg.norm(rotated)


@dataclass(frozen=True)
class OrientationDependence:
    """Result of :func:`orientation_dependence`, one entry per angle.

    angles_deg: (K,). mean_abs, max_abs, rms: (K,) statistics of |rotated-back - unrotated| over the
    compared pixels (channel mean). pixels: (K,) number of compared pixels.
    """

    angles_deg: np.ndarray
    mean_abs: np.ndarray
    max_abs: np.ndarray
    rms: np.ndarray
    pixels: np.ndarray


def orientation_dependence(
    render_fn: Callable[[float], object],
    angles_deg: Sequence[float],
    *,
    mask: np.ndarray | None = None,
    center: tuple[float, float] | None = None,
    erode_px: int = 1,
) -> OrientationDependence:
    """Render rotated about the view axis, rotate the image back, compare with the unrotated render.

    render_fn(angle_deg) returns the image of the scene rotated CCW by angle_deg on screen, either
    an (H, W[, C]) array or a pair (image, coverage) with a (H, W) bool coverage. The image at angle
    0 is the baseline. Compared pixels: baseline coverage (or ``mask``) AND the rotated-back
    coverage (bilinear coverage >= 1 - 1e-6) AND inside the image after rotation, eroded by
    ``erode_px`` pixels so that the bilinear resampling of edges is not counted. A method whose
    image is covariant under rotation (any triangle rasterizer on a fixed mesh, Phong shading)
    scores the resampling error only; the lecture's scan-line interpolation of a polygon does not
    (for a quad with corner twist k it moves from bilinear at 0 degrees to a diagonal split at
    45 degrees: mean gap |k|/12, :func:`split_quad_gap`).
    """

    def call(angle: float) -> tuple[np.ndarray, np.ndarray | None]:
        result = render_fn(angle)
        if isinstance(result, tuple):
            image, coverage = result
            return np.asarray(image, dtype=np.float64), np.asarray(coverage, dtype=bool)
        return np.asarray(result, dtype=np.float64), None

    base, base_cov = call(0.0)
    region = np.ones(base.shape[:2], dtype=bool)
    if mask is not None:
        region &= np.asarray(mask, dtype=bool)
    elif base_cov is not None:
        region &= base_cov
    angles = np.asarray(list(angles_deg), dtype=np.float64)
    stats = np.zeros((4, angles.size))
    for i, angle in enumerate(angles):
        image, coverage = call(float(angle))
        if image.shape != base.shape:
            raise ValueError(
                f"orientation_dependence: image at {angle} deg has shape {image.shape}, expected {base.shape}"
            )
        back, valid = rotate_image_back(image, float(angle), center)
        compare = region & valid
        if coverage is not None:
            cov_back, _ = rotate_image_back(coverage.astype(np.float64), float(angle), center)
            compare &= cov_back >= 1.0 - 1e-6
        if erode_px > 0:
            compare = scipy.ndimage.binary_erosion(compare, iterations=int(erode_px), border_value=0)
        diff = np.abs(back - base)
        if diff.ndim == 3:
            diff = diff.mean(axis=-1)
        values = diff[compare]
        if values.size == 0:
            raise ValueError(f"orientation_dependence: no pixel left to compare at {angle} deg")
        stats[:, i] = values.mean(), values.max(), np.sqrt(np.mean(values**2)), values.size
    return OrientationDependence(angles, stats[0], stats[1], stats[2], stats[3].astype(np.int64))


def split_quad_gap(c00: float, c10: float, c01: float, c11: float) -> dict[str, float]:
    """Closed-form mean gaps between the interpolations of a quad's four corner values.

    Corners c_uv at (u, v) in {0, 1}^2; twist k = c00 - c10 - c01 + c11. Bilinear interpolation B
    and the split along the diagonal (0,0)-(1,1) (T1) differ by B - T1 = -k min(u, v) (1 - max(u, v)),
    whose mean over the unit square is |k| * 2 * integral_0^1 u^2 (1 - u)/2 du = |k|/12; the other
    diagonal gives the same by symmetry, and the two splits differ by
    T1 - T2 = k [f(u, v) + f(1 - u, v)], f = min(u, v)(1 - max(u, v)) >= 0, mean |k|/6.
    Means are over the quad's parameter square (equal to screen-area means when the quad is seen
    head-on, as an affine image of a square). Returns {"twist", "bilinear_vs_split",
    "split_vs_split"}.
    """
    k = float(c00) - float(c10) - float(c01) + float(c11)
    return {"twist": k, "bilinear_vs_split": abs(k) / 12.0, "split_vs_split": abs(k) / 6.0}
