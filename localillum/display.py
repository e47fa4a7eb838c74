"""Rich display in Jupyter: a linear radiance image as tone-mapped PNG bytes.

:class:`RadianceDisplay` gives ``_repr_png_`` to any class with a (H, W, 3) linear ``radiance``
attribute (``localillum.render.Image``, ``reference.result.Reference``), using the display tone
mapping of :mod:`localillum.imageio` (exposure 0, clip, sRGB), the one that previews use.
"""

from __future__ import annotations

import io

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .imageio import to_display_srgb

__all__ = ["RadianceDisplay", "png_bytes"]


def png_bytes(rgb_linear: ArrayLike, exposure: float = 0.0, tonemap: str = "clip") -> bytes:
    """8-bit sRGB PNG (bytes) of (H, W, 3) or (H, W) finite linear radiance, quantised as
    ``localillum.imageio.write_png_preview`` does (round half up of 255 * srgb)."""
    from PIL import Image  # lazy: Pillow is needed only to encode the PNG

    srgb = to_display_srgb(np.asarray(rgb_linear), exposure, tonemap)
    pixels = np.ascontiguousarray(np.floor(srgb * 255.0 + 0.5).astype(np.uint8))
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


class RadianceDisplay:
    """Mixin: ``_repr_png_`` (Jupyter) of ``self.radiance``, (H, W, 3) linear RGB radiance."""

    radiance: NDArray[np.float32]

    def _repr_png_(self) -> bytes:
        # Non-finite pixels (a broken render) are shown black rather than refusing to display.
        return png_bytes(
            np.nan_to_num(np.asarray(self.radiance, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        )
