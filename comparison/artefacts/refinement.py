"""Refinement: when does "refine the triangulation" stop paying?

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RefinementKnee:
    """Result of :func:`refinement_knee`.

    level: the level at which refining stops paying (an entry of ``levels``); index: its position
    in the sorted levels. gain_per_doubling: (K-1,) relative error reduction per doubling of the
    level (or of the cost), one per step. reached: False when every step still paid (level is then
    the finest level tried). reason: "noise floor", "gain below threshold" or "not reached".
    """

    level: float
    index: int
    gain_per_doubling: np.ndarray
    reached: bool
    reason: str


def _gain(error_coarse: float, error_fine: float, cost_ratio: float) -> float:
    """Fraction of the error removed per doubling of x between two levels (0 errors: no gain)."""
    if error_coarse <= 0:
        return 0.0
    return 1.0 - (error_fine / error_coarse) ** (1.0 / math.log2(cost_ratio))


def refinement_knee(
    levels: Sequence[float],
    errors: Sequence[float],
    costs: Sequence[float] | None = None,
    *,
    min_gain: float = 0.1,
    noise_floor: float | None = None,
) -> RefinementKnee:
    """The level at which refining the triangulation stops paying.

    Rule: sort by level. For each step i -> i+1 the gain per doubling is
    g_i = 1 - (e_{i+1}/e_i)^(1 / log2(x_{i+1}/x_i)), the fraction of the error removed per doubling
    of x, where x is the level, or the cost when ``costs`` are given (so a step that costs 4x must
    remove more error to pay). The knee is the first level i at which either its error is already at
    or below ``noise_floor`` (e.g. the reference's noise: further gains cannot be shown), or no
    finer level j pays: the gain per doubling from i to j, 1 - (e_j/e_i)^(1 / log2(x_j/x_i)), is
    below ``min_gain`` (default 10 % per doubling; negative gains, i.e. the error grew, count as not
    paying) for every j > i. Looking past the next step matters where the error plateaus or rises
    before it falls (shading_lowpoly: a flat t4 -> t8 step that gains nothing, then t64 10x better;
    issue 12, item 7). If every level has a finer one that pays, the knee is not reached and the
    finest level is returned with reached = False. ``gain_per_doubling`` stays the next-step gain.

    levels: (K,) > 0 distinct; errors: (K,) >= 0 finite; costs: (K,) > 0 increasing with level.
    """
    n = np.asarray(levels, dtype=np.float64).reshape(-1)
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if n.size < 2 or e.shape != n.shape:
        raise ValueError(f"refinement_knee: expected >= 2 levels and as many errors, got {n.size}, {e.size}")
    if not (np.all(np.isfinite(n)) and np.all(n > 0)) or np.unique(n).size != n.size:
        raise ValueError("refinement_knee: levels must be finite, > 0 and distinct")
    if not (np.all(np.isfinite(e)) and np.all(e >= 0)):
        raise ValueError(f"refinement_knee: errors must be finite and >= 0, got {e.tolist()}")
    order = np.argsort(n)
    n, e = n[order], e[order]
    if costs is None:
        x = n
    else:
        x = np.asarray(costs, dtype=np.float64).reshape(-1)
        if x.shape != n.shape or not (np.all(np.isfinite(x)) and np.all(x > 0)):
            raise ValueError("refinement_knee: costs must be finite, > 0, one per level")
        x = x[order]
        if np.any(np.diff(x) <= 0):
            raise ValueError("refinement_knee: costs must increase with the level")
    doublings = np.log2(x[1:] / x[:-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(e[:-1] > 0, e[1:] / np.where(e[:-1] > 0, e[:-1], 1.0), 1.0)
        gain = 1.0 - ratio ** (1.0 / doublings)
    for i in range(n.size):
        if noise_floor is not None and e[i] <= noise_floor:
            return RefinementKnee(float(n[i]), i, gain, True, "noise floor")
        pays_later = any(_gain(e[i], e[j], x[j] / x[i]) >= min_gain for j in range(i + 1, n.size))
        if i < gain.size and not pays_later:
            return RefinementKnee(float(n[i]), i, gain, True, "gain below threshold")
    return RefinementKnee(float(n[-1]), n.size - 1, gain, False, "not reached")
