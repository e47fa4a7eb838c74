"""Benchmark: time each renderer needs to reach relMSE 1e-3 and 1e-4 against a converged reference.

Scenes: ``lambert_sphere``, ``physical_highlights`` and ``lights_spot_linear``, convex scenes where
the local model *is* the physics, so both renderers converge to the same image: Mitsuba's
``unshadowed`` direct light at its box-filtered pixel footprint.

* Reference: Mitsuba ``unshadowed`` at ``--reference-spp`` (seed 0, from the reference cache,
  ~/.cache/localillum; rendered once if absent). Its own noise relMSE (``relative_noise``^2,
  printed) is the floor below which no error can be measured.
* Mitsuba ladder: the same integrator at spp 2, 4, 8, ... (seed 1, uncached, timed here after
  one warm-up render that compiles the kernels); time to an error = the first rung that reaches it.
* Raster ladder: Phong shading, analytic normals, tessellation 16 .. 256 x samples_per_pixel
  1, 4, 16, 64 (box-filtered like Mitsuba's pixel), each timed here (best of 2, the scene
  database included: it depends on the tessellation); time to an error = the fastest
  configuration that reaches it.

relMSE = mean((x - r)^2 / (r^2 + 1e-2)) over all pixel-channels, silhouettes included
(``comparison.metrics.relmse``, the report's measure). Printed: both times and the ratio
Mitsuba / raster (target: >= 100 at 1e-4), measured in the same run. Nothing is asserted.

    python benchmarks/bench_time_to_error.py [--reference-spp 4096] [--max-spp 1024]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from comparison.metrics import relmse
from localillum import RenderSettings, load_scene, render
from localillum.scene import Scene
from localillum.scenes import path as scene_path
from reference.cache import default_cache_dir
from reference.render import relative_noise, render_reference

SCENES = ("lambert_sphere", "physical_highlights", "lights_spot_linear")
TARGETS = (1e-3, 1e-4)
TESSELLATIONS = (16, 32, 64, 128, 256)
RASTER_SPP = (1, 4, 16, 64)
INTEGRATOR = "unshadowed"


def raster_ladder(scene: Scene, truth: np.ndarray) -> list[tuple[str, float, float]]:
    """(configuration, seconds, relMSE) for every tessellation x samples_per_pixel."""
    rows = []
    for tessellation in TESSELLATIONS:
        for spp in RASTER_SPP:
            settings = RenderSettings(
                shading="phong", tessellation=tessellation, normals="analytic", samples_per_pixel=spp
            )
            best = np.inf
            for _ in range(2):
                start = time.perf_counter()
                image = render(scene, settings)
                best = min(best, time.perf_counter() - start)
            error = relmse(truth, image.radiance).value
            rows.append((f"tess {tessellation} spp {spp}", best, error))
    return rows


def mitsuba_ladder(scene: Scene, truth: np.ndarray, max_spp: int) -> list[tuple[str, float, float]]:
    """(spp, seconds, relMSE) for spp 2, 4, ... max_spp, stopping once the last target is met."""
    render_reference(scene, INTEGRATOR, spp=2, seed=1, cache_dir=None, progress=False)  # JIT warm-up
    rows = []
    spp = 2
    while spp <= max_spp:
        start = time.perf_counter()
        result = render_reference(scene, INTEGRATOR, spp=spp, seed=1, cache_dir=None, progress=False)
        seconds = time.perf_counter() - start
        error = relmse(truth, result.radiance).value
        rows.append((f"spp {spp}", seconds, error))
        if error <= min(TARGETS):
            break
        spp *= 2
    return rows


def time_to(rows: list[tuple[str, float, float]], target: float, ordered: bool) -> tuple[str, float] | None:
    """The cheapest row with relMSE <= target (ordered: the first such row of a ladder)."""
    reached = [(seconds, label) for label, seconds, error in rows if error <= target]
    if not reached:
        return None
    seconds, label = reached[0] if ordered else min(reached)
    return label, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference-spp", type=int, default=4096)
    parser.add_argument("--max-spp", type=int, default=1024)
    args = parser.parse_args()
    cache = default_cache_dir()
    print(f"{'scene':20s} {'target':>7s} {'Mitsuba':>24s} {'raster':>28s} {'Mitsuba/raster':>14s}")
    for name in SCENES:
        scene = load_scene(scene_path(name))
        reference = render_reference(
            scene, INTEGRATOR, spp=args.reference_spp, seed=0, cache_dir=cache, progress=False
        )
        truth = reference.radiance
        floor = relative_noise(reference) ** 2
        raster = raster_ladder(scene, truth)
        mitsuba = mitsuba_ladder(scene, truth, args.max_spp)
        best_raster = min(error for _, _, error in raster)
        print(
            f"# {name}: {scene.camera.width}x{scene.camera.height}, reference {reference.spp} spp "
            f"(noise floor relMSE {floor:.1e}); lowest raster relMSE {best_raster:.1e}; Mitsuba "
            + ", ".join(f"{label}: {error:.1e} in {seconds:.2f} s" for label, seconds, error in mitsuba)
        )
        for target in TARGETS:
            m = time_to(mitsuba, target, ordered=True)
            r = time_to(raster, target, ordered=False)
            m_text = f"{m[1]:8.3f} s ({m[0]})" if m else "not reached"
            r_text = f"{r[1]:8.4f} s ({r[0]})" if r else "not reached"
            ratio = f"{m[1] / r[1]:14.0f}" if m and r else f"{'-':>14s}"
            print(f"{name:20s} {target:7.0e} {m_text:>24s} {r_text:>28s} {ratio}", flush=True)


if __name__ == "__main__":
    main()
