"""Image files: float32 OpenEXR in and out, sRGB PNG previews, and the one display tone mapping.

EXR layout (what :func:`write_exr` writes and :func:`read_exr` returns)
-----------------------------------------------------------------------
``channels`` maps a *layer name* to an array whose first two axes are (H, W) rows x columns,
row 0 at the top (the order Mitsuba and OpenEXR use):

- ``"RGB"`` with shape (H, W, 3) is stored as the EXR channels ``R``, ``G``, ``B``;
- any other name ``X`` with shape (H, W, 3) is stored as ``X.R``, ``X.G``, ``X.B``
  (e.g. ``"var"`` for a per-pixel variance image, ``"N"`` for normals);
- any name with shape (H, W) is stored as one channel of exactly that name (``"Z"``, ``"N.x"``...).

Floating-point data of any precision is stored as float32 (float64 is converted explicitly, and a
finite value that would overflow float32 is refused); integer and boolean data are stored as
uint32 (negative or too large values are refused), e.g. primitive ids. Compression is ZIP (lossless),
so a float32 array round-trips bit for bit. :func:`read_exr` groups ``R, G, B`` back into ``"RGB"``
and ``X.R, X.G, X.B`` into ``"X"``; every other channel comes back (H, W) under its own name;
half-float channels of foreign files are widened to float32.

Header metadata: every key of ``header`` becomes an EXR string attribute holding ``json.dumps(value)``
(OpenEXR refuses dicts, lists are silently dropped and numpy scalars refused, so JSON text is the one
lossless form). The names of those attributes are listed in the attribute ``localillum_json_keys`` so
that :func:`read_exr` decodes exactly them; attributes written by other programs come back as OpenEXR
gives them. Structural attributes (``channels``, ``compression``, ``dataWindow``...) are not returned.

Display tone mapping (used by previews, CIEDE2000, SSIM and LDR-FLIP)
--------------------------------------------------------------------
:func:`to_display_linear` / :func:`to_display_srgb`: scale linear radiance by ``2**exposure``, clip
negatives to 0, then map to [0, 1] per channel with ``"clip"`` (min(x, 1)) or ``"reinhard"``
(x / (1 + x)); :func:`to_display_srgb` then applies the sRGB OETF (IEC 61966-2-1 piecewise curve).
NaN and +-Inf inputs raise ``ValueError`` (a non-finite pixel is a bug upstream, never something to
paint over).

All writes are atomic: a temporary file in the destination directory, then ``os.replace``; on any
failure (or an interrupt) the temporary file is removed and the destination is left as it was. A
symlink is written through (its target is replaced, the link kept); a special file (device,
FIFO, socket) is refused with :class:`~localillum.errors.OutputError`.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import OutputError

__all__ = [
    "TONEMAPS",
    "ImageFileError",
    "atomic_write",
    "read_exr",
    "to_display_linear",
    "to_display_srgb",
    "writable_target",
    "write_exr",
    "write_png_preview",
]


class ImageFileError(ValueError):
    """An image file is missing, unreadable, truncated or not laid out as expected."""


# Attributes OpenEXR manages itself; user metadata may not use these names.
_STRUCTURAL_ATTRIBUTES = frozenset(
    {
        "channels",
        "compression",
        "dataWindow",
        "displayWindow",
        "lineOrder",
        "pixelAspectRatio",
        "screenWindowCenter",
        "screenWindowWidth",
        "type",
        "tiles",
        "version",
        "chunkCount",
        "name",
    }
)
_JSON_KEYS_ATTRIBUTE = "localillum_json_keys"
_RGB = ("R", "G", "B")


# ----------------------------------------------------------------------------------------------
# atomic writes


def writable_target(path: str | os.PathLike[str]) -> Path:
    """The file an atomic write of ``path`` replaces: ``path`` itself, or, for a symlink, the file
    it points to (a write goes *through* a symlink and keeps the link). Raises
    :class:`~localillum.errors.OutputError` for an empty path or a special file (device, FIFO,
    socket), which an atomic rename would silently replace. A directory is left to the rename,
    which fails with ``IsADirectoryError`` (``localillum.output.output_paths`` refuses it first)."""
    if not os.fspath(path):
        raise OutputError("output path: expected a file name, got an empty path")
    target = Path(os.path.realpath(path))
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target
    except OSError as error:
        raise OutputError(f"{str(path)!r}: cannot inspect the output path: {error.strerror}") from None
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        raise OutputError(
            f"{str(path)!r}: is a special file (device, FIFO or socket); refusing to replace it"
        )
    return target


def atomic_write(path: str | os.PathLike[str], write: Callable[[str], object]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file next to ``path``'s target, then move it into place.

    Symlinks are written through (:func:`writable_target`); special files and directories are
    refused (a directory makes the final rename fail). The temporary file is removed on any exception, KeyboardInterrupt included (the
    command line turns SIGTERM into one, so a terminated write leaves nothing behind).
    """
    path = Path(path)
    target = writable_target(path)
    directory = target.parent
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {str(path)!r}: directory {str(directory)!r} does not exist")
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.close(fd)
        write(tmp)
        # mkstemp creates files 0600; a written image should be as readable as any other output.
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


