"""The Stability page: the sweeps of :mod:`comparison.stability` with their checks, charts and
trust ladders, and the summary rows the index and ``stability.csv`` share."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from ..results.files import write_text
from ..results.layout import SCENE_MEASURE_SWEEPS, anchor
from ..results.stability import StabilityResult
from .markup import figure, fmt, fmt_seconds, html_table, json_block, page

__all__ = ["STABILITY_COLUMNS", "stability_rows", "stability_summary", "write_stability_page"]

#: Columns of stability.csv (one row per stability sweep; see :func:`stability_rows`).
STABILITY_COLUMNS = [
    "sweep",
    "side",
    "title",
    "status",
    "checks",
    "failed_checks",
    "trustworthy_spp",
    "max_spp",
    "seconds",
    "error",
]


def _check_rows(checks: list[dict]) -> tuple[list[list[str]], list[str]]:
    rows, classes = [], []
    for c in checks:
        rows.append(
            [
                html.escape(c["name"]),
                fmt(c.get("measured")),
                fmt(c.get("bound")),
                html.escape(c["rule"]),
                '<span class="ok">pass</span>' if c["passed"] else '<span class="failed">FAIL</span>',
            ]
        )
        classes.append("")
    return rows, classes


def _headline_table(headline: dict) -> str:
    return html_table(["headline", "value"], [[html.escape(str(k)), fmt(v)] for k, v in headline.items()])


def _trust_section(entry: dict) -> str:
    trust = entry.get("trust") or {}
    rungs = trust.get("rungs", [])
    rows = [
        [
            fmt(r["spp"]),
            fmt(r["mean_variance"]),
            fmt(r["mean_rse"]),
            fmt(r["quantile_rse"]),
            fmt(r["firefly_fraction"]),
            fmt(r["max_ratio"]),
            fmt(r["lit"]),
            fmt(r["seconds"], 3),
            "yes" if r["trustworthy"] else "",
        ]
        for r in rungs
    ]
    spp = entry.get("trustworthy_spp")
    verdict = (
        f"<b>trustworthy at {spp} spp</b>"
        if spp is not None
        else f"<b>not trustworthy up to {fmt(entry.get('max_spp'))} spp</b> (the ladder's end)"
    )
    return (
        f"<p>Trust ladder (N spp against an independent 4N render, N = {fmt(rungs[0]['spp']) if rungs else '?'} "
        f"&times; 4^k): {verdict}. Criteria: {html.escape(str(trust.get('criteria', '')))}.</p>"
        + html_table(
            [
                "spp N",
                "mean variance",
                "mean RSE",
                "RSE quantile",
                "firefly share",
                "max L/L_4N",
                "lit",
                "s",
                "trustworthy",
            ],
            rows,
            left=0,
        )
    )


def _stability_entry(entry: dict) -> str:
    """One study as one line (its verdict) with everything else behind a click; the anchor the
    scene pages link to is the line's."""
    name = entry["name"]
    title = html.escape(entry.get("title", name))
    if "error" in entry:
        return (
            f'<details class="study" id="{anchor(name)}"><summary><b>{title}</b>: '
            f'<span class="failed">FAILED: {html.escape(entry["error"])}</span></summary>'
            f"<pre>{html.escape(entry.get('traceback', ''))}</pre></details>"
        )
    failed = [c["name"] for c in entry.get("checks", []) if not c["passed"]]
    verdict = (
        '<span class="ok">all checks pass</span>'
        if not failed
        else '<span class="failed">FAILED: ' + html.escape(", ".join(failed)) + "</span>"
    )
    parts = [
        f'<details class="study" id="{anchor(name)}"><summary><b>{title}</b>: {verdict} '
        f"({len(entry.get('checks', []))} checks; computed in {fmt_seconds(entry.get('seconds'))})</summary>"
    ]
    parts.append(figure(entry.get("figure"), name))
    rows, classes = _check_rows(entry.get("checks", []))
    parts.append(
        html_table(
            ["check", "measured", "bound", "rule (how the bound is derived)", "result"],
            rows,
            classes,
            left=(0, 3),
        )
    )
    parts.append(_headline_table(entry.get("headline", {})))
    if entry.get("side") == "reference":
        parts.append(_trust_section(entry))
    parts.append(f'<p class="note">{html.escape(entry.get("method", ""))}</p></details>')
    return "".join(parts)


def stability_rows(result: StabilityResult | dict[str, Any] | None) -> list[dict[str, Any]]:
    """One row per stability sweep (stability.csv and the index's summary table)."""
    if isinstance(result, StabilityResult):
        result = result.to_json()
    rows = []
    for entry in (result or {}).get("sweeps", []):
        checks = entry.get("checks", [])
        failed = [c["name"] for c in checks if not c["passed"]]
        status = "error" if "error" in entry else ("pass" if not failed else "fail")

        rows.append(
            {
                "sweep": entry["name"],
                "side": entry.get("side"),
                "title": entry.get("title"),
                "status": status,
                "checks": len(checks),
                "failed_checks": "; ".join(failed),
                "trustworthy_spp": entry.get("trustworthy_spp"),
                "max_spp": entry.get("max_spp"),
                "seconds": entry.get("seconds"),
                "error": entry.get("error"),
            }
        )
    return rows


