"""Shadow maps against the unshadowed frame, measured in the same run (issue 10's target: shadow
maps add at most 1.5x to a 1080p / 100k-triangle Phong frame with one light).

Usage: python benchmarks/bench_shadows.py [--width 1920 --height 1080 --tessellation 320 --repeat 2]
Prints the triangle count, the best-of-``repeat`` seconds per frame for shadows none / map (each
resolution asked for) / vertex, and the ratio to the unshadowed frame. Timings depend on the load
of the machine: compare ratios, not seconds, and say when the machine was shared.
"""

from __future__ import annotations

import argparse
import time

from localillum import RenderSettings, parse_scene, render


def scene(width: int, height: int):
    """lights_point's geometry (a sphere on a floor) with one point light, at any size."""
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 3.0, 5.5],
                "target": [0.0, 0.3, 0.0],
                "fov": 50.0,
                "width": width,
                "height": height,
            },
            "materials": {
                "floor": {"k_d": 0.8, "normalization": "physical"},
                "sphere": {"k_d": 0.5, "k_s": 0.3, "shininess": 30.0, "normalization": "physical"},
            },
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "floor",
                    "transform": [{"scale": [4.0, 4.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                },
                {"type": "sphere", "material": "sphere", "center": [0.0, 0.75, 0.0], "radius": 0.75},
            ],
            "lights": [{"type": "point", "position": [1.5, 2.5, 1.5], "intensity": 6.0}],
        }
    )


def best_time(scene_, settings: RenderSettings, repeat: int) -> tuple[float, int, dict]:
    best, count, timings = float("inf"), 0, {}
    for _ in range(repeat):
        start = time.perf_counter()
        image = render(scene_, settings)
        elapsed = time.perf_counter() - start
        if elapsed < best:
            best, count, timings = elapsed, image.triangle_count, image.timings
    return best, count, timings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    parser.add_argument("--tessellation", type=int, default=320, help="320: ~100k sphere triangles")
    parser.add_argument("--resolutions", type=int, nargs="*", default=[1024, 2048])
    parser.add_argument("--pcf", type=int, default=3)
    parser.add_argument("--vertex", action="store_true", help="also time vertex visibility (slow)")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    s = scene(args.width, args.height)
    base = RenderSettings(shading="phong", tessellation=args.tessellation)
    t0, triangles, _ = best_time(s, base, args.repeat)
    print(f"{args.width}x{args.height}, {triangles} triangles, one point light, Phong shading")
    print(f"  shadows none: {t0:.3f} s")
    configs = [
        (
            f"map {r}^2 + {args.pcf}x{args.pcf} PCF",
            base.replace(shadows="map", shadow_map_resolution=r, shadow_pcf=args.pcf),
        )
        for r in args.resolutions
    ]
    if args.vertex:
        configs.append(("vertex visibility", base.replace(shadows="vertex")))
    for label, settings in configs:
        t, _, timings = best_time(s, settings, args.repeat)
        extra = timings.get("shadows", 0.0) + timings.get("shading", 0.0)
        print(
            f"  shadows {label}: {t:.3f} s, {t / t0:.2f}x the unshadowed frame "
            f"(shadow maps {timings.get('shadows', 0.0):.3f} s, shading incl. lookups "
            f"{timings.get('shading', 0.0):.3f} s; sum {extra:.3f} s)"
        )


if __name__ == "__main__":
    main()
