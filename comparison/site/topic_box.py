"""The box that opens a scene page: the lecture topic (quoted), what was measured, and the
lecture's claims measured on this scene, each as "predict, then reveal" (issue 21, scope 7; the
claims and their verdicts: :mod:`comparison.course.registry`, :mod:`comparison.site.course_pages`)."""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

from ..course.topics import topic_of
from .course_pages import TOPICS_DIR, scene_claims_box
from .markup import fmt

__all__ = ["topic_box"]


def topic_box(result: Mapping[str, Any]) -> str:
    """The topic box and the claims of a scene's results ('' for a scene of no topic and no claim)."""
    topic = topic_of(str(result.get("scene")))
    headline = result.get("headline")
    claims = scene_claims_box(result)
    if topic is None or not headline:
        return claims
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
        f'<dl class="claim" id="claim"><dt>Lecture topic: <a href="../{TOPICS_DIR}/{topic.key}.html">'
        f"{html.escape(topic.title)}</a></dt>"
        f"<dt>The lecture</dt><dd>&ldquo;{html.escape(topic.claim)}&rdquo;</dd>"
        f"<dt>What was measured</dt><dd>{html.escape(topic.measured)} Judged image: "
        f"{html.escape(judged)}; relMSE against global illumination {fmt(headline.get('total_relmse'))}.</dd>"
        "</dl>" + claims
    )
