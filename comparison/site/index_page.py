"""The index of the report: one row per scene, the Stability summary, index.json / index.csv /
stability.csv and the stylesheet."""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..config import ReportConfig
from ..gap import SHADOW_STEP_KEYS
from ..report_layout import STABILITY_DIR
from ..report_results import IndexRow, ReportIndex, SceneResult, StabilityIndex, StabilityResult
from ..results import write_csv, write_json, write_text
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

__all__ = ["INDEX_COLUMNS", "build_index", "index_row", "write_index"]

INDEX_COLUMNS = [
    "scene", "status", "skipped", "width", "height", "total_relmse", "fraction_interpolation",
    "fraction_brdf", "fraction_mapping", "fraction_shadows", "fraction_shadows_raster",
    "fraction_shadows_residual", "fraction_indirect", "best_ambient",
    "ambient_recovered", "budget", "pick", "pick_renderer", "pick_seconds", "crossover_relmse",
    "rasterizer_floor_relmse", "seconds", "error",
]



def index_row(result: SceneResult) -> IndexRow:
    """The index.json / index.csv row of one scene."""
    findings = result.findings
    headline = None if findings is None else findings.headline
    fractions = {} if headline is None else dict(headline.fractions)
    size = (None, None) if findings is None else findings.size
    row: dict[str, Any] = {"scene": result.scene, "status": result.status, "skipped": result.skipped,
                           "width": size[0], "height": size[1]}
    for key in ("total_relmse", "best_ambient", "ambient_recovered", "budget", "pick", "pick_renderer",
                "pick_seconds", "crossover_relmse", "rasterizer_floor_relmse"):
        row[key] = None if headline is None else getattr(headline, key)
    row.update(seconds=result.seconds, error=result.error, page=f"{result.scene}/index.html",
               results=f"{result.scene}/results.json")
    for key in ("interpolation", "brdf", "mapping", "shadows", "indirect", *SHADOW_STEP_KEYS):
        row[f"fraction_{key}"] = fractions.get(key)
    if row["fraction_shadows"] is None and all(fractions.get(k) is not None for k in SHADOW_STEP_KEYS):
        # The split chain: "shadows" is the sum of its two steps (comparison.gap).
        row["fraction_shadows"] = sum(fractions[k] for k in SHADOW_STEP_KEYS)
    return IndexRow(row)


def _stability_index(stability: StabilityResult | None) -> StabilityIndex | None:
    """The index.json entry of the Stability page: status and one row per sweep with its checks."""
    if stability is None:
        return None
    sweeps = []
    for entry, row in zip(stability.sweeps, stability_rows(stability), strict=True):
        body = entry.body
        sweeps.append({**row, "checks": body.get("checks", []), "passed": body.get("passed"),
                       "headline": body.get("headline", {})})
    return StabilityIndex(status=stability.status, skipped=stability.skipped, error=stability.error,
                          seconds=stability.seconds, inputs_hash=stability.inputs_hash,
                          page=f"{STABILITY_DIR}/index.html", results=f"{STABILITY_DIR}/results.json",
                          csv="stability.csv", sweeps=tuple(sweeps))


def build_index(results: Sequence[SceneResult], config: ReportConfig, env: Mapping[str, Any], seconds: float,
                stability: StabilityResult | None = None) -> ReportIndex:
    """The typed index.json of a report run."""
    return ReportIndex(scenes=tuple(index_row(r) for r in results), stability=_stability_index(stability),
                       config=config.to_dict(), versions=dict(env), seconds=seconds)


def _stability_index_section(entry: StabilityIndex | None, stability: StabilityResult | None) -> str:
    if entry is None:
        return ""
    status = ("<span class=\"ok\">ok</span>" if entry.status == "ok" else
              f"<span class=\"failed\">FAILED</span> ({html.escape(str(entry.error))})")
    reused = " (unchanged, reused)" if entry.skipped else ""
    return (f"<h2><a href=\"{entry.page}\">Stability where methods fail</a></h2>"
            f"<p>{status}{reused}; computing took {fmt_seconds(entry.seconds)}. "
            f"Machine-readable: <a href=\"{entry.results}\">results.json</a>, "
            f"<a href=\"{entry.csv}\">stability.csv</a>.</p>"
            + stability_summary(stability_rows(stability), entry.page))


