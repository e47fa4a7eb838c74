"""Benchmark (printed, nothing asserted): GL frame times of the sweep's configurations vs NumPy.

For a few configurations of the report's sweep (naive Gouraud and Phong, shadow maps, vertex
shadows, 16 spp, area-light shadows, radiosity at vertices, a mirror) at the report's size (longer
side 128 px) and at 1920 x 1080: the median NumPy frame (``localillum.render`` with the
precomputed inputs built once, the world prebuilt) and GL's ``timings`` from
``render_opengl(repeats, warmup)``: "frame" (every pass of a frame for dynamic lights),
"frame_static" (without the once-only shadow and environment passes), "light_passes", and the
readback (not inside either), with the ratio NumPy / GL frame, in the same run. The gate's
verdict (``validation.agreement``) is printed beside each GL time. Timings under load are for
development only.

Usage: ``python benchmarks/bench_gl_frames.py [--repeats 5] [--warmup 2] [--sizes 128 1080]
[--skip-slow-numpy]`` (``--skip-slow-numpy`` leaves out the NumPy 1080p frames of 16 spp and area
shadows, minutes each on 2 cores).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from localillum import RenderSettings, load_scene, render, scenes
from localillum.radiosity.precompute import precompute
from peers import opengl
from peers.opengl.families import scaled
from peers.opengl.validation import agreement

CONFIGS = (
    ("lambert_sphere", "gouraud t64", dict(shading="gouraud", tessellation=64), False),
    ("lights_point", "phong t64", dict(shading="phong", tessellation=64), False),
    (
        "lights_point",
        "phong t64 map1024 pcf3",
        dict(shading="phong", tessellation=64, shadows="map", shadow_map_resolution=1024, shadow_pcf=3),
        False,
    ),
    (
        "lights_directional",
        "phong t64 vertex-shadows",
        dict(shading="phong", tessellation=64, shadows="vertex"),
        False,
    ),
    ("lights_point", "phong t64 spp16", dict(shading="phong", tessellation=64, samples_per_pixel=16), True),
    (
        "lights_area",
        "phong t32 map1024 area2x2",
        dict(
            shading="phong", tessellation=32, shadows="map", shadow_map_resolution=1024, area_light_samples=2
        ),
        True,
    ),
    (
        "cornell_box",
        "gouraud t16 radiosity vertex p1024",
        dict(
            shading="gouraud",
            tessellation=16,
            indirect="vertex",
            radiosity_patches=1024,
            hemicube_resolution=32,
        ),
        False,
    ),
    ("reflection_mirror", "phong t32 mirror env128", dict(shading="phong", tessellation=32), False),
)


def _sized(scene, size: int):
    if size == 1080:
        return dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, width=1920, height=1080))
    return scaled(scene, size)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--numpy-repeats", type=int, default=3)
    parser.add_argument("--sizes", type=int, nargs="*", default=[128, 1080])
    parser.add_argument("--skip-slow-numpy", action="store_true")
    args = parser.parse_args()
    info = opengl.gl_info()
    print(f"GL: {info['renderer']} / {info['version']} ({info['platform']})")
    header = f"{'size':>9s} {'configuration':38s} {'NumPy ms':>9s} {'GL frame':>9s} {'static':>8s} {'light':>8s} {'readbk':>7s} {'NumPy/GL':>8s}  gate"
    print(header)
    for size in args.sizes:
        for scene_name, label, fields, slow in CONFIGS:
            scene = _sized(load_scene(scenes.path(scene_name)), size)
            settings = RenderSettings(**fields)
            extra = {"radiosity": precompute(scene, settings)} if settings.indirect != "none" else {}
            gl = opengl.render_opengl(scene, settings, repeats=args.repeats, warmup=args.warmup, **extra)
            t = gl.timings
            numpy_ms = float("nan")
            gate = "-"
            if not (slow and size == 1080 and args.skip_slow_numpy):
                runs = []
                ours = None
                for _ in range(args.numpy_repeats if size != 1080 else 1):
                    start = time.perf_counter()
                    ours = render(scene, settings, **extra)
                    runs.append(time.perf_counter() - start)
                numpy_ms = 1e3 * statistics.median(runs)
                result = agreement(gl, ours)
                gate = f"{'pass' if result.passed else 'FAIL'} {result.worst:.0e}"
            shape = f"{scene.camera.width}x{scene.camera.height}"
            print(
                f"{shape:>9s} {label:38s} {numpy_ms:9.1f} {1e3 * t['frame']:9.2f} {1e3 * t['frame_static']:8.2f} "
                f"{1e3 * t['light_passes']:8.2f} {1e3 * t['readback']:7.2f} {numpy_ms / (1e3 * t['frame']):8.1f}  {gate}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
