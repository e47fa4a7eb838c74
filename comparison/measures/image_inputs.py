"""Images to compare, read from files and checked: EXR radiance with optional variance and coverage,
and masks (``localillum compare``).

EXR layers read (the layout of ``localillum.imageio``): ``RGB`` = linear radiance (required), ``var``
= its variance of the mean (what ``reference.cache.write_reference_exr`` writes for a Mitsuba
reference), ``A`` = coverage (0 = background). The samples per pixel come from the header: the
``spp`` of a reference's ``localillum_reference`` record, or a top-level ``spp`` (goldens).

Every problem is an :class:`InputError` whose one-line message names the file and what was expected.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from localillum.imageio import ImageFileError, read_exr

__all__ = ["ImageInput", "InputError", "check_same_size", "read_image_input", "read_mask", "read_variance"]

#: Header attribute of a reference EXR (``reference.cache.HEADER_KEY``; written here again because
#: ``comparison`` reads files of any origin and needs only this one key).
REFERENCE_HEADER_KEY = "localillum_reference"


class InputError(ValueError):
    """A file that cannot be compared; the message is one line naming it."""


@dataclass(frozen=True, eq=False)
class ImageInput:
    """One image file. rgb: (H, W, 3) float64 linear radiance. variance: (H, W, 3) float64 variance of
    the mean (>= 0, finite) or None. coverage: (H, W) float64 in [0, 1] or None. spp: or None."""

    path: Path
    rgb: NDArray[np.float64]
    variance: NDArray[np.float64] | None
    coverage: NDArray[np.float64] | None
    spp: int | None

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return int(self.rgb.shape[1]), int(self.rgb.shape[0])


def _read(path: Path) -> tuple[dict[str, NDArray[np.float32]], dict[str, object]]:
    try:
        return read_exr(path)
    except ImageFileError as error:
        raise InputError(str(error)) from None


def _spp(header: dict[str, object]) -> int | None:
    record = header.get(REFERENCE_HEADER_KEY)
    value = record.get("spp") if isinstance(record, dict) else header.get("spp")
    return int(value) if isinstance(value, (int, float)) and value >= 1 else None


def _floating(path: Path, array: np.ndarray, what: str) -> None:
    """Refuse integer channels (an id or mask layer) where radiance or a variance belongs."""
    if np.asarray(array).dtype.kind != "f":
        raise InputError(
            f"{str(path)!r}: {what} holds {np.asarray(array).dtype} integers; expected floating-point "
            "(half or float) values"
        )


def _partial(path: Path, channels: dict[str, np.ndarray], layer: str) -> None:
    """Refuse a layer present with only some of its channels (``var.R`` without ``var.G``)."""
    parts = sorted(name for name in channels if name.startswith(f"{layer}."))
    if parts and layer not in channels:
        raise InputError(
            f"{str(path)!r}: layer {layer!r} has only the channels {', '.join(parts)}; expected "
            f"{layer}.R, {layer}.G and {layer}.B"
        )


def _variance(
    path: Path, array: NDArray[np.float32], shape: tuple[int, ...], what: str
) -> NDArray[np.float64]:
    _floating(path, array, what)
    a = np.asarray(array, dtype=np.float64)
    if a.shape != shape:
        raise InputError(f"{str(path)!r}: {what} has shape {a.shape}; expected {shape}")
    if not np.isfinite(a).all() or (a < 0).any():
        raise InputError(f"{str(path)!r}: {what} has non-finite or negative values; expected variances >= 0")
    return a


def read_image_input(path: str | os.PathLike[str], *, require_finite: bool) -> ImageInput:
    """Read an EXR to compare. ``require_finite``: refuse NaN/Inf radiance (the reference must be
    finite; a test image's NaN is a failed comparison, not bad input)."""
    p = Path(path)
    channels, header = _read(p)
    if "RGB" not in channels:
        raise InputError(f"{str(p)!r}: no RGB layer (channels {sorted(channels)}); expected R, G, B")
    _floating(p, channels["RGB"], "layer 'RGB'")
    _partial(p, channels, "var")
    rgb = np.asarray(channels["RGB"], dtype=np.float64)
    if require_finite and not np.isfinite(rgb).all():
        raise InputError(
            f"{str(p)!r}: {int((~np.isfinite(rgb)).sum())} non-finite RGB values; expected a finite reference"
        )
    variance = _variance(p, channels["var"], rgb.shape, "layer 'var'") if "var" in channels else None
    coverage = None
    if "A" in channels:
        _floating(p, channels["A"], "layer 'A'")
        coverage = np.asarray(channels["A"], dtype=np.float64)
        if coverage.shape != rgb.shape[:2] or not np.isfinite(coverage).all():
            raise InputError(f"{str(p)!r}: layer 'A' must be a finite (H, W) coverage like RGB")
    return ImageInput(p, rgb, variance, coverage, _spp(header))


def read_variance(path: str | os.PathLike[str], shape: tuple[int, ...]) -> NDArray[np.float64]:
    """A variance-of-the-mean image: the ``var`` layer of ``path``, else its ``RGB`` layer."""
    p = Path(path)
    channels, _ = _read(p)
    _partial(p, channels, "var")
    layer = "var" if "var" in channels else "RGB" if "RGB" in channels else None
    if layer is None:
        raise InputError(f"{str(p)!r}: neither a 'var' nor an 'RGB' layer (channels {sorted(channels)})")
    return _variance(p, channels[layer], shape, f"layer {layer!r}")


def read_mask(path: str | os.PathLike[str], shape_hw: tuple[int, int]) -> NDArray[np.bool_]:
    """(H, W) bool include mask, True = compare: value > 0.5 (PNG: grey level / 255; EXR: the mean of
    ``RGB`` or its only channel). White compares, black is left out."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{str(p)!r}: mask file does not exist")
    if p.suffix.lower() == ".exr":
        channels, _ = _read(p)
        if "RGB" in channels:
            value = np.asarray(channels["RGB"], dtype=np.float64).mean(axis=-1)
        elif len(channels) == 1:
            value = np.asarray(next(iter(channels.values())), dtype=np.float64)
        else:
            raise InputError(f"{str(p)!r}: mask EXR has channels {sorted(channels)}; expected RGB or one")
    else:
        from PIL import Image, UnidentifiedImageError  # lazy: Pillow only for PNG masks

        try:
            with Image.open(p) as image:
                value = np.asarray(image.convert("L"), dtype=np.float64) / 255.0
        except (UnidentifiedImageError, OSError) as error:
            raise InputError(f"{str(p)!r}: not a readable mask image (PNG or EXR): {error}") from None
    if value.shape != tuple(shape_hw):
        raise InputError(
            f"{str(p)!r}: mask is {value.shape[1]}x{value.shape[0]}, the images "
            f"{shape_hw[1]}x{shape_hw[0]}; expected the same size"
        )
    include: NDArray[np.bool_] = value > 0.5
    if not include.any():
        raise InputError(f"{str(p)!r}: mask leaves out every pixel; nothing to compare")
    return include


def check_same_size(test: ImageInput, reference: ImageInput) -> None:
    """Refuse images of different sizes, naming both files."""
    if test.rgb.shape != reference.rgb.shape:
        (tw, th), (rw, rh) = test.size, reference.size
        raise InputError(
            f"{str(test.path)!r} is {tw}x{th} but {str(reference.path)!r} is {rw}x{rh}; "
            "expected images of the same size"
        )
