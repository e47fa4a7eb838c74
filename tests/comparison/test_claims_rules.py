"""The claims registry and the verdict (issue 21, scope 1): judge() against hand-made numbers, the
registry's invariants (topics, items, scenes, measures, quotes from the lecture), and that every
rule has a test where its verdict flips."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from comparison.course.claims import (
    CONTRARY,
    NO_PREDICTION,
    NOT_MEASURED,
    PREDICTED,
    WITHIN_NOISE,
    Measured,
    Rule,
    judge,
)
from comparison.course.registry import CLAIMS, CLAIMS_BY_KEY, SPEED, claims_of_scene
from comparison.course.scene_measures import MEASURES
from comparison.course.study_claims import OPTIMISATION_CLAIMS, PIPELINE_CLAIMS
from comparison.course.topics import TOPICS
from localillum import scenes

LECTURE = Path("/work/shared/seeds/000_77a4ce37cfaf0cd4.txt")
TESTS = Path(__file__).resolve().parent


@pytest.mark.parametrize(
    ("rule", "value", "noise", "expected"),
    [
        (Rule("above", 1.0), 1.5, 0.1, PREDICTED),  # 1.5 - 2 x 0.1 > 1
        (Rule("above", 1.0), 1.15, 0.1, WITHIN_NOISE),  # 1.15 - 0.2 < 1 < 1.15 + 0.2
        (Rule("above", 1.0), 0.5, 0.1, CONTRARY),
        (Rule("below", 0.01), 0.001, 0.001, PREDICTED),
        (Rule("below", 0.01), 0.011, 0.001, WITHIN_NOISE),
        (Rule("below", 0.01), 0.02, 0.001, CONTRARY),
        (Rule("above", 1.0, k=3.0), 1.25, 0.1, WITHIN_NOISE),  # k = 3: 1.25 - 0.3 < 1
        (Rule("above", 1.0), 1.0, 0.0, WITHIN_NOISE),  # on the bound, no noise: cannot tell
        (Rule("above", 1.0), 1.0 + 1e-9, 0.0, PREDICTED),
        (Rule("above", 1.0), math.nan, 0.1, NOT_MEASURED),
        (Rule("above", 1.0), None, 0.1, NOT_MEASURED),
        (Rule("above", 1.0), 2.0, math.inf, NOT_MEASURED),
        (None, 2.0, 0.1, NO_PREDICTION),
        # The tolerance: a side counts only beyond max(k noise, tolerance).
        (Rule("above", 1.0, k=3.0, tolerance=0.05), 0.992, 0.0025, WITHIN_NOISE),  # opt6 on run 1
        (Rule("above", 1.0, k=3.0, tolerance=0.05), 0.94, 0.0025, CONTRARY),
        (Rule("above", 1.0, k=3.0, tolerance=0.05), 1.04, 0.001, WITHIN_NOISE),
        (Rule("above", 1.0, k=3.0, tolerance=0.05), 1.09, 0.01, PREDICTED),
        (Rule("above", 1.0, k=3.0, tolerance=0.05), 1.09, 0.05, WITHIN_NOISE),  # the noise decides
        (Rule("below", 0.01, tolerance=0.005), 0.004, 1e-4, PREDICTED),
        (Rule("below", 0.01, tolerance=0.005), 0.006, 1e-4, WITHIN_NOISE),
    ],
)
def test_judge(rule, value, noise, expected):
    assert judge(rule, value, noise) == expected


def test_rules_refuse_nonsense():
    with pytest.raises(ValueError, match="above"):
        Rule("over", 1.0)
    with pytest.raises(ValueError, match="finite"):
        Rule("above", math.inf)
    with pytest.raises(ValueError, match="tolerance"):
        Rule("above", 1.0, tolerance=-0.1)


def test_speed_claims_need_the_run_to_run_tolerance():
    """Two consecutive cold reports put opt6's speed-up at 0.992 +- 0.0025 and 0.995 +- 0.0024:
    without a tolerance the first is "contrary", the second "within noise"."""
    assert SPEED.tolerance == 0.05 and SPEED.k == 3.0
    assert {judge(SPEED, 0.9921, 0.0025), judge(SPEED, 0.9951, 0.0024)} == {WITHIN_NOISE}
    timed = [c for c in CLAIMS if c.unit == "x faster"]
    assert len(timed) >= 8 and all(c.rule is SPEED for c in timed)


def test_a_measurement_carries_its_verdict():
    data = Measured("x", 3.0, 0.5, "detail").to_json(Rule("above", 1.0))
    assert data["verdict"] == PREDICTED and data["value"] == 3.0 and data["noise"] == 0.5


def test_registry_invariants():
    topics = {t.key for t in TOPICS}
    names = set(scenes.names())
    report_level = set(OPTIMISATION_CLAIMS.values()) | set(PIPELINE_CLAIMS)
    assert len(CLAIMS_BY_KEY) == len(CLAIMS)
    for claim in CLAIMS:
        assert claim.topic in topics, claim.key
        assert claim.items and all(1 <= i <= 35 for i in claim.items), claim.key
        assert claim.ab and claim.see and claim.question.endswith("?") and claim.measure and claim.noise
        if claim.page is None:
            assert claim.scenes and set(claim.scenes) <= names, claim.key
            assert claim.key in MEASURES, claim.key
        else:
            assert not claim.scenes and claim.key in report_level, claim.key
    assert set(MEASURES) == {c.key for c in CLAIMS if c.page is None}
    assert [c.key for c in claims_of_scene("cornell_box")][:2] == ["local_first_order", "global_expensive"]


def _normalised(text: str) -> str:
    flat = " ".join(re.sub(r"[*_„“\"\s]+", " ", text).replace("- ", " ").split())
    return flat.replace(" )", ")").replace("( ", "(")


def test_quotes_are_the_lecture_s_words():
    if not LECTURE.is_file():
        pytest.skip(f"the lecture is not at {LECTURE}")
    lecture = _normalised(LECTURE.read_text(encoding="utf-8"))
    for claim in CLAIMS:
        for fragment in claim.quote.split(" ... "):
            if fragment.startswith(("[", "(")):
                continue  # a formula the lecture typesets, or a remark marked as not the lecture's
            words = _normalised(fragment.split(" [")[0].split(" (Blinn")[0])
            assert words in lecture, (claim.key, words)


def test_every_rule_has_a_test_where_it_flips():
    """Each claim with a rule is named by a claim test (test_claims_raster/_reference), which
    measures it on its scene and on one where the verdict flips; the speed claims share one rule
    (SPEED), flipped by test_speed_rule_is_measurable_only_for_a_real_difference."""
    text = "".join(
        p.read_text(encoding="utf-8") for p in TESTS.glob("test_claims_*.py") if p.name != Path(__file__).name
    )
    for claim in CLAIMS:
        if claim.rule is None:
            continue
        if claim.rule is SPEED:
            assert "test_speed_rule_is_measurable_only_for_a_real_difference" in text
            continue
        assert f'"{claim.key}"' in text, f"no flip test names {claim.key}"