# ----------------------------------------------------------------------------------------------
# EXR


def _as_storable(name: str, array: np.ndarray, path: Path) -> np.ndarray:
    """Convert one (H, W) channel to contiguous float32 or uint32, refusing lossy surprises."""
    a = np.asarray(array)
    if a.dtype.kind == "f":
        if a.dtype != np.float32:
            with np.errstate(over="ignore"):
                converted = a.astype(np.float32)
            overflow = np.isfinite(a) & ~np.isfinite(converted)
            if overflow.any():
                raise ValueError(
                    f"{str(path)!r}: channel {name!r} has {int(overflow.sum())} finite values outside "
                    "the float32 range; expected values representable as float32"
                )
            a = converted
    elif a.dtype.kind in "biu":
        if a.size and (a.min() < 0 or a.max() > np.iinfo(np.uint32).max):
            raise ValueError(
                f"{str(path)!r}: channel {name!r} has integer values outside [0, 2**32 - 1]; "
                "expected uint32-representable ids"
            )
        a = a.astype(np.uint32)
    else:
        raise ValueError(
            f"{str(path)!r}: channel {name!r} has dtype {a.dtype}; expected a float, integer or bool array"
        )
    # OpenEXR writes non-contiguous arrays scrambled without any error: always hand it C order.
    return np.ascontiguousarray(a)


def _flatten_channels(channels: Mapping[str, np.ndarray], path: Path) -> dict[str, np.ndarray]:
    if not isinstance(channels, Mapping) or not channels:
        raise ValueError(f"{str(path)!r}: channels must be a non-empty dict of name -> array")
    flat: dict[str, np.ndarray] = {}
    shape_hw: tuple[int, int] | None = None
    for layer, array in channels.items():
        if not isinstance(layer, str) or not layer or layer != layer.strip():
            raise ValueError(
                f"{str(path)!r}: channel name {layer!r} must be a non-empty string without spaces at the ends"
            )
        a = np.asarray(array)
        if a.ndim == 3 and a.shape[2] == 3:
            names = _RGB if layer == "RGB" else tuple(f"{layer}.{c}" for c in _RGB)
            planes = [a[:, :, i] for i in range(3)]
        elif a.ndim == 2:
            if layer == "RGB":
                raise ValueError(f"{str(path)!r}: channel 'RGB' has shape {a.shape}; expected (H, W, 3)")
            names, planes = (layer,), [a]
        else:
            raise ValueError(
                f"{str(path)!r}: channel {layer!r} has shape {a.shape}; expected (H, W, 3) or (H, W)"
            )
        hw = (int(a.shape[0]), int(a.shape[1]))
        if hw[0] == 0 or hw[1] == 0:
            raise ValueError(f"{str(path)!r}: channel {layer!r} is empty (shape {a.shape})")
        if shape_hw is None:
            shape_hw = hw
        elif hw != shape_hw:
            raise ValueError(
                f"{str(path)!r}: channel {layer!r} is {hw[0]}x{hw[1]} but earlier channels are "
                f"{shape_hw[0]}x{shape_hw[1]}; expected all channels to have the same (H, W)"
            )
        for name, plane in zip(names, planes, strict=True):
            if name in flat:
                raise ValueError(f"{str(path)!r}: EXR channel {name!r} is given twice")
            flat[name] = _as_storable(name, plane, path)
    return flat


