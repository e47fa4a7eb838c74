"""Pinhole camera rays written from the convention (docs/CONVENTIONS.md, Mitsuba's ``look_at``), not
from the renderers: the one copy the tests' closed forms use.

Frame: forward ``f = normalize(target - origin)``, ``left = normalize(up x f)``, ``up' = f x left``
(right = -left). Film positions ``film_xy`` (..., 2) are in pixels, x to the right, y down, pixel
(i, j) covering [i, i+1) x [j, j+1), so row 0 is the top of the image. The film point (x, y) has
the direction ``f + (2x/W - 1) tan_x right + (1 - 2y/H) tan_y up'``. All arrays float64, world frame.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "camera_directions",
    "film_directions",
    "look_at_frame",
    "pixel_centres",
    "pixel_ray_directions",
    "pixel_subsamples",
    "tan_half_fov",
]


def look_at_frame(origin: Any, target: Any, up: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up') unit (3,) vectors of Mitsuba's look_at: left = normalize(up x f)."""
    f = np.asarray(target, float) - np.asarray(origin, float)
    f /= np.linalg.norm(f)
    left = np.cross(np.asarray(up, float), f)
    left /= np.linalg.norm(left)
    up2 = np.cross(f, left)
    return f, -left, up2


def tan_half_fov(fov_deg: float, fov_axis: str, width: int, height: int) -> tuple[float, float]:
    """(tan_x, tan_y) of the half field of view; ``fov_axis`` x, y, smaller or larger (Mitsuba's)."""
    if fov_axis == "smaller":
        fov_axis = "y" if width >= height else "x"
    elif fov_axis == "larger":
        fov_axis = "x" if width >= height else "y"
    t = math.tan(math.radians(fov_deg) / 2.0)
    aspect = width / height
    return (t, t / aspect) if fov_axis == "x" else (t * aspect, t)


def film_directions(
    origin: Any,
    target: Any,
    up: Any,
    tan_x: float,
    tan_y: float,
    width: int,
    height: int,
    film_xy: np.ndarray,
) -> np.ndarray:
    """(..., 3) unit world directions of the pinhole rays through film positions (..., 2) [pixels]."""
    f, right, up2 = look_at_frame(origin, target, up)
    x = (2.0 * film_xy[..., 0] / width - 1.0) * tan_x
    y = (1.0 - 2.0 * film_xy[..., 1] / height) * tan_y
    d = f + x[..., None] * right + y[..., None] * up2
    unit: np.ndarray = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return unit


def pixel_ray_directions(
    origin: Any, target: Any, up: Any, fov_x_deg: float, width: int, height: int, film_xy: np.ndarray
) -> np.ndarray:
    """:func:`film_directions` with the field of view along x (Mitsuba's default fov_axis)."""
    tan_x, tan_y = tan_half_fov(fov_x_deg, "x", width, height)
    return film_directions(origin, target, up, tan_x, tan_y, width, height, film_xy)


def camera_directions(camera: Any, film_xy: np.ndarray) -> np.ndarray:
    """:func:`film_directions` for a ``localillum.scene.Camera`` (its origin, target, up, fov)."""
    tan_x, tan_y = camera.tan_half_fov
    return film_directions(
        camera.origin, camera.target, camera.up, tan_x, tan_y, camera.width, camera.height, film_xy
    )


def pixel_centres(width: int, height: int) -> np.ndarray:
    """Film positions (H, W, 2) of the pixel centres (i + 0.5, j + 0.5)."""
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    return np.stack([cols, rows], axis=-1)


def pixel_subsamples(width: int, height: int, sub: int) -> np.ndarray:
    """Film positions (H, W, sub*sub, 2) of a sub x sub midpoint grid per pixel (x fastest)."""
    offsets = (np.arange(sub) + 0.5) / sub
    ox, oy = np.meshgrid(offsets, offsets)
    cols, rows = np.meshgrid(np.arange(width), np.arange(height))
    x = cols[..., None] + ox.ravel()[None, None, :]
    y = rows[..., None] + oy.ravel()[None, None, :]
    return np.stack([x, y], axis=-1)
