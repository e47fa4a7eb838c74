"""A speed-up with its interval: interleaved timed pairs, repeated until the interval excludes 1
or a stated cap (issue 21, scope 3).

One timed pair is one call of each side, the order alternating from pair to pair (ABBA...), so
that a drift of the machine's speed (a loaded, shared machine) falls on both sides alike. The
timed quantity is the sum of the named pipeline stages (``Image.timings``: the stage an
optimisation acts on, where its effect is not diluted by the rest of the frame), or the whole
call without stages; the frame's own speed-up is estimated from the same pairs beside it. The
speed-up is exp(median of the log ratios t_without / t_with) and its standard error, robust to
the odd slow call, is 1.4826 MAD / sqrt(pairs) x 1.2533 (the median's efficiency against the
mean) on the log scale, times the speed-up. After each look (``looks`` pairs: 12, 24, 48, 96, 192
by default; a median and a MAD of fewer pairs are too unsteady to stop on) the repeats stop when the
interval speed-up +- ``k`` standard errors lies wholly above or below 1, or when ``max_seconds``
of timing are spent; at the cap the page says "no measurable difference". Looking several times
at an interval raises the chance of a false "faster"; ``k`` = 3 at five looks keeps it under
1.5 % per optimisation (each look 0.27 %).

The interval holds the noise of one run's pairs, not the spread between runs (the machine's state,
other jobs, the CPU's clock): two consecutive cold reports on this 2-core machine gave the same
speed-ups up to 4.8 % apart (flat vs Gouraud: 1.69 and 1.61, each with an interval of +-4 %). A
speed-up within :data:`SAME_SPEED` of 1 is therefore called "no difference of 5 % or more" even
where its interval excludes 1: a verdict that the next run can turn over is not one.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["LOOKS", "SAME_SPEED", "SpeedUp", "paired_speedup"]

#: Pair counts after which the interval is looked at.
LOOKS = (12, 24, 48, 96, 192)
#: Speed-ups within this fraction of 1 are "no difference" (the module docstring: run-to-run spread).
SAME_SPEED = 0.05


@dataclass(frozen=True)
class SpeedUp:
    """speedup: exp(median log(t_without / t_with)) of the timed quantity (``stage``: the named
    stages' sum, "frame" for the whole call); noise: its standard error (module docstring); low /
    high: speedup x exp(-+ k se); pairs: timed pairs; stopped: "interval excludes 1" or "cap";
    seconds_without / seconds_with: median seconds per call (the frame); stage_without /
    stage_with: median seconds of the timed stages, None for the frame; frame_speedup,
    frame_low, frame_high: the frame's speed-up and interval from the same pairs; samples: the
    (without, with) timed seconds of every pair, in order."""

    speedup: float
    noise: float
    low: float
    high: float
    k: float
    pairs: int
    stopped: str
    seconds_without: float
    seconds_with: float
    stage: str | None = None
    stage_without: float | None = None
    stage_with: float | None = None
    frame_speedup: float | None = None
    frame_low: float | None = None
    frame_high: float | None = None
    samples: tuple[tuple[float, float], ...] = field(default=(), repr=False)

    @property
    def measurable(self) -> bool:
        return self.low > 1.0 or self.high < 1.0

    @property
    def direction(self) -> str:
        """ "faster" or "slower" (the interval excludes 1 and the speed-up is at least
        :data:`SAME_SPEED` away from it), "no difference of 5 % or more" (it excludes 1, within
        SAME_SPEED) or "no measurable difference" (the interval holds 1)."""
        if not self.measurable:
            return "no measurable difference"
        if self.low > 1.0 and self.speedup >= 1.0 + SAME_SPEED:
            return "faster"
        if self.high < 1.0 and self.speedup <= 1.0 - SAME_SPEED:
            return "slower"
        return f"no difference of {100 * SAME_SPEED:g} % or more"

    def statement(self) -> str:
        what = f"{self.stage} stage" if self.stage else "frame"
        interval = f"{what} {self.speedup:.3g} x ({self.low:.3g}-{self.high:.3g}, +-{self.k:g} se, {self.pairs} pairs)"
        if not self.measurable:
            return f"no measurable difference: {interval}, stopped at the cap"
        return f"{self.direction}: {interval}"

    def to_json(self) -> dict[str, Any]:
        return {
            "speedup": self.speedup,
            "noise": self.noise,
            "low": self.low,
            "high": self.high,
            "k": self.k,
            "pairs": self.pairs,
            "stopped": self.stopped,
            "seconds_without": self.seconds_without,
            "seconds_with": self.seconds_with,
            "stage": self.stage,
            "stage_without": self.stage_without,
            "stage_with": self.stage_with,
            "frame_speedup": self.frame_speedup,
            "frame_low": self.frame_low,
            "frame_high": self.frame_high,
            "statement": self.statement(),
            "samples": [list(s) for s in self.samples],
        }


def _stage_seconds(result: Any, stages: Sequence[str]) -> float | None:
    """The sum of ``stages`` in the frame's ``timings`` (None when a stage is missing)."""
    timings = getattr(result, "timings", None)
    if not stages or not isinstance(timings, dict):
        return None
    present = [float(timings[s]) for s in stages if s in timings]
    return sum(present) if present else None


def _estimate(ratios: Sequence[float], k: float) -> tuple[float, float, float, float]:
    logs = np.log(np.asarray(ratios, np.float64))
    centre = float(np.median(logs))
    mad = float(np.median(np.abs(logs - centre)))
    se = 1.4826 * mad * 1.2533 / math.sqrt(logs.size)
    speedup = math.exp(centre)
    return speedup, speedup * se, math.exp(centre - k * se), math.exp(centre + k * se)


def paired_speedup(
    without: Callable[[int], Any],
    with_: Callable[[int], Any],
    *,
    k: float = 3.0,
    looks: Sequence[int] = LOOKS,
    max_seconds: float = 20.0,
    warmup: int = 1,
    stages: Sequence[str] = (),
    extra_with: float = 0.0,
) -> SpeedUp:
    """The speed-up of ``with_`` over ``without`` (module docstring).

    without, with_: called with the pair's index (a camera path can use it), each returning the
    frame (an ``Image``). stages: the stages of ``Image.timings`` whose sum is timed (empty: the
    whole call). extra_with: seconds added to every ``with_`` call and its timed stages (a
    one-off precomputation spread over the frames it serves). max_seconds: the cap on the timed
    calls (checked at each look; the first look is always completed).
    """
    if not looks or min(looks) < 2:
        raise ValueError(f"paired_speedup: expected looks >= 2 pairs, got {looks!r}")
    for i in range(warmup):
        without(i)
        with_(i)
    frames: list[tuple[float, float]] = []
    timed: list[tuple[float, float]] = []
    spent = 0.0
    estimate = None
    for look in sorted(looks):
        while len(frames) < look:
            i = len(frames)
            order = (0, 1) if i % 2 == 0 else (1, 0)
            seconds, stage_s = [0.0, 0.0], [0.0, 0.0]
            for side in order:
                start = time.perf_counter()
                frame = (without, with_)[side](i)
                seconds[side] = time.perf_counter() - start
                part = _stage_seconds(frame, stages)
                stage_s[side] = seconds[side] if part is None else part
            spent += seconds[0] + seconds[1]
            frames.append((seconds[0], seconds[1] + extra_with))
            timed.append((stage_s[0], stage_s[1] + extra_with))
        estimate = _estimate([a / b for a, b in timed], k)
        if estimate[2] > 1.0 or estimate[3] < 1.0 or spent >= max_seconds:
            break
    assert estimate is not None
    speedup, noise, low, high = estimate
    frame_speedup, _, frame_low, frame_high = _estimate([a / b for a, b in frames], k)
    stopped = "interval excludes 1" if (low > 1.0 or high < 1.0) else "cap"
    return SpeedUp(
        speedup,
        noise,
        low,
        high,
        k,
        len(frames),
        stopped,
        statistics.median(a for a, _ in frames),
        statistics.median(b for _, b in frames),
        "+".join(stages) or None,
        statistics.median(a for a, _ in timed) if stages else None,
        statistics.median(b for _, b in timed) if stages else None,
        frame_speedup,
        frame_low,
        frame_high,
        tuple(timed),
    )
