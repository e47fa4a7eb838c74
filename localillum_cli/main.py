"""Command line: ``localillum render | reference | report | import``.

``render`` is the empirical pipeline (NumPy only). ``reference`` (package ``reference``, Mitsuba)
and ``report`` (package ``comparison``) are imported lazily, so ``localillum render`` never loads
Mitsuba.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from localillum.settings import FLAT_AT, INTERPOLATIONS, NORMAL_MODES, SHADING_MODES, RenderSettings
from localillum_cli.xml_scenes import add_import_parser, imported_toml, is_xml, run_import

__all__ = ["main", "build_parser"]


def _add_size(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--width", type=int, help="override the scene's image width (pixels)")
    parser.add_argument("--height", type=int, help="override the scene's image height (pixels)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="localillum", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    r = commands.add_parser("render", help="render a scene with the empirical rasterizer")
    r.add_argument("scene", type=Path, help="scene TOML file (or a Mitsuba XML, imported)")
    r.add_argument("-o", "--output", type=Path, required=True, help="output EXR path (a .png preview is written beside it)")
    r.add_argument("--shading", choices=SHADING_MODES, default="phong")
    r.add_argument("--tessellation", type=int, default=64)
    r.add_argument("--normals", choices=NORMAL_MODES, default="analytic")
    r.add_argument("--interpolation", choices=INTERPOLATIONS, default="perspective")
    r.add_argument("--no-culling", action="store_true", help="disable backface culling")
    r.add_argument("--non-local-viewer", action="store_true", help="viewer at infinity (constant v)")
    r.add_argument("--flat-at", choices=FLAT_AT, default="centroid")
    r.add_argument("--area-light-samples", type=int, default=4)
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
    rep.add_argument("--cache", type=Path, default=None, help="reference cache directory")
    add_import_parser(commands)
    return parser


def _load(path: Path, width: int | None, height: int | None):
    from localillum.scenefile import load_scene

    scene = load_scene(_scene_path(path))
    changes = {k: v for k, v in (("width", width), ("height", height)) if v is not None}
    return scene.with_camera(**changes) if changes else scene


def _scene_path(path: Path) -> Path:
    """A scene TOML path; a Mitsuba XML is imported first (``localillum_cli.xml_scenes``)."""
    return imported_toml(path) if is_xml(path) else path


def _render(args: argparse.Namespace) -> int:
    from localillum.output import save_image
    from localillum.render import render

    scene = _load(args.scene, args.width, args.height)
    settings = RenderSettings(shading=args.shading, tessellation=args.tessellation,
                              normals=args.normals, interpolation=args.interpolation,
                              culling=not args.no_culling, local_viewer=not args.non_local_viewer,
                              flat_at=args.flat_at, area_light_samples=args.area_light_samples)
    image = render(scene, settings)
    save_image(image, args.output, exposure=args.exposure)
    total = sum(image.timings.values())
    print(f"{args.output}: {scene.camera.width}x{scene.camera.height}, {image.triangle_count} "
          f"triangles, {settings.shading} shading, {total * 1e3:.1f} ms")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from localillum.scene import SceneError

    try:
        if args.command == "import":
            return run_import(args)
        if args.command == "report" and args.scenes:
            args.scenes = [str(_scene_path(Path(s))) if is_xml(s) else s for s in args.scenes]
        if args.command == "render":
            return _render(args)
        if args.command == "reference":
            from localillum_cli.reference_command import run_reference

            return run_reference(args, _load(args.scene, args.width, args.height))
        from comparison.report import run_report

        return run_report(args)
    except SceneError as error:  # XMLImportError is one
        print(f"localillum: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
