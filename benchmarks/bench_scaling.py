"""Benchmark: time and peak memory of a Phong frame against triangle count and pixel count.

Rows: triangles 10k .. 1M at 1920x1080, pixels 256^2 .. 3840x2160 at ~100k triangles, and the
3840x2160 / 1M-triangle frame (target: peak <= 1.5 GiB). The scene is one tessellated sphere
filling most of the frame, one point light and ambient light (as ``bench_render``). Each row
runs in a fresh interpreter, so one row's allocations cannot lower or raise another's peak:

* ms: one render after building the world (the scene database is excluded, as in a renderer);
* traced MiB: the peak of ``tracemalloc`` over a second render (NumPy reports its buffers to it),
  the render's own working set;
* RSS MiB: the process's peak resident set (``resource.getrusage``), world and interpreter
  included, and its increase during the renders.

This is a benchmark, not a test: it asserts nothing; the machine's load changes the times.

    python benchmarks/bench_scaling.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from localillum import RenderSettings, parse_scene, render  # noqa: E402
from localillum.database import build_world  # noqa: E402
from localillum.scene import Scene  # noqa: E402

GIB = 2**30


def scene(width: int, height: int) -> Scene:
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


def measure(width: int, height: int, triangles: int, spp: int) -> dict[str, float]:
    """One row, in this process: render once timed, once traced."""
    level = max(3, round(math.sqrt(triangles)))  # a sphere at level n has about n^2 triangles
    sc = scene(width, height)
    settings = RenderSettings(shading="phong", tessellation=level, samples_per_pixel=spp)
    world = build_world(sc, settings)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    start = time.perf_counter()
    image = render(sc, settings, world=world)
    seconds = time.perf_counter() - start
    tracemalloc.start()
    render(sc, settings, world=world)
    traced = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    stages = {k: round(v * 1e3) for k, v in image.timings.items() if k != "database"}
    return {
        "triangles": world.triangle_count,
        "ms": seconds * 1e3,
        "traced": traced,
        "rss": rss,
        "rss_growth": rss - rss_before,
        "stages": stages,
    }


def run_row(width: int, height: int, triangles: int, spp: int) -> dict[str, float]:
    """measure() in a fresh interpreter (its peak RSS is this row's alone)."""
    code = (
        f"import json, sys; sys.path.insert(0, {str(ROOT)!r}); sys.argv = ['x'];"
        f"from benchmarks.bench_scaling import measure;"
        f"print(json.dumps(measure({width}, {height}, {triangles}, {spp})))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rows, no 4K / 1M frame")
    args = parser.parse_args()
    by_triangles = [10_000, 100_000] if args.quick else [10_000, 30_000, 100_000, 300_000, 1_000_000]
    by_pixels = (
        [(256, 256), (1024, 1024)]
        if args.quick
        else [(256, 256), (512, 512), (1024, 1024), (1920, 1080), (3840, 2160)]
    )
    rows = [("triangles", 1920, 1080, t, 1) for t in by_triangles]
    rows += [("pixels", w, h, 100_000, 1) for w, h in by_pixels]
    rows += [("antialiasing", 1920, 1080, 100_000, 16)]
    if not args.quick:
        rows += [("4K / 1M target", 3840, 2160, 1_000_000, 1)]
    print(
        f"{'series':15s} {'size':>10s} {'spp':>3s} {'triangles':>9s} {'ms':>8s} {'ns/px':>6s} "
        f"{'traced MiB':>10s} {'RSS MiB':>8s} {'RSS growth':>10s}  stages (ms)"
    )
    for series, width, height, triangles, spp in rows:
        r = run_row(width, height, triangles, spp)
        per_pixel = r["ms"] * 1e6 / (width * height * spp)
        stages = " ".join(f"{k}={v}" for k, v in r["stages"].items())
        print(
            f"{series:15s} {f'{width}x{height}':>10s} {spp:3d} {r['triangles']:9d} {r['ms']:8.0f} "
            f"{per_pixel:6.0f} {r['traced']:10.0f} {r['rss']:8.0f} {r['rss_growth']:10.0f}  {stages}",
            flush=True,
        )
        if series.startswith("4K"):
            verdict = "met" if r["traced"] * 2**20 <= 1.5 * GIB else "NOT met"
            print(
                f"  4K / 1M Phong peak traced {r['traced'] / 1024:.2f} GiB, RSS {r['rss'] / 1024:.2f} GiB: "
                f"target <= 1.5 GiB {verdict}"
            )


if __name__ == "__main__":
    main()
