"""Stability of sweeps: relative jumps between neighbours and finite bounded images.

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

import numpy as np


def max_relative_jump(values: np.ndarray, *, floor: float = 1e-12) -> tuple[float, int]:
    """Largest relative change between neighbouring entries of a sweep.

    values: (K, ...) results along the sweep (axis 0), e.g. one number or one image per parameter
    value. The jump between entries i and i+1 is |v_{i+1} - v_i| / max(|v_i|, |v_{i+1}|, floor),
    maximised over the remaining axes: symmetric, in [0, 2], 1 when a value drops to 0, 2 on a sign
    flip. Returns (jump, i) for the worst step i -> i+1. A NaN or Inf anywhere is the worst
    possible result: (inf, index of the first entry holding it). K < 2 gives (0.0, 0).
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 0:
        raise ValueError("max_relative_jump: expected a sweep (K, ...) of values")
    v = v.reshape(v.shape[0], -1)
    bad = ~np.isfinite(v)
    if bad.any():
        return float("inf"), int(np.flatnonzero(bad.any(axis=1))[0])
    if v.shape[0] < 2:
        return 0.0, 0
    a, b = v[:-1], v[1:]
    jump = np.abs(b - a) / np.maximum(np.maximum(np.abs(a), np.abs(b)), floor)
    per_step = jump.max(axis=1)
    i = int(np.argmax(per_step))
    return float(per_step[i]), i


def is_finite_bounded(array: np.ndarray, bound: float, *, lower: float | None = None) -> bool:
    """True when every entry is finite and within [lower, bound] (lower defaults to -bound).

    For radiance images pass lower=0 to also require non-negative values.
    """
    a = np.asarray(array, dtype=np.float64)
    low = -float(bound) if lower is None else float(lower)
    return bool(np.all(np.isfinite(a)) and np.all(a <= bound) and np.all(a >= low))
