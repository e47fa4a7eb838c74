"""Command line: ``localillum render | reference | report | import``.

``render`` is the empirical pipeline (NumPy only). ``reference`` (package ``reference``, Mitsuba)
and ``report`` (package ``comparison``) are imported lazily, so ``localillum render`` never loads
Mitsuba. The defaults of ``render``'s options are those of :class:`localillum.settings.RenderSettings`
(read from it, not repeated here).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from localillum import scenes as builtin_scenes
from localillum.output import save_image
from localillum.render import render
from localillum.scene import Scene, SceneError
from localillum.scenefile import load_scene
from localillum.settings import (
    FLAT_AT,
    INTERPOLATIONS,
    NORMAL_MODES,
    SHADING_MODES,
    SHADOW_MODES,
    RenderSettings,
)
from localillum_cli.compare_command import add_compare_parser, run_compare
from localillum_cli.xml_scenes import add_import_parser, imported_toml, is_xml, run_import

__all__ = ["build_parser", "main", "render_settings", "report_config"]

#: The defaults of the render options.
DEFAULTS = RenderSettings()


def _add_size(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--width", type=int, help="override the scene's image width (pixels)")
    parser.add_argument("--height", type=int, help="override the scene's image height (pixels)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="localillum", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    r = commands.add_parser("render", help="render a scene with the empirical rasterizer")
    r.add_argument("scene", type=Path, help="scene TOML file, a Mitsuba XML (imported) or the name of a built-in scene")
    r.add_argument("-o", "--output", type=Path, required=True, help="output EXR path (a .png preview is written beside it)")
    r.add_argument("--shading", choices=SHADING_MODES, default=DEFAULTS.shading)
    r.add_argument("--tessellation", type=int, default=DEFAULTS.tessellation)
    r.add_argument("--normals", choices=NORMAL_MODES, default=DEFAULTS.normals)
    r.add_argument("--interpolation", choices=INTERPOLATIONS, default=DEFAULTS.interpolation)
    culling = r.add_mutually_exclusive_group()
    culling.add_argument("--culling", dest="culling", action="store_true", default=DEFAULTS.culling,
                         help="enable backface culling" + (" (default)" if DEFAULTS.culling else ""))
    culling.add_argument("--no-culling", dest="culling", action="store_false",
                         help="disable backface culling" + ("" if DEFAULTS.culling else " (default)"))
    viewer = r.add_mutually_exclusive_group()
    viewer.add_argument("--local-viewer", dest="local_viewer", action="store_true", default=DEFAULTS.local_viewer,
                        help="v per point" + (" (default)" if DEFAULTS.local_viewer else ""))
    viewer.add_argument("--non-local-viewer", dest="local_viewer", action="store_false",
                        help="viewer at infinity (constant v)" + ("" if DEFAULTS.local_viewer else " (default)"))
    r.add_argument("--flat-at", choices=FLAT_AT, default=DEFAULTS.flat_at)
    r.add_argument("--area-light-samples", type=int, default=DEFAULTS.area_light_samples)
    r.add_argument("--samples-per-pixel", type=int, default=DEFAULTS.samples_per_pixel,
                   help="stratified n x n samples per pixel, box-filtered (a perfect square: 1, 4, 9, 16, ...)")
    r.add_argument("--max-fragments", type=int, default=DEFAULTS.max_fragments,
                   help="fragment budget of one tile pass")
    r.add_argument("--threads", type=int, default=DEFAULTS.threads,
                   help="worker threads of the rasterizer (0: one per core; the image is the same for any count)")
    r.add_argument("--shadows", choices=SHADOW_MODES, default=DEFAULTS.shadows,
                   help="raster shadows: none, vertex (ray cast per vertex), map (shadow maps)")
    r.add_argument("--shadow-map-resolution", type=int, default=DEFAULTS.shadow_map_resolution,
                   help="texels per side of a shadow map")
    r.add_argument("--shadow-bias-constant", type=float, default=DEFAULTS.shadow_bias_constant,
                   help="depth bias in texels")
    r.add_argument("--shadow-bias-slope", type=float, default=DEFAULTS.shadow_bias_slope,
                   help="slope-scaled bias (texels per tan)")
    r.add_argument("--shadow-pcf", type=int, default=DEFAULTS.shadow_pcf,
                   help="percentage-closer filter size k (odd)")
    r.add_argument("--exposure", type=float, default=0.0, help="preview exposure in stops")
    _add_size(r)

    ref = commands.add_parser("reference", help="render a Mitsuba 3 reference of a scene")
    ref.add_argument("scene", type=Path)
    ref.add_argument("-o", "--output", type=Path, required=True)
    ref.add_argument("--integrator", choices=("gi", "direct", "unshadowed"), default="gi")
    ref.add_argument("--spp", type=int, default=256)
    ref.add_argument("--seed", type=int, default=0)
    ref.add_argument("--variant", default=None, help="Mitsuba variant (default: probed)")
    ref.add_argument("--cache", type=Path, default=None, help="reference cache directory")
    _add_size(ref)

    rep = commands.add_parser("report", help="batch comparison report on the built-in scenes")
    rep.add_argument("--scenes", nargs="*", default=None, help="scene names or files (default: all of scenes/)")
    rep.add_argument("--out", type=Path, default=Path("reports/latest"), help="report directory")
    rep.add_argument("--quick", action="store_true", help="small sizes for a fast look")
    rep.add_argument("--cache", type=Path, default=None,
                     help="reference cache directory (with --workers/--scheduler: a path every worker sees)")
    rep.add_argument("--size", type=int, default=None,
                     help="images of about SIZE^2 pixels, aspect kept (default: the preset's, 128; --quick 64)")
    cluster = rep.add_mutually_exclusive_group()
    cluster.add_argument("--workers", type=int, default=None, metavar="N",
                         help="run the scenes' stages on a local Dask cluster of N worker processes "
                              "(needs the `distributed` extra; default: in this process, without Dask)")
    cluster.add_argument("--scheduler", default=None, metavar="ADDRESS",
                         help="run them on the dask.distributed scheduler at ADDRESS (its workers started "
                              "with --nthreads 1 --resources timing=1)")

    add_compare_parser(commands)
    add_import_parser(commands)
    return parser


def render_settings(args: argparse.Namespace) -> RenderSettings:
    """The RenderSettings of ``localillum render``'s options (the others keep their defaults)."""
    return DEFAULTS.replace(shading=args.shading, tessellation=args.tessellation, normals=args.normals,
                            interpolation=args.interpolation, culling=args.culling,
                            local_viewer=args.local_viewer, flat_at=args.flat_at,
                            area_light_samples=args.area_light_samples, samples_per_pixel=args.samples_per_pixel,
                            max_fragments=args.max_fragments, threads=args.threads,
                            shadows=args.shadows, shadow_map_resolution=args.shadow_map_resolution,
                            shadow_bias_constant=args.shadow_bias_constant,
                            shadow_bias_slope=args.shadow_bias_slope, shadow_pcf=args.shadow_pcf)


