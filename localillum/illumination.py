"""Illumination stage: the local (empirical) lighting model evaluated at shaded points.

The shading stage calls :func:`illuminate` at the vertices (Gouraud), at the pixels (Phong shading)
or at one point per face (flat). For N points it returns the reflected radiance

    L = k_a I_a + sum_lights f_att * spot * lobe * I_p * [k_d (n.l)^+ + specular]

with, per material (``localillum.database.MaterialTable``):

* ``classic`` normalisation (the lecture's / OpenGL's): specular = k_s (r.v)^n ("phong") or
  k_s (n.h)^n ("blinn"), only where n.l > 0 (OpenGL's f_i), r = 2 (n.l) n - l, h = normalize(l + v);
* ``physical`` normalisation: specular = k_s (n+2)/2 (r.v)^n (n.l) (modified Phong of Lafortune &
  Willems) or k_s (n+8)/8 (n.h)^n (n.l) (normalised Blinn-Phong). With I = pi I_p these are exactly
  the BSDF f = k_d/pi + k_s (n+2)/(2 pi) cos^n times E = I cos(theta_i)/d^2 that the Mitsuba side
  renders (``localillum.radiometry``).

Conventions and decisions (tested in ``tests/localillum/test_illumination.py``):

* l points from the surface point toward the light; a directional light has l = -direction
  (``direction`` is the way light travels). v points toward the viewer.
* Exponents: bases are clamped to 0 first, then raised to n; n = 0 gives 1 everywhere on the lit
  side (n.l > 0), including where the base clamps to 0 (GL's pow(max(dot, 0), 0) = 1; not Mesa's
  (n.l)^(n.l) quirk). The same rule holds for the Warn spot exponent inside the cutoff.
* f_att = 1 for directional lights, 1 / (c1 + c2 d + c3 d^2) for point and spot lights (or the
  lecture's general 1 / (a d^n + b) where ``light.attenuation_power`` is set), min(., 1)
  when ``light.clamp``. The denominator is floored at 1e-30 so that f_att <= 1e30 (reached only
  with tiny attenuation coefficients; physical 1/d^2 at d >= ``min_distance`` stays exact).
* A light closer to the point than ``min_distance`` (default 1e-12 scene units, e.g. the light
  exactly at the point) contributes nothing: l is undefined there and 1/d^2 has no finite limit.
* Spot "warn" (OpenGL): max(-l.s, 0)^exponent where the angle between -l and the axis s is
  <= cutoff, 0 outside; cutoff >= 180 means no spot restriction (factor 1, as in OpenGL).
  Spot "linear" (Mitsuba's ``spot``): 1 where theta <= beam_width, (cutoff - theta) /
  (cutoff - beam_width) between (linear in the angle theta), 0 where theta >= cutoff.
* A point light with ``light.normal`` (a sample of an expanded area light) emits a cosine lobe,
  front side only: lobe = max(0, normal . (-l)); lobe = 1 for all other lights.
* Zero normals (degenerate geometry) give n.l = 0: ambient only, finite. The half vector at
  l = -v is undefined: n.h is taken as 0 there.
* Two-sided lighting: where ``two_sided_flip`` is True the normal is negated before lighting
  (OpenGL's two-sided lighting; the caller decides which points are seen from their back).
* Non-finite inputs raise ``ValueError`` naming the argument; the output is then always finite.

Lecture optimisations that are real in NumPy: specular terms are evaluated only at the lit points
of materials with k_s != 0; with a non-local viewer (``v_constant``) and a directional light the
half vector h is computed once; grey lights accumulate scalar weights (one multiply per point, not
three); a spot's in-cone test runs first and the rest of its terms only inside the cone; a
single-material batch uses broadcast coefficients instead of per-point gathers. The first four can
be switched off (``light_constants``, ``skip_zero_specular``) to measure what they save; the
image stays the same (bit for bit, except h: to 1e-12). All
arithmetic is float64 and deterministic: points are evaluated in chunks (``chunk_size``) so that
temporaries stay in cache, vectors are handled as three component arrays (NumPy is slow on a
trailing axis of length 3), and dot products are summed in a fixed order (no BLAS), so a point's
result does not depend on the chunking or on the other points.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

from .database import MaterialTable
from .radiometry import lobe_peak_factor
from .scene import DepthCue, Light

__all__ = ["SPECULAR_NORMALIZATION", "SPOT_FALLOFFS", "attenuation", "depth_cue", "illuminate"]

# Floor of the attenuation denominator c1 + c2 d + c3 d^2 (keeps f_att <= 1e30, finite).
_ATTENUATION_FLOOR = 1e-30
# |l + v| below which the half vector is undefined (l = -v); n.h is then taken as 0.
_HALF_VECTOR_EPS = 1e-12
_TERMS = ("all", "ambient_diffuse", "specular")

# A 3-vector as its components (NumPy is slow on a trailing axis of length 3): floats for one
# constant vector, or three (C,) float64 arrays with one value per point.
_Vec3 = tuple[float, float, float]
_Columns3 = tuple[np.ndarray, np.ndarray, np.ndarray]


def _warn_falloff(cos_theta: np.ndarray, light: Light) -> np.ndarray:
    """OpenGL / Warn spot: max(cos theta, 0)^exponent inside the cutoff cone, 0 outside."""
    if light.cutoff >= 180.0:
        return np.ones_like(cos_theta)
    inside = cos_theta >= math.cos(math.radians(light.cutoff))
    factor = _power(np.maximum(cos_theta, 0.0), light.exponent)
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

#: Specular lobe normalisation factor per (normalization, specular model), and whether the lobe
#: carries the cos(theta_i) = n.l factor of a BRDF times irradiance.
SPECULAR_NORMALIZATION: dict[tuple[str, str], tuple[Callable[[np.ndarray], np.ndarray], bool]] = {
    ("classic", "phong"): (lambda n: np.ones_like(n), False),
    ("classic", "blinn"): (lambda n: np.ones_like(n), False),
    ("physical", "phong"): (lambda n: lobe_peak_factor("phong", n), True),
    ("physical", "blinn"): (lambda n: lobe_peak_factor("blinn", n), True),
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
        denominator = d2.copy() if exponent == 2.0 else _power(np.array(d, dtype=np.float64), exponent)
        denominator *= a
        denominator += b
        np.maximum(denominator, _ATTENUATION_FLOOR, out=denominator)
        f_att = np.reciprocal(denominator, out=denominator)
    elif (c1, c2, c3) == (0.0, 0.0, 1.0) and inv_d is not None:
        # The physical inverse square law: a multiply instead of a division.
        f_att = inv_d * inv_d
    else:
        denominator = c3 * d2
        if c2 != 0.0:
            denominator += c2 * d
        denominator += c1
        np.maximum(denominator, _ATTENUATION_FLOOR, out=denominator)
        f_att = np.reciprocal(denominator, out=denominator)
    if light.clamp:
        np.minimum(f_att, 1.0, out=f_att)
    return f_att


def _require_finite(name: str, array: np.ndarray) -> None:
    # A sum is finite only if every element is (NaN and Inf propagate): one cheap reduction;
    # the exact test runs only when the sum is not finite (it may also just overflow).
    if array.size and not np.isfinite(array.sum()):
        bad = ~np.isfinite(array)
        if bad.any():
            row = int(np.argwhere(bad)[0][0]) if array.ndim > 1 else int(np.argmax(bad))
            raise ValueError(f"illuminate: {name} must be finite; row {row} is {array[row]!r}")


def _power(base: np.ndarray, exponent: float | np.ndarray) -> np.ndarray:
    """base^exponent for base >= 0 (already clamped), with x^0 = 1 (also for x = 0).

    ``base`` is a temporary of the caller and may be overwritten.

    A scalar integer exponent uses binary exponentiation (a few in-place multiplies, ~10x
    cheaper than ``np.power`` and exact for base 0 and 1); other exponents use ``np.power``.
    """
    if np.ndim(exponent) == 0:
        exponent = float(exponent)
        if exponent == 0.0:
            return np.ones_like(base)
        # k >= 1: a negative k never reaches 0 under >>= (-1 >> 1 == -1); np.power handles it.
        if 1.0 <= exponent <= 2.0**31 and exponent == int(exponent):
            k = int(exponent)
            result: np.ndarray | None = None
            square = base  # consumed: the caller passes a temporary
            while True:
                if k & 1:
                    if result is None:
                        if k == 1:
                            return square
                        result = square.copy()
                    else:
                        result *= square
                k >>= 1
                if not k:
                    assert result is not None  # k >= 1 has a highest set bit
                    return result
                np.multiply(square, square, out=square)
    with np.errstate(under="ignore"):
        powered: np.ndarray = np.power(base, exponent)
        return powered


@overload
def _dot3(x: _Vec3, y: _Vec3) -> float: ...
@overload
def _dot3(x: _Columns3, y: _Vec3 | _Columns3) -> np.ndarray: ...
@overload
def _dot3(x: _Vec3, y: _Columns3) -> np.ndarray: ...
def _dot3(x: _Vec3 | _Columns3, y: _Vec3 | _Columns3) -> float | np.ndarray:
    """x . y for vectors given as 3 components (arrays (C,) or floats); fixed summation order.

    Returns a (C,) array, or a float when both are constant vectors. Column-wise products keep
    the result bit-for-bit independent of chunking and BLAS (a matvec may reorder the sum).
    """
    result: float | np.ndarray = x[0] * y[0]
    result += x[1] * y[1]
    result += x[2] * y[2]
    return result


def _map3(function: Callable[[Any], np.ndarray], x: _Vec3 | _Columns3 | np.ndarray) -> _Columns3:
    """(function(x[0]), function(x[1]), function(x[2])): a 3-vector's components mapped."""
    return (function(x[0]), function(x[1]), function(x[2]))


