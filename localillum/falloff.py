"""How a light's intensity falls off: distance attenuation f_att and the spot-light cone.

* f_att = 1 for directional lights, 1 / (c1 + c2 d + c3 d^2) for point and spot lights (or the
  lecture's general 1 / (a d^n + b) where ``light.attenuation_power`` is set), min(., 1)
  when ``light.clamp``. The denominator is floored at 1e-30 so that f_att <= 1e30.
* Spot "warn" (OpenGL): max(-l.s, 0)^exponent where the angle between -l and the axis s is
  <= cutoff, 0 outside; cutoff >= 180 means no spot restriction. Spot "linear" (Mitsuba's
  ``spot``): 1 where theta <= beam_width, linear in the angle theta down to 0 at the cutoff.

The illumination model (``localillum.illumination``) multiplies both into each light's weight.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .scene import Light
from .vector_math import power

__all__ = ["ATTENUATION_FLOOR", "SPOT_FALLOFFS", "attenuation"]

# Floor of the attenuation denominator c1 + c2 d + c3 d^2 (keeps f_att <= 1e30, finite).
ATTENUATION_FLOOR = 1e-30


def _warn_falloff(cos_theta: np.ndarray, light: Light) -> np.ndarray:
    """OpenGL / Warn spot: max(cos theta, 0)^exponent inside the cutoff cone, 0 outside."""
    if light.cutoff >= 180.0:
        return np.ones_like(cos_theta)
    inside = cos_theta >= math.cos(math.radians(light.cutoff))
    factor = power(np.maximum(cos_theta, 0.0), light.exponent)
    factor[~inside] = 0.0
    return factor


def _linear_falloff(cos_theta: np.ndarray, light: Light) -> np.ndarray:
    """Mitsuba's spot: 1 inside beam_width, linear in angle to 0 at cutoff (half-angles, degrees)."""
    cos_beam = math.cos(math.radians(light.beam_width))
    cos_cutoff = math.cos(math.radians(light.cutoff))
    factor = (cos_theta >= cos_beam).astype(np.float64)
    # arccos only on the transition ring: it is the expensive part and most points are outside it.
    ring = np.flatnonzero((cos_theta < cos_beam) & (cos_theta > cos_cutoff))
    if ring.size:
        theta = np.degrees(np.arccos(np.clip(cos_theta[ring], -1.0, 1.0)))
        factor[ring] = np.clip((light.cutoff - theta) / (light.cutoff - light.beam_width), 0.0, 1.0)
    return factor


#: Spot falloff family: name -> f(cos_theta (N,), light) -> (N,) factor in [0, 1].
SPOT_FALLOFFS: dict[str, Callable[[np.ndarray, Light], np.ndarray]] = {
    "warn": _warn_falloff,
    "linear": _linear_falloff,
}


def attenuation(
    d: np.ndarray, light: Light, d_squared: np.ndarray | None = None, inv_d: np.ndarray | None = None
) -> np.ndarray:
    """f_att of a point or spot light at distances ``d`` (N,) float64, scene units.

    1 / (c1 + c2 d + c3 d^2), min(., 1) when ``light.clamp``; the denominator is floored at 1e-30
    (f_att <= 1e30). ``d_squared`` and ``inv_d`` (1/d) may pass what the caller already has;
    with (c1, c2, c3) = (0, 0, 1) f_att is then inv_d^2 (0 where the caller set inv_d = 0).
    With ``light.attenuation_power`` = (a, n, b) it is the lecture's 1 / (a d^n + b) instead.
    """
    c1, c2, c3 = (float(c) for c in light.attenuation)
    d2 = d * d if d_squared is None else d_squared
    if light.attenuation_power is not None:
        a, exponent, b = light.attenuation_power
        denominator = d2.copy() if exponent == 2.0 else power(np.array(d, dtype=np.float64), exponent)
        denominator *= a
        denominator += b
        np.maximum(denominator, ATTENUATION_FLOOR, out=denominator)
        f_att = np.reciprocal(denominator, out=denominator)
    elif (c1, c2, c3) == (0.0, 0.0, 1.0) and inv_d is not None:
        # The physical inverse square law: a multiply instead of a division.
        f_att = inv_d * inv_d
    else:
        denominator = c3 * d2
        if c2 != 0.0:
            denominator += c2 * d
        denominator += c1
        np.maximum(denominator, ATTENUATION_FLOOR, out=denominator)
        f_att = np.reciprocal(denominator, out=denominator)
    if light.clamp:
        np.minimum(f_att, 1.0, out=f_att)
    return f_att
