"""The index's cross-scene summary chart (issue 12, scope 2), an inline SVG written here (no
plotting library): per scene, on a log relMSE axis, the rasterizer's floor (its best configuration)
against the error budget, and on a log time axis the time the GI reference needs to reach that
floor against the budget pick's time."""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["summary_chart"]

ROW = 18
LEFT = 190
PANEL = 300
GAP = 40


def _log_position(value: float, low: float, high: float) -> float:
    return PANEL * (math.log10(value) - math.log10(low)) / (math.log10(high) - math.log10(low))


def _range(values: Sequence[float | None]) -> tuple[float, float]:
    finite = [v for v in values if v is not None and math.isfinite(v) and v > 0]
    if not finite:
        return 1e-3, 1.0
    low, high = min(finite), max(finite)
    return 10 ** math.floor(math.log10(low)), 10 ** math.ceil(math.log10(high) + 1e-9)


def _axis(x0: float, low: float, high: float, y: float, unit: str) -> str:
    parts = [f'<line x1="{x0}" y1="{y}" x2="{x0 + PANEL}" y2="{y}" stroke="#888"/>']
    decade = math.log10(low)
    while decade <= math.log10(high) + 1e-9:
        x = x0 + _log_position(10**decade, low, high)
        parts.append(
            f'<line x1="{x:.1f}" y1="{y}" x2="{x:.1f}" y2="{y + 4}" stroke="#888"/>'
            f'<text x="{x:.1f}" y="{y + 15}" font-size="10" text-anchor="middle">1e{decade:.0f}</text>'
        )
        decade += 1
    parts.append(
        f'<text x="{x0 + PANEL / 2}" y="{y + 28}" font-size="11" text-anchor="middle">'
        f"{html.escape(unit)}</text>"
    )
    return "".join(parts)


def summary_chart(rows: Sequence[Mapping[str, Any]], reference_seconds: Mapping[str, float | None]) -> str:
    """The SVG of the chart; rows: index rows (scene, rasterizer_floor_relmse, budget,
    pick_seconds); reference_seconds: scene -> time the GI reference needs for the floor."""
    rows = [r for r in rows if r.get("status") == "ok"]
    if not rows:
        return ""
    e_low, e_high = _range([r.get("rasterizer_floor_relmse") for r in rows] + [r.get("budget") for r in rows])
    t_low, t_high = _range([r.get("pick_seconds") for r in rows] + list(reference_seconds.values()))
    height = ROW * len(rows) + 50
    x2 = LEFT + PANEL + GAP
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="summary" width="{x2 + PANEL + 120}" '
        f'height="{height}" role="img" aria-label="cross-scene summary">'
    ]
    for i, r in enumerate(rows):
        y = 10 + ROW * i + ROW / 2
        parts.append(
            f'<text x="{LEFT - 6}" y="{y + 4}" font-size="11" text-anchor="end">'
            f"{html.escape(str(r['scene']))}</text>"
        )
        budget, floor = r.get("budget"), r.get("rasterizer_floor_relmse")
        if budget:
            x = LEFT + _log_position(budget, e_low, e_high)
            parts.append(
                f'<line x1="{x:.1f}" y1="{y - 6}" x2="{x:.1f}" y2="{y + 6}" stroke="#2a9d8f" '
                'stroke-width="2"><title>budget</title></line>'
            )
        if floor and floor > 0:
            x = LEFT + _log_position(floor, e_low, e_high)
            colour = "#1b7f3b" if budget and floor <= budget else "#b00020"
            parts.append(
                f'<circle cx="{x:.1f}" cy="{y}" r="4" fill="{colour}"><title>rasterizer floor '
                f"{floor:.3g}</title></circle>"
            )
        pick, ref = r.get("pick_seconds"), reference_seconds.get(str(r["scene"]))
        for value, colour, what in (
            (pick, "#264653", "budget pick"),
            (ref, "#e76f51", "GI reference at the floor"),
        ):
            if value and value > 0:
                x = x2 + _log_position(value, t_low, t_high)
                parts.append(
                    f'<rect x="{x - 3:.1f}" y="{y - 3}" width="6" height="6" fill="{colour}">'
                    f"<title>{what} {value:.3g} s</title></rect>"
                )
    axis_y = 10 + ROW * len(rows) + 2
    parts.append(_axis(LEFT, e_low, e_high, axis_y, "relMSE: rasterizer floor (dot) vs budget (bar)"))
    parts.append(
        _axis(x2, t_low, t_high, axis_y, "seconds: budget pick (dark) vs GI reference at the floor (orange)")
    )
    parts.append("</svg>")
    return "".join(parts)
