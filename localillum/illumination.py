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

Modules, one concept each: this one validates the inputs, resolves the materials and is the public
face (it re-exports :func:`attenuation`, :data:`SPOT_FALLOFFS` and :func:`depth_cue`);
``localillum.light_loop`` evaluates the model on chunks of points; ``localillum.falloff`` holds
f_att and the spot cone; ``localillum.vector_math`` the component-wise 3-vectors and powers;
``localillum.depth_cueing`` the depth cue of stage 6.4.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .database import MaterialTable
from .depth_cueing import depth_cue
from .falloff import SPOT_FALLOFFS, attenuation
from .light_loop import Plan, illuminate_chunk, prepare_light
from .radiometry import lobe_peak_factor
from .scene import Light
from .vector_math import as_vec3

__all__ = ["SPECULAR_NORMALIZATION", "SPOT_FALLOFFS", "attenuation", "depth_cue", "illuminate"]

_TERMS = ("all", "ambient_diffuse", "specular")

#: Specular lobe normalisation factor per (normalization, specular model), and whether the lobe
#: carries the cos(theta_i) = n.l factor of a BRDF times irradiance.
SPECULAR_NORMALIZATION: dict[tuple[str, str], tuple[Callable[[np.ndarray], np.ndarray], bool]] = {
    ("classic", "phong"): (lambda n: np.ones_like(n), False),
    ("classic", "blinn"): (lambda n: np.ones_like(n), False),
    ("physical", "phong"): (lambda n: lobe_peak_factor("phong", n), True),
    ("physical", "blinn"): (lambda n: lobe_peak_factor("blinn", n), True),
}


def _require_finite(name: str, array: np.ndarray) -> None:
    # A sum is finite only if every element is (NaN and Inf propagate): one cheap reduction;
    # the exact test runs only when the sum is not finite (it may also just overflow).
    if array.size and not np.isfinite(array.sum()):
        bad = ~np.isfinite(array)
        if bad.any():
            row = int(np.argwhere(bad)[0][0]) if array.ndim > 1 else int(np.argmax(bad))
            raise ValueError(f"illuminate: {name} must be finite; row {row} is {array[row]!r}")


def material_arrays(materials: MaterialTable) -> dict[str, np.ndarray]:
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
    table = material_arrays(materials)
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
    plan = Plan(
        table=table,
        uniform=uniform,
        lights=tuple(prepare_light(light) for light in lights),
        grey=light_constants and all(light.is_grey for light in lights),
        specular=specular_present.size > 0 and len(lights) > 0 and terms != "ambient_diffuse",
        blinn=bool(table["blinn"][specular_present].any()),
        phong=bool((~table["blinn"][specular_present]).any()),
        v_constant=None if v_const is None else as_vec3(v_const),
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
        illuminate_chunk(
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
