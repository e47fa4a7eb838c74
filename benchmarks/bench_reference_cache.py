"""Benchmark: Mitsuba reference render time per spp (scalar vs LLVM) and the cache-hit time.

    python benchmarks/bench_reference_cache.py [--size 64] [--scene scenes/physical_highlights.toml]

Each variant runs in its own subprocess (a process holds one Dr.Jit backend state; the LLVM one
must never share a process with a bad libLLVM). Per variant and integrator: one warm-up render
(JIT tracing/compilation, translation; excluded), then ``render_reference`` at two spp counts,
median of ``--repeats``; the time per spp is the slope between them (the fixed cost of translating
and loading the scene is the intercept). The cache benchmark renders once into a temporary cache,
then times a hit in a fresh process (which includes importing Mitsuba and probing the variant in a
subprocess) and a hit in a process that has already made one (reading and checking the EXR only).
Prints tables; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_RENDER_CHILD = r"""
import json, statistics, sys, time, warnings
warnings.simplefilter("ignore")
sys.path.insert(0, sys.argv[1])
from localillum.scenefile import load_scene
from reference.render import render_reference
scene_path, variant, size, low, high, repeats = sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6]), int(sys.argv[7])
scene = load_scene(scene_path).with_camera(width=size, height=size)
rows = []
for integrator in ("unshadowed", "direct", "gi"):
    render_reference(scene, integrator, spp=low, seed=99, variant=variant, progress=False)  # warm-up
    times = {}
    for spp in (low, high):
        samples = []
        for r in range(repeats):
            start = time.perf_counter()
            ref = render_reference(scene, integrator, spp=spp, seed=r, variant=variant, progress=False)
            samples.append(time.perf_counter() - start)
        times[spp] = statistics.median(samples)
    slope = (times[high] - times[low]) / (high - low)
    rows.append({"integrator": integrator, "t_low": times[low], "t_high": times[high],
                 "per_spp": slope, "fixed": times[low] - slope * low, "variant": ref.variant})
print("BENCH-JSON " + json.dumps(rows))
"""

_CACHE_CHILD = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
start = time.perf_counter()
sys.path.insert(0, sys.argv[1])
from localillum.scenefile import load_scene
from reference.render import render_reference
scene = load_scene(sys.argv[2]).with_camera(width=int(sys.argv[4]), height=int(sys.argv[4]))
loaded = time.perf_counter()
first = render_reference(scene, "gi", spp=int(sys.argv[5]), seed=0, cache_dir=sys.argv[3], progress=False)
hit1 = time.perf_counter()
second = render_reference(scene, "gi", spp=int(sys.argv[5]), seed=0, cache_dir=sys.argv[3], progress=False)
hit2 = time.perf_counter()
print("BENCH-JSON " + json.dumps({"import_and_load": loaded - start, "first_call": hit1 - loaded, "warm_call": hit2 - hit1,
                  "first_hit": first.cache_hit, "second_hit": second.cache_hit, "seconds": first.seconds,
                  "variant": first.variant}))
"""


def run_child(code: str, *args: str, timeout: float = 1800) -> object:
    env = dict(os.environ)
    proc = subprocess.run(
        [sys.executable, "-c", code, str(ROOT), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark child failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    # Mitsuba's own log lines (e.g. its scalar-mode warning) may share stdout.
    lines = [line for line in proc.stdout.splitlines() if "BENCH-JSON " in line]
    if not lines:
        raise RuntimeError(f"benchmark child printed no result:\n{proc.stdout[-2000:]}")
    return json.loads(lines[-1].split("BENCH-JSON ", 1)[1])


def bench_scene(scene: str, args) -> None:
    print(
        f"scene {Path(scene).name} at {args.size}x{args.size}; median of {args.repeats}; "
        f"{os.cpu_count()} CPUs"
    )
    print(
        f"{'variant':<13} {'integrator':<11} {'spp':>8} {'t_low s':>8} {'t_high s':>8} "
        f"{'ms/spp':>9} {'ns/spp/px':>10} {'fixed s':>8}"
    )
    results = {}
    for variant in args.variants:
        low, high = args.scalar_spp if variant.startswith("scalar") else args.jit_spp
        try:
            rows = run_child(
                _RENDER_CHILD, scene, variant, str(args.size), str(low), str(high), str(args.repeats)
            )
        except RuntimeError as error:
            print(f"{variant:<13} failed: {error}")
            continue
        for row in rows:
            results[(variant, row["integrator"])] = row
            print(
                f"{row['variant']:<13} {row['integrator']:<11} {f'{low}/{high}':>8} "
                f"{row['t_low']:8.3f} {row['t_high']:8.3f} {row['per_spp'] * 1e3:9.2f} "
                f"{row['per_spp'] / args.size**2 * 1e9:10.1f} {row['fixed']:8.3f}"
            )
    pairs = [
        (i, results.get(("scalar_rgb", i)), results.get(("llvm_ad_rgb", i)))
        for i in ("unshadowed", "direct", "gi")
    ]
    for integrator, scalar, llvm in pairs:
        if scalar and llvm and llvm["per_spp"] > 0:
            print(
                f"  {integrator}: LLVM is {scalar['per_spp'] / llvm['per_spp']:.1f}x faster per spp than scalar"
            )

    print()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenes",
        nargs="*",
        default=[
            str(ROOT / "scenes" / "lambert_sphere.toml"),
            str(ROOT / "scenes" / "physical_highlights.toml"),
        ],
        help="scene files (default: a diffuse scene with Mitsuba's own BSDF and one "
        "with the Python Phong BSDF plugin)",
    )
    parser.add_argument("--size", type=int, default=128, help="image width = height in pixels")
    parser.add_argument(
        "--scalar-spp",
        type=int,
        nargs=2,
        default=[4, 16],
        metavar=("LOW", "HIGH"),
        help="the two spp counts of the slope for scalar variants",
    )
    parser.add_argument(
        "--jit-spp",
        type=int,
        nargs=2,
        default=[64, 512],
        metavar=("LOW", "HIGH"),
        help="the two spp counts of the slope for LLVM/CUDA variants",
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--variants", nargs="*", default=["scalar_rgb", "llvm_ad_rgb"])
    args = parser.parse_args()

    for scene in args.scenes:
        bench_scene(scene, args)
    scene = args.scenes[0]
    with tempfile.TemporaryDirectory() as cache:
        spp = 256
        run_child(_CACHE_CHILD, scene, cache, str(args.size), str(spp))  # fills the cache
        hits = [run_child(_CACHE_CHILD, scene, cache, str(args.size), str(spp)) for _ in range(args.repeats)]
    print(
        f"cache ({Path(scene).name}, gi, {spp} spp, {args.size}x{args.size}, {hits[0]['variant']}; the render it "
        f"replaces took {hits[0]['seconds']:.2f} s):"
    )
    print(
        f"  hit in a fresh process (Mitsuba import + variant probe + EXR read): "
        f"{statistics.median(h['first_call'] for h in hits) * 1e3:8.1f} ms "
        f"(plus {statistics.median(h['import_and_load'] for h in hits) * 1e3:.0f} ms importing localillum "
        f"and loading the scene)"
    )
    print(
        f"  hit in a warm process (key + EXR read and checks):                 "
        f"{statistics.median(h['warm_call'] for h in hits) * 1e3:8.1f} ms"
    )
    assert all(h["first_hit"] and h["second_hit"] for h in hits), "expected cache hits"
    return 0


if __name__ == "__main__":
    sys.exit(main())
