"""Render time per sample-per-pixel of the Mitsuba references, per variant.

Each Mitsuba variant runs in its own child process (a variant's JIT state
cannot be reset in-process, and a broken LLVM would abort the caller). The
scene is small and analytic: a modified-Phong sphere on a diffuse plane, a
point light and a constant environment, at --res x --res pixels, rendered
with the ``unshadowed`` integrator, ``path`` with max_depth 2 (direct) and
``path`` with max_depth -1 (GI). For each (variant, integrator, spp) the
first render (JIT compilation included) is reported separately, then the
median of --repeats renders with fresh seeds.

    python benchmarks/bench_reference.py [--variants scalar_rgb llvm_ad_rgb]
                                         [--res 64] [--spp 4 16 64] [--repeats 3]

Prints figures only; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
INTEGRATORS = {
    "unshadowed": {"type": "unshadowed"},
    "direct": {"type": "path", "max_depth": 2},
    "gi": {"type": "path", "max_depth": -1},
}


def scene_dict(mi, integrator: dict, res: int) -> dict:
    T = mi.ScalarTransform4f
    return {
        "type": "scene",
        "integrator": integrator,
        "sensor": {
            "type": "perspective",
            "fov": 40.0,
            "to_world": T().look_at(origin=[0.0, -4.0, 2.0], target=[0.0, 0.0, 0.5], up=[0.0, 0.0, 1.0]),
            "film": {
                "type": "hdrfilm",
                "width": res,
                "height": res,
                "pixel_format": "rgb",
                "rfilter": {"type": "box"},
            },
            "sampler": {"type": "independent"},
        },
        "sphere": {
            "type": "sphere",
            "center": [0.0, 0.0, 1.0],
            "radius": 1.0,
            "bsdf": {"type": "localillum_phong", "k_d": [0.5, 0.2, 0.1], "k_s": 0.3, "exponent": 40.0},
        },
        "floor": {
            "type": "rectangle",
            "to_world": T().scale([4.0, 4.0, 1.0]),
            "bsdf": {
                "type": "twosided",
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.6}},
            },
        },
        "light": {"type": "point", "position": [2.0, -2.0, 4.0], "intensity": {"type": "rgb", "value": 30.0}},
        "ambient": {"type": "constant", "radiance": {"type": "rgb", "value": 0.2}},
    }


def child(variant: str, res: int, spp_list: list[int], repeats: int) -> None:
    sys.path.insert(0, str(REPO_ROOT))
    t0 = time.perf_counter()
    from reference import register_plugins
    from reference.variant import import_mitsuba

    mi = import_mitsuba(variant)
    register_plugins(mi)
    import_s = time.perf_counter() - t0
    print(json.dumps({"kind": "import", "variant": variant, "seconds": import_s}), flush=True)
    for name, integrator in INTEGRATORS.items():
        scene = mi.load_dict(scene_dict(mi, integrator, res))
        for spp in spp_list:
            start = time.perf_counter()
            image = mi.render(scene, spp=spp, seed=0)
            _ = float(image.numpy().sum()) if hasattr(image, "numpy") else None
            first = time.perf_counter() - start
            times = []
            for seed in range(1, repeats + 1):
                start = time.perf_counter()
                image = mi.render(scene, spp=spp, seed=seed)
                _ = image.numpy() if hasattr(image, "numpy") else None  # force evaluation
                times.append(time.perf_counter() - start)
            print(
                json.dumps(
                    {
                        "kind": "render",
                        "variant": variant,
                        "integrator": name,
                        "spp": spp,
                        "first": first,
                        "median": statistics.median(times),
                    }
                ),
                flush=True,
            )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--variants",
        nargs="+",
        default=None,
        help="default: scalar_rgb plus the variant reference.variant selects",
    )
    parser.add_argument("--res", type=int, default=64)
    parser.add_argument("--spp", type=int, nargs="+", default=[4, 16, 64])
    parser.add_argument(
        "--scalar-spp",
        type=int,
        nargs="+",
        default=[4, 16],
        help="spp for scalar variants (Python plugins are slow there)",
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.child:
        spp = args.scalar_spp if args.child.startswith("scalar") else args.spp
        child(args.child, args.res, spp, args.repeats)
        return 0

    variants = args.variants
    if variants is None:
        sys.path.insert(0, str(REPO_ROOT))
        from reference.variant import select_variant

        variants = ["scalar_rgb"]
        best = select_variant()
        if best != "scalar_rgb":
            variants.append(best)

    print(
        f"reference render timings, {args.res}x{args.res} px, median of {args.repeats} "
        f"(first render incl. JIT compilation separately); {os.cpu_count()} CPU(s)"
    )
    print(f"{'variant':<13} {'integrator':<11} {'spp':>5} {'first s':>9} {'median s':>9} {'ms/spp':>8}")
    for variant in variants:
        cmd = [
            sys.executable,
            __file__,
            "--child",
            variant,
            "--res",
            str(args.res),
            "--repeats",
            str(args.repeats),
            "--spp",
            *map(str, args.spp),
            "--scalar-spp",
            *map(str, args.scalar_spp),
        ]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for line in proc.stdout:
            # Mitsuba's warnings may share a line with our JSON (no newline).
            start = line.find('{"kind"')
            if start < 0:
                continue
            row = json.loads(line[start:])
            if row["kind"] == "import":
                print(f"{variant:<13} {'(import)':<11} {'':>5} {row['seconds']:9.2f}")
                continue
            print(
                f"{variant:<13} {row['integrator']:<11} {row['spp']:5d} {row['first']:9.3f} "
                f"{row['median']:9.3f} {1000.0 * row['median'] / row['spp']:8.2f}",
                flush=True,
            )
        proc.wait()
        if proc.returncode != 0:
            tail = " | ".join(proc.stderr.read().strip().splitlines()[-3:])
            print(f"{variant:<13} failed (exit {proc.returncode}): {tail}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
