"""The index of the report: one row per scene, the Stability summary, index.json / index.csv /
stability.csv and the stylesheet."""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..gap.chain import SHADOW_STEP_KEYS
from ..measures.baseline import BaselineComparison
from ..results.files import write_csv, write_json, write_text
from ..results.index import IndexRow, ReportIndex, StabilityIndex
from ..results.layout import STABILITY_DIR
from ..results.scene import SceneResult
from ..results.stability import StabilityResult
from ..study.config import ReportConfig
from . import markup
from .course_pages import TOPICS_DIR
from .guide_page import GUIDE_PAGE, write_guide
from .index_extras import (
    ambient_cell,
    baseline_cell,
    baseline_summary,
    mark_changed,
    summary_section,
    topics_section,
)
from .markup import (
    fmt,
    fmt_seconds,
    html_table,
    json_block,
    page,
    pct,
    stylesheet,
)
from .stability_page import STABILITY_COLUMNS, stability_rows, stability_summary
from .viewer_block import viewer_script

__all__ = ["INDEX_COLUMNS", "build_index", "index_row", "write_index"]

INDEX_COLUMNS = [
    "scene",
    "status",
    "skipped",
    "width",
    "height",
    "total_relmse",
    "fraction_interpolation",
    "fraction_brdf",
    "fraction_mapping",
    "fraction_shadows",
    "fraction_shadows_raster",
    "fraction_shadows_residual",
    "fraction_indirect",
    "best_ambient",
    "ambient_recovered",
    "budget",
    "pick",
    "pick_renderer",
    "pick_seconds",
    "crossover_relmse",
    "crossover_kind",
    "reference_converged",
    "rasterizer_floor_relmse",
    "seconds",
    "error",
]


def index_row(result: SceneResult) -> IndexRow:
    """The index.json / index.csv row of one scene."""
    findings = result.findings
    headline = None if findings is None else findings.headline
    fractions = {} if headline is None else dict(headline.fractions)
    size = (None, None) if findings is None else findings.size
    row: dict[str, Any] = {
        "scene": result.scene,
        "status": result.status,
        "skipped": result.skipped,
        "width": size[0],
        "height": size[1],
    }
    for key in (
        "total_relmse",
        "best_ambient",
        "ambient_recovered",
        "budget",
        "pick",
        "pick_renderer",
        "pick_seconds",
        "crossover_relmse",
        "rasterizer_floor_relmse",
    ):
        row[key] = None if headline is None else getattr(headline, key)
    crossing = {} if findings is None else dict(findings.sweep.get("crossover") or {})
    row["crossover_kind"] = crossing.get("kind")
    noise = None if findings is None else findings.reference_noise
    row["reference_converged"] = None if not noise else bool(noise.get("converged"))
    row.update(
        seconds=result.seconds,
        error=result.error,
        page=f"{result.scene}/index.html",
        results=f"{result.scene}/results.json",
    )
    for key in ("interpolation", "brdf", "mapping", "shadows", "indirect", *SHADOW_STEP_KEYS):
        row[f"fraction_{key}"] = fractions.get(key)
    if row["fraction_shadows"] is None and all(fractions.get(k) is not None for k in SHADOW_STEP_KEYS):
        # The split chain: "shadows" is the sum of its two steps (comparison.gap.chain).
        row["fraction_shadows"] = sum(fractions[k] for k in SHADOW_STEP_KEYS)
    return IndexRow(row)


def crossover_cell(row: IndexRow) -> str:
    """The index's crossover cell: the level where the speed curves cross, or why there is none."""
    kind = row.values.get("crossover_kind")
    floor = row.values.get("rasterizer_floor_relmse")
    if kind == "floor":
        return (
            f"none: the rasterizer is faster at every level it reaches (floor {fmt(floor)}); "
            "below it only Mitsuba gets there"
        )
    if kind == "never":
        return "none: the rasterizer is faster at every measured level"
    if kind == "always":
        return f"{fmt(row.values.get('crossover_relmse'))} (Mitsuba never slower)"
    return fmt(row.values.get("crossover_relmse"))


