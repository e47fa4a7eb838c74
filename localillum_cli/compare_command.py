"""``localillum compare TEST.exr REF.exr``: regression test of an image against a reference.

::

    localillum compare test.exr ref.exr [--variance VAR.exr] [--test-variance VAR.exr] [--spp N]
        [--max-relmse X] [--max-abs-error X] [--percentile P --max-percentile-error X]
        [--min-psnr DB] [--min-ssim S] [--max-flip F] [--max-delta-e E] [--z-fraction F] [--alpha A]
        [--mask MASK.png] [--exclude-background] [--diagnostics DIR] [--json]

Prints relMSE, PSNR, SSIM, HDR-FLIP, CIEDE2000, max and percentile errors, the z-test (when the
reference has a variance: ``--variance`` or the ``var`` layer a ``localillum reference`` EXR
carries; the test image's own ``var`` layer or ``--test-variance`` is added for noisy-vs-noisy) and
the worst pixels; ``--json`` prints :meth:`comparison.measures.image_comparison.Comparison.to_json` instead.
``--diagnostics DIR`` writes the diff, heat-map and z-map images. Exit status: 0 pass, 1 fail,
2 bad input (one line on stderr naming the file).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from localillum.output import MAX_EXPOSURE

__all__ = ["EXPOSURE_STOPS", "add_compare_parser", "exposure_stops", "run_compare"]

#: The range of a display exposure in stops (``localillum.output.MAX_EXPOSURE``).
EXPOSURE_STOPS = MAX_EXPOSURE


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def exposure_stops(text: str) -> float:
    """argparse type of ``--exposure``: a finite number of stops within +-:data:`EXPOSURE_STOPS`."""
    value = _number(text)
    if abs(value) > EXPOSURE_STOPS:
        raise argparse.ArgumentTypeError(
            f"expected an exposure in [-{EXPOSURE_STOPS:g}, {EXPOSURE_STOPS:g}] stops, got {text!r}"
        )
    return value


def _ranged(low: float, high: float, *, open_low: bool = False, what: str = "a number") -> Any:
    def parse(text: str) -> float:
        value = _number(text)
        if value < low or value > high or (open_low and value == low):
            bracket = "(" if open_low else "["
            raise argparse.ArgumentTypeError(f"expected {what} in {bracket}{low:g}, {high:g}], got {text!r}")
        return value

    return parse


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


_NONNEGATIVE = _ranged(0.0, math.inf, what="a number >= 0")


def add_compare_parser(commands: Any) -> argparse.ArgumentParser:
    """Add the ``compare`` subcommand to ``commands`` (an argparse subparsers object)."""
    c = commands.add_parser(
        "compare", help="compare a test EXR against a reference EXR (exit 0 pass, 1 fail, 2 bad input)"
    )
    c.add_argument("test", type=Path, help="the image under test (EXR, layer RGB)")
    c.add_argument("reference", type=Path, help="the reference (EXR; its 'var' layer enables the z-test)")
    c.add_argument(
        "--variance",
        type=Path,
        help="EXR of the reference's variance of the mean "
        "(layer 'var' or RGB); default: the reference's 'var'",
    )
    c.add_argument(
        "--test-variance",
        type=Path,
        help="EXR of the test image's variance of the mean; default: the test's own 'var' layer if any",
    )
    c.add_argument(
        "--ignore-test-variance",
        action="store_true",
        help="treat the test image as deterministic even if it has a 'var' layer",
    )
    c.add_argument(
        "--spp",
        type=_count,
        help="reference spp for the variance floor 1e-4/spp (default: from the reference's header)",
    )
    c.add_argument(
        "--min-variance", type=_NONNEGATIVE, help="variance-of-the-mean floor (instead of 1e-4/spp)"
    )
    c.add_argument("--max-relmse", type=_NONNEGATIVE)
    c.add_argument("--max-abs-error", type=_NONNEGATIVE)
    c.add_argument(
        "--percentile",
        type=_ranged(0.0, 100.0, what="a percentile"),
        default=99.0,
        help="percentile of |diff| reported (99)",
    )
    c.add_argument("--max-percentile-error", type=_NONNEGATIVE)
    c.add_argument("--min-psnr", type=_number)
    c.add_argument("--min-ssim", type=_ranged(-1.0, 1.0, what="an SSIM"))
    c.add_argument("--max-flip", type=_NONNEGATIVE, help="bound on the mean HDR-FLIP")
    c.add_argument("--max-delta-e", type=_NONNEGATIVE, help="bound on the mean CIEDE2000")
    c.add_argument(
        "--z-fraction",
        type=_ranged(0.0, 1.0, open_low=True, what="a fraction"),
        default=0.9975,
        help="fraction of pixel-channels the z-test must accept (0.9975)",
    )
    c.add_argument(
        "--alpha",
        type=_ranged(0.0, 1.0, open_low=True, what="a level"),
        default=0.01,
        help="family-wise level of the z-test (0.01)",
    )
    c.add_argument("--mask", type=Path, help="PNG/EXR mask: white = compare, black = leave out")
    c.add_argument(
        "--exclude-background",
        action="store_true",
        help="leave out pixels with zero coverage in the reference's 'A' layer",
    )
    c.add_argument(
        "--exposure",
        type=exposure_stops,
        default=0.0,
        help=f"display exposure of SSIM/CIEDE2000 (stops, within +-{EXPOSURE_STOPS:g})",
    )
    c.add_argument("--diagnostics", type=Path, help="directory for the diff / heat-map / z-map images")
    c.add_argument("--json", action="store_true", help="print the result as JSON")
    return c


def _fail(message: str) -> int:
    print(f"localillum compare: error: {message}", file=sys.stderr)
    return 2


def run_compare(args: argparse.Namespace) -> int:
    """Run the ``compare`` subcommand; returns the exit status (0 pass, 1 fail, 2 bad input)."""
    # lazy: comparison loads SciPy, scikit-image and colour-science; `localillum render` must not.
    from comparison.measures.image_comparison import Tolerances, compare, write_diagnostics
    from comparison.measures.image_inputs import (
        InputError,
        check_same_size,
        read_image_input,
        read_mask,
        read_variance,
    )

    try:
        test = read_image_input(args.test, require_finite=False)
        reference = read_image_input(args.reference, require_finite=True)
        check_same_size(test, reference)
        shape = reference.rgb.shape
        variance = read_variance(args.variance, shape) if args.variance else reference.variance
        image_variance = None
        if args.test_variance:
            image_variance = read_variance(args.test_variance, shape)
        elif not args.ignore_test_variance:
            image_variance = test.variance
        include = np.ones(shape[:2], dtype=bool)
        if args.mask:
            include &= read_mask(args.mask, (shape[0], shape[1]))
        if args.exclude_background:
            if reference.coverage is None:
                raise InputError(f"{str(args.reference)!r}: --exclude-background needs a coverage layer 'A'")
            include &= reference.coverage > 0
        if not include.any():
            raise InputError("the mask and --exclude-background leave no pixel to compare")
        spp = args.spp if args.spp is not None else reference.spp
        if variance is not None and spp is None and args.min_variance is None:
            raise InputError(
                f"{str(args.reference)!r}: no spp in the header for the variance floor; "
                "give --spp or --min-variance"
            )
        if variance is None and image_variance is not None:
            image_variance = None  # a test variance alone tests nothing: there is no reference noise model
        tolerances = Tolerances(
            max_relmse=args.max_relmse,
            max_abs_error=args.max_abs_error,
            percentile=args.percentile,
            max_percentile_error=args.max_percentile_error,
            min_psnr=args.min_psnr,
            min_ssim=args.min_ssim,
            max_flip=args.max_flip,
            max_delta_e=args.max_delta_e,
            z_fraction=args.z_fraction,
            alpha=args.alpha,
        )
        result = compare(
            reference.rgb,
            test.rgb,
            variance=variance,
            image_variance=image_variance,
            spp=spp,
            min_variance_of_mean=args.min_variance,
            exclude=None if include.all() else ~include,
            tolerances=tolerances,
            exposure=args.exposure,
        )
    except ValueError as error:  # InputError included: one line naming the file
        return _fail(str(error).splitlines()[0])
    files = []
    if args.diagnostics:
        try:
            files = write_diagnostics(result, args.diagnostics)
        except OSError as error:
            return _fail(f"cannot write diagnostics to {str(args.diagnostics)!r}: {error}")
    if args.json:
        record = result.to_json()
        record.update(test=str(args.test), reference=str(args.reference), diagnostics=[str(f) for f in files])
        print(json.dumps(record, indent=1, sort_keys=True, allow_nan=False))
    else:
        print(f"{args.test} vs {args.reference}: {result.summary()}")
        if files:
            print(f"  diagnostics: {len(files)} files in {args.diagnostics}")
    return 0 if result.passed else 1
