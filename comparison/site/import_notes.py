"""The import cause on the page of a scene imported from a Mitsuba XML
(:mod:`comparison.gap.import_cause`): the original XML against the imported scene on each rung."""

from __future__ import annotations

import html

from .markup import fmt, html_table

__all__ = ["import_paragraph"]


def import_paragraph(cause: dict | None) -> str:
    """The section of the gap's ``import`` record, or "" for a scene that was not imported."""
    if not cause:
        return ""
    rows = [
        [
            html.escape(str(r["rung"])),
            str(r["spp"]),
            fmt(r["relmse"]),
            fmt(r["noise"]),
            "noise" if r["relmse"] <= 2.0 * r["noise"] else "<b>import error</b>",
        ]
        for r in cause.get("rungs", [])
    ]
    return (
        f"<h3>The import: the original XML against the imported scene</h3><p>Mitsuba renders "
        f"<code>{html.escape(str(cause.get('source')))}</code> itself (its own BSDFs, textures, "
        "environment and film filter; its integrator replaced by each rung, at this page's size and "
        "spp, other seeds) and the imported scene's references are measured against it. The chain's "
        "truth is the original's GI (I6), and <b>import</b> (I5 &minus; I6) is its first cause: what "
        "the translation approximates or drops (the mapping table below says item by item, with "
        "each approximation's measured size).</p>"
        + html_table(["rung", "spp", "relMSE(original, imported)", "noise part", "verdict"], rows, left=1)
    )
