"""Radiometry shared by both sides: the unit mappings and normalisations between the empirical
model (``localillum``) and the physical reference (``reference``), each written once.

Units (``docs/CONVENTIONS.md``): a scene gives a point, spot or directional light's *empirical*
intensity I_p, defined so that the local model's diffuse term k_d I_p (n.l) / d^2 is the radiance
[W m^-2 sr^-1] that a Lambertian surface of albedo k_d reflects. With the BRDF k_d / pi this holds
for a physical light of

* radiant intensity I = pi I_p [W/sr] (point and spot lights, :func:`radiant_intensity`);
* irradiance E = pi I_p [W/m^2] at normal incidence (directional lights, :func:`irradiance`).

Specular lobes (``Material.specular``, exponent n >= 0, dimensionless): the *physical* lobes are
the modified Phong lobe k_s (n+2)/(2 pi) cos^n(alpha) and the normalised Blinn-Phong lobe
k_s (n+8)/(8 pi) cos^n(theta_h) [1/sr] (:func:`lobe_normalization`); times E = pi I_p (n.l) / d^2
they are k_s (n+2)/2 (r.v)^n (n.l) I_p / d^2 and k_s (n+8)/8 (n.h)^n (n.l) I_p / d^2, the
rasterizer's ``physical`` normalisation (:func:`lobe_peak_factor`). The *classic* lobe k_s (.)^n
(no cos(theta_i), no normalisation) has no reciprocal BRDF; the reference replaces it by the
physical lobe of the same shape and the same peak at normal incidence (:func:`physical_k_s`).

Independent checks stay separate ON PURPOSE and do not import this module: the GLSL shader in
``peers/``, the Mitsuba BSDF kernels in ``reference/bsdfs.py`` and the closed forms in ``tests/``
write these formulas again, so that an error here cannot hide by being shared by the code under
test and its check.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np

__all__ = [
    "REC709_LUMINANCE",
    "classic_to_physical_factor",
    "empirical_intensity",
    "irradiance",
    "lobe_normalization",
    "lobe_peak_factor",
    "physical_k_s",
    "radiant_intensity",
]

#: Rec. 709 / sRGB weights of linear R, G, B in the luminance Y (dimensionless; sum 1).
REC709_LUMINANCE: tuple[float, float, float] = (0.2126, 0.7152, 0.0722)

# The one constant of each lobe: normalisation (n + c) / (c pi) [1/sr].
_LOBE_CONSTANT = {"phong": 2.0, "blinn": 8.0}


def _lobe_constant(specular: str) -> float:
    try:
        return _LOBE_CONSTANT[specular]
    except KeyError:
        raise ValueError(
            f"radiometry: specular model must be one of {', '.join(_LOBE_CONSTANT)}, got {specular!r}"
        ) from None


def radiant_intensity(i_p: np.ndarray | float) -> np.ndarray:
    """I = pi I_p [W/sr] of a point or spot light of empirical intensity ``i_p`` (RGB (3,) or any
    shape, float64 out)."""
    return math.pi * np.asarray(i_p, dtype=np.float64)


def empirical_intensity(intensity: np.ndarray | float) -> np.ndarray:
    """I_p = I / pi: the empirical intensity of a point emitter of radiant intensity ``intensity``
    [W/sr] (any shape, float64 out); the inverse of :func:`radiant_intensity`."""
    return np.asarray(intensity, dtype=np.float64) / math.pi


def irradiance(i_p: np.ndarray | float) -> np.ndarray:
    """E = pi I_p [W/m^2] (at normal incidence) of a directional light of empirical intensity
    ``i_p`` (any shape, float64 out)."""
    return math.pi * np.asarray(i_p, dtype=np.float64)


def lobe_normalization(specular: str, n: float) -> float:
    """(n+2)/(2 pi) (``"phong"``, modified Phong) or (n+8)/(8 pi) (``"blinn"``, normalised
    Blinn-Phong) [1/sr]: the factor of k_s cos^n in the physical BRDF."""
    c = _lobe_constant(specular)
    return (n + c) / (c * math.pi)


@overload
def lobe_peak_factor(specular: str, n: float) -> float: ...


@overload
def lobe_peak_factor(specular: str, n: np.ndarray) -> np.ndarray: ...


def lobe_peak_factor(specular: str, n: np.ndarray | float) -> np.ndarray | float:
    """(n+2)/2 (``"phong"``) or (n+8)/8 (``"blinn"``), dimensionless: pi times
    :func:`lobe_normalization`, the factor of k_s (.)^n (n.l) I_p / d^2 in the empirical units
    (``n`` a float or an array of exponents; same type out)."""
    c = _lobe_constant(specular)
    return (n + c) / c


def classic_to_physical_factor(specular: str, n: float) -> float:
    """2/(n+2) (Phong) or 8/(n+8) (Blinn), dimensionless: k_s' / k_s of the physical lobe with the
    classic lobe's shape and its peak at normal incidence (1 / :func:`lobe_peak_factor`)."""
    c = _lobe_constant(specular)
    return c / (n + c)


def physical_k_s(k_s: np.ndarray, k_d: np.ndarray, specular: str, n: float) -> tuple[np.ndarray, bool]:
    """The classic-to-physical conversion of a material's specular coefficient.

    k_s, k_d: (3,) RGB reflectance coefficients (dimensionless); specular: ``"phong"`` or
    ``"blinn"``; n: the exponent. Returns (k_s', lowered): k_s' = :func:`classic_to_physical_factor`
    x k_s (same lobe shape, same peak at normal incidence), lowered per channel to 1 - k_d (floored
    at 0) where needed so that k_d + k_s' <= 1 (energy conservation); ``lowered`` says whether any
    channel was. (3,) float64. Away from normal incidence the classic lobe is 1/cos(theta_i) times
    brighter: the conversion is an approximation, recorded as such by ``reference.translate``.
    """
    k_s = np.asarray(k_s, dtype=np.float64)
    k_d = np.asarray(k_d, dtype=np.float64)
    scaled = k_s * classic_to_physical_factor(specular, n)
    k_s_physical = np.minimum(scaled, np.maximum(1.0 - k_d, 0.0))
    return k_s_physical, bool(np.any(k_s_physical < scaled))
