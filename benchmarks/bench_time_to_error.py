"""Benchmark: time each renderer needs to reach relMSE 1e-3 and 1e-4 against a converged reference.

Scenes: ``lambert_sphere``, ``physical_highlights`` and ``lights_spot_linear``, convex scenes where
the local model *is* the physics, so both renderers converge to the same image: Mitsuba's
``unshadowed`` direct light at its box-filtered pixel footprint. Each size (``--sizes``: about
SIZE^2 pixels, aspect kept; 1440^2 = 1920 x 1080) is measured on its own:

* Reference: Mitsuba ``unshadowed`` at ``--reference-spp`` (seed 0, from the reference cache,
  ~/.cache/localillum; rendered once if absent). Its own noise relMSE (``relative_noise``^2,
  printed) is the floor below which no error can be measured.
* Mitsuba ladder: warm frames (``reference.frames``: the scene loaded once, a warm-up frame
  compiles the kernels, then one ``mi.render`` per frame) at spp 2, 4, 8, ... (seed 1), median of
  ``--repeats``; time to an error = the first rung that reaches it.
* Raster ladder: Phong shading, analytic normals, tessellation 16 .. 256 x samples_per_pixel
  1, 4, 16, 64 (box-filtered like Mitsuba's pixel). Each configuration on GL (``peers.opengl``,
  warm frame, ``glFinish`` before the clock stops, upload and read-back outside; the engine's
  GL_RENDERER is printed) with its GL image's error; and, with ``--numpy``, on the NumPy raster
  (scene to image). At sizes up to ``--gate-max`` the GL image is also checked against the NumPy
  image of the same configuration (``peers.opengl.validation.agreement``; a failed gate is
  printed beside the row). Time to an error = the fastest configuration that reaches it.

relMSE = mean((x - r)^2 / (r^2 + 1e-2)) over all pixel-channels, silhouettes included
(``comparison.measures.metrics.relmse``, the report's measure). Printed: the times and the ratios Mitsuba /
GL (target: >= 100) and Mitsuba / NumPy, measured in the same run. Nothing is asserted.

    python benchmarks/bench_time_to_error.py [--sizes 256 1440] [--reference-spp 4096] [--numpy]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from comparison.measures.metrics import relmse
from comparison.study.variants import resized_scene
from localillum import RenderSettings, load_scene, render
from localillum.scene import Scene
from localillum.scenes import path as scene_path
from reference.cache import default_cache_dir
from reference.frames import prepare, thread_count
from reference.render import relative_noise, render_reference

SCENES = ("lambert_sphere", "physical_highlights", "lights_spot_linear")
TARGETS = (1e-3, 1e-4)
TESSELLATIONS = (16, 32, 64, 128, 256)
RASTER_SPP = (1, 4, 16, 64)
INTEGRATOR = "unshadowed"

Row = tuple[str, float, float, str]  # (configuration, seconds, relMSE, note)


def raster_ladder(scene: Scene, truth: np.ndarray, args: argparse.Namespace) -> tuple[list[Row], list[Row]]:
    """GL rows and NumPy rows (empty without --numpy) for every tessellation x samples_per_pixel."""
    import peers.opengl as gl
    from peers.opengl.validation import agreement

    gl_rows, numpy_rows = [], []
    pixels = scene.camera.width * scene.camera.height
    for tessellation in TESSELLATIONS:
        for spp in RASTER_SPP:
            settings = RenderSettings(
                shading="phong", tessellation=tessellation, normals="analytic", samples_per_pixel=spp
            )
            label = f"tess {tessellation} spp {spp}"
            image = gl.render_opengl(scene, settings, repeats=args.repeats, warmup=1)
            note = ""
            numpy_image = None
            if args.numpy or pixels <= args.gate_max**2:
                start = time.perf_counter()
                numpy_image = render(scene, settings)
                numpy_seconds = time.perf_counter() - start
                if args.numpy:
                    numpy_rows.append((label, numpy_seconds, relmse(truth, numpy_image.radiance).value, ""))
            if numpy_image is not None and pixels <= args.gate_max**2:
                verdict = agreement(image, numpy_image)
                note = "" if verdict.passed else f"GATE FAILED (worst {verdict.worst:.2g})"
            gl_rows.append((label, float(image.timings["frame"]), relmse(truth, image.radiance).value, note))
    return gl_rows, numpy_rows


def mitsuba_ladder(scene: Scene, truth: np.ndarray, args: argparse.Namespace) -> list[Row]:
    """(spp, seconds, relMSE) for spp 2, 4, ... max_spp, stopping once the last target is met."""
    prepared = prepare(scene, INTEGRATOR)
    prepared.render(2, 1)  # kernel compilation
    rows = []
    spp = 2
    while spp <= args.max_spp:
        times = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            image = prepared.render(spp, 1)
            times.append(time.perf_counter() - start)
        error = relmse(truth, image).value
        rows.append((f"spp {spp}", statistics.median(times), error, ""))
        if error <= min(TARGETS):
            break
        spp *= 2
    return rows


def time_to(rows: list[Row], target: float, ordered: bool) -> tuple[str, float] | None:
    """The cheapest row with relMSE <= target (ordered: the first such row of a ladder)."""
    reached = [(seconds, label) for label, seconds, error, _ in rows if error <= target]
    if not reached:
        return None
    seconds, label = reached[0] if ordered else min(reached)
    return label, seconds


def _cell(found: tuple[str, float] | None) -> str:
    return f"{found[1] * 1e3:10.2f} ms ({found[0]})" if found else "not reached"


def _ratio(a: tuple[str, float] | None, b: tuple[str, float] | None) -> str:
    return f"{a[1] / b[1]:10.0f}x" if a and b else f"{'-':>11s}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[256, 1440])
    parser.add_argument("--reference-spp", type=int, default=4096)
    parser.add_argument("--max-spp", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--numpy", action="store_true", help="also time the NumPy raster")
    parser.add_argument("--gate-max", type=int, default=512, help="largest size checked against NumPy")
    parser.add_argument("--scenes", nargs="*", default=list(SCENES))
    args = parser.parse_args()
    import peers.opengl as gl

    cache = default_cache_dir()
    info = gl.gl_info()
    print(
        f"# GL: {info.get('renderer')} / {info.get('version')}; Mitsuba: warm frames, "
        f"{thread_count()} threads"
    )
    header = f"{'scene':20s} {'size':>10s} {'target':>7s} {'Mitsuba':>26s} {'GL raster':>30s} {'Mi/GL':>11s}"
    print(header + (f" {'NumPy raster':>30s} {'Mi/NumPy':>11s}" if args.numpy else ""))
    for size in args.sizes:
        for name in args.scenes:
            scene = resized_scene(load_scene(scene_path(name)), size)
            reference = render_reference(
                scene, INTEGRATOR, spp=args.reference_spp, seed=0, cache_dir=cache, progress=False
            )
            truth = np.asarray(reference.radiance, dtype=np.float64)
            floor = relative_noise(reference) ** 2
            gl_rows, numpy_rows = raster_ladder(scene, truth, args)
            mitsuba = mitsuba_ladder(scene, truth, args)
            failed = [label for label, _, _, note in gl_rows if note]
            dims = f"{scene.camera.width}x{scene.camera.height}"
            print(
                f"# {name} {dims}: reference {reference.spp} spp (noise floor relMSE {floor:.1e}); lowest "
                f"GL relMSE {min(r[2] for r in gl_rows):.1e}; gate failed: {failed or 'none'}; Mitsuba "
                + ", ".join(f"{label}: {error:.1e} in {s * 1e3:.1f} ms" for label, s, error, _ in mitsuba)
            )
            for target in TARGETS:
                m = time_to(mitsuba, target, ordered=True)
                g = time_to(gl_rows, target, ordered=False)
                line = f"{name:20s} {dims:>10s} {target:7.0e} {_cell(m):>26s} {_cell(g):>30s} {_ratio(m, g)}"
                if args.numpy:
                    n = time_to(numpy_rows, target, ordered=False)
                    line += f" {_cell(n):>30s} {_ratio(m, n)}"
                if target < 10 * floor:
                    line += f"  (target within 10x of the reference noise {floor:.1e})"
                print(line, flush=True)


if __name__ == "__main__":
    main()
