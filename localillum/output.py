"""Writing rendered frames: linear float32 EXR with geometry buffers, and an sRGB PNG preview.

Output safety (:func:`output_paths`, used by every command that writes an image): the output must end
in ``.exr`` (the preview is the same name with ``.png``, so it can never overwrite the EXR); neither
file may be an input of the same run (the scene file, a mesh, a cached reference) nor lie inside a
protected directory (the reference cache); a symlink is written through and a special file or a
directory refused (:func:`localillum.imageio.writable_target`); a missing output directory is
created, by every command alike.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .errors import InputError, OutputError
from .imageio import writable_target, write_exr, write_png_preview
from .render import Image
from .scene import Scene

__all__ = ["MAX_EXPOSURE", "blank_result", "image_channels", "output_paths", "save_image", "scene_inputs"]


#: The widest preview exposure in stops: 2^64 times any float32 radiance is still finite in the
#: float64 tone mapping, and no display shows anything beyond it.
MAX_EXPOSURE = 64.0


def scene_inputs(scene: Scene) -> list[Path]:
    """The files a run of ``scene`` reads: its scene file (when it has one) and its mesh files."""
    files = [Path(shape.file) for shape in scene.shapes if shape.file]
    source = Path(scene.source)
    if scene.source and source.is_file():
        files.insert(0, source)
    return files


def blank_result(radiance: np.ndarray, surface_id: np.ndarray | None = None) -> str | None:
    """Why an image is blank (one line), or None when it shows something.

    radiance: (H, W, 3) linear RGB; surface_id: (H, W) int, -1 where no surface is seen (None when
    unknown, e.g. a reference). Blank: no pixel sees a surface; every pixel is black; or pixels are
    non-finite (brighter than float32 can hold).
    """
    values = np.asarray(radiance)
    bad = int(np.count_nonzero(~np.isfinite(values).all(axis=-1)))
    if bad:
        return f"{bad} pixels are not finite (radiance beyond float32); the input is out of range"
    if surface_id is not None and not np.any(np.asarray(surface_id) >= 0):
        return "nothing is visible: no pixel sees a surface (check the camera and the geometry)"
    if not np.any(values > 0):
        return "the image is black: no light reaches the camera (check the lights and the background)"
    return None


def _inside(path: Path, directory: Path) -> bool:
    try:
        path.relative_to(directory)
    except ValueError:
        return False
    return True


def output_paths(
    output: str | Path, inputs: Iterable[str | Path] = (), protected: Iterable[str | Path] = ()
) -> tuple[Path, Path]:
    """(EXR path, PNG preview path) of an ``-o`` argument, checked and with its directory created.

    Raises :class:`OutputError` (naming the path and what was expected) for an extension other than
    ``.exr``, an output that is one of ``inputs`` or lies inside a ``protected`` directory, a
    directory or a special file. Symlinks are written through, so an input reached through a link
    is refused too (paths are compared after resolving links).
    """
    text = str(output)
    if not text:
        raise OutputError("-o/--output: expected a file name ending in .exr, got an empty path")
    exr = Path(output)
    if exr.suffix.lower() != ".exr":
        raise OutputError(
            f"-o/--output {text!r}: expected a file name ending in .exr (the EXR holds the "
            f"float radiance; a .png preview is written beside it), got "
            f"{exr.suffix or 'no extension'!r}"
        )
    png = exr.with_suffix(".png")
    resolved_inputs = {Path(os.path.realpath(p)): Path(p) for p in inputs}
    guarded = [Path(os.path.realpath(d)) for d in protected]
    for path in (exr, png):
        target = writable_target(path)
        if target.is_dir():
            raise OutputError(f"-o/--output {text!r}: {str(path)!r} is a directory; expected a file name")
        if target in resolved_inputs:
            raise OutputError(
                f"-o/--output {text!r}: {str(path)!r} is an input of this run "
                f"({str(resolved_inputs[target])!r}); refusing to overwrite it"
            )
        for directory in guarded:
            if _inside(target, directory):
                raise OutputError(
                    f"-o/--output {text!r}: {str(path)!r} lies inside the cache {str(directory)!r}; "
                    "refusing to write there"
                )
    directory = writable_target(exr).parent
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"-o/--output {text!r}: {str(directory)!r} is not a directory") from None
    except PermissionError:
        raise OutputError(
            f"-o/--output {text!r}: cannot create the directory {str(directory)!r} (permission denied)"
        ) from None
    return exr, png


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


def save_image(
    image: Image,
    path: str | Path,
    *,
    preview: bool = True,
    exposure: float = 0.0,
    extra_header: dict[str, object] | None = None,
) -> Path:
    """Write ``path`` (EXR, atomically) with the scene hash and render settings in its header,
    and ``path`` with suffix .png as an sRGB preview (clip tone map at ``exposure`` stops)."""
    path = Path(path)
    writable_target(path).parent.mkdir(parents=True, exist_ok=True)
    header = {
        "localillum_scene_hash": image.scene_hash,
        "localillum_settings": image.settings.to_dict(),
        "localillum_renderer": "localillum rasterizer",
        "localillum_triangles": image.triangle_count,
    }
    header.update(extra_header or {})
    if preview and path.with_suffix(".png") == path:
        raise OutputError(f"{str(path)!r}: the preview would overwrite the image; expected an .exr path")
    if preview and not (np.isfinite(exposure) and abs(float(exposure)) <= MAX_EXPOSURE):
        # checked before anything is written: 2**exposure overflows past about 1024 stops
        raise InputError(
            f"exposure {exposure!r}: expected a finite number of stops within +-{MAX_EXPOSURE:g}"
        )
    written = write_exr(path, image_channels(image), header)
    if preview:
        write_png_preview(path.with_suffix(".png"), image.radiance, exposure=exposure)
    return written
