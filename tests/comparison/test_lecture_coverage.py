"""docs/lecture-coverage.md is the claims registry's coverage table (issue 21, acceptance), not a
hand-written one: the file must equal what comparison.course.coverage derives."""

from __future__ import annotations

from pathlib import Path

from comparison.course import coverage as cov
from comparison.course.lecture import ITEMS
from comparison.course.registry import CLAIMS

ROOT = Path(__file__).resolve().parents[2]


def test_the_coverage_file_is_generated_from_the_registry():
    text = (ROOT / "docs" / "lecture-coverage.md").read_text(encoding="utf-8")
    assert text == cov.coverage_markdown(), "run: PYTHONPATH=. python3 tools/lecture_coverage.py"


def test_the_lecture_has_35_items_each_with_a_status():
    assert [i.number for i in ITEMS] == list(range(1, 36))
    table = cov.coverage()
    assert len(table) == 35 and {e.status for e in table} <= {"covered", "partly", "missing"}
    assert all(e.claims for e in table if e.status != "missing")


def test_an_item_whose_claim_is_not_measured_is_not_covered(monkeypatch):
    # drop the measures of the view-dependence claims: items 7 and 11 lose their only measured
    # claim and must fall to "partly", not stay "covered"
    measures = {k: v for k, v in cov.MEASURES.items() if "view" not in k}
    monkeypatch.setattr(cov, "MEASURES", measures)
    status = {e.item.number: e.status for e in cov.coverage()}
    assert status[11] == "partly" and status[7] == "partly"
    assert status[10] == "covered"
    # no claim at all: missing
    monkeypatch.setattr(cov, "CLAIMS", tuple(c for c in CLAIMS if 24 not in c.items))
    assert {e.item.number: e.status for e in cov.coverage()}[24] == "missing"
