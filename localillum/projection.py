"""World -> view -> clip for vertices, and clip -> NDC -> raster for (clipped) triangles.

Stages 2 and 5 of the lecture's pipeline ("transform to WC and VRC", "projection of clipped
polygons"). Frames and ranges are those of ``localillum.camera`` / ``docs/CONVENTIONS.md``.

Precision: float64 throughout (per vertex or per clipped triangle, so cheap): the snapped
int64 positions must not depend on a float32 rounding of the projection, or two renders of the
same mesh would be snapped differently from the OpenGL peer's float32-free reference (kept
float64; the stage is a few ms, so float32 would not pay).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import clip_from_view, raster_from_ndc, view_from_world
from .frozen import lock_arrays
from .parallel import row_product
from .scene import Camera

__all__ = ["SUBPIXEL_BITS", "ClipVertices", "ScreenTriangles", "to_clip", "to_raster"]

#: Raster positions are snapped to 1/2^8 pixel (as GPUs do) so that edge functions are exact
#: integers: two triangles that share an edge then agree bit for bit on which side a pixel is.
SUBPIXEL_BITS = 8


@dataclass(frozen=True, eq=False)
class ClipVertices:
    """Vertices after the viewing transform.

    p_clip: (V, 4) float64 homogeneous clip coordinates, w = -z_view.
    """

    p_clip: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)


@dataclass(frozen=True, eq=False)
class ScreenTriangles:
    """Clipped triangles in raster space, ready for the rasterizer (T triangles).

    xy_fixed: (T, 3, 2) int64 raster positions in 1/2^SUBPIXEL_BITS pixels (x right, y down):
        these decide coverage (exact integer edge functions).
    xy_raster: (T, 3, 2) float64 unsnapped raster positions in pixels: these give the
        interpolation weights, so attributes do not inherit the snapping error (which a
        near-clipped triangle with 1/w varying by orders of magnitude would amplify).
    z_ndc: (T, 3) float64 depth in [0, 1] (affine in raster space).
    inv_w: (T, 3) float64 1 / w_clip = 1 / view depth (affine in raster space).
    source_face: (T,) int64 index of the world face each triangle was clipped from.
    weights: (T, 3, 3) float64; row k holds the barycentric weights of clipped vertex k with
        respect to the three vertices of its source face (identity for unclipped triangles).
    """

    xy_fixed: np.ndarray
    xy_raster: np.ndarray
    z_ndc: np.ndarray
    inv_w: np.ndarray
    source_face: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)


def to_clip(p_world: np.ndarray, camera: Camera) -> ClipVertices:
    """Apply view_from_world and clip_from_view. p_world: (V, 3) float64, world frame."""
    view = view_from_world(camera)
    p_view = row_product(p_world, view[:3, :3].T) + view[:3, 3]
    clip = clip_from_view(camera)
    p_clip = np.empty((p_view.shape[0], 4))
    p_clip[:, 0] = clip[0, 0] * p_view[:, 0]
    p_clip[:, 1] = clip[1, 1] * p_view[:, 1]
    p_clip[:, 2] = clip[2, 2] * p_view[:, 2] + clip[2, 3]
    p_clip[:, 3] = -p_view[:, 2]
    return ClipVertices(p_clip)


def to_raster(
    p_clip: np.ndarray,
    source_face: np.ndarray,
    weights: np.ndarray,
    camera: Camera,
    offset: tuple[float, float] = (0.0, 0.0),
) -> ScreenTriangles:
    """Perspective divide and viewport for clipped triangles.

    p_clip: (T, 3, 4) float64 clip coordinates, every vertex inside the (guard-band) clip volume
    so w >= near > 0. offset: (ox, oy) [pixels] sub-pixel sample position relative to the pixel
    centre: the raster is shifted by -offset before snapping, so the rasterizer's pixel centre
    (i + 0.5, j + 0.5) samples the camera's raster position (i + 0.5 + ox, j + 0.5 + oy).
    (0, 0) leaves the positions bit for bit as without it.
    """
    w = p_clip[..., 3]
    inv_w = 1.0 / w
    ndc_x = p_clip[..., 0] * inv_w
    ndc_y = p_clip[..., 1] * inv_w
    z_ndc = np.clip(p_clip[..., 2] * inv_w, 0.0, 1.0)
    viewport = raster_from_ndc(camera)
    scale = float(1 << SUBPIXEL_BITS)
    x = (ndc_x * viewport[0, 0] + (viewport[0, 2] - offset[0])) * scale
    y = (ndc_y * viewport[1, 1] + (viewport[1, 2] - offset[1])) * scale
    xy_fixed = np.stack([np.rint(x), np.rint(y)], axis=-1).astype(np.int64)
    xy_raster = np.stack([x, y], axis=-1) / scale
    return ScreenTriangles(xy_fixed, xy_raster, z_ndc, inv_w, source_face, weights)
