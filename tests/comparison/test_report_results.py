"""The typed report results read files of results format 1 (written by the report code before
these types existed, tests/fixtures/report_format1) and write them back unchanged."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from comparison.results.index import ReportIndex
from comparison.results.scene import SceneResult
from comparison.results.stability import StabilityResult

FIXTURES = Path(__file__).parent / "fixtures" / "report_format1"


def _load(name: str) -> dict:
    return json.loads((FIXTURES / name).read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    ("kind", "name"),
    [
        (SceneResult, "lambert_sphere_results.json"),
        (StabilityResult, "stability_results.json"),
        (ReportIndex, "index.json"),
    ],
)
def test_format1_files_round_trip_unchanged(kind, name):
    data = _load(name)
    result = kind.from_json(data)
    assert result.to_json() == data
    assert kind.from_json(result.to_json()) == result


def test_scene_result_fields_are_typed():
    result = SceneResult.from_json(_load("lambert_sphere_results.json"))
    assert result.ok and result.findings is not None
    findings = result.findings
    assert findings.size == (64, 64)
    assert [r.name for r in findings.images if r.integrator] == ["direct", "gi", "unshadowed"]
    gi = next(r for r in findings.images if r.name == "gi")
    assert gi.spp == 64 and gi.png == "img_gi.png"
    # the PSNR of the GI reference against itself is stored as "inf": a float here
    metrics = {m.image: m for m in findings.metrics}
    assert metrics["gi"].values["psnr"] == math.inf
    assert findings.headline.budget == 0.02
    assert findings.figures["gap"].svg == "gap.svg"


def test_failed_scene_round_trips():
    data = {
        "scene": "broken",
        "source": "/x/broken.toml",
        "status": "failed",
        "format": 1,
        "error": "SceneError: bad",
        "traceback": "Traceback ...",
        "versions": {"python": "3"},
        "config": {"size": 32},
        "timings": {"load": 0.1},
        "seconds": 0.1,
    }
    result = SceneResult.from_json(data)
    assert not result.ok and result.findings is None
    assert result.to_json() == data
