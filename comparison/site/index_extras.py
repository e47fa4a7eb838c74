"""Parts of the index added by issue 12: the scenes grouped by the lecture's topics (with each
claim and whether it holds), the cross-scene summary chart, and the regression columns."""

from __future__ import annotations

import html
from collections.abc import Sequence

from ..baseline import BaselineComparison, SceneCheck
from ..index_results import IndexRow
from ..report_results import SceneResult
from ..topics import TOPICS, topic_of, verdict
from .markup import fmt, link, pct
from .summary_chart import summary_chart

__all__ = [
    "INDEX_CELL_OF",
    "ambient_cell",
    "baseline_cell",
    "baseline_summary",
    "mark_changed",
    "summary_section",
    "topics_section",
]

#: Column of the index table that shows each compared headline number (comparison.baseline).
INDEX_CELL_OF = {
    "total_relmse": 3,
    "fraction_interpolation": 4,
    "fraction_brdf": 5,
    "fraction_mapping": 6,
    "fraction_shadows": 7,
    "fraction_indirect": 8,
    "ambient_recovered": 9,
    "pick": 11,
    "crossover_relmse": 12,
}


def _holds(result: SceneResult) -> str:
    topic = topic_of(result.scene)
    if topic is None or result.findings is None:
        return ""
    ok, why = verdict(topic, result.findings.headline.to_json())
    word = {
        True: '<span class="ok">holds</span>',
        False: '<span class="failed">does not hold</span>',
        None: "not measured",
    }[ok]
    return f"{word}: {html.escape(why)}"


def topics_section(results: Sequence[SceneResult]) -> str:
    """The pages grouped by lecture topic, in the lecture's order; scenes of no topic last."""
    parts = ["<h2>By lecture topic</h2>"]
    placed: set[str] = set()
    for topic in TOPICS:
        members = [r for r in results if topic_of(r.scene) is topic]
        if not members:
            continue
        placed.update(r.scene for r in members)
        failed = '<span class="failed">FAILED</span>'
        items = "".join(
            f"<li>{link(f'{r.scene}/index.html', r.scene)} &mdash; {_holds(r) if r.ok else failed}</li>"
            for r in members
        )
        parts.append(
            f'<h3 id="topic-{topic.key}">{html.escape(topic.title)}</h3>'
            f'<p class="note">&ldquo;{html.escape(topic.claim)}&rdquo;</p><ul>{items}</ul>'
        )
    rest = [r for r in results if r.scene not in placed]
    if rest:
        parts.append(
            "<h3>Other scenes</h3><ul>"
            + "".join(f"<li>{link(f'{r.scene}/index.html', r.scene)}</li>" for r in rest)
            + "</ul>"
        )
    return "".join(parts)


def summary_section(results: Sequence[SceneResult], rows: Sequence[IndexRow]) -> str:
    """The cross-scene chart: rasterizer floor vs budget, budget pick vs reference cost."""
    seconds: dict[str, float | None] = {}
    for r in results:
        if r.findings is not None:
            seconds[r.scene] = (r.findings.sweep.get("crossover") or {}).get("reference_seconds_for_floor")
    chart = summary_chart([dict(row.values) for row in rows], seconds)
    if not chart:
        return ""
    return (
        '<h2>Across scenes</h2><p class="note">Left: the rasterizer\'s best relMSE (green: within the '
        "budget, red: not) against the budget. Right: the budget pick's time against the time the GI "
        "reference needs to reach the rasterizer's best error.</p>" + chart
    )


def baseline_cell(check: SceneCheck | None) -> str:
    """The index's regression cell of one scene."""
    if check is None:
        return "&ndash;"
    if check.passed:
        return f'<span class="ok">pass</span> ({len(check.images)} images)'
    failed = [i.image for i in check.images if not i.passed]
    why = check.problem or "z-test failed: " + ", ".join(failed)
    return f'<span class="failed">FAIL</span> {html.escape(why)}'


def mark_changed(cells: list[str], check: SceneCheck | None) -> list[str]:
    """Highlight the cells whose number changed against the baseline (title: the old value)."""
    if check is None:
        return cells
    out = list(cells)
    for key, old, _ in check.changed:
        column = INDEX_CELL_OF.get(key)
        if column is not None:
            out[column] = (
                f'<span class="changed" title="baseline: {html.escape(fmt(old))}">{out[column]}</span>'
            )
    return out


def baseline_summary(baseline: BaselineComparison) -> str:
    """The regression verdict above the table."""
    failed = [s.scene for s in baseline.scenes if not s.passed]
    verdict_html = (
        '<span class="ok">every scene passes</span>'
        if not failed
        else f'<span class="failed">{len(failed)} scene(s) fail</span>: ' + html.escape(", ".join(failed))
    )
    problems = baseline.input_problems
    not_compared = (
        '<p class="note caveat"><b>Could not be compared</b> (the baseline\'s files are not what a '
        "report writes; those scenes count as failed):</p><ul>"
        + "".join(f"<li>{html.escape(p)}</li>" for p in problems)
        + "</ul>"
        if problems
        else ""
    )
    return (
        f"<h2>Regression against <code>{html.escape(baseline.baseline)}</code></h2><p>{verdict_html} "
        "(z-test of every image against the baseline's, both variances; failures first, changed "
        'numbers highlighted; <a href="baseline.json">baseline.json</a>).</p>' + not_compared
    )


def ambient_cell(result: SceneResult) -> str:
    """The index's "ambient recovers" cell: n/a where the scene has no ambient light (the fit then
    adds an ambient term the scene does not have; issue 12, item 7)."""
    findings = result.findings
    if findings is None:
        return "&ndash;"
    scene_ambient = findings.ambient.get("scene_ambient")
    values = scene_ambient if isinstance(scene_ambient, list) else [scene_ambient]
    if all(v is not None and v == 0 for v in values):
        return "n/a (no ambient light)"
    return pct(findings.headline.ambient_recovered)