def _material_arrays(materials: MaterialTable) -> dict[str, np.ndarray]:
    """Per-material tables (M,): specular presence, exponent, model, normalisation, cos flag."""
    shininess = np.asarray(materials.shininess, dtype=np.float64)
    count = np.asarray(materials.k_d).shape[0]
    for key in ("k_a", "k_d", "k_s"):
        values = np.asarray(getattr(materials, key), dtype=np.float64)
        if values.shape != (count, 3) or not np.all(np.isfinite(values)) or np.any(values < 0):
            raise ValueError(
                f"illuminate: materials.{key} must be ({count}, 3) finite values >= 0, got {values!r}"
            )
    if shininess.shape != (count,) or not np.all(np.isfinite(shininess)) or np.any(shininess < 0):
        raise ValueError(
            f"illuminate: materials.shininess must be ({count},) finite values >= 0, got {shininess!r}"
        )
    blinn = np.asarray(materials.blinn, dtype=bool)
    physical = np.asarray(materials.physical, dtype=bool)
    factor = np.ones_like(shininess)
    uses_cos = np.zeros(shininess.shape, dtype=bool)
    for (normalization, model), (norm, cos_flag) in SPECULAR_NORMALIZATION.items():
        select = (physical == (normalization == "physical")) & (blinn == (model == "blinn"))
        factor[select] = norm(shininess[select])
        uses_cos[select] = cos_flag
    return {
        "has_specular": np.any(np.asarray(materials.k_s) != 0.0, axis=1),
        "shininess": shininess,
        "blinn": blinn,
        "factor": factor,
        "uses_cos": uses_cos,
    }


