"""The camera model of ``docs/CONVENTIONS.md`` written out independently, and exact ray casts.

Expected values of the sweeps (coverage, surface points, normals) come from here, never from the
rasterizer under test: pixel-centre rays against planes, spheres and triangles in float64.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localillum.scene import Scene

from .results import Check


@dataclass(frozen=True)
class _Pinhole:
    """The camera model of ``docs/CONVENTIONS.md``, written out here (independent of localillum.camera).

    eye: (3,) world. right, up, forward: (3,) unit world axes (Mitsuba look-at: left = up x f).
    tan_x, tan_y: half extents of the image plane at unit distance. width, height: pixels.
    """

    eye: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray
    tan_x: float
    tan_y: float
    width: int
    height: int
    near: float
    far: float

    @classmethod
    def of(cls, scene: Scene) -> _Pinhole:
        cam = scene.camera
        f = np.asarray(cam.target, float) - np.asarray(cam.origin, float)
        f /= np.linalg.norm(f)
        left = np.cross(cam.up, f)
        left /= np.linalg.norm(left)
        up = np.cross(f, left)
        tan_x, tan_y = cam.tan_half_fov
        return cls(
            np.asarray(cam.origin, float),
            -left,
            up,
            f,
            tan_x,
            tan_y,
            cam.width,
            cam.height,
            cam.near,
            cam.far,
        )

    def rays(self, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """(H, W, 3) world ray directions through the pixel centres (+ offset pixels), unit
        view-axis component."""
        i = np.arange(self.width) + 0.5 + offset[0]
        j = np.arange(self.height) + 0.5 + offset[1]
        sx = (2.0 * i / self.width - 1.0) * self.tan_x
        sy = (1.0 - 2.0 * j / self.height) * self.tan_y
        return self.forward + sx[None, :, None] * self.right + sy[:, None, None] * self.up

    def project(self, p_world: np.ndarray) -> np.ndarray:
        """(N, 2) raster positions (x right, y down, pixels) of world points in front of the camera."""
        q = np.asarray(p_world, float) - self.eye
        depth = q @ self.forward
        sx = (q @ self.right) / depth / self.tan_x
        sy = (q @ self.up) / depth / self.tan_y
        return np.stack([(sx + 1.0) * self.width / 2.0, (1.0 - sy) * self.height / 2.0], axis=-1)


def _polygon_area_perimeter(xy: np.ndarray) -> tuple[float, float]:
    x, y = xy[:, 0], xy[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    perimeter = float(np.sum(np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)))
    return area, perimeter


def _plane_points(pinhole: _Pinhole, normal: np.ndarray, point: np.ndarray) -> np.ndarray:
    """(H, W, 3) world hit points of the pixel-centre rays with the plane (normal, point) (NaN on
    a miss or behind the camera); the exact surface point each pixel of a flat shape shows."""
    d = pinhole.rays()
    denominator = d @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((point - pinhole.eye) @ normal) / denominator
    t = np.where((t > 0) & np.isfinite(t), t, np.nan)
    return pinhole.eye + t[..., None] * d


def _ray_sphere(pinhole: _Pinhole, center: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact first hits of the pixel-centre rays with a sphere: (hit (H, W) bool, normal (H, W, 3))."""
    d = pinhole.rays()
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    o = pinhole.eye - center
    b = d @ o
    disc = b * b - (o @ o - radius * radius)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    hit = (disc > 0) & (t > 0)
    normal = (o + t[..., None] * d) / radius
    return hit, normal


def _ray_triangles(
    pinhole: _Pinhole, triangles: np.ndarray, offset: tuple[float, float] = (0.0, 0.0)
) -> np.ndarray:
    """(H, W) view depth of the nearest hit of the pixel-centre rays with world triangles (inf: none).

    triangles: (T, 3, 3) float64. Moller-Trumbore in float64, written here; rays have a unit
    view-axis component, so the ray parameter is the view depth. Hits outside [near, far] are
    dropped (the clip volume). offset: (dx, dy) pixels added to every pixel centre.
    """
    d = pinhole.rays(offset).reshape(-1, 3)
    best = np.full(d.shape[0], np.inf)
    for a, b, c in np.asarray(triangles, dtype=np.float64):
        e1, e2 = b - a, c - a
        pvec = np.cross(d, e2)
        det = pvec @ e1
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = pinhole.eye - a
        u = (pvec @ s) * inv
        q = np.cross(s, e1)
        v = (d @ q) * inv
        t = (q @ e2) * inv
        inside = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= pinhole.near) & (t <= pinhole.far)
        best = np.where(inside & (t < best), t, best)
    return best.reshape(pinhole.height, pinhole.width)


#: Raster positions are snapped to 1/256 pixel: an edge moves by at most half of that.
_SNAP_PX = 1.0 / 256.0


def _expected_coverage(pinhole: _Pinhole, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(expected, ambiguous) (H, W) bool: ray-cast coverage, and the pixels whose coverage changes
    when the centre moves by 1/256 px (snapping and the fill rule's ties decide those)."""
    centre = np.isfinite(_ray_triangles(pinhole, triangles))
    ambiguous = np.zeros_like(centre)
    for offset in ((_SNAP_PX, 0.0), (-_SNAP_PX, 0.0), (0.0, _SNAP_PX), (0.0, -_SNAP_PX)):
        ambiguous |= np.isfinite(_ray_triangles(pinhole, triangles, offset)) != centre
    return centre, ambiguous


def _coverage_check(
    name: str, covered: np.ndarray, expected: np.ndarray, ambiguous: np.ndarray, rule: str
) -> Check:
    wrong = int(np.sum((covered != expected) & ~ambiguous))
    return Check(
        name,
        wrong == 0,
        float(wrong),
        0.0,
        rule + f"; pixels within 1/256 px of an edge ({int(ambiguous.sum())}) may go either way",
    )
