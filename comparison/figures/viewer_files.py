"""The files behind a scene page's image viewer (issue 12, scope 3): linear EXRs of each image, its
signed error against the GI reference and, for a reference, its variance of the mean, plus one
small JavaScript file per image holding its linear RGB values as base64 float32.

Browsers cannot decode EXR, and a page opened from disk (``file://``) may not ``fetch`` a file
beside it, but it may load a ``<script src>``: so each ``img_<name>.values.js`` calls
``LocalillumViewer.register(name, width, height, base64)`` with the very float32 values of
``img_<name>.exr`` (row-major, rows top to bottom, RGB interleaved, little-endian), and the viewer
reads pixel values from there. ``viewer.json`` lists the images (the page is built from it).
"""

from __future__ import annotations

import base64
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from localillum.imageio import write_exr

from ..results.files import write_json, write_text

__all__ = ["VIEWER_MANIFEST", "ViewerImage", "values_script", "write_viewer_files"]

#: The manifest of a scene's viewer images (in the scene's folder).
VIEWER_MANIFEST = "viewer.json"


@dataclass(frozen=True)
class ViewerImage:
    """One image of the viewer: name, label and its files (relative to the scene folder); error_exr
    and variance_exr are None where the image has none (the GI reference has no error)."""

    name: str
    label: str
    png: str
    exr: str
    values: str
    error_exr: str | None
    variance_exr: str | None

    def to_json(self) -> dict[str, str | None]:
        return dict(self.__dict__)


def values_script(name: str, rgb: np.ndarray) -> str:
    """The ``.values.js`` text of an (H, W, 3) image (stored as float32, the EXR's precision)."""
    data = np.ascontiguousarray(np.asarray(rgb, dtype="<f4"))
    height, width = data.shape[:2]
    encoded = base64.b64encode(data.tobytes()).decode("ascii")
    return f'LocalillumViewer.register({json.dumps(name)}, {width}, {height}, "{encoded}");\n'


def write_viewer_files(
    scene_dir: Path,
    images: Sequence[tuple[str, str, str, np.ndarray]],
    truth: np.ndarray,
    variances: Mapping[str, np.ndarray | None],
) -> list[ViewerImage]:
    """Write each image's EXR, error EXR (image minus ``truth``), variance EXR and values script.

    images: (name, label, png file, (H, W, 3) linear radiance); truth: (H, W, 3) the GI reference;
    variances: name -> (H, W, 3) variance of the mean (references only). Returns the manifest
    entries, also written to ``viewer.json``.
    """
    entries = []
    truth32 = np.asarray(truth, np.float32)
    for name, label, png, rgb in images:
        rgb32 = np.asarray(rgb, np.float32)
        exr = f"img_{name}.exr"
        write_exr(scene_dir / exr, {"RGB": rgb32}, {"image": name, "unit": "radiance W m^-2 sr^-1"})
        error = None
        if not np.array_equal(rgb32, truth32):
            error = f"err_{name}.exr"
            write_exr(scene_dir / error, {"RGB": rgb32 - truth32}, {"image": name, "minus": "gi"})
        variance = None
        if variances.get(name) is not None:
            variance = f"var_{name}.exr"
            write_exr(
                scene_dir / variance,
                {"RGB": np.asarray(variances[name], np.float32)},
                {"image": name, "quantity": "variance of the mean"},
            )
        values = f"img_{name}.values.js"
        write_text(scene_dir / values, values_script(name, rgb32))
        entries.append(ViewerImage(name, label, png, exr, values, error, variance))
    write_json(scene_dir / VIEWER_MANIFEST, {"images": [e.to_json() for e in entries]})
    return entries
