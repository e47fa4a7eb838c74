"""What the speed/accuracy section of a scene page must say beside its numbers (issue 12, items 2, 4):
whether the budget pick is comparable, whether the rasterizer can meet the budget at all, how
noisy the timings are, and when refining the judged model does not make it better.

Each function reads a scene's results as stored in its ``results.json`` and returns HTML.
"""

from __future__ import annotations

import html
import itertools
from collections.abc import Mapping, Sequence
from typing import Any

from .markup import fmt, fmt_seconds

__all__ = [
    "budget_notes",
    "different_model_items",
    "interval_cell",
    "non_monotone_levels",
    "refinement_notes",
    "timing_notes",
]

JsonMap = Mapping[str, Any]


def different_model_items(result: JsonMap) -> list[str]:
    """Items of the GI reference's translation record that Mitsuba does not represent: where there
    are any, the reference renders a different model than the page's (e.g. 1/d^2 for a clamped
    attenuation)."""
    gi = (result.get("images") or {}).get("gi") or {}
    return sorted({str(item) for item, status, _ in gi.get("mapping", []) if status == "not represented"})


def interval_cell(point: JsonMap) -> str:
    """The range of a point's timed repeats in ms ("1 repeat" when there is none)."""
    samples = (point.get("timing") or {}).get("samples") or []
    if len(samples) < 2:
        return "1 repeat" if samples else "&ndash;"
    return f"{fmt(min(samples) * 1e3, 3)}&ndash;{fmt(max(samples) * 1e3, 3)}"


def budget_notes(result: JsonMap) -> str:
    """The budget pick's caveats: tie within timing noise, no rasterizer within budget, another model."""
    sweep = result["sweep"]
    points = sweep["points"]
    detail = sweep.get("pick_detail") or {}
    parts = []
    if detail.get("reason") and sweep.get("pick") is not None:
        parts.append(html.escape(detail["reason"]))
    best = detail.get("rasterizer_best")
    if detail and not detail.get("rasterizer_meets") and best is not None:
        parts.append(
            f"<b>No rasterizer configuration meets the budget</b>: its best, "
            f"{html.escape(points[best]['label'])}, reaches relMSE {fmt(points[best]['relmse'])} "
            f"against the budget {fmt(sweep['budget'])}."
        )
    missing = different_model_items(result)
    if missing:
        parts.append(
            "<b>Not comparable:</b> Mitsuba renders a different model here (not represented: "
            + html.escape(", ".join(missing))
            + "), and its errors are measured against its own "
            "converged image; a reference rung &ldquo;within budget&rdquo; reproduces the physical "
            "model, not this page's empirical one."
        )
    return "".join(f'<p class="note caveat">{p}</p>' for p in parts)


def timing_notes(result: JsonMap) -> str:
    """Points timed once, and reference rungs whose time falls while spp rises."""
    points = result["sweep"]["points"]
    single = [p["label"] for p in points if len((p.get("timing") or {}).get("samples") or []) == 1]
    parts = []
    if single:
        parts.append(
            f"{len(single)} configuration(s) were timed once (slower than the per-point timing "
            "budget allows repeats): their time has no noise estimate ("
            + html.escape(", ".join(single[:6]))
            + ("&hellip;" if len(single) > 6 else "")
            + ")."
        )
    for integrator in ("direct", "gi"):
        rungs = sorted(
            (p for p in points if p.get("params", {}).get("integrator") == integrator),
            key=lambda p: p["params"].get("spp", 0),
        )
        for low, high in itertools.pairwise(rungs):
            if high["seconds"] < low["seconds"]:
                parts.append(
                    f"Timing not monotone in spp: {html.escape(high['label'])} "
                    f"({fmt_seconds(high['seconds'])}) is faster than {html.escape(low['label'])} "
                    f"({fmt_seconds(low['seconds'])}): at these sizes Mitsuba's fixed cost "
                    "per frame (launching its kernels; the scene is loaded before) and the machine's "
                    "load dominate; "
                    "compare the ranges of the repeats, not the medians."
                )
    return "".join(f'<p class="note caveat">{p}</p>' for p in parts)


def non_monotone_levels(
    levels: Sequence[float], errors: Sequence[float], tolerance: float = 0.05
) -> list[tuple[float, float, float, float]]:
    """(coarser level, its error, finer level, its error) wherever refining raises the error by more
    than ``tolerance`` (relative)."""
    pairs = sorted(zip(levels, errors, strict=False))
    return [(a, ea, b, eb) for (a, ea), (b, eb) in itertools.pairwise(pairs) if eb > ea * (1 + tolerance)]


def refinement_notes(result: JsonMap) -> str:
    """Explain on the page when refining the judged shading mode makes the error worse."""
    chosen = (result.get("settings") or {}).get("chosen") or {}
    shading = chosen.get("shading")
    groups: dict[str, list[JsonMap]] = {}
    for p in result["sweep"]["points"]:
        if p["renderer"] == "rasterizer" and p["params"].get("shading") == shading:
            rest = {k: v for k, v in p["params"].items() if k != "tessellation"}
            groups.setdefault(repr(sorted(rest.items())), []).append(p)
    bad: list[tuple[float, float, float, float]] = []
    for group in groups.values():
        bad = bad or non_monotone_levels(
            [p["params"]["tessellation"] for p in group], [p["relmse"] for p in group]
        )
    if not bad:
        return ""
    steps = "; ".join(f"t{a:g} {fmt(ea)} &rarr; t{b:g} {fmt(eb)}" for a, ea, b, eb in bad)
    return (
        f'<p class="note caveat"><b>Refining does not always help here</b> ({html.escape(str(shading))} '
        f"shading: {steps}). With vertex-sampled lighting the error depends on where the vertices land, "
        "not only on how many there are: a vertex that happens to sit under a highlight or close to a "
        "point light samples its peak and the interpolation spreads that peak over the neighbouring "
        "triangles, so a finer mesh can be worse until the triangles are small against the feature. "
        "Read the refinement curve, not one level.</p>"
    )
