"""The speed-vs-accuracy tables of a scene page and the paragraph saying what timed them (issue 20).

Reads a scene's ``results.json`` sweep (``comparison.sweep.points.SweepResult.to_dict``, the points'
``costs`` of :mod:`comparison.sweep.cost`) and returns HTML.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from typing import Any

from .markup import fmt, fmt_seconds, html_table
from .sweep_notes import interval_cell

__all__ = ["cost_table", "engine_paragraph", "engine_summary", "gl_gate_counts", "topic_clause"]

#: What each topic budget measure is, for the page (``comparison.sweep.topic_budget``).
TOPIC_WORDS = {
    "highlight_peak": "the highlight's relative peak error (largest over the glossy shapes)",
    "mach_bands": "the Mach-band strength on the scan row, relative to its peak",
}


def topic_clause(topic: Mapping[str, Any] | None) -> str:
    """' and <measure> <= limit' for a scene with a topic budget, '' without."""
    if not topic:
        return ""
    words = TOPIC_WORDS.get(str(topic.get("measure")), html.escape(str(topic.get("measure"))))
    return (
        f" and {words} &le; {fmt(topic.get('limit'))} (whole-image relMSE alone cannot see the "
        "artefact this page teaches)"
    )


JsonMap = Mapping[str, Any]


def _ms(seconds: Any) -> str:
    return fmt(seconds * 1e3, 3) if isinstance(seconds, (int, float)) else "&ndash;"


def _gate_cell(point: JsonMap) -> str:
    costs = point.get("costs") or {}
    gl = costs.get("gl")
    if point.get("renderer") != "rasterizer" or gl is None:
        return "&ndash;"
    if "refused" in gl:
        return f'<span title="{html.escape(str(gl["refused"]))}">refused</span>'
    gate = gl.get("gate") or {}
    worst = gate.get("worst")
    verdict = "pass" if gl.get("passed") else "FAIL"
    return f"{verdict} ({fmt(worst, 2)})" if worst is not None else verdict


def _engine_cell(point: JsonMap) -> str:
    costs = point.get("costs") or {}
    engine = costs.get("engine") or ("mitsuba" if point.get("renderer") == "reference" else "numpy")
    flag = costs.get("flag")
    name = {"gl": "GL", "numpy": "NumPy", "mitsuba": "Mitsuba"}.get(engine, html.escape(str(engine)))
    return f'{name} <span class="flag" title="{html.escape(flag)}">&#9873;</span>' if flag else name


def _hd_cell(point: JsonMap) -> str:
    hd = (point.get("costs") or {}).get("hd")
    if not hd:
        return "&ndash;"
    seconds = hd.get("seconds")
    if seconds is None:
        return html.escape(str(hd.get("kind", "")))
    text = fmt_seconds(seconds)
    return f"~{text} (estimate)" if hd.get("kind") == "estimate" else text


def _numpy_frame(point: JsonMap) -> Any:
    return ((point.get("costs") or {}).get("numpy") or {}).get("frame")


def _gl_static(point: JsonMap) -> Any:
    gl = (point.get("costs") or {}).get("gl") or {}
    return (gl.get("cost") or {}).get("frame_static")


def cost_table(
    points: Sequence[JsonMap],
    indices: Sequence[int],
    budget: float,
    front: set[int],
    pick: int | None,
    metric_names: Sequence[str],
    detail: bool = False,
    in_budget: set[int] | None = None,
    topic: Mapping[str, Any] | None = None,
) -> str:
    """The sweep's points ``indices`` as a table: the cost the pick reads (per frame, static
    lights, one-off work amortised), its engine, the moving-light frame, the ~1080p column, the
    errors (with the topic measure of a topic budget); ``detail`` adds the NumPy and GL frames,
    the gate and the precomputation. in_budget: the points that meet the budget (None: relMSE <=
    budget)."""
    headers = ["configuration", "renderer", "engine", "cost ms", "repeats range ms", "moving lights ms"]
    headers += ["~1080p"]
    if detail:
        headers += ["NumPy frame ms", "GL frame ms", "GL gate (worst)", "precompute"]
    headers += ["relMSE"]
    if topic:
        headers += [html.escape(str(topic.get("measure")).replace("_", " "))]
    headers += [*metric_names, "in budget", "Pareto"]
    rows, classes = [], []
    for i in indices:
        p = points[i]
        costs = p.get("costs") or {}
        row = [
            html.escape(p["label"]),
            p["renderer"],
            _engine_cell(p),
            _ms(p["seconds"]),
            interval_cell(p),
            _ms(costs.get("dynamic")),
            _hd_cell(p),
        ]
        if detail:
            row += [
                _ms(_numpy_frame(p)),
                _ms(_gl_static(p)),
                _gate_cell(p),
                fmt_seconds(p.get("precompute_seconds")),
            ]
        meets = (i in in_budget) if in_budget is not None else p["relmse"] <= budget
        row += [fmt(p["relmse"])]
        if topic:
            row += [fmt(p.get("topic_error"))]
        row += [
            *[fmt((p.get("metrics") or {}).get(m)) for m in metric_names],
            "yes" if meets else "",
            "yes" if i in front else "",
        ]
        rows.append(row)
        classes.append("pick" if i == pick else ("front" if i in front else ""))
    return html_table(headers, rows, classes, left=3)


def gl_gate_counts(points: Sequence[JsonMap]) -> dict[str, int]:
    """How many raster points were timed on GL, failed its gate, or were refused by it."""
    counts = {"gl": 0, "failed": 0, "refused": 0, "numpy": 0}
    for p in points:
        if p.get("renderer") != "rasterizer":
            continue
        costs = p.get("costs") or {}
        gl = costs.get("gl")
        if costs.get("engine") == "gl":
            counts["gl"] += 1
        elif gl is not None and "refused" in gl:
            counts["refused"] += 1
        elif gl is not None and gl.get("passed") is False:
            counts["failed"] += 1
        else:
            counts["numpy"] += 1
    return counts


def engine_summary(sweep: JsonMap) -> str:
    """One line for the index: which engine timed the raster side."""
    raster = (sweep.get("engines") or {}).get("raster") or {}
    return str(raster.get("description") or "the NumPy rasterizer")


def engine_paragraph(sweep: JsonMap) -> str:
    """What timed the points, in words: the raster engine (GL_RENDERER, GL_VERSION), what a
    frame includes, the gate, the amortisation, Mitsuba's variant and threads."""
    engines = sweep.get("engines") or {}
    raster = engines.get("raster") or {}
    mitsuba = engines.get("mitsuba") or {}
    frames = engines.get("amortise_frames")
    counts = gl_gate_counts(sweep.get("points") or [])
    parts = [f"<b>Cost engine:</b> raster configurations are costed on {html.escape(engine_summary(sweep))}"]
    if raster.get("name") == "gl":
        parts[0] = (
            "<b>Cost engine:</b> raster configurations are costed on OpenGL (GL_RENDERER "
            f"&ldquo;{html.escape(str(raster.get('renderer')))}&rdquo;, GL_VERSION "
            f"&ldquo;{html.escape(str(raster.get('version')))}&rdquo;)"
        )
        parts.append(
            ": a frame is every GL pass of it "
            "with <code>glFinish</code> before the clock stops, warm (geometry uploaded and shaders "
            "compiled before; read-back outside), median of the timed repeats. A configuration's GL "
            "time is used only where its GL image agrees with the NumPy image of the same "
            f"configuration (the gate): {counts['gl']} of the raster points here; "
            f"{counts['failed']} failed the gate and {counts['refused']} cannot be expressed "
            "exactly on GL (scan-line interpolation): those keep their NumPy time, flagged &#9873;."
        )
    elif raster.get("note"):
        parts.append(f". {html.escape(str(raster['note']))}")
    else:
        parts.append(
            ". NumPy times measure this project's Python rasterizer (the accuracy oracle), not a "
            "real-time engine: at this image size they are mostly interpreter overhead."
        )
    if frames:
        parts.append(
            f" <b>Cost</b> is per frame with static lights: shadow maps, vertex visibility and "
            f"radiosity are done once and amortised over {int(frames)} frames "
            f"(cost = frame without light passes + (light passes + precomputation) / {int(frames)}); "
            "&ldquo;moving lights&rdquo; redoes the light passes every frame."
        )
    variant = mitsuba.get("variant")
    if variant:
        threads = mitsuba.get("threads")
        parts.append(
            f" Mitsuba rungs are warm frames (the scene loaded once; one frame = one "
            f"<code>mi.render</code> of that many spp) on the variant {html.escape(str(variant))}"
            + (f" with {int(threads)} threads" if threads else "")
            + "."
        )
    parts.append(
        " The ~1080p column renders the points shown at about 1920 &times; 1080 pixels (aspect kept): "
        "GL measured; Mitsuba estimated from its ladder's measured frames, a fixed cost per frame plus "
        "a cost per sample and pixel (a least-squares line of time against spp), the samples scaled "
        "to the larger image."
    )
    return f'<p class="note">{"".join(parts)}</p>'
