"""The lecture's claims as data (issue 21, scope 1): what each claim predicts, the number that
settles it, the rule, and the verdict of one measurement.

A :class:`Claim` quotes the lecture, asks the student the lecture's question (the topic pages show
it first and hide the answer behind a click), says what is measured and states its :class:`Rule`:
the lecture predicts that the measured value lies ``above`` or ``below`` a bound. A measurement is
a :class:`Measured` (value, its noise, how the noise was obtained, the A/B pair); :func:`judge`
turns it into one of :data:`VERDICTS`:

- "as the lecture predicts": the value is on the predicted side of the bound by more than
  ``Rule.k`` times its noise, and by more than ``Rule.tolerance`` (the spread between runs that
  the noise does not hold: timings; 0 elsewhere);
- "contrary to the lecture": it is on the other side by more than that;
- "within noise": the bound lies within ``k`` noise of the value: the measurement cannot tell;
- "no prediction": the claim only names a stage or a method (its rule is None); the page shows
  the measurement without a verdict and says so.

The noise of a number is the standard deviation of its estimate: Monte Carlo noise of the
reference propagated into it, the spread of timed repeats, or, for a deterministic rasterizer
measure, the resolution of the measure itself (stated with each claim's ``noise`` field).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "CONTRARY",
    "NOT_MEASURED",
    "NO_PREDICTION",
    "PREDICTED",
    "VERDICTS",
    "WITHIN_NOISE",
    "AbImage",
    "Claim",
    "Measured",
    "Rule",
    "judge",
]

PREDICTED = "as the lecture predicts"
CONTRARY = "contrary to the lecture"
WITHIN_NOISE = "within noise"
NO_PREDICTION = "no prediction"
NOT_MEASURED = "not measured"
VERDICTS = (PREDICTED, CONTRARY, WITHIN_NOISE, NO_PREDICTION, NOT_MEASURED)


@dataclass(frozen=True)
class Rule:
    """The lecture predicts ``value`` ``direction`` ("above" or "below") ``bound``; a side counts
    when it is more than ``k`` noise and more than ``tolerance`` (in the value's unit) away from
    the bound."""

    direction: str
    bound: float
    k: float = 2.0
    tolerance: float = 0.0

    def __post_init__(self) -> None:
        if self.direction not in ("above", "below"):
            raise ValueError(f"Rule.direction: expected 'above' or 'below', got {self.direction!r}")
        if not (math.isfinite(self.bound) and self.k > 0):
            raise ValueError(f"Rule: expected a finite bound and k > 0, got {self.bound}, {self.k}")
        if not (math.isfinite(self.tolerance) and self.tolerance >= 0):
            raise ValueError(f"Rule.tolerance: expected a finite number >= 0, got {self.tolerance}")

    def text(self, unit: str = "") -> str:
        unit = f" {unit}" if unit else ""
        beyond = f" and {self.tolerance:g}{unit}" if self.tolerance else ""
        return (
            f"the lecture predicts a value {self.direction} {self.bound:g}{unit} "
            f"(by more than {self.k:g} noise{beyond})"
        )


@dataclass(frozen=True)
class Claim:
    """One claim of the lecture.

    key: identifier (anchors, JSON); topic: a :data:`comparison.course.topics.TOPICS` key; items: numbers
    of the lecture's items (:mod:`comparison.course.lecture`) it settles; quote: the lecture's words
    (fragments joined by " ... ", formulas transliterated in brackets); question: what the student
    is asked to predict; measure: what is measured, in one sentence; unit: of the value; noise: how
    the value's noise is obtained; rule: the prediction (None: nothing to predict, the item names
    a stage or a method); scenes: built-in scenes measuring it, or () for a report-level page;
    page: the report page of a report-level claim (relative to the report folder); ab: labels of
    the images of its A/B pair, in order; see: the one-line "what you should see" caption.
    """

    key: str
    topic: str
    items: tuple[int, ...]
    quote: str
    question: str
    measure: str
    unit: str
    noise: str
    rule: Rule | None
    scenes: tuple[str, ...]
    ab: tuple[str, ...]
    see: str
    page: str | None = None


@dataclass(frozen=True)
class AbImage:
    """One image of an A/B pair: its label, PNG (relative to the page that measured it) and size
    (width, height) [px], or None where unknown."""

    label: str
    png: str
    size: tuple[int, int] | None = None

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"label": self.label, "png": self.png}
        if self.size is not None:
            data["size"] = list(self.size)
        return data


@dataclass(frozen=True)
class Measured:
    """One measurement of a claim: ``value`` (in the claim's unit) and ``noise`` (the standard
    deviation of its estimate, >= 0), ``detail``: one or two sentences with the numbers behind
    it; ``images``: the A/B pair (as many as ``Claim.ab``); ``extra``: further numbers (JSON)."""

    claim: str
    value: float | None
    noise: float
    detail: str
    images: tuple[AbImage, ...] = ()
    extra: Mapping[str, Any] = field(default_factory=dict)

    def verdict(self, rule: Rule | None) -> str:
        return judge(rule, self.value, self.noise)

    def to_json(self, rule: Rule | None) -> dict[str, Any]:
        return {
            "claim": self.claim,
            "value": self.value,
            "noise": self.noise,
            "detail": self.detail,
            "images": [i.to_json() for i in self.images],
            "extra": dict(self.extra),
            "verdict": self.verdict(rule),
        }


def judge(rule: Rule | None, value: float | None, noise: float) -> str:
    """The verdict of ``value`` +- ``noise`` under ``rule`` (module docstring)."""
    if rule is None:
        return NO_PREDICTION
    if value is None or not math.isfinite(value) or not math.isfinite(noise) or noise < 0:
        return NOT_MEASURED
    margin = max(rule.k * noise, rule.tolerance)
    above, below = value - margin > rule.bound, value + margin < rule.bound
    if rule.direction == "above":
        return PREDICTED if above else CONTRARY if below else WITHIN_NOISE
    return PREDICTED if below else CONTRARY if above else WITHIN_NOISE


def claim_index(claims: Sequence[Claim]) -> dict[str, Claim]:
    """key -> claim; raises ValueError on a repeated key."""
    index: dict[str, Claim] = {}
    for claim in claims:
        if claim.key in index:
            raise ValueError(f"claim {claim.key!r} registered twice")
        index[claim.key] = claim
    return index
