"""Benchmark of the empirical rasterizer: ms per frame for flat / Gouraud / Phong shading.

Scenes: 512x512 with ~2k triangles and 1920x1080 with ~100k triangles (a sphere, one point light
and ambient light, a Phong material). Prints the median of repeats after a warm-up, the
per-stage split of the median run, the peak traced memory (tracemalloc) of one frame, and the
same frame drawn by Mesa's llvmpipe (``peers.opengl``: draw + glFinish + readback, median of the
same number of runs) with the ratio ours / GL, measured in the same run (ratios, not absolute
times, are comparable across machines). A ``samples_per_pixel`` row shows the antialiasing cost.
This is a benchmark, not a test: it asserts nothing.

    python benchmarks/bench_render.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from localillum import RenderSettings, parse_scene, render
from localillum.database import build_world

try:
    from peers import opengl
except ImportError:  # GL (PyOpenGL + Mesa) is optional: ours alone is still measured
    opengl = None


def scene(width: int, height: int):
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 0.0, 3.2],
                "target": [0.0, 0.0, 0.0],
                "fov": 40,
                "width": width,
                "height": height,
            },
            "materials": {"m": {"k_d": 0.5, "k_s": 0.3, "shininess": 20}},
            "shapes": [{"type": "sphere", "material": "m"}],
            "lights": [
                {"type": "point", "position": [3, 3, 3], "intensity": 20},
                {"type": "ambient", "intensity": 0.1},
            ],
        }
    )


CASES = [("512x512, ~2k triangles", 512, 512, 46), ("1920x1080, ~100k triangles", 1920, 1080, 316)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(
        f"{'case':28s} {'shading':8s} {'spp':>3s} {'triangles':>9s} {'median ms':>10s} {'min ms':>8s} "
        f"{'GL ms':>7s} {'ours/GL':>7s} {'peak MiB':>9s}  stages (ms, median run)"
    )
    for label, width, height, level in CASES:
        sc = scene(width, height)
        variants = [("flat", 1), ("gouraud", 1), ("phong", 1)] + ([("phong", 4)] if width < 1000 else [])
        for shading, spp in variants:
            # flat_at = "last": GL's provoking vertex, so both draw the same flat frame.
            settings = RenderSettings(
                shading=shading, tessellation=level, flat_at="last", samples_per_pixel=spp
            )
            world = build_world(sc, settings)  # the scene database is built once, as in a renderer
            render(sc, settings, world=world)  # warm-up
            runs = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                image = render(sc, settings, world=world)
                runs.append((time.perf_counter() - start, image.timings))
            tracemalloc.start()
            render(sc, settings, world=world)
            peak = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
            times = sorted(r[0] for r in runs)
            median_run = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
            stages = " ".join(f"{k}={v * 1e3:.0f}" for k, v in median_run[1].items() if k != "database")
            ours = statistics.median(times) * 1e3
            gl_text, ratio = f"{'-':>7s}", f"{'-':>7s}"
            if opengl is not None and spp == 1:
                gl = opengl.render_opengl(sc, settings, world=world, repeats=args.repeats, warmup=1)
                gl_ms = 1e3 * (statistics.median(gl.timings["draw_runs"]) + gl.timings["readback"])
                gl_text, ratio = f"{gl_ms:7.1f}", f"{ours / gl_ms:7.1f}"
            print(
                f"{label:28s} {shading:8s} {spp:3d} {world.triangle_count:9d} {ours:10.1f} "
                f"{times[0] * 1e3:8.1f} {gl_text} {ratio} {peak:9.0f}  {stages}",
                flush=True,
            )


if __name__ == "__main__":
    main()