def _json_default(value: object) -> object:
    # numpy scalars and arrays are common in settings; store them as plain JSON numbers/lists.
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"object of type {type(value).__name__} is not JSON serialisable")


def _encode_header(header: Mapping[str, object] | None, path: Path) -> dict[str, object]:
    import OpenEXR

    attributes: dict[str, object] = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    if header is None:
        return attributes
    if not isinstance(header, Mapping):
        raise ValueError(f"{str(path)!r}: header must be a dict, got {type(header).__name__}")
    keys = []
    for key, value in header.items():
        if not isinstance(key, str) or not key:
            raise ValueError(f"{str(path)!r}: header key {key!r} must be a non-empty string")
        if key in _STRUCTURAL_ATTRIBUTES or key == _JSON_KEYS_ATTRIBUTE:
            raise ValueError(f"{str(path)!r}: header key {key!r} is reserved by OpenEXR/localillum")
        try:
            attributes[key] = json.dumps(value, default=_json_default, allow_nan=False, sort_keys=True)
        except (TypeError, ValueError) as error:
            raise ValueError(
                f"{str(path)!r}: header key {key!r} is not JSON-serialisable ({error}); expected "
                "str/int/float/bool/None/list/dict values with finite numbers"
            ) from None
        keys.append(key)
    attributes[_JSON_KEYS_ATTRIBUTE] = json.dumps(keys)
    return attributes


def write_exr(
    path: str | os.PathLike[str],
    channels: Mapping[str, np.ndarray],
    header: Mapping[str, object] | None = None,
) -> Path:
    """Write an uncompressed-lossless (ZIP) scanline EXR atomically.

    Parameters
    ----------
    path : destination file; its directory must exist.
    channels : layer name -> array; ``"RGB"``: (H, W, 3), other names (H, W, 3) or (H, W); float
        arrays are stored float32, integer/bool arrays uint32 (see the module docstring for names).
    header : optional metadata; each value must be JSON-serialisable and comes back from
        :func:`read_exr` decoded (dict key order and tuples-vs-lists follow JSON).

    Returns the path written. Raises ``ValueError`` (naming file and channel/key) for bad input;
    on any failure no file (not even a temporary one) is left behind.
    """
    import OpenEXR

    path = Path(path)
    flat = _flatten_channels(channels, path)
    attributes = _encode_header(header, path)

    def write(tmp: str) -> None:
        try:
            OpenEXR.File(attributes, flat).write(tmp)
        except Exception as error:  # OpenEXR raises RuntimeError/ValueError/TypeError
            raise ImageFileError(f"{str(path)!r}: OpenEXR could not write the file: {error}") from error

    return atomic_write(path, write)


@contextlib.contextmanager
def _library_stderr() -> Any:
    """Collect what the OpenEXR library says while it reads: the C library writes to the
    process's stderr (file descriptor 2), its Python binding prints warnings to ``sys.stdout``.
    On a failure the caller puts the first line into one error message; on success the text is
    written back where it was going. Yields a function returning the text collected so far."""
    import io
    import sys

    printed = io.StringIO()
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable descriptor 2: collect the Python part only
        with contextlib.redirect_stdout(printed):
            yield printed.getvalue
        sys.stdout.write(printed.getvalue())
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        failed = False

        def said() -> str:
            sink.seek(0)
            return sink.read().decode("utf-8", "replace") + printed.getvalue()

        try:
            with contextlib.redirect_stdout(printed):
                yield said
        except BaseException:
            failed = True
            raise
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if not failed:
                sink.seek(0)
                text = sink.read()
                if text:
                    os.write(2, text)
                sys.stdout.write(printed.getvalue())