def illuminate(
    p_world: np.ndarray,
    n_world: np.ndarray,
    v_world: np.ndarray | None,
    material_id: np.ndarray,
    materials: MaterialTable,
    lights: tuple[Light, ...],
    ambient: np.ndarray,
    *,
    two_sided_flip: np.ndarray | None = None,
    v_constant: np.ndarray | None = None,
    min_distance: float = 1e-12,
    chunk_size: int = 16384,
    check_finite: bool = True,
    visibility: np.ndarray | None = None,
    light_constants: bool = True,
    skip_zero_specular: bool = True,
    terms: str = "all",
) -> np.ndarray:
    """Reflected radiance of the local illumination model at N points.

    p_world: (N, 3) float64 world positions, scene units.
    n_world: (N, 3) float64 unit shading normals, world frame (zero rows allowed: ambient only).
    v_world: (N, 3) float64 unit vectors from each point toward the viewer, world frame; may be
        None when ``v_constant`` is given.
    material_id: (N,) integer index into ``materials``.
    materials: the scene's :class:`~localillum.database.MaterialTable` (M materials).
    lights: directional, point and spot :class:`~localillum.scene.Light` (area lights expanded
        by ``localillum.lights.expand_lights``; ambient light goes in ``ambient``).
    ambient: (3,) float64 I_a, linear RGB radiance.
    two_sided_flip: optional (N,) bool: negate n at these points before lighting (back side of
        a two-sided material, as decided by the caller).
    v_constant: optional (3,) unit world vector toward the viewer shared by all points (the
        non-local viewer); it then replaces ``v_world`` and lets h be computed once per
        directional light.
    min_distance: a point or spot light closer than this (scene units) contributes nothing.
    chunk_size: points evaluated at a time; temporaries stay in cache. The result does not
        depend on it (bit for bit): every point is computed by the same elementwise operations.
    check_finite: raise on NaN/Inf in the point arrays (the default). The renderer's shaders pass
        False: their inputs come from validated, clipped geometry, and the output stage still
        refuses to let a non-finite pixel through.
    visibility: optional (N, len(lights)) float64 in [0, 1]: the fraction of each light that
        reaches each point (shadows, ``localillum.shadows``); it scales both the diffuse and the
        specular term of that light. None: every light reaches every point (the local model).
    light_constants: the lecture's optimisation 2 (directional l and h once, grey lights in one
        channel, the spot in-cone early out); False evaluates them per point (same result).
    skip_zero_specular: optimisation 7, no specular work for k_s = 0; False evaluates it anyway.
    terms: "all", "ambient_diffuse" (no specular: the view-independent part, optimisation 8) or
        "specular" (only the view-dependent specular term).

    Returns L: (N, 3) float64 linear RGB radiance (C-contiguous), finite and >= 0.
    """
    p = np.asarray(p_world, dtype=np.float64)
    n = np.asarray(n_world, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"illuminate: p_world must have shape (N, 3), got {p.shape}")
    count = p.shape[0]
    if n.shape != p.shape:
        raise ValueError(f"illuminate: n_world must have shape {p.shape}, got {n.shape}")
    v = v_const = None
    if v_constant is not None:
        v_const = np.asarray(v_constant, dtype=np.float64)
        if v_const.shape != (3,):
            raise ValueError(f"illuminate: v_constant must have shape (3,), got {v_const.shape}")
        _require_finite("v_constant", v_const)
    else:
        if v_world is None:
            raise ValueError("illuminate: v_world is None and no v_constant was given")
        v = np.asarray(v_world, dtype=np.float64)
        if v.shape != p.shape:
            raise ValueError(f"illuminate: v_world must have shape {p.shape}, got {v.shape}")
    mid = np.asarray(material_id)
    if mid.shape != (count,) or (count and not np.issubdtype(mid.dtype, np.integer)):
        raise ValueError(
            f"illuminate: material_id must be an integer array of shape ({count},), "
            f"got {mid.dtype} {mid.shape}"
        )
    material_count = np.asarray(materials.k_d).shape[0]
    ambient = np.asarray(ambient, dtype=np.float64)
    if ambient.shape != (3,):
        raise ValueError(f"illuminate: ambient must have shape (3,), got {ambient.shape}")
    _require_finite("ambient", ambient)
    if check_finite:
        for name, array in (("p_world", p), ("n_world", n), ("v_world", v)):
            if array is not None:
                _require_finite(name, array)
    flip = None
    if two_sided_flip is not None:
        flip = np.asarray(two_sided_flip, dtype=bool)
        if flip.shape != (count,):
            raise ValueError(f"illuminate: two_sided_flip must have shape ({count},), got {flip.shape}")
        if not flip.any():
            flip = None
    for index, light in enumerate(lights):
        _check_light(index, light)
    if not (isinstance(chunk_size, int) and chunk_size >= 1):
        raise ValueError(f"illuminate: chunk_size must be an integer >= 1, got {chunk_size!r}")
    vis = None
    if visibility is not None:
        vis = np.asarray(visibility, dtype=np.float64)
        if vis.shape != (count, len(lights)):
            raise ValueError(
                f"illuminate: visibility must have shape ({count}, {len(lights)}), got {vis.shape}"
            )
    if terms not in _TERMS:
        raise ValueError(f"illuminate: terms must be one of {', '.join(_TERMS)}, got {terms!r}")
    table = _material_arrays(materials)
    if not skip_zero_specular:
        table["has_specular"] = np.ones_like(table["has_specular"])
    if count == 0:
        return np.zeros((0, 3))
    lo, hi = int(mid.min()), int(mid.max())
    if lo < 0 or hi >= material_count:
        raise ValueError(
            f"illuminate: material_id must be in [0, {material_count}), got values in [{lo}, {hi}]"
        )

    table["k_a I_a"] = np.asarray(materials.k_a, dtype=np.float64) * ambient
    table["k_d"] = np.asarray(materials.k_d, dtype=np.float64)
    table["k_s"] = np.asarray(materials.k_s, dtype=np.float64)
    # One material for the whole batch (the common case per draw): scalar coefficients instead
    # of per-point gathers.
    uniform = lo if lo == hi else None
    present = (
        np.array([lo]) if uniform is not None else np.flatnonzero(np.bincount(mid, minlength=material_count))
    )
    specular_present = present[table["has_specular"][present]]
    plan = _Plan(
        table=table,
        uniform=uniform,
        lights=tuple(_prepare_light(light) for light in lights),
        grey=light_constants and all(light.is_grey for light in lights),
        specular=specular_present.size > 0 and len(lights) > 0 and terms != "ambient_diffuse",
        blinn=bool(table["blinn"][specular_present].any()),
        phong=bool((~table["blinn"][specular_present]).any()),
        v_constant=None if v_const is None else _vec3(v_const),
        min_distance=float(min_distance),
        exponents=tuple(float(e) for e in np.unique(table["shininess"][specular_present])),
        light_constants=light_constants,
        diffuse=terms != "specular",
    )
    if terms == "specular" and not plan.specular:
        # Nothing view-dependent to add (optimisation 8 with k_s = 0): skip the light loop.
        return np.zeros((count, 3))
    radiance = np.empty((count, 3))
    for start in range(0, count, chunk_size):
        stop = min(start + chunk_size, count)
        _illuminate_chunk(
            plan,
            radiance[start:stop],
            p[start:stop],
            n[start:stop],
            None if v is None else v[start:stop],
            mid[start:stop],
            None if flip is None else flip[start:stop],
            None if vis is None else vis[start:stop],
        )
    return radiance