def _stability_index(stability: StabilityResult | None) -> StabilityIndex | None:
    """The index.json entry of the Stability page: status and one row per sweep with its checks."""
    if stability is None:
        return None
    sweeps = []
    for entry, row in zip(stability.sweeps, stability_rows(stability), strict=True):
        body = entry.body
        sweeps.append(
            {
                **row,
                "checks": body.get("checks", []),
                "passed": body.get("passed"),
                "headline": body.get("headline", {}),
            }
        )
    return StabilityIndex(
        status=stability.status,
        skipped=stability.skipped,
        error=stability.error,
        seconds=stability.seconds,
        inputs_hash=stability.inputs_hash,
        page=f"{STABILITY_DIR}/index.html",
        results=f"{STABILITY_DIR}/results.json",
        csv="stability.csv",
        sweeps=tuple(sweeps),
    )


def build_index(
    results: Sequence[SceneResult],
    config: ReportConfig,
    env: Mapping[str, Any],
    seconds: float,
    stability: StabilityResult | None = None,
) -> ReportIndex:
    """The typed index.json of a report run."""
    return ReportIndex(
        scenes=tuple(index_row(r) for r in results),
        stability=_stability_index(stability),
        config=config.to_dict(),
        versions=dict(env),
        seconds=seconds,
    )


def _stability_index_section(entry: StabilityIndex | None, stability: StabilityResult | None) -> str:
    if entry is None:
        return ""
    status = (
        '<span class="ok">ok</span>'
        if entry.status == "ok"
        else f'<span class="failed">FAILED</span> ({html.escape(str(entry.error))})'
    )
    reused = " (unchanged, reused)" if entry.skipped else ""
    return (
        f"<h2>{markup.link(entry.page, 'Stability where methods fail')}</h2>"
        f"<p>{status}{reused}; computing took {fmt_seconds(entry.seconds)}. "
        f"Machine-readable: {markup.link(entry.results, 'results.json')}, "
        f"{markup.link(entry.csv, 'stability.csv')}.</p>"
        + stability_summary(stability_rows(stability), entry.page)
    )


