"""The budget pick of a sweep, with timing noise taken into account (issue 12, item 4).

The fastest configuration within the error budget is decided by the median of at most 3 timed
repeats; two configurations a fraction of a millisecond apart (local vs non-local viewer) are not
told apart by that. Here each point's time carries an interval, the range of its timed repeats
(a point timed once has no interval: :attr:`BudgetPick.single_repeat` lists it), and among the
configurations within budget whose interval overlaps the fastest one's, the *simplest* model is
picked (:func:`complexity`: rasterizer before path tracing, flat < Gouraud < Phong, non-local
before local viewer, fewer area-light samples, coarser tessellation, fewer spp, direct before GI).

The pick also says whether any rasterizer configuration meets the budget at all, and which is the
rasterizer's best (lowest error).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["BudgetPick", "TimedPoint", "complexity", "pick_within_budget", "timing_interval", "within_budget"]

_SHADING_RANK = {"flat": 0, "gouraud": 1, "phong": 2}
_INTEGRATOR_RANK = {"unshadowed": 0, "direct": 1, "gi": 2}


class TimedPoint(Protocol):
    """What the pick reads of a sweep point (:class:`comparison.sweep.points.SweepPoint`)."""

    # Read-only members: the points are frozen dataclasses.
    @property
    def renderer(self) -> str: ...
    @property
    def params(self) -> Mapping[str, Any]: ...
    @property
    def seconds(self) -> float: ...
    @property
    def relmse(self) -> float: ...
    @property
    def timing(self) -> Any: ...


def within_budget(point: TimedPoint, budget: float, topic_limit: float | None = None) -> bool:
    """The point meets the budget: relMSE <= ``budget`` and, where the scene's study sets a topic
    budget (``topic_limit``: :mod:`comparison.sweep.topic_budget`), its ``topic_error`` <= the limit (a
    point whose topic error could not be measured does not meet it)."""
    if not point.relmse <= budget:
        return False
    if topic_limit is None:
        return True
    topic = getattr(point, "topic_error", None)
    return topic is not None and topic <= topic_limit


def timing_interval(point: TimedPoint) -> tuple[float, float]:
    """(low, high) seconds: the range of the point's timed repeats; (t, t) without repeats."""
    samples = tuple(getattr(point.timing, "samples", ()) or ())
    if len(samples) < 2:
        return point.seconds, point.seconds
    return float(min(samples)), float(max(samples))


def complexity(point: TimedPoint) -> tuple[float, ...]:
    """Sort key, simpler model first (module docstring)."""
    p = point.params
    return (
        0.0 if point.renderer == "rasterizer" else 1.0,
        float(_SHADING_RANK.get(str(p.get("shading")), 3)),
        1.0 if p.get("local_viewer") else 0.0,
        float(p.get("area_light_samples") or 0),
        float(p.get("tessellation") or 0),
        float(_INTEGRATOR_RANK.get(str(p.get("integrator")), 3)),
        float(p.get("spp") or 0),
    )


@dataclass(frozen=True)
class BudgetPick:
    """The budget pick of a sweep (indices into its points).

    index: the pick (None: nothing meets the budget); fastest: the fastest point within budget
    (by median time); tied: the points within budget whose timing interval overlaps the fastest
    one's (the pick is the simplest of them); rasterizer_meets: some rasterizer point is within
    budget; rasterizer_best: the rasterizer point of lowest error (None without rasterizer points);
    single_repeat: points timed only once (their interval is unknown); reason: one sentence.
    """

    index: int | None
    fastest: int | None
    tied: tuple[int, ...]
    rasterizer_meets: bool
    rasterizer_best: int | None
    single_repeat: tuple[int, ...]
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "fastest": self.fastest,
            "tied": list(self.tied),
            "rasterizer_meets": self.rasterizer_meets,
            "rasterizer_best": self.rasterizer_best,
            "single_repeat": list(self.single_repeat),
            "reason": self.reason,
        }


def pick_within_budget(
    points: Sequence[TimedPoint],
    budget: float,
    labels: Sequence[str] | None = None,
    topic_limit: float | None = None,
) -> BudgetPick:
    """The simplest configuration within budget (:func:`within_budget`) whose time is within
    noise of the fastest's."""
    names = list(labels) if labels is not None else [f"#{i}" for i in range(len(points))]
    ok = [i for i, p in enumerate(points) if within_budget(p, budget, topic_limit)]
    rast = [i for i, p in enumerate(points) if p.renderer == "rasterizer"]
    rast_best = min(rast, key=lambda i: (points[i].relmse, i)) if rast else None
    rast_meets = any(points[i].renderer == "rasterizer" for i in ok)
    single = tuple(
        i
        for i, p in enumerate(points)
        if len(getattr(p.timing, "samples", ()) or ()) < 2 and p.timing is not None
    )
    if not ok:
        return BudgetPick(None, None, (), False, rast_best, single, "no configuration meets the budget")
    fastest = min(ok, key=lambda i: (points[i].seconds, points[i].relmse, i))
    f_low, f_high = timing_interval(points[fastest])
    tied = tuple(
        i for i in ok if timing_interval(points[i])[0] <= f_high and timing_interval(points[i])[1] >= f_low
    )
    pick = min(tied, key=lambda i: (complexity(points[i]), points[i].seconds, i))
    if pick == fastest:
        reason = f"{names[pick]} is the fastest configuration within the budget"
        if len(tied) > 1:
            reason += " and the simplest of those within timing noise of it"
    else:
        reason = (
            f"{names[fastest]} has the lowest median time, but {names[pick]} is within its timing "
            "noise (the ranges of their timed repeats overlap) and is the simpler model"
        )
    return BudgetPick(pick, fastest, tied, rast_meets, rast_best, single, reason + ".")
