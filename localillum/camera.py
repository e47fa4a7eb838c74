"""Viewing transforms: world -> view (VRC) -> clip -> NDC -> raster, Mitsuba's pinhole convention.

Frames (``docs/CONVENTIONS.md``):

* world: right-handed, scene units.
* view (VRC): right-handed, camera at the origin, x right, y up, looking down -z (OpenGL eye space).
  Mitsuba's camera frame is (left, up, forward) = (-x_view, y_view, -z_view), the same camera.
* clip: homogeneous, w_clip = -z_view = view depth d; the view volume is
  -w <= x <= w, -w <= y <= w, 0 <= z <= w (depth range [0, 1], near -> 0, far -> 1).
* raster: x to the right, y down, in pixels; pixel (i, j) covers [i, i+1) x [j, j+1) and its
  centre is (i + 0.5, j + 0.5); row 0 is the top of the image (Mitsuba's film).
"""

from __future__ import annotations

import numpy as np

from .scene import Camera

__all__ = [
    "camera_position",
    "clip_from_view",
    "project_points",
    "raster_from_ndc",
    "view_from_world",
    "world_from_raster",
]


def view_from_world(camera: Camera) -> np.ndarray:
    """(4, 4) float64 rigid transform world -> view, with Mitsuba's look-at (left = up x forward)."""
    forward = camera.forward
    right = np.cross(forward, camera.up)
    right = right / np.linalg.norm(right)
    up = np.cross(right, forward)
    rotation = np.stack([right, up, -forward])
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = -rotation @ camera.origin
    return matrix


def clip_from_view(camera: Camera) -> np.ndarray:
    """(4, 4) float64 perspective projection view -> clip, depth range [0, 1], w = -z_view."""
    tan_x, tan_y = camera.tan_half_fov
    n, f = camera.near, camera.far
    matrix = np.zeros((4, 4))
    matrix[0, 0] = 1.0 / tan_x
    matrix[1, 1] = 1.0 / tan_y
    matrix[2, 2] = -f / (f - n)
    matrix[2, 3] = -f * n / (f - n)
    matrix[3, 2] = -1.0
    return matrix


def raster_from_ndc(camera: Camera) -> np.ndarray:
    """(3, 3) float64 affine map of (x_ndc, y_ndc, 1) to raster (x, y, 1); y is flipped (row 0 top)."""
    w, h = camera.width, camera.height
    return np.array([[w / 2.0, 0.0, w / 2.0], [0.0, -h / 2.0, h / 2.0], [0.0, 0.0, 1.0]])


def camera_position(camera: Camera) -> np.ndarray:
    """(3,) float64 eye position, world frame."""
    return np.asarray(camera.origin, dtype=np.float64)


def project_points(camera: Camera, p_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project world points to raster positions.

    p_world: (N, 3) float64, world frame. Returns (xy_raster (N, 2) float64 pixels, depth (N,)
    float64 view depth d = -z_view in scene units). Points behind the camera get depth <= 0 and a
    meaningless xy.
    """
    p = np.asarray(p_world, dtype=np.float64)
    homogeneous = np.concatenate([p, np.ones((p.shape[0], 1))], axis=1)
    p_clip = homogeneous @ (clip_from_view(camera) @ view_from_world(camera)).T
    w = p_clip[:, 3]
    safe_w = np.where(w != 0, w, 1.0)
    ndc = p_clip[:, :2] / safe_w[:, None]
    xy = ndc @ raster_from_ndc(camera)[:2, :2].T + raster_from_ndc(camera)[:2, 2]
    return xy, w


def world_from_raster(camera: Camera) -> np.ndarray:
    """(3, 3) float64 M with M @ (x, y, 1) = the world direction of the camera ray through raster
    position (x, y) [pixels], scaled to a unit component along the view axis (so a point at view
    depth d on that ray is eye + d * M @ (x, y, 1))."""
    tan_x, tan_y = camera.tan_half_fov
    view_from_raster = np.array(
        [
            [2.0 * tan_x / camera.width, 0.0, -tan_x],
            [0.0, -2.0 * tan_y / camera.height, tan_y],
            [0.0, 0.0, -1.0],
        ]
    )
    world_from_raster: np.ndarray = view_from_world(camera)[:3, :3].T @ view_from_raster
    return world_from_raster
