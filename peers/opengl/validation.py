"""The validation gate: a GL frame time counts only where the GL image agrees with the NumPy image.

:func:`agreement` compares a :class:`~peers.opengl.GLImage` with the ``localillum.Image`` of the
same scene, settings and precomputed inputs, on *interior* pixels:

* both renderers see the same face there (``face``, -1 = background). With one sample per pixel
  that is the whole id rule: a pixel's value is a function of the face at its centre and of the
  centre's position on it, which both engines share, so a pixel whose centre lands on the same
  face in both is comparable even next to an edge (the two rasterizers snap vertices to 1/256 px
  in float64 and float32, so only a centre within rounding of an edge may land on different
  faces, and such a pixel has different ids). With n > 1 samples per pixel the ids are those of
  one sample (``localillum.render``'s), so the other samples are trusted only away from id
  changes: the face must be the same at every pixel of the 3 x 3 neighbourhood, in both images;
* the pixel is outside the GL image's ``band`` dilated by ``band_px`` pixels (default 1): pixels
  whose shadow-map footprint, widened by one texel, holds both lit and shadowed comparisons for
  some light (there the float32 GL and float64 NumPy light-view rasterizations may decide a texel
  differently: a one-texel shift of a shadow edge), mirror pixels that read an environment texel
  next to such an edge or an id change of the map's own render, and triangles cut by the near
  plane under screen-linear interpolation (two published conventions, see ``peers.opengl``).

The tolerance is 1e-4 per channel, absolute for radiance up to 1 and relative above it:
|GL - NumPy| <= 1e-4 max(1, |NumPy|). Absolute because the images' display range is about
[0, 1] (1e-4 is a hundredth of one 8-bit step); relative above 1 because GL computes in float32,
whose rounding grows with the value (emitters of radiance 18, highlights).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["TOLERANCE", "Agreement", "agreement", "interior_mask"]

#: The gate's tolerance (see the module docstring).
TOLERANCE = 1e-4


@dataclass(frozen=True)
class Agreement:
    """The gate's verdict on one GL image against its NumPy image.

    passed: at least ``min_interior`` interior pixels and every one within tolerance.
    tolerance: the per-channel bound's scale (1e-4). worst: the largest |GL - NumPy| /
    max(1, |NumPy|) over interior pixels and channels (0 without interior pixels). worst_pixel:
    (row, column) of it or None. interior: pixels compared. band: covered pixels left out by the
    band. edges: pixels left out by id changes. covered: pixels some surface covers in either
    image. rule: one line stating the rule.
    """

    passed: bool
    tolerance: float
    worst: float
    worst_pixel: tuple[int, int] | None
    interior: int
    band: int
    edges: int
    covered: int
    rule: str

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["worst_pixel"] = None if self.worst_pixel is None else list(self.worst_pixel)
        return data


def _uniform_neighbourhood(face: np.ndarray) -> np.ndarray:
    """(H, W) bool: all 3 x 3 neighbours (clamped at the border) have the centre's id."""
    height, width = face.shape
    padded = np.pad(face, 1, mode="edge")
    same = np.ones(face.shape, dtype=bool)
    for dy in range(3):
        for dx in range(3):
            same &= padded[dy : dy + height, dx : dx + width] == face
    return same


def _dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    out = mask.copy()
    height, width = mask.shape
    padded = np.pad(mask, radius)
    for dy in range(2 * radius + 1):
        for dx in range(2 * radius + 1):
            out |= padded[dy : dy + height, dx : dx + width]
    return out


def interior_mask(
    gl_face: np.ndarray,
    numpy_face: np.ndarray,
    band: np.ndarray | None,
    band_px: int = 1,
    samples_per_pixel: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(interior, band_out, edges) (H, W) bool masks of the rule in the module docstring."""
    same = gl_face == numpy_face
    if samples_per_pixel > 1:
        same &= _uniform_neighbourhood(gl_face) & _uniform_neighbourhood(numpy_face)
    banded = np.zeros(gl_face.shape, bool) if band is None else _dilate(np.asarray(band, bool), band_px)
    return same & ~banded, same & banded, ~same


def agreement(
    gl_image: Any,
    numpy_image: Any,
    *,
    tolerance: float = TOLERANCE,
    band_px: int = 1,
    min_interior: int = 1,
    samples_per_pixel: int | None = None,
) -> Agreement:
    """The gate (module docstring) on ``gl_image`` (a GLImage) and ``numpy_image`` (a
    ``localillum.Image``, or anything with (H, W, 3) ``radiance`` and (H, W) ``face``).
    samples_per_pixel: of both images (default: ``numpy_image.settings``', else 1)."""
    if samples_per_pixel is None:
        settings = getattr(numpy_image, "settings", None)
        samples_per_pixel = int(getattr(settings, "samples_per_pixel", 1))
    gl_radiance = np.asarray(gl_image.radiance, dtype=np.float64)
    np_radiance = np.asarray(numpy_image.radiance, dtype=np.float64)
    if gl_radiance.shape != np_radiance.shape:
        raise ValueError(f"agreement: image shapes differ: GL {gl_radiance.shape}, NumPy {np_radiance.shape}")
    gl_face = np.asarray(gl_image.face)
    np_face = np.asarray(numpy_image.face)
    interior, banded, edges = interior_mask(
        gl_face, np_face, getattr(gl_image, "band", None), band_px, samples_per_pixel
    )
    scaled = np.abs(gl_radiance - np_radiance) / np.maximum(1.0, np.abs(np_radiance))
    per_pixel = np.where(np.isfinite(scaled), scaled, np.inf).max(axis=-1)
    count = int(interior.sum())
    worst = float(per_pixel[interior].max()) if count else 0.0
    where = None
    if count:
        flat = int(np.argmax(np.where(interior, per_pixel, -1.0)))
        where = (flat // gl_face.shape[1], flat % gl_face.shape[1])
    covered = (gl_face >= 0) | (np_face >= 0)
    where_ids = "face id agrees" if samples_per_pixel == 1 else "3x3 face ids agree and are uniform"
    rule = (
        f"|GL - NumPy| <= {tolerance:g} max(1, |NumPy|) per channel on pixels whose {where_ids} in "
        f"both images, outside GL's shadow/mirror/near-clip band dilated by {band_px} px"
    )
    return Agreement(
        passed=bool(count >= min_interior and worst <= tolerance),
        tolerance=float(tolerance),
        worst=worst,
        worst_pixel=where,
        interior=count,
        band=int((banded & covered).sum()),
        edges=int((edges & covered).sum()),
        covered=int(covered.sum()),
        rule=rule,
    )
