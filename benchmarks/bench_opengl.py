"""Benchmark: our NumPy rasterizer (``localillum.render``) against Mesa's llvmpipe (``peers.opengl``).

Prints tables (nothing is asserted; speed is reported, not tested):

1. flat / Gouraud / Phong at 512x512 with ~2k triangles and at 1920x1080 with ~100k triangles:
   median ms of ``repeats`` runs after ``warmup`` runs, both renderers in the same process and
   run, ratio ours / GL. Both get the prebuilt world (tessellation excluded from both); GL's time
   is draw + glFinish + readback (context creation, shader compilation and VBO upload excluded
   and shown separately as "GL upload").
2. Where our time goes at 1080p (median per pipeline stage, from ``Image.timings``).
3. Our Phong time against triangle count (10k .. 1M, at 1920x1080) and pixel count
   (256^2 .. 4K, ~100k triangles), with GL alongside, and our peak traced memory per frame
   (``tracemalloc``, a separate untimed run).

Usage: ``python benchmarks/bench_opengl.py [--quick] [--repeats N]``. If ``localillum.render``
cannot be imported, only the GL figures are printed.
"""

from __future__ import annotations

import argparse
import functools
import platform
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from localillum.database import build_world
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings
from peers import opengl

try:
    from localillum import render
except ImportError as error:  # the benchmark still measures GL alone
    render = None
    RENDER_ERROR = repr(error)


MATERIALS = {
    "m": {"k_d": [0.6, 0.5, 0.4], "k_a": 0.3, "k_s": 0.4, "shininess": 30.0, "specular": "blinn"},
    "floor": {"k_d": [0.4, 0.5, 0.6], "k_a": 0.2, "k_s": 0.2, "shininess": 8.0, "specular": "blinn"},
}
LIGHTS = [
    {"type": "ambient", "intensity": 0.15},
    {"type": "directional", "direction": [-0.4, -1.0, -0.6], "intensity": [0.8, 0.75, 0.7]},
    {
        "type": "point",
        "position": [0.5, 1.5, 1.5],
        "intensity": [2.0, 1.6, 1.2],
        "attenuation": [0.3, 0.2, 0.4],
    },
]


def two_spheres(width: int, height: int):
    """Two spheres on a floor; tessellation n gives about 4 n^2 / 2 + n^2 / 8 triangles."""
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 1.2, 4.5],
                "target": [0.0, -0.2, 0.0],
                "fov": 45.0,
                "width": width,
                "height": height,
                "near": 0.1,
                "far": 100.0,
            },
            "materials": MATERIALS,
            "shapes": [
                {"type": "sphere", "material": "m", "center": [-0.9, 0.0, 0.0], "radius": 0.8},
                {"type": "sphere", "material": "m", "center": [0.9, 0.2, -0.5], "radius": 0.8},
                {
                    "type": "rectangle",
                    "material": "floor",
                    "transform": [
                        {"rotate": {"axis": [1, 0, 0], "angle": -90}},
                        {"scale": 3.0},
                        {"translate": [0, -0.8, 0]},
                    ],
                },
            ],
            "lights": LIGHTS,
        }
    )


def one_sphere(width: int, height: int):
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 0.0, 3.2],
                "target": [0.0, 0.0, 0.0],
                "fov": 45.0,
                "width": width,
                "height": height,
                "near": 0.1,
                "far": 100.0,
            },
            "materials": MATERIALS,
            "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
            "lights": LIGHTS,
        }
    )


def median_ms(function, repeats: int, warmup: int) -> float:
    for _ in range(warmup):
        function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def gl_ms(scene, settings, world, repeats: int, warmup: int) -> tuple[float, float, str]:
    image = opengl.render_opengl(scene, settings, world=world, repeats=repeats, warmup=warmup)
    runs = image.timings["draw_runs"]
    draw = 1e3 * statistics.median(runs)
    return (
        draw + 1e3 * image.timings["readback"],
        1e3 * (image.timings["upload"] + image.timings["compile"]),
        image.pipeline,
    )


def ours_stages(scene, settings, world, repeats: int) -> dict[str, float]:
    runs = [render(scene, settings, world=world).timings for _ in range(repeats)]
    return {stage: 1e3 * statistics.median(r[stage] for r in runs) for stage in runs[0]}


