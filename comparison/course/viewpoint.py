"""Does the radiance of a surface point change when the camera moves? (Lambert: no; the Phong
model's specular term: yes.) Measured on the physical reference, at the same surface points.

:func:`orbit` moves the camera about its target; :func:`view_change` takes the radiance of the
same scene from both cameras and the rasterizer's geometry of both views (which surface each pixel
sees, and at what depth), carries every pixel of view A whose surface point is visible in view B to
its position there (the point ``eye + d M (x, y, 1)`` projected into B) and samples B bilinearly.
Pixels within 2 px of a silhouette in either view, outside B, or occluded in B (B's depth there
differs from the point's by more than 1 %) are left out.

The measure is the relative RMS change of luminance, ``R = sqrt(mean((L_B - L_A)^2)) / mean(L_A)``.
Monte Carlo noise adds ``N^2 = mean(Var_A + Var_B') / mean(L_A)^2`` to R^2 (Var_B' the bilinear
weights squared times B's variance of the mean), so the value reported is ``sqrt(max(R^2 - N^2,
0))`` and its noise ``N (2 / M)^(1/4)`` for M pixels: the spread of the debiased estimate when the
true change is 0 (the case the claims hinge on), an upper estimate otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.ndimage

from localillum.camera import project_points, world_from_raster
from localillum.render import Image
from localillum.scene import Scene

from .context import LUMINANCE, luminance

__all__ = ["ViewChange", "orbit", "view_change"]


def orbit(scene: Scene, degrees: float) -> Scene:
    """The scene with its camera turned by ``degrees`` about the camera's up axis through its
    target (same distance, same target, same up)."""
    cam = scene.camera
    axis = np.asarray(cam.up, np.float64)
    axis = axis / np.linalg.norm(axis)
    offset = np.asarray(cam.origin, np.float64) - np.asarray(cam.target, np.float64)
    a = math.radians(degrees)
    rotated = (
        offset * math.cos(a)
        + np.cross(axis, offset) * math.sin(a)
        + axis * float(axis @ offset) * (1.0 - math.cos(a))
    )
    return scene.with_camera(origin=np.asarray(cam.target, np.float64) + rotated)


@dataclass(frozen=True)
class ViewChange:
    """value: debiased relative RMS change; noise: its noise (module docstring); raw: R before
    debiasing; noise_level: N; pixels: M, the surface points compared."""

    value: float
    noise: float
    raw: float
    noise_level: float
    pixels: int


def _sample(image: np.ndarray, x: np.ndarray, y: np.ndarray, power: int = 1) -> np.ndarray:
    """sum_k w_k^power image[k] over the bilinear taps of (H, W) ``image`` at raster positions
    (pixel centres at i + 1/2): the bilinear sample (power 1), or with power 2 and a variance
    image the variance of that sample."""
    gx, gy = x - 0.5, y - 0.5
    i0, j0 = np.floor(gx).astype(int), np.floor(gy).astype(int)
    fx, fy = gx - i0, gy - j0
    value = np.zeros(x.shape)
    for dj, wy in ((0, 1.0 - fy), (1, fy)):
        for di, wx in ((0, 1.0 - fx), (1, fx)):
            value += (wx * wy) ** power * image[j0 + dj, i0 + di]
    return value


def _neighbours_equal(ids: np.ndarray, x: np.ndarray, y: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    gx, gy = x - 0.5, y - 0.5
    i0, j0 = np.floor(gx).astype(int), np.floor(gy).astype(int)
    ok = np.ones(x.shape, bool)
    for dj in (0, 1):
        for di in (0, 1):
            ok &= ids[j0 + dj, i0 + di] == wanted
    return ok


def view_change(
    radiance_a: np.ndarray,
    variance_a: np.ndarray | None,
    radiance_b: np.ndarray,
    variance_b: np.ndarray | None,
    geometry_a: Image,
    geometry_b: Image,
    scene_a: Scene,
    scene_b: Scene,
    shapes: tuple[int, ...] | None = None,
) -> ViewChange:
    """The relative RMS change of the radiance at the same surface points between two views.

    radiance_*: (H, W, 3) linear radiance of the scene from camera A and B (``scene_a``,
    ``scene_b``: the same scene but the camera); variance_*: their per-pixel variance of the mean,
    or None for a deterministic image; geometry_*: rasterizer images of the two views (``shape_id``
    (H, W) int32 and ``depth`` (H, W) view depth [scene units]); shapes: the shape ids compared
    (None: all). Raises ValueError when no surface point is seen in both views.
    """
    ids_a, ids_b = np.asarray(geometry_a.shape_id), np.asarray(geometry_b.shape_id)
    keep = ids_a >= 0 if shapes is None else np.isin(ids_a, shapes)
    # 2 px from any silhouette: there the pixel averages of the reference mix two surfaces
    edges_a = scipy.ndimage.morphological_gradient(ids_a, size=3) != 0
    edges_b = scipy.ndimage.morphological_gradient(ids_b, size=3) != 0
    keep &= ~scipy.ndimage.binary_dilation(edges_a, iterations=2)
    rows, cols = np.nonzero(keep)
    depth = np.asarray(geometry_a.depth, np.float64)[rows, cols]
    rays = (
        np.stack([cols + 0.5, rows + 0.5, np.ones(rows.size)], axis=1) @ world_from_raster(scene_a.camera).T
    )
    points = np.asarray(scene_a.camera.origin, np.float64) + depth[:, None] * rays
    xy, depth_b = project_points(scene_b.camera, points)
    height, width = ids_b.shape
    x, y = xy[:, 0], xy[:, 1]
    inside = (depth_b > 0) & (x >= 1.0) & (x <= width - 1.0) & (y >= 1.0) & (y <= height - 1.0)
    x, y, depth_b, rows, cols = x[inside], y[inside], depth_b[inside], rows[inside], cols[inside]
    wanted = ids_a[rows, cols]
    ok = _neighbours_equal(ids_b, x, y, wanted)
    near_i = np.clip(np.floor(x).astype(int), 0, width - 1)
    near_j = np.clip(np.floor(y).astype(int), 0, height - 1)
    seen = np.asarray(geometry_b.depth, np.float64)[near_j, near_i]
    ok &= np.abs(seen - depth_b) <= 0.01 * depth_b
    ok &= ~scipy.ndimage.binary_dilation(edges_b, iterations=2)[near_j, near_i]
    if not ok.any():
        raise ValueError("view_change: no surface point is seen in both views")
    x, y, rows, cols = x[ok], y[ok], rows[ok], cols[ok]
    la = luminance(radiance_a)[rows, cols]
    lb = _sample(luminance(radiance_b), x, y)
    variance = np.zeros(la.shape)
    # the luminance of independent channels has variance sum_c w_c^2 Var_c
    weights = LUMINANCE**2
    if variance_a is not None:
        variance += (np.asarray(variance_a, np.float64) @ weights)[rows, cols]
    if variance_b is not None:
        variance += _sample(np.asarray(variance_b, np.float64) @ weights, x, y, power=2)
    mean = float(la.mean())
    if not mean > 0:
        raise ValueError("view_change: the compared surface points are black")
    raw = math.sqrt(float(np.mean((lb - la) ** 2))) / mean
    level = math.sqrt(float(variance.mean())) / mean
    value = math.sqrt(max(raw * raw - level * level, 0.0))
    return ViewChange(value, level * (2.0 / la.size) ** 0.25, raw, level, int(la.size))