def write_index(out: Path, results: Sequence[SceneResult], config: ReportConfig, env: Mapping[str, Any],
                seconds: float, stability: StabilityResult | None = None) -> ReportIndex:
    """index.html, index.json, index.csv, stability.csv and style.css under ``out``; returns the index.

    stability: the Stability page's results (:func:`comparison.stability_report.report_stability`),
    or None when it was not run.
    """
    out = Path(out)
    write_text(out / "style.css", stylesheet())
    index = build_index(results, config, env, seconds, stability)
    rows = index.scenes
    stability_entry = index.stability
    write_json(out / "index.json", index.to_json())
    write_csv(out / "index.csv", [dict(r.values) for r in rows], INDEX_COLUMNS)
    if stability is not None:
        write_csv(out / "stability.csv", stability_rows(stability), STABILITY_COLUMNS)
    table_rows, classes = [], []
    for result, row in zip(results, rows, strict=True):
        name = html.escape(row["scene"])
        link = f"<a href=\"{row['page']}\">{name}</a>"
        if row["status"] == "ok":
            status = "<span class=\"ok\">ok</span>" + (" (reused)" if row["skipped"] else "")
            thumbs = (f"<img class=\"thumb\" src=\"{name}/img_empirical.png\" alt=\"empirical\"> "
                      f"<img class=\"thumb\" src=\"{name}/img_gi.png\" alt=\"GI\">")
        else:
            status = (f"<span class=\"failed\">FAILED</span><details><summary>"
                      f"{html.escape(str(row['error']))[:200]}</summary><pre>"
                      f"{html.escape(str(result.traceback or ''))}</pre></details>")
            thumbs = ""
        table_rows.append([link, status, f"<span class=\"thumbs\">{thumbs}</span>", fmt(row["total_relmse"]), pct(row["fraction_interpolation"]),
                           pct(row["fraction_brdf"]), pct(row["fraction_mapping"]), pct(row["fraction_shadows"]),
                           pct(row.values.get("fraction_shadows_residual")), pct(row["fraction_indirect"]), pct(row["ambient_recovered"]), fmt(row["budget"]),
                           fmt(row["pick"]), fmt(row["crossover_relmse"]), fmt(row["seconds"], 3)])
        classes.append("")
    table = html_table(["scene", "status", "empirical | GI", "relMSE total", "interp.", "BRDF", "mapping",
                    "shadows", "of which residual", "indirect", "ambient recovers", "budget", "cheapest within budget",
                    "crossover relMSE", "s"], table_rows, classes, left=3)
    ok = sum(1 for r in rows if r["status"] == "ok")
    reused = sum(1 for r in rows if r["skipped"])
    computed = sum(r["seconds"] or 0.0 for r in rows)
    body = (f"<h1>localillum report</h1><p>{ok} of {len(rows)} scenes ok"
            f"{' (--quick)' if config.quick else ''}; this run took {seconds:.1f} s ({reused} unchanged "
            f"scenes reused); computing the scenes took {computed:.0f} s in all (column s). Images of "
            f"about {config.size}&times;{config.size} pixels (aspect kept). "
            "Machine-readable: <a href=\"index.json\">index.json</a>, <a href=\"index.csv\">index.csv</a>, "
            "and each scene's results.json.</p>"
            "<p class=\"note\">Columns interp. .. indirect: each cause's share of the empirical image's "
            "relMSE against the GI reference (they add up to 100%; negative where a cause cancels "
            "another). Ambient recovers: share of the local model's no-ambient error that the best "
            "ambient term removes. Crossover: the relMSE level at and below which the Mitsuba "
            "reference is at least as fast as the rasterizer.</p>" + table
            + _stability_index_section(stability_entry, stability)
            + ("<p><a href=\"optimisations.html\">Lighting optimisations</a></p>"
               if (out / "optimisations.html").exists() else "")
            + "<h2>Versions</h2>" + json_block(dict(env)))
    write_text(out / "index.html", page("localillum report", body, "style.css"))
    return index
