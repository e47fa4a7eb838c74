"""Golden-image regression checks on EXR outputs.

Two kinds of golden, both small float32 ZIP EXRs written by :func:`write_golden`:

- deterministic images (the rasterizer): :func:`compare_to_golden`, every pixel-channel must satisfy
  ``|image - golden| <= atol + rtol * |golden|`` (NaN never does);
- Monte Carlo references: :func:`compare_to_golden_ztest`, the variance-aware z-test of
  :func:`comparison.measures.metrics.z_test` against the golden's variance of the mean.

A golden file holds the layer ``"RGB"`` (H, W, 3), optionally ``"var"`` (H, W, 3, the golden's
per-pixel variance of the mean) and the header keys ``golden_provenance`` (what the golden was
checked against: a closed form, Mitsuba, OpenGL...), ``golden_format`` (1) and, for Monte Carlo
goldens, ``spp``. A golden is never produced and accepted by the code under test alone: the
provenance string has to name the independent check.

On failure both comparisons write into ``out_dir``: ``<stem>.image.exr``, ``<stem>.golden.exr``,
``<stem>.diff.exr`` (|image - golden|), for the z-test also ``<stem>.pvalue.exr`` (and the variance
``<stem>.var.exr``), each with a PNG preview (the diff and p-value PNGs are scaled to their own
range, see the message), then raise ``AssertionError`` listing the maximum absolute difference,
the failing fraction and every file written.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from comparison.measures.metrics import mitsuba_variance_floor, z_test
from localillum.imageio import ImageFileError, read_exr, write_exr, write_png_preview

__all__ = ["GOLDEN_FORMAT", "compare_to_golden", "compare_to_golden_ztest", "read_golden", "write_golden"]

GOLDEN_FORMAT = 1


def write_golden(
    path: str | os.PathLike,
    image: np.ndarray,
    provenance: str,
    *,
    variance_of_mean: np.ndarray | None = None,
    spp: int | None = None,
    metadata: dict | None = None,
) -> Path:
    """Write a golden EXR (atomically).

    image : (H, W, 3) linear RGB, finite. provenance : non-empty text saying what independent result
    this golden was checked against (stored as ``golden_provenance``). variance_of_mean : optional
    (H, W, 3) per-pixel variance of the golden's mean (Monte Carlo goldens), stored as layer "var".
    spp : samples per pixel of a Monte Carlo golden. metadata : extra JSON-serialisable header keys.
    """
    if not isinstance(provenance, str) or not provenance.strip():
        raise ValueError(f"{str(path)!r}: provenance must say what the golden was checked against")
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"{str(path)!r}: golden image has shape {image.shape}; expected (H, W, 3)")
    if not np.isfinite(image).all():
        raise ValueError(f"{str(path)!r}: golden image has non-finite values")
    channels = {"RGB": image}
    if variance_of_mean is not None:
        variance_of_mean = np.asarray(variance_of_mean)
        if variance_of_mean.shape != image.shape:
            raise ValueError(
                f"{str(path)!r}: variance_of_mean has shape {variance_of_mean.shape}; expected {image.shape}"
            )
        if not np.isfinite(variance_of_mean).all() or (variance_of_mean < 0).any():
            raise ValueError(f"{str(path)!r}: variance_of_mean must be finite and >= 0")
        channels["var"] = variance_of_mean
    header = dict(metadata or {})
    header.update(golden_provenance=provenance, golden_format=GOLDEN_FORMAT)
    if spp is not None:
        if int(spp) != spp or spp < 1:
            raise ValueError(f"{str(path)!r}: spp {spp!r} must be a positive integer")
        header["spp"] = int(spp)
    return write_exr(path, channels, header)


def read_golden(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray | None, dict]:
    """Read a golden: ``(rgb (H, W, 3) float32, var (H, W, 3) float32 or None, header)``.

    Raises :class:`ImageFileError` naming the file when it is missing, unreadable or has no "RGB".
    """
    path = Path(path)
    if not path.exists():
        raise ImageFileError(
            f"{str(path)!r}: golden file does not exist; create it with "
            "comparison.measures.regression.write_golden (see the README's golden-regeneration command)"
        )
    channels, header = read_exr(path)
    if "RGB" not in channels:
        raise ImageFileError(f"{str(path)!r}: golden has no RGB layer (channels: {sorted(channels)})")
    return channels["RGB"], channels.get("var"), header


def _stem(golden_path: Path, name: str | None) -> str:
    return name if name else golden_path.name.removesuffix(".exr")


def _preview(path: Path, rgb: np.ndarray, scale: float = 1.0) -> Path:
    # Diagnostics must be written even for a broken image: show non-finite values as black here,
    # and count them in the failure message.
    safe = np.nan_to_num(np.asarray(rgb, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    return write_png_preview(path, safe * scale)


def _write_diagnostics(out_dir: Path, stem: str, layers: dict[str, np.ndarray], header: dict) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for suffix, rgb in layers.items():
        exr = out_dir / f"{stem}.{suffix}.exr"
        write_exr(exr, {"RGB": rgb}, header)
        written.append(exr)
        finite_max = float(np.max(np.abs(rgb), where=np.isfinite(rgb), initial=0.0))
        # Differences and p-values are small numbers: stretch them to the display range.
        scale = 1.0 / finite_max if suffix in ("diff", "var") and finite_max > 0 else 1.0
        written.append(_preview(out_dir / f"{stem}.{suffix}.png", rgb, scale))
    return written


def _format_files(files: list[Path]) -> str:
    return "\n".join(f"  {f.resolve()}" for f in files)


def _check_shape(img, golden, golden_path, out_dir, stem, header) -> None:
    """Raise AssertionError (writing the image for inspection) when the shapes differ."""
    if img.shape != golden.shape:
        files = []
        if img.ndim == 3 and img.shape[2] == 3 and img.size:
            files = _write_diagnostics(out_dir, stem, {"image": img}, header)
        raise AssertionError(
            f"{golden_path}: image shape {img.shape} differs from the golden's {golden.shape}\n"
            f"files written:\n{_format_files(files)}"
        )


def compare_to_golden(
    golden_path: str | os.PathLike,
    image_test: np.ndarray,
    *,
    atol: float,
    rtol: float = 0.0,
    out_dir: str | os.PathLike,
    name: str | None = None,
) -> None:
    """Check a deterministic image against a golden EXR with a tight tolerance.

    Argument order ``(true, test)`` as every comparison function: the golden first.
    image_test : (H, W, 3) linear RGB (what the rasterizer produced now). Passes when every
    pixel-channel satisfies ``|image_test - golden| <= atol + rtol * |golden|``; otherwise writes
    image/golden/diff EXRs and PNGs named ``<name or golden stem>.*`` into ``out_dir`` and raises
    ``AssertionError``.
    """
    if not (atol >= 0 and rtol >= 0 and math.isfinite(atol) and math.isfinite(rtol)):
        raise ValueError(f"atol {atol!r} and rtol {rtol!r} must be finite and >= 0")
    golden_path = Path(golden_path)
    golden, _, golden_header = read_golden(golden_path)
    stem = _stem(golden_path, name)
    out_dir = Path(out_dir)
    img = np.asarray(image_test, dtype=np.float64)
    header = {"golden": str(golden_path), "golden_provenance": golden_header.get("golden_provenance", "")}
    _check_shape(img, golden, golden_path, out_dir, stem, header)
    gold = golden.astype(np.float64)
    diff = np.abs(img - gold)
    ok = diff <= atol + rtol * np.abs(gold)  # NaN compares False: a NaN pixel always fails
    if ok.all():
        return
    failing = ~ok
    n_nonfinite = int((~np.isfinite(img)).sum())
    finite_diff = np.where(np.isfinite(diff), diff, -np.inf)
    worst = np.unravel_index(int(np.argmax(finite_diff)), diff.shape)
    max_abs = float(finite_diff[worst]) if np.isfinite(finite_diff[worst]) else math.nan
    header.update(atol=atol, rtol=rtol)
    files = _write_diagnostics(out_dir, stem, {"image": img, "golden": gold, "diff": diff}, header)
    raise AssertionError(
        f"{golden_path}: image differs from the golden (atol {atol:g}, rtol {rtol:g}):\n"
        f"  max abs diff {max_abs:.6g} at (row, col, channel) {tuple(int(i) for i in worst)}\n"
        f"  failing pixel-channels {int(failing.sum())} of {failing.size} "
        f"({failing.mean():.4%}); non-finite image values: {n_nonfinite}\n"
        f"  golden provenance: {golden_header.get('golden_provenance', '(none)')}\n"
        f"files written (diff PNG scaled so that its max is white):\n{_format_files(files)}"
    )


def compare_to_golden_ztest(
    golden_path: str | os.PathLike,
    image_test: np.ndarray,
    golden_var_path: str | os.PathLike | None = None,
    *,
    out_dir: str | os.PathLike,
    variance_test: np.ndarray | None = None,
    min_variance_of_mean: float | None = None,
    alpha: float = 0.01,
    required_fraction: float = 0.9975,
    exclude: np.ndarray | None = None,
    name: str | None = None,
) -> None:
    """Check an image against a Monte Carlo golden with the variance-aware z-test.

    Argument order ``(true, test)`` as every comparison function: the golden first.
    image_test : (H, W, 3) linear RGB. The golden's variance of the mean is the "var" layer of
    ``golden_var_path`` if given (its "RGB" layer is also accepted), else of the golden file itself.
    variance_test : the test image's own variance of the mean when it is noisy too (added).
    min_variance_of_mean : variance floor; default Mitsuba's 1e-4 / spp with spp from the golden's
    header (an error if the header has none). exclude : (H, W) bool pixels not tested.
    Failure writes image/golden/diff/var/pvalue EXRs + PNGs and raises ``AssertionError``.
    """
    golden_path = Path(golden_path)
    golden, golden_var, golden_header = read_golden(golden_path)
    if golden_var_path is not None:
        var_channels, _ = read_exr(golden_var_path)
        golden_var = var_channels.get("var", var_channels.get("RGB"))
        if golden_var is None:
            raise ImageFileError(f"{str(golden_var_path)!r}: has neither a 'var' nor an 'RGB' layer")
    if golden_var is None:
        raise ImageFileError(
            f"{str(golden_path)!r}: golden has no 'var' layer and no golden_var_path was given; "
            "a z-test needs the golden's variance"
        )
    if min_variance_of_mean is None:
        spp = golden_header.get("spp")
        if spp is None:
            raise ValueError(
                f"{str(golden_path)!r}: header has no 'spp'; pass min_variance_of_mean explicitly"
            )
        min_variance_of_mean = mitsuba_variance_floor(spp)
    stem = _stem(golden_path, name)
    out_dir = Path(out_dir)
    img = np.asarray(image_test, dtype=np.float64)
    header = {"golden": str(golden_path), "golden_provenance": golden_header.get("golden_provenance", "")}
    _check_shape(img, golden, golden_path, out_dir, stem, header)
    n_nonfinite = int((~np.isfinite(img)).sum())
    diff = np.abs(img - golden)
    if n_nonfinite:
        result = None
    else:
        result = z_test(
            image_true=golden,
            image_test=img,
            variance_true=golden_var,
            variance_test=variance_test,
            min_variance_of_mean=min_variance_of_mean,
            alpha=alpha,
            required_fraction=required_fraction,
            exclude=exclude,
        )
        if result.passed:
            return
    layers = {"image": img, "golden": golden, "diff": diff, "var": golden_var}
    if result is not None:
        layers["pvalue"] = result.p_value
    header.update(alpha=alpha, required_fraction=required_fraction, min_variance_of_mean=min_variance_of_mean)
    files = _write_diagnostics(out_dir, stem, layers, header)
    finite_diff = np.where(np.isfinite(diff), diff, 0.0)
    verdict = (
        f"  {n_nonfinite} non-finite image values (z-test not run)"
        if result is None
        else f"  {result.summary()}\n  failing pixel-channels {result.n_rejected} of {result.n_tests} "
        f"({1.0 - result.accepted_fraction:.4%})"
    )
    raise AssertionError(
        f"{golden_path}: image is not consistent with the Monte Carlo golden:\n"
        f"  max abs diff {float(finite_diff.max()):.6g}\n{verdict}\n"
        f"  variance floor (of the mean) {min_variance_of_mean:.3g}; golden provenance: "
        f"{golden_header.get('golden_provenance', '(none)')}\n"
        f"files written (diff/var PNGs scaled to their max; pvalue PNG: per-channel p, dark = small p):\n"
        f"{_format_files(files)}"
    )
