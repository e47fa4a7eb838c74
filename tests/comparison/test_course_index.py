"""Issue 12, scope 2 and item 7: the index by lecture topic, the claim box, the cross-scene chart,
the "ambient recovers" cell and the guide page."""

from __future__ import annotations

import re
from pathlib import Path

from comparison.course.topics import TOPICS, topic_of
from comparison.site.guide_page import write_guide
from comparison.site.summary_chart import summary_chart
from comparison.site.topic_box import topic_box
from localillum import scenes

LECTURE = Path("/work/shared/seeds/000_77a4ce37cfaf0cd4.txt")


def test_every_builtin_scene_has_a_topic_and_topics_follow_the_lecture() -> None:
    assert all(topic_of(name) is not None for name in scenes.names())
    if LECTURE.is_file():
        text = " ".join(LECTURE.read_text(encoding="utf-8").split())
        headings = [
            "Illumination Models",
            "Reflexion Properties",
            "Ambient Light",
            "Lambertian",
            "Intensity attenuation",
            "Depth-cueing",
            "Shaders, shading models",
            "Phong Illumination",
            "Interpolation Problems",
            "Rendering Polygonal Scene",
            "Definition of Light Sources",
            "Lighting Optimization",
        ]
        positions = [text.index(h) for h in headings]
        assert positions == sorted(positions) and len(headings) == len(TOPICS)


def test_claims_are_quoted_from_the_lecture() -> None:
    if not LECTURE.is_file():
        return
    text = re.sub(r"[*_„“\"\s]+", " ", LECTURE.read_text(encoding="utf-8")).replace("- ", " ")
    for topic in TOPICS:
        for fragment in topic.claim.split(" ... "):
            if fragment.startswith("["):
                continue  # a formula the lecture typesets, transliterated
            fragment = fragment.split(" [")[0]
            words = re.sub(r"[*_„“\"\s]+", " ", fragment).replace("- ", " ").strip()
            assert " ".join(words.split()) in " ".join(text.split()), (topic.key, words)


def test_topic_box_asks_first_and_reveals_the_claims_on_a_click() -> None:
    claim = {
        "claim": "empirical_attenuation_bounded",
        "value": 2.2,
        "noise": 0.0,
        "detail": "the numbers",
        "images": [{"label": "A", "png": "a.png"}, {"label": "B", "png": "b.png"}],
        "verdict": "as the lecture predicts",
    }
    box = topic_box(
        {
            "scene": "attenuation_clamped",
            "headline": {"total_relmse": 0.5, "budget": 0.02, "fractions": {"mapping": 0.9}},
            "settings": {"chosen": {"shading": "phong", "tessellation": 16, "normals": "analytic"}},
            "claims": [claim],
        }
    )
    question, reveal = box.index("Bring a lamp"), box.index('<details class="reveal">')
    assert question < reveal < box.index("as the lecture predicts") < box.index('src="a.png"')
    assert "What you should see" in box and "../topics/attenuation.html" in box
    # a scene of no topic and no claim has no box
    assert topic_box({"scene": "browser_box", "headline": {"total_relmse": 0.1}}) == ""


def test_summary_chart_and_guide(tmp_path: Path) -> None:
    rows = [
        {
            "scene": "a",
            "status": "ok",
            "rasterizer_floor_relmse": 0.004,
            "budget": 0.02,
            "pick_seconds": 0.01,
        },
        {"scene": "b", "status": "ok", "rasterizer_floor_relmse": 0.3, "budget": 0.02, "pick_seconds": 0.2},
    ]
    svg = summary_chart(rows, {"a": 2.0, "b": None})
    assert svg.startswith("<svg") and svg.count("<circle") == 2
    assert "#1b7f3b" in svg and "#b00020" in svg  # a within budget, b not
    text = write_guide(tmp_path).read_text()
    for needed in ("relMSE", "exceed 100 %", "z-test", "Each cause alone".lower()):
        assert needed.lower() in text.lower()
