"""Command line: ``localillum render | reference | report | compare | import | lab``.

``render`` is the empirical pipeline (NumPy only): one option per field of
:class:`localillum.settings.RenderSettings`, generated from it with its defaults and help
(``localillum_cli.render_options``), plus ``--static-lighting`` and ``--radiosity-cache``.
``reference`` (package ``reference``, Mitsuba) renders a Mitsuba 3 reference, ``report`` (package
``comparison``) the comparison report, ``compare`` tests an EXR against a reference EXR and
``import`` turns a Mitsuba XML scene into a scene TOML, ``lab`` serves the live lab (package
``lab``); the Mitsuba and report packages are
imported lazily, so ``localillum render`` never loads Mitsuba.

Errors (``localillum.errors``): bad input (a scene file, an option, an output path) exits 2, a run
that fails on valid input (out of memory, disk full, a reference over its time budget) exits 1,
SIGINT or SIGTERM exits 130 with every temporary file removed; each with one line on stderr naming
the file, key or option and what was expected. ``--debug`` (before or after the subcommand) shows
the traceback instead. A new subcommand registers its parser in :func:`build_parser` and its
runner in ``COMMANDS``; its errors are mapped by :func:`main` like those of the others.
"""

from __future__ import annotations

import argparse
import errno
import math
import signal
import sys
import traceback
import warnings
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

from lab.command import add_lab_parser, run_lab
from localillum import scenes as builtin_scenes
from localillum.errors import (
    EXIT_FAILURE,
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    InputError,
    RadianceOverflowWarning,
    RunFailure,
)
from localillum.output import blank_result, output_paths, save_image, scene_inputs
from localillum.radiosity.precompute import load_or_precompute
from localillum.render import render
from localillum.scene import Scene
from localillum.scenefile import MAX_IMAGE_SIZE, load_scene
from localillum.settings import RenderSettings
from localillum.static_lighting import precompute_static_lighting
from localillum_cli.compare_command import EXPOSURE_STOPS, add_compare_parser, exposure_stops, run_compare
from localillum_cli.render_options import add_render_options
from localillum_cli.render_options import render_settings as options_settings
from localillum_cli.xml_scenes import add_import_parser, imported_toml, is_xml, run_import

__all__ = ["build_parser", "main", "render_settings", "report_config"]


