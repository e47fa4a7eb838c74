"""Depth cueing (stage 6.4): the lecture's blend of a surface's radiance toward a background colour
with distance from the eye (OpenGL's linear fog is a special case)."""

from __future__ import annotations

import numpy as np

from .falloff import ATTENUATION_FLOOR
from .scene import DepthCue
from .vector_math import power

__all__ = ["depth_cue"]


def depth_cue(L: np.ndarray, depth: np.ndarray, cue: DepthCue) -> np.ndarray:
    """The lecture's depth cueing I' = s0 I + (1 - s0) I_b, s0 linear in depth or, with
    ``cue.power`` = (a, n, b), the lecture's general s0 = min(1, 1 / (a d^n + b)).

    L: (..., 3) float64 linear RGB radiance. depth: (...) float64 view depth (distance along the
    view axis, scene units; +inf allowed, e.g. for background). cue: s0 goes linearly from
    ``cue.s_front`` at ``cue.front`` to ``cue.s_back`` at ``cue.back`` and is held constant
    outside; I_b = ``cue.colour``. OpenGL's linear fog is s_front = 1, s_back = 0, front = start,
    back = end (with c = |z_eye|). Returns a new (..., 3) float64 array.
    """
    L = np.asarray(L, dtype=np.float64)
    depth = np.asarray(depth, dtype=np.float64)
    if L.shape[-1:] != (3,) or depth.shape != L.shape[:-1]:
        raise ValueError(f"depth_cue: expected L (..., 3) and depth (...), got {L.shape} and {depth.shape}")
    if np.isnan(depth).any():
        raise ValueError("depth_cue: depth contains NaN")
    colour = np.asarray(cue.colour, dtype=np.float64)
    if cue.power is not None:
        # The lecture's "fog = I/(a d^n + b)": s0 = min(1, 1/(a d^n + b)).
        a, exponent, b = cue.power
        with np.errstate(over="ignore"):
            denominator = a * power(np.maximum(depth, 0.0), exponent) + b
        s0 = np.minimum(1.0, 1.0 / np.maximum(denominator, ATTENUATION_FLOOR))
        fogged: np.ndarray = s0[..., None] * L + (1.0 - s0)[..., None] * colour
        return fogged
    if not cue.back > cue.front:
        raise ValueError(f"depth_cue: expected back > front, got front {cue.front}, back {cue.back}")
    t = np.clip((depth - cue.front) / (cue.back - cue.front), 0.0, 1.0)
    s0 = cue.s_front + (cue.s_back - cue.s_front) * t
    cued: np.ndarray = s0[..., None] * L + (1.0 - s0)[..., None] * colour
    return cued
