"""Benchmark (a table, nothing asserted): the validation gate per configuration family and scene.

For every built-in scene and every family of ``peers.opengl.families`` that applies to it, renders
the family with ``localillum.render`` and with ``peers.opengl.render_opengl`` from the same
precomputed inputs at the report's size (longer side ``--size`` px, default 128) and prints the
gate's verdict (``peers.opengl.validation.agreement``): the worst interior difference
(|GL - NumPy| / max(1, |NumPy|), per channel), the interior and band pixel counts, pass/fail.

Usage: ``python benchmarks/bench_gl_agreement.py [--size 128] [--tessellation 16]
[--shadow-map-resolution 1024] [--scenes a b ...] [--families f ...] [--markdown]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from localillum import load_scene, scenes
from peers import opengl
from peers.opengl.families import BASE, FAMILIES, applies, render_pair, scaled
from peers.opengl.validation import agreement


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--tessellation", type=int, default=16)
    parser.add_argument("--area-samples", type=int, default=2)
    parser.add_argument("--shadow-map-resolution", type=int, default=1024)
    parser.add_argument("--scenes", nargs="*", default=None)
    parser.add_argument("--families", nargs="*", default=None)
    parser.add_argument("--markdown", action="store_true", help="print a markdown table (families x scenes)")
    args = parser.parse_args()
    info = opengl.gl_info()
    print(f"GL: {info['renderer']} / {info['version']} ({info['platform']})")
    base = BASE.replace(tessellation=args.tessellation, area_light_samples=args.area_samples)
    families = args.families or list(FAMILIES)
    names = args.scenes or scenes.names()
    table: dict[tuple[str, str], str] = {}
    failed = 0
    start = time.perf_counter()
    for name in names:
        scene = scaled(load_scene(scenes.path(name)), args.size)
        for family in families:
            if not applies(family, scene):
                continue
            overrides = {"shadow_map_resolution": args.shadow_map_resolution}
            ours, gl, _ = render_pair(scene, family, base, overrides)
            result = agreement(gl, ours)
            failed += not result.passed
            table[(family, name)] = f"{result.worst:.0e}{'' if result.passed else ' FAIL'}"
            print(
                f"{'ok  ' if result.passed else 'FAIL'} {name:28s} {family:20s} worst {result.worst:.1e} "
                f"interior {result.interior:6d} band {result.band:5d} edges {result.edges:5d}",
                flush=True,
            )
    print(f"{len(table)} cases, {failed} failed, {time.perf_counter() - start:.0f} s; rule: {result.rule}")
    if args.markdown:
        print("| family | " + " | ".join(names) + " |")
        print("|---|" + "---|" * len(names))
        for family in families:
            print(f"| {family} | " + " | ".join(table.get((family, n), "") for n in names) + " |")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