def image_size(text: str) -> int:
    """argparse type of ``--width``/``--height``: the scene format's range, 1..MAX_IMAGE_SIZE."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 1 <= value <= MAX_IMAGE_SIZE:
        raise argparse.ArgumentTypeError(f"expected an integer in [1, {MAX_IMAGE_SIZE}], got {value}")
    return value


def finite_float(text: str) -> float:
    """argparse type of a float option that must be finite (``nan``/``inf`` refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_seconds(text: str) -> float:
    """argparse type of a duration: a finite number of seconds > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a number of seconds > 0, got {text!r}")
    return value


def output_file(text: str) -> Path:
    """argparse type of ``-o``: a non-empty path (the rest is checked by ``localillum.output``)."""
    if not text:
        raise argparse.ArgumentTypeError("expected a file name ending in .exr, got an empty path")
    return Path(text)


class Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error (``prog: error: message (see prog --help)``), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_debug(parser: argparse.ArgumentParser) -> None:
    """``--debug`` on a (sub)parser: show tracebacks (the top-level flag works for every command)."""
    parser.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="show the Python traceback of an error",
    )


def _add_size(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--width", type=image_size, help="override the scene's image width (pixels)")
    parser.add_argument("--height", type=image_size, help="override the scene's image height (pixels)")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="localillum", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show the Python traceback of an error")
    commands = parser.add_subparsers(dest="command", required=True)

    r = commands.add_parser("render", help="render a scene with the empirical rasterizer")
    r.add_argument(
        "scene", type=Path, help="scene TOML file, a Mitsuba XML (imported) or the name of a built-in scene"
    )
    r.add_argument(
        "-o",
        "--output",
        type=output_file,
        required=True,
        help="output EXR path (a .png preview is written beside it)",
    )
    add_render_options(r)
    r.add_argument(
        "--exposure",
        type=exposure_stops,
        default=0.0,
        help=f"preview exposure in stops (within +-{EXPOSURE_STOPS:g})",
    )
    r.add_argument(
        "--verbose",
        action="store_true",
        help="say on stderr when the precomputation and the render start",
    )
    _add_size(r)
    add_debug(r)

    ref = commands.add_parser("reference", help="render a Mitsuba 3 reference of a scene")
    ref.add_argument("scene", type=Path)
    ref.add_argument("-o", "--output", type=output_file, required=True)
    ref.add_argument("--integrator", choices=("gi", "direct", "unshadowed"), default="gi")
    ref.add_argument("--spp", type=int, default=256)
    ref.add_argument("--seed", type=int, default=0)
    ref.add_argument("--variant", default=None, help="Mitsuba variant (default: probed)")
    ref.add_argument("--cache", type=Path, default=None, help="reference cache directory")
    ref.add_argument(
        "--time-budget",
        type=positive_seconds,
        default=None,
        help="seconds the render may take (default: reference.render.default_time_budget, "
        "which grows with the pixels times the spp)",
    )
    ref.add_argument("--verbose", action="store_true", help="a line on stderr before each batch")
    _add_size(ref)
    add_debug(ref)

    rep = commands.add_parser("report", help="batch comparison report on the built-in scenes")
    rep.add_argument(
        "--scenes", nargs="*", default=None, help="scene names or files (default: all of scenes/)"
    )
    rep.add_argument("--out", type=Path, default=Path("reports/latest"), help="report directory")
    rep.add_argument(
        "--baseline",
        type=Path,
        default=None,
        help="a previous report directory: z-test every image against it, exit 1 on a failure",
    )
    rep.add_argument("--quick", action="store_true", help="small sizes for a fast look")
    rep.add_argument("--cache", type=Path, default=None, help="reference cache directory")
    rep.add_argument(
        "--size",
        type=int,
        default=None,
        help="images of about SIZE^2 pixels, aspect kept (default: the preset's, 128; --quick 64)",
    )
    rep.add_argument(
        "--cost-engine",
        choices=("gl", "numpy"),
        default=None,
        help="engine that times the raster configurations (default gl: OpenGL where it runs and its "
        "image agrees with the NumPy raster's, else NumPy with a note)",
    )
    rep.add_argument(
        "--amortise-frames",
        type=int,
        default=None,
        metavar="N",
        help="frames over which shadow maps, vertex visibility and radiosity of a static scene are "
        "amortised in the cost (default 1000)",
    )
    cluster = rep.add_mutually_exclusive_group()
    cluster.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="run the scenes' stages on a local Dask cluster of N worker processes "
        "(needs the `distributed` extra; default: in this process, without Dask)",
    )
    cluster.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run them on the dask.distributed scheduler at ADDRESS (its workers started "
        "with --nthreads 1 --resources timing=1)",
    )
    add_debug(rep)

    add_debug(add_compare_parser(commands))
    add_debug(add_import_parser(commands))
    add_debug(add_lab_parser(commands))
    return parser


def render_settings(args: argparse.Namespace) -> RenderSettings:
    """The RenderSettings of ``localillum render``'s options (``localillum_cli.render_options``).

    Raises :class:`InputError` naming the option (``--tessellation``) for a value the settings refuse.
    """
    return options_settings(args)


def report_config(args: argparse.Namespace) -> Any:  # comparison.study.config.ReportConfig (lazy import)
    """The ReportConfig of ``localillum report``'s options: the preset, with ``--size``,
    ``--cost-engine`` and ``--amortise-frames``."""
    # lazy: the comparison package (and its scientific dependencies) loads only for `report`
    from comparison.study.config import default_config, quick_config

    config = quick_config() if args.quick else default_config()
    options = {
        "size": ("--size", getattr(args, "size", None)),
        "cost_engine": ("--cost-engine", getattr(args, "cost_engine", None)),
        "amortise_frames": ("--amortise-frames", getattr(args, "amortise_frames", None)),
    }
    for field, (option, value) in options.items():
        if value is None:
            continue
        try:
            config = config.replace(**{field: value})
        except ValueError as error:  # e.g. --size below the minimum
            raise InputError(f"{option}: {error}") from None
    return config


def _scene_file(entry: Path) -> Path:
    """A scene argument -> its file: an existing path, else the built-in scene of that name."""
    if entry.exists() or entry.suffix == ".toml" or len(entry.parts) > 1:
        return entry
    try:
        return builtin_scenes.path(str(entry))
    except FileNotFoundError as error:
        raise InputError(f"{entry}: no such scene file, and {error}") from None


def _scene_path(path: Path) -> Path:
    """A scene TOML path; a Mitsuba XML is imported first (``localillum_cli.xml_scenes``)."""
    return imported_toml(path) if is_xml(path) else _scene_file(path)


def _load(path: Path, width: int | None, height: int | None) -> Scene:
    scene = load_scene(_scene_path(path))
    changes = {k: v for k, v in (("width", width), ("height", height)) if v is not None}
    return scene.with_camera(**changes) if changes else scene


def _render(args: argparse.Namespace) -> int:
    settings = render_settings(args)
    scene = _load(args.scene, args.width, args.height)
    exr, _ = output_paths(args.output, scene_inputs(scene))
    say = _say if args.verbose else _quiet
    say(f"localillum render: preparing {scene.source}")
    precomputed = _precomputed(args, scene, settings)
    say(f"localillum render: rendering {scene.source} ({scene.camera.width}x{scene.camera.height})")
    image = render(scene, settings, **precomputed)
    blank = blank_result(image.radiance, image.shape_id)
    save_image(image, exr, exposure=args.exposure)
    total = sum(image.timings.values())
    print(
        f"{exr}: {scene.camera.width}x{scene.camera.height}, {image.triangle_count} "
        f"triangles, {settings.shading} shading, {total * 1e3:.1f} ms"
    )
    if blank is not None:
        print(f"localillum render: warning: {scene.source}: {blank}", file=sys.stderr)
    return 0


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _quiet(line: str) -> None:
    return None


def _precomputed(args: argparse.Namespace, scene: Scene, settings: RenderSettings) -> dict[str, Any]:
    """The precomputed lighting ``render`` gets: static vertex lighting (``--static-lighting``) or
    the radiosity solution from ``--radiosity-cache`` (``--indirect`` vertex or lightmap)."""
    if args.static_lighting:
        if settings.indirect != "none":
            raise InputError(
                "--static-lighting: radiosity (--indirect) replaces the same terms; pass one of them"
            )
        return {"static": precompute_static_lighting(scene, settings)}
    if settings.indirect != "none" and args.radiosity_cache is not None:
        return {"radiosity": load_or_precompute(scene, settings, args.radiosity_cache)}
    return {}


def _reference(args: argparse.Namespace) -> int:
    # lazy: Mitsuba loads only for `reference` and `report`
    from localillum_cli.reference_command import run_reference

    return run_reference(args, _load(args.scene, args.width, args.height))


def _report(args: argparse.Namespace) -> int:
    # lazy: as above
    from comparison.report.run import ReportError, resolve_scenes, run_report

    config = report_config(args)
    if args.scenes:
        args.scenes = [str(_scene_path(Path(s))) if is_xml(s) else s for s in args.scenes]
        # A name that is no scene is bad input (exit 2) before anything runs, not a failed scene.
        unknown = [job.problem for job in resolve_scenes(args.scenes) if job.problem]
        if unknown:
            raise InputError(f"--scenes: {unknown[0]}")
    try:
        if args.workers is None and args.scheduler is None:
            return run_report(config, args.scenes, args.out, args.cache, baseline=args.baseline)
        return _distributed_report(args, config)
    except ReportError as error:
        raise InputError(str(error)) from None


def _distributed_report(args: argparse.Namespace, config: Any) -> int:
    """``report --workers N`` / ``--scheduler ADDRESS`` (Ctrl-C stops the cluster, then exit 130)."""
    # lazy: Dask is optional (the `distributed` extra) and the default report never loads it
    from comparison.distributed.cluster import run_distributed_report

    return run_distributed_report(
        config,
        args.scenes,
        args.out,
        args.cache,  # type: ignore[arg-type]
        workers=args.workers,
        scheduler=args.scheduler,
        baseline=args.baseline,
    )


def _lab(args: argparse.Namespace) -> int:
    args.scenes = [_scene_path(Path(s)) for s in args.scenes]  # names resolved, XML imported
    return run_lab(args)


#: Subcommand name -> its runner (parsed arguments -> exit code).
COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "render": _render,
    "reference": _reference,
    "report": _report,
    "compare": run_compare,
    "import": run_import,
    "lab": _lab,
}


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like SIGINT so that every ``finally`` and temporary-file cleanup runs."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _Terminated()


def _message(error: BaseException) -> tuple[int, str]:
    """(exit code, one-line message) of an error that ended a command."""
    if isinstance(error, InputError):
        return EXIT_INPUT, f"error: {error}"
    if isinstance(error, RunFailure):
        return EXIT_FAILURE, f"error: {error}"
    if isinstance(error, RadianceOverflowWarning):
        return EXIT_INPUT, (
            f"error: {error} (radiance beyond float32, 3.4e38): lower the light intensities "
            "or raise the attenuation"
        )
    if isinstance(error, FloatingPointError):
        return EXIT_INPUT, f"error: {error} (radiance beyond float32; lower the light intensities)"
    if isinstance(error, MemoryError):
        return EXIT_FAILURE, (
            "error: out of memory (reduce --width/--height, --tessellation, "
            "--area-light-samples or --samples-per-pixel)"
        )
    if isinstance(error, OSError):
        name = f" {error.filename!r}:" if error.filename else ""
        reason = error.strerror or str(error)
        if error.errno == errno.ENOSPC:
            reason = "no space left on the device (nothing was half written)"
        return EXIT_FAILURE, f"error:{name} {reason}"
    if isinstance(error, RecursionError):
        return EXIT_INPUT, "error: input nested too deeply"
    return EXIT_FAILURE, (
        f"internal error: {type(error).__name__}: {error} (run with --debug for the traceback)"
    )


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit code (0 ok, 1 runtime failure, 2 bad input, 130 interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = bool(getattr(args, "debug", False))
    prog = f"localillum {args.command}"
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        with warnings.catch_warnings():
            if not debug:
                # NumPy's overflow warnings are replaced by the one-line report of a blank result.
                warnings.simplefilter("ignore", RuntimeWarning)
            # A pixel beyond float32 is an input out of range: an error, before anything is written.
            warnings.simplefilter("error", RadianceOverflowWarning)
            return COMMANDS[args.command](args)
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc()
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as error:
        if debug:
            traceback.print_exc()
        code, message = _message(error)
        print(f"{prog}: {message}", file=sys.stderr)
        return code
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
