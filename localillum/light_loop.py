"""The light loop of the illumination model: the local model evaluated for one chunk of points.

:func:`localillum.illumination.illuminate` validates its inputs, resolves once per call what
every chunk shares (:class:`Plan`: material tables, prepared lights, which specular models are
present) and calls :func:`illuminate_chunk` on chunks of points, so that temporaries stay in
cache. Per light: l, distance, f_att and spot falloff (``localillum.falloff``), the cosine lobe
of an area-light sample, the shadow visibility, then the diffuse term and, where n.l > 0 and
k_s != 0, the specular lobe; the sums per light are combined per channel at the end. Vectors
are three component arrays (``localillum.vector_math``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .falloff import SPOT_FALLOFFS, attenuation
from .scene import Light
from .vector_math import Columns3, Vec3, as_vec3, dot3, map3, minus_unit_vec3, power

__all__ = ["Plan", "PreparedLight", "illuminate_chunk", "prepare_light"]

# |l + v| below which the half vector is undefined (l = -v); n.h is then taken as 0.
_HALF_VECTOR_EPS = 1e-12


@dataclass(frozen=True)
class Plan:
    """Everything :func:`localillum.illumination.illuminate` resolves once per call, shared by all chunks."""

    table: dict[str, np.ndarray]
    uniform: int | None
    lights: tuple[PreparedLight, ...]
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
class PreparedLight:
    light: Light
    intensity: np.ndarray
    l_dir: tuple[float, float, float] | None  # directional: unit vector toward the light
    position: tuple[float, float, float] | None
    minus_axis: tuple[float, float, float] | None  # spot: -s (unit)
    minus_normal: tuple[float, float, float] | None  # area sample: -normal


def _picker(select: np.ndarray | None) -> Callable[[np.ndarray], np.ndarray]:
    """The function that takes the selected points (indices ``select``) of a per-point array; the
    identity where ``select`` is None (all points)."""
    if select is None:
        return lambda a: a
    return lambda a: a[select]


def prepare_light(light: Light) -> PreparedLight:
    minus = minus_unit_vec3
    return PreparedLight(
        light=light,
        intensity=np.asarray(light.intensity, dtype=np.float64),
        l_dir=minus(light.direction) if light.kind == "directional" else None,
        position=(None if light.kind == "directional" or light.position is None else as_vec3(light.position)),
        minus_axis=minus(light.direction) if light.kind == "spot" else None,
        minus_normal=None if light.normal is None else as_vec3(-np.asarray(light.normal, dtype=np.float64)),
    )


def illuminate_chunk(
    plan: Plan,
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
    p_c: Columns3 = (p[:, 0], p[:, 1], p[:, 2])
    n_c: Columns3 = (n[:, 0], n[:, 1], n[:, 2])
    if flip is not None:
        # Two-sided lighting: the back side is lit with -n.
        sign = np.where(flip, -1.0, 1.0)
        n_c = map3(lambda component: component * sign, n_c)
    # Exactly one of v and plan.v_constant is given (illuminate checks it).
    v_c: Vec3 | Columns3
    if v is None:
        assert plan.v_constant is not None
        v_c = plan.v_constant
    else:
        v_c = (v[:, 0], v[:, 1], v[:, 2])
    n_dot_v = dot3(n_c, v_c) if plan.specular else None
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
        to_light: Columns3 | None
        if prepared.l_dir is not None and plan.light_constants:
            n_dot_l = dot3(n_c, prepared.l_dir)
            weight = inv_d = to_light = None
        elif prepared.l_dir is not None:
            # Without optimisation 2: the direction normalised again at every point.
            assert light.direction is not None
            minus = map3(lambda c: np.full(count, -float(c)), light.direction)
            length = np.sqrt(dot3(minus, minus))
            to_light = (minus[0] / length, minus[1] / length, minus[2] / length)
            inv_d = np.ones(count)
            n_dot_l = dot3(n_c, to_light)
            weight = None
        else:
            assert prepared.position is not None
            position = prepared.position
            to_light = (position[0] - p_c[0], position[1] - p_c[1], position[2] - p_c[2])
            d2 = dot3(to_light, to_light)
            d = np.sqrt(d2)
            # inv_d = 0 for a light closer than min_distance makes n.l = 0: no contribution.
            inv_d = np.zeros(count)
            np.divide(1.0, d, out=inv_d, where=d >= plan.min_distance)
            early_out = prepared.minus_axis is not None and plan.light_constants and light.cutoff < 180.0
            if early_out:
                n_dot_l, weight = _spot_in_cone(prepared, n_c, to_light, d, d2, inv_d)
            else:
                n_dot_l = dot3(n_c, to_light)
                n_dot_l *= inv_d
                weight = attenuation(d, light, d2, inv_d)
            if prepared.minus_axis is not None and not early_out:
                cos_theta = dot3(to_light, prepared.minus_axis)
                cos_theta *= inv_d
                weight *= SPOT_FALLOFFS[light.falloff](cos_theta, light)
            if prepared.minus_normal is not None:
                lobe = dot3(to_light, prepared.minus_normal)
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
                dot3(prepared.l_dir, plan.v_constant)
                if plan.v_constant is not None
                else dot3(map3(pick, v_c), prepared.l_dir)
            )
        else:
            assert inv_d is not None
            l_dot_v = dot3(
                map3(pick, to_light), plan.v_constant if plan.v_constant is not None else map3(pick, v_c)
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
                    else dot3(map3(pick, n_c), as_vec3(h / length))
                )
            else:
                length = np.sqrt(np.maximum(2.0 + 2.0 * l_dot_v, 0.0))
                n_h = np.zeros_like(nl)
                np.divide(nl + nv, length, out=n_h, where=length >= _HALF_VECTOR_EPS)
            base = n_h if base is None else np.where(per_point("blinn", select), n_h, base)
        assert base is not None  # plan.specular: some material present is Phong or Blinn
        np.maximum(base, 0.0, out=base)
        if uniform is not None:
            lobe_value = power(base, table["shininess"][uniform])
        else:
            # One power per distinct exponent, so that a point's result does not depend on
            # which other materials share the call.
            shininess = per_point("shininess", select)
            lobe_value = np.empty_like(base)
            for exponent in plan.exponents:
                group = np.flatnonzero(shininess == exponent)
                if group.size:
                    lobe_value[group] = power(base[group], exponent)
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
    prepared: PreparedLight,
    n_c: Columns3,
    to_light: Columns3,
    d: np.ndarray,
    d2: np.ndarray,
    inv_d: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(n.l, f_att * spot) of a spot light, both 0 outside its cone: the lecture's in-cone test
    first, then attenuation, n.l and falloff only at the points inside (optimisation 2)."""
    light = prepared.light
    assert prepared.minus_axis is not None
    cos_theta = dot3(to_light, prepared.minus_axis)
    cos_theta *= inv_d
    if light.falloff == "linear":
        inside = np.flatnonzero(cos_theta > math.cos(math.radians(light.cutoff)))
    else:
        inside = np.flatnonzero(cos_theta >= math.cos(math.radians(light.cutoff)))
    n_dot_l = np.zeros(d.shape[0])
    weight = np.zeros(d.shape[0])
    if inside.size:
        nl = dot3(map3(lambda c: c[inside], n_c), map3(lambda c: c[inside], to_light))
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
