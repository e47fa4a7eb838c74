"""The lat-long environment map: a scene's light at infinity (``[environment]``), as Mitsuba's ``envmap``.

Convention (Mitsuba 3's ``envmap`` plugin, read in its source and checked against its ``eval`` on
Mitsuba 3.9.1: ``tests/localillum/test_latlong.py``). A world direction d goes to the map frame by
m = R^T d / |d| (R = ``world_from_map``, a rotation, the scene file's ``environment.transform``,
Mitsuba's ``to_world``); then, +y being the map's "up",

    u = atan2(m_x, -m_z) / (2 pi)     (periodic; u = 1/2 looks along +z)
    v = acos(m_y) / pi                (0 at +y, 1 at -y)

A map of H rows x W columns (row 0 the top row of the image file) has column j's centre at
u = (j + 1/2) / W and row i at v = i / (H - 1): the first row lies on +y itself, the last on -y.
The radiance L(d) = scale x the bilinear interpolation of the four texels around
(x, y) = ((u - 1/(2W)) W mod W, v (H - 1)), periodic across the u seam, with rows clamped to the
last pair. Units: a texel holds radiance [W m^-2 sr^-1] (linear RGB) before ``scale``, on both
sides (Mitsuba reads the same float32 texels, ``reference.translate``).

The lecture's ambient term from a map (:func:`mean_weights`, :func:`solid_angle_mean`): I_a is the
map's mean radiance over the sphere of directions, (1 / 4 pi) int L dw (scale included). That is
what a uniform environment of the same *normal-averaged* irradiance has: for a convex unoccluded
Lambertian surface the exact radiance is rho E(n) / pi with E(n) = int L(w) max(0, n.w) dw,
whose mean over all normals n is pi I_a; k_a I_a stands for that mean and misses how E(n)
varies with n (the map's directional variation: :func:`irradiance` computes E(n), and
:func:`ambient_error` the relMSE of the constant against it over all normals). The mean is the
exact integral of the interpolated map: the mean over u of a row is its texel mean (periodic
linear interpolation keeps it), and row i is weighted by int hat_i(theta) sin(theta) d theta over
its linear "hat" in theta (closed form below); for a fine map this is sin(theta_i) delta-theta,
the sin(theta) weighting of the texel rows (a plain texel mean over-weights the poles).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

__all__ = [
    "MIN_HEIGHT",
    "MIN_WIDTH",
    "MapError",
    "ambient_error",
    "irradiance",
    "lookup",
    "mean_weights",
    "read_map",
    "seen_behind",
    "solid_angle_mean",
    "to_map",
    "uv_of",
]

#: Smallest map Mitsuba accepts (its ``envmap`` refuses fewer than 2 columns or 3 rows).
MIN_WIDTH, MIN_HEIGHT = 2, 3


class MapError(ValueError):
    """A map file that cannot be an environment (the message names the file and says why)."""


def read_map(path: str | Path, maximum: float) -> tuple[np.ndarray, str]:
    """((H, W, 3) float32 texels, row 0 at the top; SHA-256 hex of the file's bytes) of an OpenEXR
    file of exactly the channels R, G, B holding finite radiance in [0, ``maximum``], at least
    :data:`MIN_WIDTH` x :data:`MIN_HEIGHT` texels. Raises :class:`MapError` naming the file."""
    from .imageio import ImageFileError, read_exr  # lazy: OpenEXR loads only when a map is read

    path = Path(path)
    shown = repr(str(path))
    if path.suffix.lower() != ".exr":
        raise MapError(f"{shown}: expected an OpenEXR file (.exr) of linear RGB radiance")
    try:
        channels, _ = read_exr(path)
        data = path.read_bytes()
    except ImageFileError as error:
        raise MapError(str(error)) from None
    except OSError as error:
        raise MapError(f"{shown}: cannot read the map: {error.strerror or error}") from None
    if set(channels) != {"RGB"}:
        names = ", ".join(sorted(channels)) or "none"
        raise MapError(f"{shown}: expected exactly the channels R, G, B (linear RGB radiance), got {names}")
    texels = np.ascontiguousarray(channels["RGB"], dtype=np.float32)
    height, width = texels.shape[:2]
    if width < MIN_WIDTH or height < MIN_HEIGHT:
        raise MapError(
            f"{shown}: a lat-long map needs at least {MIN_WIDTH} x {MIN_HEIGHT} texels, got {width} x {height}"
        )
    for bad, what in (
        (~np.isfinite(texels), "not finite (NaN or Inf)"),
        (texels < 0.0, "negative"),
        (texels > maximum, f"above {maximum:g}"),
    ):
        if bad.any():
            row, column, _ = np.argwhere(bad)[0]
            count = int(bad.any(axis=2).sum())
            raise MapError(
                f"{shown}: {count} texel(s) are {what}, the first at row {row}, column {column}; "
                f"expected finite radiance in [0, {maximum:g}]"
            )
    return texels, hashlib.sha256(data).hexdigest()


def to_map(directions_world: np.ndarray, world_from_map: np.ndarray) -> np.ndarray:
    """(P, 3) float64 map-frame unit directions m = R^T d / |d| of world directions (P, 3); a
    zero direction stays 0."""
    d = np.asarray(directions_world, dtype=np.float64) @ np.asarray(world_from_map, dtype=np.float64)
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    unit: np.ndarray = np.divide(d, length, out=np.zeros_like(d), where=length > 0.0)
    return unit


def uv_of(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u in (-1/2, 1/2], v in [0, 1]) of map-frame unit directions m (P, 3) (module docstring)."""
    u = np.arctan2(m[:, 0], -m[:, 2]) / (2.0 * np.pi)
    v = np.arccos(np.clip(m[:, 1], -1.0, 1.0)) / np.pi
    return u, v


def lookup(texels: np.ndarray, m: np.ndarray) -> np.ndarray:
    """(P, 3) float64 bilinear radiance of ``texels`` (H, W, 3) (scale not applied) along the
    map-frame unit directions ``m`` (P, 3) (module docstring); 0 for a zero direction."""
    height, width = texels.shape[:2]
    u, v = uv_of(m)
    x = u - 0.5 / width
    x = (x - np.floor(x)) * width  # [0, W]: W only by rounding, then the seam's weight is 1
    y = v * (height - 1)
    x0 = np.minimum(np.floor(x).astype(np.int64), width - 1)
    y0 = np.minimum(np.floor(y).astype(np.int64), height - 2)
    x1 = (x0 + 1) % width  # periodic: column W is column 0
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    t = texels.astype(np.float64) if texels.dtype != np.float64 else texels
    top = t[y0, x0] * (1.0 - fx) + t[y0, x1] * fx
    bottom = t[y0 + 1, x0] * (1.0 - fx) + t[y0 + 1, x1] * fx
    out: np.ndarray = top * (1.0 - fy) + bottom * fy
    out[~np.any(m != 0.0, axis=1)] = 0.0
    return out


def mean_weights(height: int) -> np.ndarray:
    """(H,) float64 weights of the row means in the solid-angle mean (they sum to 1).

    Row i sits at theta_i = i h, h = pi / (H - 1), and the map is linear in theta between rows,
    so row i's weight is (1/2) int hat_i(theta) sin(theta) d theta, with, over [a, b] = [theta_i,
    theta_i+1]: int (theta - a)/h sin = (sin b - sin a)/h - cos b (to row i + 1) and the rest of
    int sin = cos a - cos b (to row i)."""
    if height < 2:
        raise ValueError(f"mean_weights: expected at least 2 rows, got {height}")
    theta = np.arange(height) * (np.pi / (height - 1))
    a, b = theta[:-1], theta[1:]
    h = np.pi / (height - 1)
    upper = (np.sin(b) - np.sin(a)) / h - np.cos(b)
    lower = (np.cos(a) - np.cos(b)) - upper
    weights = np.zeros(height)
    weights[:-1] += lower
    weights[1:] += upper
    result: np.ndarray = 0.5 * weights
    return result


def solid_angle_mean(texels: np.ndarray) -> np.ndarray:
    """(3,) float64 mean radiance of the map over all directions (scale not applied): the row
    means weighted by :func:`mean_weights`."""
    rows = np.asarray(texels, dtype=np.float64).mean(axis=1)  # (H, 3)
    mean: np.ndarray = mean_weights(rows.shape[0]) @ rows
    return mean


def _sphere_grid(rows: int) -> tuple[np.ndarray, np.ndarray]:
    """((rows 2 rows, 3) unit directions, their solid angles [sr]): midpoints of a (theta, phi)
    grid of ``rows`` x 2 ``rows`` cells (z-polar; any frame, the sphere is covered uniformly)."""
    theta = (np.arange(rows) + 0.5) * np.pi / rows
    phi = (np.arange(2 * rows) + 0.5) * np.pi / rows
    t, p = np.meshgrid(theta, phi, indexing="ij")
    direction = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    solid = (np.sin(t) * (np.pi / rows) ** 2).reshape(-1)
    return direction, solid


def irradiance(texels: np.ndarray, scale: float, m_normals: np.ndarray, rows: int = 64) -> np.ndarray:
    """(N, 3) float64 irradiance E(n) = int L(w) max(0, n.w) dw [W m^-2] of the map (scale
    applied) on unit normals ``m_normals`` (N, 3) in the map frame, by a midpoint quadrature over
    ``rows`` x 2 ``rows`` cells of the sphere (the map looked up bilinearly at each cell's centre;
    64 rows: about 1e-3 relative on smooth maps, finer maps need more)."""
    direction, solid = _sphere_grid(rows)
    radiance = lookup(texels, direction) * (scale * solid)[:, None]  # (D, 3)
    out = np.empty((m_normals.shape[0], 3))
    for start in range(0, m_normals.shape[0], 256):  # (256, D) cosines at a time
        cosine = np.maximum(m_normals[start : start + 256] @ direction.T, 0.0)
        out[start : start + 256] = cosine @ radiance
    return out


def ambient_error(texels: np.ndarray, scale: float, normals: int = 1024, epsilon: float = 1e-2) -> float:
    """relMSE mean((k - x)^2 / (x^2 + epsilon)) of the ambient constant k = scale x
    :func:`solid_angle_mean` against x = E(n) / pi (:func:`irradiance`), the exact radiance of a
    white (rho = 1) convex unoccluded Lambertian surface, over ``normals`` normals spread evenly
    over the sphere (a Fibonacci lattice) and the three channels: what the lecture's ambient term
    misses of this map (0 for a constant map)."""
    k = np.arange(normals) + 0.5
    z = 1.0 - 2.0 * k / normals
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5.0**0.5) * k
    n = np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)
    exact = irradiance(texels, scale, n) / np.pi
    constant = scale * solid_angle_mean(texels)
    return float(np.mean((constant - exact) ** 2 / (exact * exact + epsilon)))


def seen_behind(
    texels: np.ndarray,
    scale: float,
    world_from_map: np.ndarray,
    world_from_pixel: np.ndarray,
    width: int,
    pixels: np.ndarray,
) -> np.ndarray:
    """(K, 3) float64 radiance of the map seen through the centres of ``pixels`` (K,) int (flat
    row-major indices of a ``width``-wide frame): the ray through raster (x + 1/2, y + 1/2) has the
    world direction ``world_from_pixel`` (3, 3) @ (x + 1/2, y + 1/2, 1) (``camera.world_from_raster``,
    with a sample's offset folded in)."""
    column = (pixels % width).astype(np.float64) + 0.5
    row = (pixels // width).astype(np.float64) + 0.5
    d = np.stack([column, row, np.ones_like(column)], axis=1) @ np.asarray(world_from_pixel, np.float64).T
    return scale * lookup(texels, to_map(d, world_from_map))