def write_index(
    out: Path,
    results: Sequence[SceneResult],
    config: ReportConfig,
    env: Mapping[str, Any],
    seconds: float,
    stability: StabilityResult | None = None,
    baseline: BaselineComparison | None = None,
) -> ReportIndex:
    """index.html, index.json, index.csv, stability.csv and style.css under ``out``; returns the index.

    stability: the Stability page's results (:func:`comparison.report.stability.report_stability`),
    or None when it was not run. baseline: the regression check against a previous report
    (:mod:`comparison.measures.baseline`): a column per scene, failures first, changed numbers highlighted.
    """
    out = Path(out)
    write_text(out / "style.css", stylesheet())
    write_text(out / "viewer.js", viewer_script())
    write_guide(out)
    index = build_index(results, config, env, seconds, stability)
    rows = index.scenes
    stability_entry = index.stability
    write_json(out / "index.json", index.to_json())
    write_csv(out / "index.csv", [dict(r.values) for r in rows], INDEX_COLUMNS)
    if stability is not None:
        write_csv(out / "stability.csv", stability_rows(stability), STABILITY_COLUMNS)
    table_rows, classes, failing = [], [], []
    for result, row in zip(results, rows, strict=False):
        name = row["scene"]
        link = markup.link(row["page"], name)
        if row["status"] == "ok":
            status = '<span class="ok">ok</span>' + (" (reused)" if row["skipped"] else "")
            if row.values.get("reference_converged") is False:
                status += ' <span class="failed">reference not converged</span>'
            thumbs = (
                markup.image(f"{name}/img_empirical.png", "empirical", "thumb")
                + " "
                + markup.image(f"{name}/img_gi.png", "GI", "thumb")
            )
        else:
            status = (
                f'<span class="failed">FAILED</span><details><summary>'
                f"{html.escape(str(row['error']))[:200]}</summary><pre>"
                f"{html.escape(str(result.traceback or ''))}</pre></details>"
            )
            thumbs = ""
        table_rows.append(
            [
                link,
                status,
                f'<span class="thumbs">{thumbs}</span>',
                fmt(row["total_relmse"]),
                pct(row["fraction_interpolation"]),
                pct(row["fraction_brdf"]),
                pct(row["fraction_mapping"]),
                pct(row["fraction_shadows"]),
                pct(row.values.get("fraction_shadows_residual")),
                pct(row["fraction_indirect"]),
                ambient_cell(result),
                fmt(row["budget"]),
                fmt(row["pick"]),
                crossover_cell(row),
                fmt(row["seconds"], 3),
            ]
        )
        check = None if baseline is None else baseline.of(row["scene"])
        if baseline is not None:
            table_rows[-1] = mark_changed(table_rows[-1], check)
            table_rows[-1].append(baseline_cell(check))
        failing.append(row["status"] != "ok" or (check is not None and not check.passed))
        classes.append("changed" if baseline is not None and failing[-1] else "")
    if baseline is not None:  # failures first
        order = sorted(range(len(table_rows)), key=lambda i: (not failing[i], i))
        table_rows, classes = [table_rows[i] for i in order], [classes[i] for i in order]
    table = html_table(
        [
            "scene",
            "status",
            "empirical | GI",
            "relMSE total",
            "interp.",
            "BRDF",
            "mapping",
            "shadows",
            "of which residual",
            "indirect",
            "ambient recovers",
            "budget",
            "cheapest within budget",
            "crossover relMSE",
            "s",
        ]
        + (["baseline"] if baseline is not None else []),
        table_rows,
        classes,
        left=3,
    )
    table = table.replace("<table>", '<table class="sortable" id="scenes">', 1)
    table = (
        '<input class="filter" data-table="scenes" placeholder="filter scenes"> '
        '<span class="note">click a column header to sort</span>' + table
    )
    if baseline is not None:
        table = baseline_summary(baseline) + table
    ok = sum(1 for r in rows if r["status"] == "ok")
    reused = sum(1 for r in rows if r["skipped"])
    computed = sum(r["seconds"] or 0.0 for r in rows)
    course_links = [
        (f"{TOPICS_DIR}/index.html", "The lecture's claims, topic by topic"),
        ("optimisations.html", "Lighting optimisations"),
        ("pipeline.html", "The polygon pipeline, stage by stage"),
        ("raytracing.html", "What ray and path tracing add"),
        ("global_models.html", "Global models: radiosity vs path tracing"),
        (f"{STABILITY_DIR}/index.html", "Stability where methods fail"),
        (GUIDE_PAGE, "How to read this report"),
    ]
    links = " &middot; ".join(markup.link(p, label) for p, label in course_links if (out / p).exists())
    body = (
        f"<h1>localillum report</h1><p>{ok} of {len(rows)} scenes ok"
        f"{' (--quick)' if config.quick else ''}; this run took {seconds:.1f} s ({reused} unchanged "
        f"scenes reused); computing the scenes took {computed:.0f} s in all (column s). Images of "
        f"about {config.size}&times;{config.size} pixels (aspect kept). "
        'Machine-readable: <a href="index.json">index.json</a>, <a href="index.csv">index.csv</a>, '
        "and each scene's results.json.</p>"
        f'<p class="courselinks">{links}</p>'
        + topics_section(results)
        + "<details open><summary><h2>All scenes</h2></summary>"
        "<p class=\"note\">Columns interp. .. indirect: each cause's share of the empirical image's "
        "relMSE against the GI reference (they add up to 100%; negative where a cause cancels "
        "another). Ambient recovers: share of the local model's no-ambient error that the best "
        "ambient term removes. Crossover: the relMSE level at and below which the Mitsuba "
        "reference is at least as fast as the rasterizer, where both reach it; &ldquo;none&rdquo; "
        "says why there is no such level (the rasterizer always faster, or faster wherever it can "
        "get at all).</p>"
        + table
        + "</details>"
        + summary_section(results, rows)
        + _stability_index_section(stability_entry, stability)
        + '<script src="viewer.js"></script>'
        + "<details><summary>Versions</summary>"
        + json_block(dict(env))
        + "</details>"
    )
    write_text(out / "index.html", page("localillum report", body, "style.css"))
    return index
