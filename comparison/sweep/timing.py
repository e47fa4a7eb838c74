"""The one timing protocol of the report: warm-up calls, then the median of timed repeats.

Both renderers are timed by :func:`time_call` in the same process and run, from scene to image
(the rasterizer includes tessellation; a reference includes Mitsuba's scene construction), with
``time.perf_counter`` wall-clock seconds.
"""

from __future__ import annotations

import platform
import statistics
import time
from dataclasses import dataclass

__all__ = ["Timing", "time_call"]


@dataclass(frozen=True)
class Timing:
    """seconds: median of ``samples`` (wall clock, s). samples: every timed repeat, in order.
    host: the machine that measured them (``platform.node()``; None in results written before it
    was recorded): times of different machines are not comparable."""

    seconds: float
    samples: tuple[float, ...]
    warmup: int
    host: str | None = None

    def to_dict(self) -> dict:
        return {
            "seconds": self.seconds,
            "samples": list(self.samples),
            "warmup": self.warmup,
            "host": self.host,
        }


def time_call(function, *, repeats: int, warmup: int = 1, max_seconds: float | None = None):
    """Call ``function()`` ``warmup`` times untimed, then ``repeats`` times timed.

    max_seconds: a budget for the timed repeats of one configuration: when the last warm-up call
    took t, only max(1, floor(max_seconds / t)) repeats (at most ``repeats``) are timed, so that a
    slow configuration (a 500k-triangle scene, a 64 spp Cornell box) does not dominate the run.
    Returns ``(result of the last call, Timing)``. The warm-up absorbs one-off costs (imports,
    JIT compilation, caches) that a user re-rendering a scene would not pay again.
    """
    if repeats < 1 or warmup < 0:
        raise ValueError(f"time_call: expected repeats >= 1 and warmup >= 0, got {repeats}, {warmup}")
    result = None
    last = None
    for _ in range(warmup):
        start = time.perf_counter()
        result = function()
        last = time.perf_counter() - start
    if max_seconds is not None and last is not None and last > 0:
        repeats = max(1, min(repeats, int(max_seconds // last)))
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        samples.append(time.perf_counter() - start)
    return result, Timing(statistics.median(samples), tuple(samples), warmup, platform.node())