def read_exr(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read an EXR file into ``(channels, header)`` (layout and decoding: module docstring).

    Returns arrays as writable float32 (or uint32) copies, rows top to bottom. Raises
    :class:`ImageFileError`, naming the file, when it is missing, not an EXR, truncated,
    multi-part, subsampled, or its ``localillum`` JSON metadata does not parse.
    """
    import OpenEXR

    path = Path(path)
    if not path.exists():
        raise ImageFileError(f"{str(path)!r}: EXR file does not exist")
    if not path.is_file():
        raise ImageFileError(f"{str(path)!r}: is not a regular file")
    with _library_stderr() as said:
        try:
            exr = OpenEXR.File(str(path), separate_channels=True)
            parts = exr.parts
            if not parts:  # the library reports the bad chunk on stderr and returns no part
                raise ValueError("no readable part")
            if len(parts) != 1:
                raise ImageFileError(f"{str(path)!r}: has {len(parts)} parts; expected a single-part EXR")
            raw_header = dict(exr.header())
            raw_channels = {name: channel.pixels for name, channel in exr.channels().items()}
        except ImageFileError:
            raise
        except Exception as error:  # truncation shows up as RuntimeError or ValueError
            detail = said().strip().splitlines()
            reason = detail[0] if detail else str(error)
            raise ImageFileError(
                f"{str(path)!r}: not a readable EXR file (missing data, truncated or corrupt): {reason}"
            ) from None
    if not raw_channels:
        raise ImageFileError(f"{str(path)!r}: EXR file has no channels")

    planes: dict[str, np.ndarray] = {}
    shape_hw = None
    for name, pixels in raw_channels.items():
        a = np.asarray(pixels)
        if a.ndim != 2:
            raise ImageFileError(f"{str(path)!r}: channel {name!r} has shape {a.shape}; expected (H, W)")
        if shape_hw is None:
            shape_hw = a.shape
        elif a.shape != shape_hw:
            raise ImageFileError(
                f"{str(path)!r}: channel {name!r} is {a.shape} but others are {shape_hw}; "
                "subsampled channels are not supported"
            )
        if a.dtype == np.float16:
            a = a.astype(np.float32)
        planes[name] = np.array(a, copy=True)

    channels: dict[str, np.ndarray] = {}
    used: set[str] = set()
    if all(c in planes for c in _RGB):
        channels["RGB"] = np.stack([planes[c] for c in _RGB], axis=-1)
        used.update(_RGB)
    prefixes = sorted({name.rsplit(".", 1)[0] for name in planes if "." in name})
    for prefix in prefixes:
        group = [f"{prefix}.{c}" for c in _RGB]
        if (
            all(g in planes for g in group)
            and prefix not in planes
            and prefix != "RGB"
            and len({planes[g].dtype for g in group}) == 1
        ):
            channels[prefix] = np.stack([planes[g] for g in group], axis=-1)
            used.update(group)
    for name in sorted(planes):
        if name not in used:
            channels[name] = planes[name]

    json_keys: list[str] = []
    if _JSON_KEYS_ATTRIBUTE in raw_header:
        try:
            json_keys = json.loads(raw_header[_JSON_KEYS_ATTRIBUTE])
            if not isinstance(json_keys, list):
                raise ValueError("not a list")
        except (TypeError, ValueError) as error:
            raise ImageFileError(
                f"{str(path)!r}: header attribute {_JSON_KEYS_ATTRIBUTE!r} is not a JSON list ({error})"
            ) from None
    header: dict[str, Any] = {}
    for key, value in raw_header.items():
        if key in _STRUCTURAL_ATTRIBUTES or key == _JSON_KEYS_ATTRIBUTE:
            continue
        if key in json_keys:
            try:
                header[key] = json.loads(value)
            except (TypeError, ValueError) as error:
                raise ImageFileError(
                    f"{str(path)!r}: header attribute {key!r} should hold JSON text but does not ({error})"
                ) from None
        else:
            header[key] = value
    return channels, header


# ----------------------------------------------------------------------------------------------
# display tone mapping


def _tonemap_clip(x: np.ndarray) -> np.ndarray:
    clipped: np.ndarray = np.minimum(x, 1.0)
    return clipped


def _tonemap_reinhard(x: np.ndarray) -> np.ndarray:
    # Per channel, so that a saturated colour keeps its hue ordering; x >= 0 here.
    return x / (1.0 + x)


TONEMAPS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "clip": _tonemap_clip,
    "reinhard": _tonemap_reinhard,
}


def _check_finite_image(rgb: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(rgb)
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{what}: dtype {a.dtype}; expected a real-valued array")
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] != 3):
        raise ValueError(f"{what}: shape {a.shape}; expected (H, W, 3) linear RGB or (H, W) grey")
    bad = ~np.isfinite(a)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(
            f"{what}: {int(bad.sum())} non-finite values (NaN/Inf), first at index {first}; "
            "expected finite linear radiance"
        )
    return a.astype(np.float64)


def to_display_linear(rgb_linear: np.ndarray, exposure: float = 0.0, tonemap: str = "clip") -> np.ndarray:
    """Tone-map linear radiance to display-referred *linear* values in [0, 1].

    ``y = T(max(x * 2**exposure, 0))`` per channel with ``T`` from :data:`TONEMAPS`
    (``"clip"``: min(x, 1); ``"reinhard"``: x / (1 + x)).

    rgb_linear : (H, W, 3) or (H, W), linear sRGB primaries, any real dtype, finite.
    Returns float64 of the same shape. Raises ``ValueError`` on NaN/Inf or an unknown tone map.
    """
    if tonemap not in TONEMAPS:
        raise ValueError(f"unknown tonemap {tonemap!r}; expected one of {sorted(TONEMAPS)}")
    exposure = float(exposure)
    if not np.isfinite(exposure):
        raise ValueError(f"exposure {exposure!r} must be finite")
    x = _check_finite_image(rgb_linear, "to_display_linear input")
    x = np.maximum(x * 2.0**exposure, 0.0)
    display: np.ndarray = np.clip(TONEMAPS[tonemap](x), 0.0, 1.0)
    return display


def _srgb_oetf(y: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB encoding of linear y in [0, 1] (written out: importing colour-science
    just for this curve costs seconds per process)."""
    y = np.asarray(y, dtype=np.float64)
    encoded = np.where(y <= 0.0031308, 12.92 * y, 1.055 * np.power(np.maximum(y, 0.0031308), 1 / 2.4) - 0.055)
    return np.clip(encoded, 0.0, 1.0)


def to_display_srgb(rgb_linear: np.ndarray, exposure: float = 0.0, tonemap: str = "clip") -> np.ndarray:
    """The display image: :func:`to_display_linear` followed by the sRGB OETF.

    Returns float64 in [0, 1], same shape as ``rgb_linear`` ((H, W, 3) or (H, W)), sRGB-encoded.
    """
    return _srgb_oetf(to_display_linear(rgb_linear, exposure, tonemap))


def write_png_preview(
    path: str | os.PathLike[str],
    rgb_linear: np.ndarray,
    exposure: float = 0.0,
    tonemap: str = "clip",
) -> Path:
    """Write an 8-bit sRGB PNG of a linear image (tone mapping of :func:`to_display_srgb`), atomically.

    rgb_linear : (H, W, 3) or (H, W) linear radiance, finite (``ValueError`` otherwise).
    Values are quantised with round-half-up of ``255 * srgb``.
    """
    from PIL import Image

    path = Path(path)
    srgb = to_display_srgb(rgb_linear, exposure, tonemap)
    pixels = np.ascontiguousarray(np.floor(srgb * 255.0 + 0.5).astype(np.uint8))
    image = Image.fromarray(pixels)

    def write(tmp: str) -> None:
        image.save(tmp, format="PNG")

    return atomic_write(path, write)
