"""Benchmark: per built-in scene, the budget pick and its cost under each raster cost engine.

Reads a finished report (``./run report`` writes ``reports/latest``): every raster point of its
sweeps carries both its NumPy and its GL frame times (and the GL gate), measured in the same run
(``comparison.sweep.cost``). This re-costs the same measurements under ``--engines`` (gl, numpy), picks
again with the report's rule (``comparison.sweep.points.summarise``) and prints, per scene: whether any
raster configuration meets the budget, whether Mitsuba renders the page's model (the GI reference's
mapping has no "not represented" item), and each engine's pick with its cost per frame. The
closing lines count the scenes where the raster meets the budget and Mitsuba renders the same
model, and how many of them have a raster pick under each engine. Nothing is asserted.

    python benchmarks/bench_cost_engines.py [--report reports/latest] [--amortise-frames 1000]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from comparison.site.sweep_notes import different_model_items
from comparison.sweep.cost import recost
from comparison.sweep.points import SweepPoint, summarise


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", type=Path, default=Path("reports/latest"))
    parser.add_argument("--engines", nargs="+", default=["gl", "numpy"])
    parser.add_argument("--amortise-frames", type=int, default=None, help="default: the report's")
    args = parser.parse_args()
    files = sorted(args.report.glob("*/results.json"))
    if not files:
        sys.exit(f"{args.report}: no */results.json (run ./run report first)")
    counts = dict.fromkeys(args.engines, 0)
    eligible = 0
    engines_seen = set()
    print(
        f"{'scene':28s} {'raster ok':>9s} {'same model':>10s} "
        + " ".join(f"{'pick (' + e + ')':>46s}" for e in args.engines)
    )
    for path in files:
        result = json.loads(path.read_text(encoding="utf-8"))
        sweep = result.get("sweep")
        if not sweep:
            continue
        engines_seen.add(((sweep.get("engines") or {}).get("raster") or {}).get("description"))
        frames = args.amortise_frames or (sweep.get("engines") or {}).get("amortise_frames") or 1000
        points = [SweepPoint.from_dict(p) for p in sweep["points"]]
        topic = sweep.get("topic_budget")
        topic_pair = None if topic is None else (topic["measure"], topic["limit"])
        raster_ok = (sweep.get("pick_detail") or {}).get("rasterizer_meets", False)
        same_model = not different_model_items(result)
        eligible += int(raster_ok and same_model)
        cells = []
        for engine in args.engines:
            picked = summarise([recost(p, engine, frames) for p in points], sweep["budget"], topic=topic_pair)
            if picked.pick is None:
                cells.append(f"{'none meets the budget':>46s}")
                continue
            p = picked.points[picked.pick]
            if p.renderer == "rasterizer" and raster_ok and same_model:
                counts[engine] += 1
            cells.append(f"{p.label[:32]:>32s} {p.seconds * 1e3:10.3f} ms")
        name = result.get("scene_name", path.parent.name)
        print(
            f"{name:28s} {'yes' if raster_ok else 'no':>9s} {'yes' if same_model else 'no':>10s} "
            + " ".join(cells)
        )
    print(f"# raster engine(s) of the report: {', '.join(sorted(str(e) for e in engines_seen))}")
    print(
        f"# scenes where a raster configuration meets the budget and Mitsuba renders the same model: {eligible}"
    )
    for engine in args.engines:
        print(f"# {engine}: the budget pick is a raster configuration on {counts[engine]} of them")


if __name__ == "__main__":
    main()