@dataclass(frozen=True)
class _Plan:
    """Everything :func:`illuminate` resolves once per call, shared by all chunks."""

    table: dict[str, np.ndarray]
    uniform: int | None
    lights: tuple[_PreparedLight, ...]
    grey: bool
    specular: bool
    blinn: bool
    phong: bool
    v_constant: tuple[float, float, float] | None
    min_distance: float
    exponents: tuple[float, ...]  # distinct shininess values of the specular materials present
    light_constants: bool  # optimisation 2 on (see illuminate)
    diffuse: bool  # ambient and diffuse terms wanted (terms != "specular")


@dataclass(frozen=True)
class _PreparedLight:
    light: Light
    intensity: np.ndarray
    l_dir: tuple[float, float, float] | None  # directional: unit vector toward the light
    position: tuple[float, float, float] | None
    minus_axis: tuple[float, float, float] | None  # spot: -s (unit)
    minus_normal: tuple[float, float, float] | None  # area sample: -normal


def _vec3(vector: np.ndarray) -> _Vec3:
    """A (3,) array as a tuple of 3 Python floats."""
    x, y, z = (float(c) for c in np.asarray(vector, dtype=np.float64))
    return (x, y, z)


def _unit(vector: np.ndarray) -> _Vec3:
    vector = np.asarray(vector, dtype=np.float64)
    return _vec3(vector / np.linalg.norm(vector))


