"""Issue 12, scope 2 and item 7: the index by lecture topic, the claim box, the cross-scene chart,
the "ambient recovers" cell and the guide page."""

from __future__ import annotations

import re
from pathlib import Path

from comparison.site.guide_page import write_guide
from comparison.site.summary_chart import summary_chart
from comparison.site.topic_box import topic_box
from comparison.topics import TOPICS, topic_of, verdict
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


def test_verdicts() -> None:
    interpolation = next(t for t in TOPICS if t.key == "interpolation")
    ok, why = verdict(
        interpolation,
        {"total_relmse": 0.2, "budget": 0.02, "fractions": {"interpolation": 0.7, "indirect": 0.3}},
    )
    assert ok is True and "70.0%" in why
    ok, why = verdict(
        interpolation,
        {"total_relmse": 0.2, "budget": 0.02, "fractions": {"interpolation": 0.1, "indirect": 0.9}},
    )
    assert ok is False and "largest is indirect" in why
    attenuation = next(t for t in TOPICS if t.key == "attenuation")
    ok, _ = verdict(attenuation, {"total_relmse": 0.5, "budget": 0.02, "fractions": {"mapping": 0.01}})
    assert ok is True
    box = topic_box(
        {
            "scene": "attenuation_clamped",
            "headline": {"total_relmse": 0.5, "budget": 0.02, "fractions": {"mapping": 0.9}},
            "settings": {"chosen": {"shading": "phong", "tessellation": 16, "normals": "analytic"}},
        }
    )
    assert "Claim" in box and "What was measured" in box and "Holds here?" in box and ">no<" in box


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


def test_ambient_and_measure_verdicts() -> None:
    ambient = next(t for t in TOPICS if t.key == "ambient")
    ok, why = verdict(
        ambient, {"ambient_recovered": 0.62, "fractions": {"indirect": -0.3}, "total_relmse": 0.2}
    )
    assert ok is True and "62.0%" in why
    pipeline = next(t for t in TOPICS if t.key == "pipeline")
    assert verdict(pipeline, {"fractions": {"interpolation": 0.0}, "total_relmse": 0.9})[0] is None
    depth = next(t for t in TOPICS if t.key == "depth_cue")
    assert verdict(depth, {"fractions": {"mapping": 0.136, "shadows": 0.8}, "total_relmse": 0.3})[0] is True