def report_config(args: argparse.Namespace):  # -> comparison.config.ReportConfig (lazy import)
    """The ReportConfig of ``localillum report``'s options: the preset, with ``--size``."""
    # lazy: the comparison package (and its scientific dependencies) loads only for `report`
    from comparison.config import default_config, quick_config

    config = quick_config() if args.quick else default_config()
    return config if args.size is None else config.replace(size=args.size)


def _scene_file(entry: Path) -> Path:
    """A scene argument -> its file: an existing path, else the built-in scene of that name."""
    if entry.exists() or entry.suffix == ".toml" or len(entry.parts) > 1:
        return entry
    try:
        return builtin_scenes.path(str(entry))
    except FileNotFoundError as error:
        raise SystemExit(f"localillum: {entry}: no such file, and {error}") from None


def _load(path: Path, width: int | None, height: int | None) -> Scene:
    scene = load_scene(_scene_path(path))
    changes = {k: v for k, v in (("width", width), ("height", height)) if v is not None}
    return scene.with_camera(**changes) if changes else scene


def _scene_path(path: Path) -> Path:
    """A scene TOML path; a Mitsuba XML is imported first (``localillum_cli.xml_scenes``)."""
    return imported_toml(path) if is_xml(path) else _scene_file(path)


def _render(args: argparse.Namespace) -> int:
    scene = _load(args.scene, args.width, args.height)
    settings = render_settings(args)
    image = render(scene, settings)
    save_image(image, args.output, exposure=args.exposure)
    total = sum(image.timings.values())
    print(f"{args.output}: {scene.camera.width}x{scene.camera.height}, {image.triangle_count} "
          f"triangles, {settings.shading} shading, {total * 1e3:.1f} ms")
    return 0


def _distributed_report(args: argparse.Namespace, config: object) -> int:
    """``report --workers N`` / ``--scheduler ADDRESS``; 130 after Ctrl-C (the cluster stopped)."""
    # lazy: Dask is optional (the `distributed` extra) and the default report never loads it
    from comparison.distributed import run_distributed_report

    try:
        return run_distributed_report(config, args.scenes, args.out, args.cache,  # type: ignore[arg-type]
                                      workers=args.workers, scheduler=args.scheduler)
    except KeyboardInterrupt:
        return 130


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "import":
            return run_import(args)
        if args.command == "report" and args.scenes:
            args.scenes = [str(_scene_path(Path(s))) if is_xml(s) else s for s in args.scenes]
        if args.command == "render":
            return _render(args)
        if args.command == "compare":
            return run_compare(args)
        if args.command == "reference":
            # lazy: Mitsuba loads only for `reference` and `report`
            from localillum_cli.reference_command import run_reference

            return run_reference(args, _load(args.scene, args.width, args.height))
        # lazy: as above
        from comparison.report import ReportError, run_report

        try:
            config = report_config(args)
        except ValueError as error:  # e.g. --size below the minimum
            print(f"localillum report: error: {error}", file=sys.stderr)
            return 2
        try:
            if args.workers is None and args.scheduler is None:
                return run_report(config, args.scenes, args.out, args.cache)
            return _distributed_report(args, config)
        except ReportError as error:
            print(f"localillum report: error: {error}", file=sys.stderr)
            return 2
    except SceneError as error:
        print(f"localillum: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