def _minus_unit(vector: np.ndarray | None) -> tuple[float, float, float] | None:
    """-vector / |vector| as a tuple, or None for None."""
    if vector is None:
        return None
    x, y, z = _unit(vector)
    return (-x, -y, -z)


def _picker(select: np.ndarray | None) -> Callable[[np.ndarray], np.ndarray]:
    """The function that takes the selected points (indices ``select``) of a per-point array; the
    identity where ``select`` is None (all points)."""
    if select is None:
        return lambda a: a
    return lambda a: a[select]


def _prepare_light(light: Light) -> _PreparedLight:
    minus = _minus_unit
    return _PreparedLight(
        light=light,
        intensity=np.asarray(light.intensity, dtype=np.float64),
        l_dir=minus(light.direction) if light.kind == "directional" else None,
        position=(None if light.kind == "directional" or light.position is None else _vec3(light.position)),
        minus_axis=minus(light.direction) if light.kind == "spot" else None,
        minus_normal=None if light.normal is None else _vec3(-np.asarray(light.normal, dtype=np.float64)),
    )


def _illuminate_chunk(
    plan: _Plan,
    out: np.ndarray,
    p: np.ndarray,
    n: np.ndarray,
    v: np.ndarray | None,
    mid: np.ndarray,
    flip: np.ndarray | None,
    vis: np.ndarray | None = None,
) -> None:
    """Write L for one chunk of C points into ``out`` (C, 3)."""
    table, uniform = plan.table, plan.uniform
    count = p.shape[0]

    def per_point(key: str, select: np.ndarray | None = None, channel: int | None = None) -> Any:
        """Material ``key`` per point (at ``select``), or one scalar for a uniform material."""
        values = table[key] if channel is None else table[key][:, channel]
        if uniform is not None:
            return values[uniform]
        return np.take(values, mid if select is None else mid[select])

    # Components as separate (C,) arrays: NumPy is slow on a trailing axis of length 3.
    p_c: _Columns3 = (p[:, 0], p[:, 1], p[:, 2])
    n_c: _Columns3 = (n[:, 0], n[:, 1], n[:, 2])
    if flip is not None:
        # Two-sided lighting: the back side is lit with -n.
        sign = np.where(flip, -1.0, 1.0)
        n_c = _map3(lambda component: component * sign, n_c)
    # Exactly one of v and plan.v_constant is given (illuminate checks it).
    v_c: _Vec3 | _Columns3
    if v is None:
        assert plan.v_constant is not None
        v_c = plan.v_constant
    else:
        v_c = (v[:, 0], v[:, 1], v[:, 2])
    n_dot_v = _dot3(n_c, v_c) if plan.specular else None
    has_specular = None
    if plan.specular and uniform is None:
        has_specular = np.take(table["has_specular"], mid)

    # Per-light sums of weight * I_p: (C,) for grey lights, (3, C) otherwise.
    sums: dict[str, np.ndarray | None] = {"diffuse": None, "specular": None}
    for index, prepared in enumerate(plan.lights):
        light = prepared.light
        scale = float(prepared.intensity[0]) if plan.grey else prepared.intensity
        weight: np.ndarray | None
        inv_d: np.ndarray | None
        to_light: _Columns3 | None
        if prepared.l_dir is not None and plan.light_constants:
            n_dot_l = _dot3(n_c, prepared.l_dir)
            weight = inv_d = to_light = None
        elif prepared.l_dir is not None:
            # Without optimisation 2: the direction normalised again at every point.
            assert light.direction is not None
            minus = _map3(lambda c: np.full(count, -float(c)), light.direction)
            length = np.sqrt(_dot3(minus, minus))
            to_light = (minus[0] / length, minus[1] / length, minus[2] / length)
            inv_d = np.ones(count)
            n_dot_l = _dot3(n_c, to_light)
            weight = None
        else:
            assert prepared.position is not None
            position = prepared.position
            to_light = (position[0] - p_c[0], position[1] - p_c[1], position[2] - p_c[2])
            d2 = _dot3(to_light, to_light)
            d = np.sqrt(d2)
            # inv_d = 0 for a light closer than min_distance makes n.l = 0: no contribution.
            inv_d = np.zeros(count)
            np.divide(1.0, d, out=inv_d, where=d >= plan.min_distance)
            early_out = prepared.minus_axis is not None and plan.light_constants and light.cutoff < 180.0
            if early_out:
                n_dot_l, weight = _spot_in_cone(prepared, n_c, to_light, d, d2, inv_d)
            else:
                n_dot_l = _dot3(n_c, to_light)
                n_dot_l *= inv_d
                weight = attenuation(d, light, d2, inv_d)
            if prepared.minus_axis is not None and not early_out:
                cos_theta = _dot3(to_light, prepared.minus_axis)
                cos_theta *= inv_d
                weight *= SPOT_FALLOFFS[light.falloff](cos_theta, light)
            if prepared.minus_normal is not None:
                lobe = _dot3(to_light, prepared.minus_normal)
                lobe *= inv_d
                np.maximum(lobe, 0.0, out=lobe)
                weight *= lobe
        if vis is not None:
            # Shadows: the light's share that reaches the point scales diffuse and specular.
            weight = vis[:, index].copy() if weight is None else weight * vis[:, index]
        if plan.diffuse:
            lambert = np.maximum(n_dot_l, 0.0)
            if weight is not None:
                lambert *= weight
            _accumulate(sums, "diffuse", lambert, scale, count, plan.grey)

        if not plan.specular:
            continue
        # Specular only where n.l > 0 (OpenGL's f_i) and k_s != 0. The classic lobe has no cos
        # factor, so it jumps at n.l = 0: a light exactly in the surface's plane gives n.l = +-1e-17
        # from rounding, and a bare > 0 would light random pixels. Treat |n.l| <= 1e-12 as unlit.
        lit = n_dot_l > 1e-12
        if has_specular is not None:
            lit &= has_specular
        select: np.ndarray | None = np.flatnonzero(lit)
        assert select is not None
        if select.size == 0:
            continue
        if select.size == count:
            select = None
        pick = _picker(select)
        assert n_dot_v is not None  # plan.specular
        nl = pick(n_dot_l)
        nv = pick(n_dot_v)
        if to_light is None:
            assert prepared.l_dir is not None
            # A scalar for a directional light and a non-local viewer.
            l_dot_v: float | np.ndarray = (
                _dot3(prepared.l_dir, plan.v_constant)
                if plan.v_constant is not None
                else _dot3(_map3(pick, v_c), prepared.l_dir)
            )
        else:
            assert inv_d is not None
            l_dot_v = _dot3(
                _map3(pick, to_light), plan.v_constant if plan.v_constant is not None else _map3(pick, v_c)
            )
            l_dot_v *= pick(inv_d)
        base: np.ndarray | None = None
        if plan.phong:
            # r.v with r = 2 (n.l) n - l, without forming r.
            base = nl * nv
            base *= 2.0
            base -= l_dot_v
        if plan.blinn:
            if to_light is None and v is None:
                # The lecture's optimisation: one half vector per directional light and scene.
                assert prepared.l_dir is not None
                assert plan.v_constant is not None
                h = np.add(prepared.l_dir, plan.v_constant)
                length = float(np.linalg.norm(h))
                n_h = (
                    np.zeros_like(nl)
                    if length < _HALF_VECTOR_EPS
                    else _dot3(_map3(pick, n_c), _vec3(h / length))
                )
            else:
                length = np.sqrt(np.maximum(2.0 + 2.0 * l_dot_v, 0.0))
                n_h = np.zeros_like(nl)
                np.divide(nl + nv, length, out=n_h, where=length >= _HALF_VECTOR_EPS)
            base = n_h if base is None else np.where(per_point("blinn", select), n_h, base)
        assert base is not None  # plan.specular: some material present is Phong or Blinn
        np.maximum(base, 0.0, out=base)
        if uniform is not None:
            lobe_value = _power(base, table["shininess"][uniform])
        else:
            # One _power per distinct exponent, so that a point's result does not depend on
            # which other materials share the call.
            shininess = per_point("shininess", select)
            lobe_value = np.empty_like(base)
            for exponent in plan.exponents:
                group = np.flatnonzero(shininess == exponent)
                if group.size:
                    lobe_value[group] = _power(base[group], exponent)
        factor = per_point("factor", select)
        uses_cos = per_point("uses_cos", select)
        if uniform is not None:
            if factor != 1.0:
                lobe_value *= factor
            if uses_cos:
                lobe_value *= nl
        else:
            lobe_value *= factor
            lobe_value *= np.where(uses_cos, nl, 1.0)
        if weight is not None:
            lobe_value *= pick(weight)
        _accumulate(sums, "specular", lobe_value, scale, count, plan.grey, select)

    # L = k_a I_a + k_d * sum_diffuse + k_s * sum_specular, one channel at a time.
    column = np.empty(count)
    for channel in range(3):
        column.fill(0.0)
        if plan.diffuse:
            column += per_point("k_a I_a", channel=channel)
        for key, coefficient in (("diffuse", "k_d"), ("specular", "k_s")):
            total = sums[key]
            if total is not None:
                column += per_point(coefficient, channel=channel) * (total if plan.grey else total[channel])
        out[:, channel] = column


