"""The box that opens a scene page: the lecture's claim (quoted), what was measured, and whether
the claim holds here (issue 12, scope 2; the topics and the judgement: :mod:`comparison.topics`)."""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

from ..topics import topic_of, verdict
from .markup import fmt

__all__ = ["topic_box"]


def topic_box(result: Mapping[str, Any]) -> str:
    """The claim / measured / holds-here box of a scene's results ('' for a scene of no topic)."""
    topic = topic_of(str(result.get("scene")))
    headline = result.get("headline")
    if topic is None or not headline:
        return ""
    ok, why = verdict(topic, headline)
    holds = {
        True: '<span class="ok">yes</span>',
        False: '<span class="failed">no</span>',
        None: "not measured",
    }[ok]
    chosen = (result.get("settings") or {}).get("chosen") or {}
    judged = (
        (
            f"{chosen.get('shading')} shading, tessellation {chosen.get('tessellation')}, "
            f"{chosen.get('normals')} normals"
        )
        if chosen
        else "the judged configuration"
    )
    return (
        f'<dl class="claim" id="claim"><dt>Lecture topic: {html.escape(topic.title)}</dt>'
        f"<dt>Claim</dt><dd>&ldquo;{html.escape(topic.claim)}&rdquo;</dd>"
        f"<dt>What was measured</dt><dd>{html.escape(topic.measured)} Judged image: "
        f"{html.escape(judged)}; relMSE against global illumination {fmt(headline.get('total_relmse'))}.</dd>"
        f"<dt>Holds here?</dt><dd>{holds}: {html.escape(why)}.</dd></dl>"
    )
