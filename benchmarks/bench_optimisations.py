"""The lecture's lighting optimisations 1-8, each against the same configuration without it, in the
same run (issue 10, scope 3).

Usage: python benchmarks/bench_optimisations.py [--sizes 512x512 1920x1080] [--tessellation 64]
       [--max-seconds 20] [--frames 30] [--gi WxH] [--out DIR]
Scene: ``heavy`` (30 glossy spheres on a floor, one directional and one point light; 119552
triangles at tessellation 64). For every optimisation it prints the median seconds per frame
without / with it over interleaved timed pairs, the speed-up with its interval (pairs are added
until it excludes 1 or ``--max-seconds``: comparison.course.speedup), the seconds of the stage it
acts on (the profile: that stage must shrink), and the error of the optimised image against the unoptimised one (relMSE, max
|difference|, mean CIEDE2000, FLIP); optimisation 8 is the time per frame over a camera path of
``frames`` positions, the precomputation included. ``--gi WxH`` adds both images' relMSE against
Mitsuba's GI reference at that (small) size, from the reference cache. ``--out`` writes the
"Lighting optimisations" report page there. Timings depend on the load of the machine: compare
ratios, not seconds, and say when the machine was shared.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from comparison.course.optimisations import JND_DELTA_E2000, OptimisationStudy, measure_optimisations
from comparison.site.optimisations_page import write_optimisations_page
from localillum import RenderSettings, scenes
from localillum.scenefile import load_scene


def report(study: OptimisationStudy) -> None:
    print(
        f"\n{study.scene} {study.width}x{study.height}, {study.triangles} triangles "
        f"(optimisation 8 over {study.frames} frames)"
    )
    print(
        f"{'#':>2} {'optimisation':<22} {'stage':>12} {'stage x':>8} {'interval':>15} {'frame x':>8} "
        f"{'interval':>15} {'pairs':>5} {'relMSE':>9} {'max|d|':>8} {'dE00':>6}  verdict"
    )
    for r in study.rows:
        s = r.speed
        stage_interval = f"[{s.low:.3f}, {s.high:.3f}]"
        frame_interval = f"[{s.frame_low:.3f}, {s.frame_high:.3f}]"
        print(
            f"{r.number:>2} {r.key:<22} {s.stage!s:>12} {s.speedup:8.3f} {stage_interval:>15} "
            f"{s.frame_speedup:8.3f} {frame_interval:>15} {s.pairs:5d} {r.relmse:9.2e} {r.max_abs:8.1e} "
            f"{r.delta_e2000:6.3f}  {r.verdict}"
        )
    print(f"JND: mean CIEDE2000 {JND_DELTA_E2000:g} (Sharma, Wu & Dalal 2005)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["512x512", "1920x1080"])
    parser.add_argument("--tessellation", type=int, default=64)
    parser.add_argument(
        "--max-seconds", type=float, default=20.0, help="cap of each optimisation's timed pairs"
    )
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--gi", default=None, help="WxH of the GI comparison (e.g. 160x90)")
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    scene = load_scene(scenes.path("heavy"))
    settings = RenderSettings(tessellation=args.tessellation)
    studies = []
    for size in args.sizes:
        w, h = (int(x) for x in size.split("x"))
        start = time.perf_counter()
        study = measure_optimisations(
            scene.with_camera(width=w, height=h), settings, max_seconds=args.max_seconds, frames=args.frames
        )
        report(study)
        print(f"({time.perf_counter() - start:.0f} s for this size)")
        studies.append(study)
    if args.gi:
        from reference.render import render_reference  # lazy: Mitsuba is optional

        w, h = (int(x) for x in args.gi.split("x"))
        small = scene.with_camera(width=w, height=h)
        gi = np.asarray(render_reference(small, "gi", args.spp, 0, progress=False).radiance)
        study = measure_optimisations(
            small, settings, max_seconds=args.max_seconds, frames=args.frames, gi=gi
        )
        report(study)
        studies.append(study)
    if args.out:
        print("page:", write_optimisations_page(studies, args.out))


if __name__ == "__main__":
    main()
