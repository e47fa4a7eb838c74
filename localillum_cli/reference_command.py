"""``localillum reference``: render a Mitsuba reference of a scene file (parser: ``localillum_cli.main``).

::

    localillum reference scenes/<name>.toml --integrator gi|direct|unshadowed --spp N --seed S \
        [--variant V] [--cache DIR] [--time-budget SECONDS] [--width W --height H] -o ref.exr

Writes ``ref.exr`` (layers RGB = radiance, var = variance of the mean, A = coverage; the settings,
versions, timing and the translation mapping as JSON in the header attribute
``localillum_reference``: ``reference.cache.write_reference_exr``) and an sRGB preview ``ref.png``
beside it, and prints the timing, the measured noise and every mapping note (what the physical
scene approximates or leaves out). References come from the cache in ``--cache`` or else
``reference.cache.default_cache_dir()``.
"""

from __future__ import annotations

import argparse
import sys
import time

from localillum.errors import InputError, RunFailure
from localillum.imageio import ImageFileError, write_png_preview
from localillum.output import blank_result, output_paths, scene_inputs
from localillum.scene import Scene
from reference.cache import default_cache_dir, write_reference_exr
from reference.render import relative_noise, render_reference
from reference.variant import VariantError

__all__ = ["run_reference"]


def run_reference(args: argparse.Namespace, scene: Scene) -> int:
    """Run the ``reference`` subcommand for an already loaded ``scene``; returns the exit code."""
    cache_dir = args.cache if args.cache is not None else default_cache_dir()
    output, preview_path = output_paths(args.output, scene_inputs(scene), protected=[cache_dir])
    start = time.perf_counter()
    try:
        reference = render_reference(
            scene,
            args.integrator,
            args.spp,
            args.seed,
            variant=args.variant,
            cache_dir=cache_dir,
            progress=True,
            time_budget=args.time_budget,
            verbose=args.verbose,
        )
    except VariantError as error:
        raise RunFailure(f"Mitsuba: {error}") from None
    except ValueError as error:
        if isinstance(error, InputError):
            raise
        raise InputError(str(error)) from None
    blank = blank_result(reference.radiance)
    try:
        write_reference_exr(output, reference)
        preview = write_png_preview(preview_path, reference.radiance)
    except ImageFileError as error:
        raise RunFailure(f"cannot write {str(output)!r}: {error}") from None
    elapsed = time.perf_counter() - start
    camera = scene.camera
    source = "cache hit" if reference.cache_hit else "rendered"
    print(
        f"{output}: {camera.width}x{camera.height}, {reference.integrator}, {reference.spp} spp "
        f"({reference.batches} batches), seed {reference.seed}, {reference.variant} "
        f"(Mitsuba {reference.mitsuba_version})"
    )
    print(
        f"  render {reference.seconds:.2f} s ({source}; {reference.seconds / reference.spp * 1e3:.2f} "
        f"ms/spp), total {elapsed:.2f} s; RMS relative standard error "
        f"{relative_noise(reference):.3g}; preview {preview}"
    )
    notes = reference.mapping.notes()
    print(f"  mapping: {'exact' if not notes else f'{len(notes)} item(s) not exact'}")
    for line in notes:
        print(f"    - {line}")
    if blank is not None:
        print(f"localillum reference: warning: {scene.source}: {blank}", file=sys.stderr)
    return 0
