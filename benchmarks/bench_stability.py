"""Run the stability sweeps of comparison.stability and print their headline numbers and timings.

    python benchmarks/bench_stability.py [--empirical-only | --reference-only] [--target 0.02]
                                         [--max-spp 65536] [--json out.json]

Empirical sweeps (rasterizer) and, for each reference case of ``noise_scenes``, the noise ladder
and the trustworthy spp at ``--target`` (ladder 4 * 4^k up to ``--max-spp``; the GI case stops at
``--max-spp-gi``). Prints figures only; asserts nothing. ``--json`` writes every result
(``to_dict``) atomically.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from comparison import stability as st


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--empirical-only", action="store_true")
    parser.add_argument("--reference-only", action="store_true")
    parser.add_argument("--target", type=float, default=0.02)
    parser.add_argument("--max-spp", type=int, default=65536)
    parser.add_argument("--max-spp-gi", type=int, default=16384)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    config = st.StabilityConfig(target=args.target)
    results: dict = {}
    if not args.reference_only:
        for name, sweep_fn in st.EMPIRICAL_SWEEPS.items():
            start = time.perf_counter()
            sweep = sweep_fn(config)
            seconds = time.perf_counter() - start
            print(f"{sweep.summary()}\n  (sweep wall time {seconds:.2f} s)\n")
            results[name] = sweep.to_dict() | {"wall_seconds": seconds}
    if not args.empirical_only:
        for name, (scene, integrator) in st.noise_scenes(config).items():
            start = time.perf_counter()
            ladder = st.noise_ladder(scene, integrator, config, name=name)
            ladder_seconds = time.perf_counter() - start
            print(f"{ladder.summary()}\n  (ladder wall time {ladder_seconds:.2f} s)")
            top = args.max_spp_gi if integrator == "gi" else args.max_spp
            start = time.perf_counter()
            trust = st.trustworthy_spp(scene, integrator, config=replace(config, max_spp=top), name=name)
            trust_seconds = time.perf_counter() - start
            rungs = ", ".join(
                f"{r.spp}: RSE q{config.quantile:g} {r.quantile_rse:.4f} fireflies {r.firefly_fraction:.4f}"
                for r in trust.rungs
            )
            print(
                f"  trustworthy spp at target {config.target:g}: "
                f"{trust.spp if trust.reached else f'not reached by {top}'} ({trust_seconds:.1f} s)\n"
                f"  rungs: {rungs}\n"
            )
            results[f"noise_{name}"] = {
                "ladder": ladder.to_dict(),
                "trust": trust.to_dict(),
                "ladder_seconds": ladder_seconds,
                "trust_seconds": trust_seconds,
            }
    if args.json:
        from comparison.results.files import write_json

        write_json(args.json, results)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
