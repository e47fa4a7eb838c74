"""Writing rendered frames: linear float32 EXR with geometry buffers, and an sRGB PNG preview."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .imageio import write_exr, write_png_preview
from .render import Image

__all__ = ["image_channels", "save_image"]


def image_channels(image: Image) -> dict[str, np.ndarray]:
    """EXR layers of a frame: RGB radiance, Z view depth (inf where empty), N world normal,
    ``ID`` = world face index + 1 (uint32, 0 where empty), ``shape_id`` = shape index + 1."""
    return {
        "RGB": image.radiance,
        "Z": image.depth,
        "N": image.normal,
        "ID": (image.face.astype(np.int64) + 1).astype(np.uint32),
        "shape_id": (image.shape_id.astype(np.int64) + 1).astype(np.uint32),
    }


def save_image(image: Image, path: str | Path, *, preview: bool = True, exposure: float = 0.0,
               extra_header: Mapping[str, object] | None = None) -> Path:
    """Write ``path`` (EXR, atomically) with the scene hash and render settings in its header,
    and ``path`` with suffix .png as an sRGB preview (clip tone map at ``exposure`` stops)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = {"localillum_scene_hash": image.scene_hash,
              "localillum_settings": image.settings.to_dict(),
              "localillum_renderer": "localillum rasterizer",
              "localillum_triangles": image.triangle_count}
    header.update(extra_header or {})
    written = write_exr(path, image_channels(image), header)
    if preview:
        write_png_preview(path.with_suffix(".png"), image.radiance, exposure=exposure)
    return written