def stability_summary(rows: list[dict], prefix: str) -> str:
    cells = []
    for row in rows:
        status = {
            "pass": '<span class="ok">pass</span>',
            "fail": '<span class="failed">FAIL</span>',
            "error": '<span class="failed">ERROR</span>',
        }[row["status"]]
        if (
            row["status"] == "pass"
            and row["side"] == "reference"
            and row["trustworthy_spp"] is None
            and row.get("max_spp") is not None
        ):
            # its checks (finite, variance ~ 1/spp) pass, but the reference never became trustworthy:
            # not a plain "pass" (issue 12, item 6)
            status = 'checks pass, <span class="failed">reference not trustworthy</span>'
        trust = (
            "&ndash;"
            if row["side"] != "reference"
            else (
                fmt(row["trustworthy_spp"])
                if row["trustworthy_spp"] is not None
                else f"not reached (&le; {fmt(row['max_spp'])})"
            )
        )
        cells.append(
            [
                f'<a href="{prefix}#{anchor(row["sweep"])}">{html.escape(row["sweep"])}</a>',
                html.escape(str(row["title"] or "")),
                row["side"] or "",
                status,
                f"{row['checks'] - len([c for c in row['failed_checks'].split('; ') if c])} / {row['checks']}",
                html.escape(row["failed_checks"] or row["error"] or ""),
                trust,
                fmt_seconds(row["seconds"]),
            ]
        )
    return html_table(
        [
            "sweep",
            "title",
            "side",
            "result",
            "checks passed",
            "failed checks / error",
            "trustworthy spp",
            "time",
        ],
        cells,
        left=3,
    )


def write_stability_page(directory: Path, stability: StabilityResult) -> Path:
    """Write ``directory``/index.html: the stability sweeps (ok, partly failed or failed)."""
    # The sections read the results as stored in results.json (the page shows that file's values).
    result = stability.to_json()
    cfg = result.get("config", {})
    head = (
        '<p><a href="../index.html">&larr; all scenes</a></p><h1>Stability where methods fail</h1>'
        "<p>Sweeps of one parameter each, on small scenes built for the purpose "
        "(<code>comparison.stability</code>), asserting finite, bounded and smooth behaviour: no NaN, no "
        "Inf, no jump between neighbouring parameter values larger than a bound derived from the model's "
        "closed form (each sweep's rule says how). Empirical side: the rasterizer at "
        f"{fmt(cfg.get('resolution'))}&times;{fmt(cfg.get('resolution'))} px, tessellation "
        f"{fmt(cfg.get('tessellation'))}. Reference side: Mitsuba's variance and fireflies against spp at "
        f"{fmt(cfg.get('reference_resolution'))}&times;{fmt(cfg.get('reference_resolution'))} px, ladder "
        f"{html.escape(str(cfg.get('spp_ladder')))} against a {fmt(cfg.get('converged_factor'))}&times; "
        f"converged render, and the spp at which each reference becomes trustworthy (trust ladder up to "
        f"{fmt(cfg.get('max_spp'))} spp). A failed check is a measured result, shown as it is.</p>"
        '<p>Machine-readable: <a href="results.json">results.json</a></p>'
    )
    parts = [head]
    if result.get("status") != "ok":
        parts.append(f'<p class="failed">FAILED: {html.escape(str(result.get("error")))}</p>')
        if result.get("traceback"):
            parts.append(f"<pre>{html.escape(result['traceback'])}</pre>")
    rows = stability_rows(result)
    if rows:
        parts.append("<h2>Summary</h2>" + stability_summary(rows, ""))
    for side, title in (
        ("empirical", "Empirical side (rasterizer)"),
        ("reference", "Reference side (Mitsuba noise)"),
    ):
        entries = [e for e in result.get("sweeps", []) if e.get("side") == side]
        if entries:
            parts.append(
                f"<h2>{title}: one line per study, click for its checks</h2>"
                + "".join(_stability_entry(e) for e in entries)
            )
    # Scene pages link to these sections: keep their anchors when a sweep was not run.
    done = {e["name"] for e in result.get("sweeps", [])}
    missing = sorted({n for names in SCENE_MEASURE_SWEEPS.values() for n in names} - done)
    if missing:
        parts.append(
            "<h2>Not run</h2>"
            + "".join(
                f'<p id="{anchor(n)}"><b>{html.escape(n)}</b>: not run in this report '
                "(ReportConfig.stability_sweeps, or the batch failed before it)</p>"
                for n in missing
            )
        )
    parts.append(
        "<details><summary>Options and versions (raw JSON)</summary>"
        + json_block(cfg)
        + json_block(result.get("versions", {}))
        + "</details>"
    )
    return write_text(
        Path(directory) / "index.html", page("localillum report: stability", "".join(parts), "../style.css")
    )
