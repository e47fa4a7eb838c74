"""Parts of the index added by issue 12: the scenes grouped by the lecture's topics (with each
claim and whether it holds), the cross-scene summary chart, and the regression columns."""

from __future__ import annotations

import html
from collections.abc import Sequence

from ..course.topics import TOPICS, topic_of
from ..measures.baseline import BaselineComparison, SceneCheck
from ..results.index import IndexRow
from ..results.scene import SceneResult
from .course_pages import TOPICS_DIR, verdict_badge
from .markup import fmt, html_table, link, pct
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

#: Column of the index table that shows each compared headline number (comparison.measures.baseline).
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
    """The verdicts of the lecture's claims measured on the scene, one badge each."""
    if result.findings is None or not result.findings.claims:
        return "no claim measured here"
    return ", ".join(
        f"{html.escape(str(c.get('claim')))} {verdict_badge(str(c.get('verdict')))}"
        for c in result.findings.claims
    )


def topics_section(results: Sequence[SceneResult]) -> str:
    """The pages grouped by lecture topic, in the lecture's order, one row per topic (its topic
    page, its scenes with the verdicts of the claims measured there); scenes of no topic last."""
    rows = []
    placed: set[str] = set()
    failed = '<span class="failed">FAILED</span>'
    for topic in TOPICS:
        members = [r for r in results if topic_of(r.scene) is topic]
        placed.update(r.scene for r in members)
        scenes = "<br>".join(
            f"{link(f'{r.scene}/index.html', r.scene)}: {_holds(r) if r.ok else failed}" for r in members
        )
        rows.append(
            [
                f'<span id="topic-{topic.key}">{link(f"{TOPICS_DIR}/{topic.key}.html", topic.title)}</span>',
                html.escape(topic.question),
                scenes or '<span class="note">report-level pages (see the topic page)</span>',
            ]
        )
    rest = [r for r in results if r.scene not in placed]
    if rest:
        rows.append(["other scenes", "", "<br>".join(link(f"{r.scene}/index.html", r.scene) for r in rest)])
    return (
        '<h2>By lecture topic</h2><p class="note">Each topic page asks the lecture\'s questions first and '
        "reveals the measured answers on a click; the scenes below show the verdicts of the claims "
        "measured on each.</p>"
        + html_table(["topic", "the question", "scenes and their claims"], rows, left=3)
    )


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