def _spot_in_cone(
    prepared: _PreparedLight,
    n_c: _Columns3,
    to_light: _Columns3,
    d: np.ndarray,
    d2: np.ndarray,
    inv_d: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(n.l, f_att * spot) of a spot light, both 0 outside its cone: the lecture's in-cone test
    first, then attenuation, n.l and falloff only at the points inside (optimisation 2)."""
    light = prepared.light
    assert prepared.minus_axis is not None
    cos_theta = _dot3(to_light, prepared.minus_axis)
    cos_theta *= inv_d
    if light.falloff == "linear":
        inside = np.flatnonzero(cos_theta > math.cos(math.radians(light.cutoff)))
    else:
        inside = np.flatnonzero(cos_theta >= math.cos(math.radians(light.cutoff)))
    n_dot_l = np.zeros(d.shape[0])
    weight = np.zeros(d.shape[0])
    if inside.size:
        nl = _dot3(_map3(lambda c: c[inside], n_c), _map3(lambda c: c[inside], to_light))
        nl *= inv_d[inside]
        n_dot_l[inside] = nl
        w = attenuation(d[inside], light, d2[inside], inv_d[inside])
        w *= SPOT_FALLOFFS[light.falloff](cos_theta[inside], light)
        weight[inside] = w
    return n_dot_l, weight


def _accumulate(
    sums: dict[str, np.ndarray | None],
    key: str,
    weight: np.ndarray,
    scale: float | np.ndarray,
    count: int,
    grey: bool,
    select: np.ndarray | None = None,
) -> None:
    """sums[key] (+)= weight * scale at ``select`` (all points when None), in place.

    weight: (C,) or (len(select),) scalar weights (reused as scratch); scale: I_p, a float for
    grey lights (sums are (C,)) or a (3,) array (sums are (3, C)).
    """
    if grey:
        if scale != 1.0:
            weight *= scale
        contribution = weight
    else:
        contribution = np.multiply.outer(scale, weight)
    total = sums[key]
    if total is None:
        if select is None:
            sums[key] = contribution
            return
        total = sums[key] = np.zeros((count,) if grey else (3, count))
    if select is None:
        total += contribution
    elif grey:
        total[select] += contribution
    else:
        total[:, select] += contribution


def _check_light(index: int, light: Light) -> None:
    where = f"illuminate: lights[{index}] ({light.kind})"
    if light.kind not in ("directional", "point", "spot"):
        hint = (
            " (ambient light goes in the 'ambient' argument)"
            if light.kind == "ambient"
            else " (expand area lights first: localillum.lights.expand_lights)"
            if light.kind == "area"
            else ""
        )
        raise ValueError(f"{where}: expected kind directional, point or spot{hint}")
    intensity = np.asarray(light.intensity, dtype=np.float64)
    if intensity.shape != (3,) or not np.all(np.isfinite(intensity)):
        raise ValueError(f"{where}: intensity must be 3 finite numbers, got {light.intensity!r}")
    if light.kind in ("directional", "spot"):
        direction = None if light.direction is None else np.asarray(light.direction, np.float64)
        if (
            direction is None
            or direction.shape != (3,)
            or not np.all(np.isfinite(direction))
            or not np.any(direction)
        ):
            raise ValueError(
                f"{where}: direction must be a finite non-zero 3-vector, got {light.direction!r}"
            )
    if light.kind in ("point", "spot"):
        position = None if light.position is None else np.asarray(light.position, np.float64)
        if position is None or position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"{where}: position must be 3 finite numbers, got {light.position!r}")
        c = np.asarray(light.attenuation, dtype=np.float64)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or np.any(c < 0) or not np.any(c):
            raise ValueError(
                f"{where}: attenuation must be 3 finite numbers >= 0, not all 0, got {light.attenuation!r}"
            )
    if light.kind == "spot":
        if light.falloff not in SPOT_FALLOFFS:
            raise ValueError(
                f"{where}: falloff must be one of {', '.join(SPOT_FALLOFFS)}, got {light.falloff!r}"
            )
        if light.falloff == "linear" and not (0.0 <= light.beam_width <= light.cutoff):
            raise ValueError(
                f"{where}: expected 0 <= beam_width <= cutoff, got beam_width "
                f"{light.beam_width}, cutoff {light.cutoff}"
            )
    if light.normal is not None:
        normal = np.asarray(light.normal, dtype=np.float64)
        if normal.shape != (3,) or not np.all(np.isfinite(normal)):
            raise ValueError(f"{where}: normal must be 3 finite numbers, got {light.normal!r}")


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
            denominator = a * _power(np.maximum(depth, 0.0), exponent) + b
        s0 = np.minimum(1.0, 1.0 / np.maximum(denominator, _ATTENUATION_FLOOR))
        fogged: np.ndarray = s0[..., None] * L + (1.0 - s0)[..., None] * colour
        return fogged
    if not cue.back > cue.front:
        raise ValueError(f"depth_cue: expected back > front, got front {cue.front}, back {cue.back}")
    t = np.clip((depth - cue.front) / (cue.back - cue.front), 0.0, 1.0)
    s0 = cue.s_front + (cue.s_back - cue.s_front) * t
    cued: np.ndarray = s0[..., None] * L + (1.0 - s0)[..., None] * colour
    return cued