def peak_mb(scene, settings, world) -> float:
    tracemalloc.start()
    render(scene, settings, world=world)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, smaller sweeps")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per figure")
    args = parser.parse_args()
    repeats = args.repeats or (2 if args.quick else 5)
    warmup = 1

    info = opengl.gl_info()
    print(f"# OpenGL peer benchmark: {info['renderer']}, GL {info['version']}")
    print(
        f"# Python {platform.python_version()}, {platform.machine()}; median of {repeats} "
        f"runs after {warmup} warm-up; times in ms"
    )
    if render is None:
        print(f"# localillum.render unavailable ({RENDER_ERROR}): GL figures only")

    print("\n## ours vs GL")
    header = (
        f"{'size':>10} {'triangles':>9} {'shading':>8} {'ours':>9} {'GL':>8} {'GL path':>7} "
        f"{'ours/GL':>8} {'GL upload':>9}"
    )
    print(header)
    print("-" * len(header))
    cases = [(512, 512, 32), (1920, 1080, 224)]
    stages_1080 = {}
    for width, height, tessellation in cases:
        scene = two_spheres(width, height)
        for shading in ("flat", "gouraud", "phong"):
            # flat_at = "last": GL's provoking vertex, so flat runs on fixed function.
            settings = RenderSettings(shading=shading, tessellation=tessellation, flat_at="last")
            world = build_world(scene, settings)
            n = 3 if width > 1000 else repeats
            gl_time, gl_upload, path = gl_ms(scene, settings, world, n, warmup)
            if render is not None:
                ours = median_ms(functools.partial(render, scene, settings, world=world), n, warmup)
                ratio = f"{ours / gl_time:8.1f}"
                ours_text = f"{ours:9.1f}"
                stages_1080[f"{width}x{height} {shading}"] = ours_stages(scene, settings, world, 1)
            else:
                ratio, ours_text = f"{'-':>8}", f"{'-':>9}"
            print(
                f"{width:>5}x{height:<4} {world.triangle_count:>9} {shading:>8} {ours_text} "
                f"{gl_time:8.1f} {path:>7} {ratio} {gl_upload:9.1f}",
                flush=True,
            )

    if render is None:
        return

    print(
        "\n## where our time goes (ms per stage, one run; output = frame buffer allocation, the "
        "scatter is fused into shading)"
    )
    stage_names = list(next(iter(stages_1080.values())))
    print(f"{'case':>22} " + " ".join(f"{s[:13]:>13}" for s in stage_names))
    for case, stages in stages_1080.items():
        print(f"{case:>22} " + " ".join(f"{stages.get(s, 0.0):13.1f}" for s in stage_names))

    print("\n## antialiasing cost: ours Phong at samples_per_pixel vs GL Phong at 1 spp, 512x512")
    scene = two_spheres(512, 512)
    base = RenderSettings(shading="phong", tessellation=32)
    world = build_world(scene, base)
    gl_time, _, _ = gl_ms(scene, base, world, repeats, warmup)
    print(f"{'spp':>4} {'ours':>9} {'GL 1spp':>8} {'ours/GL':>8}")
    for spp in (1, 4, 16):
        settings = base.replace(samples_per_pixel=spp)
        ours = median_ms(functools.partial(render, scene, settings, world=world), 1 if args.quick else 3, 1)
        print(f"{spp:>4} {ours:9.1f} {gl_time:8.1f} {ours / gl_time:8.1f}", flush=True)

    sweep_repeats = 1 if args.quick else 2
    print("\n## ours (Phong) vs triangle count at 1920x1080")
    print(f"{'triangles':>9} {'ours':>9} {'GL':>8} {'ours/GL':>8} {'peak MB':>8}")
    levels = [100, 316, 548] if args.quick else [100, 174, 316, 548, 1000]
    for level in levels:
        scene = one_sphere(1920, 1080)
        settings = RenderSettings(shading="phong", tessellation=level)
        world = build_world(scene, settings)
        ours = median_ms(functools.partial(render, scene, settings, world=world), sweep_repeats, 1)
        gl_time, _, _ = gl_ms(scene, settings, world, sweep_repeats, 1)
        print(
            f"{world.triangle_count:>9} {ours:9.1f} {gl_time:8.1f} {ours / gl_time:8.1f} "
            f"{peak_mb(scene, settings, world):8.0f}",
            flush=True,
        )

    print("\n## ours (Phong) vs pixel count, ~100k triangles")
    print(f"{'size':>10} {'pixels':>9} {'ours':>9} {'GL':>8} {'ours/GL':>8} {'peak MB':>8}")
    sizes = (
        [(256, 256), (512, 512), (1920, 1080)]
        if args.quick
        else [(256, 256), (512, 512), (1024, 1024), (1920, 1080), (3840, 2160)]
    )
    for width, height in sizes:
        scene = one_sphere(width, height)
        settings = RenderSettings(shading="phong", tessellation=316)
        world = build_world(scene, settings)
        ours = median_ms(functools.partial(render, scene, settings, world=world), sweep_repeats, 1)
        gl_time, _, _ = gl_ms(scene, settings, world, sweep_repeats, 1)
        print(
            f"{width:>5}x{height:<4} {width * height:>9} {ours:9.1f} {gl_time:8.1f} "
            f"{ours / gl_time:8.1f} {peak_mb(scene, settings, world):8.0f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
