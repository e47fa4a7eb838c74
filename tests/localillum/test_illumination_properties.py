"""Property tests of ``localillum.illumination``: a scalar per-point transcription of the model
(:func:`_reference_radiance`, written out here) on random inputs, rotation invariance and
linearity in I_p."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from support.illumination_cases import table, unit

from localillum.illumination import illuminate
from localillum.scene import Light

# ----------------------------------------------------------------------------------------------
# Property tests
# ----------------------------------------------------------------------------------------------


def _reference_radiance(p, n, v, mat, lights, ambient):
    """Scalar transcription of the model for one point (independent of the vectorised code)."""
    L = mat["k_a"] * ambient
    for light in lights:
        if light.kind == "directional":
            l = -light.direction / np.linalg.norm(light.direction)
            weight = 1.0
        else:
            to_light = light.position - p
            d = math.sqrt(float(to_light @ to_light))
            if d < 1e-12:
                continue
            l = to_light / d
            c1, c2, c3 = light.attenuation
            weight = 1.0 / (c1 + c2 * d + c3 * d * d)
            if light.clamp:
                weight = min(weight, 1.0)
            if light.kind == "spot":
                cos_theta = float(-l @ light.direction)
                theta = math.degrees(math.acos(max(-1.0, min(1.0, cos_theta))))
                if light.falloff == "warn":
                    weight *= max(cos_theta, 0.0) ** light.exponent if theta <= light.cutoff else 0.0
                elif theta <= light.beam_width:
                    pass
                elif theta < light.cutoff:
                    weight *= (light.cutoff - theta) / (light.cutoff - light.beam_width)
                else:
                    weight = 0.0
            if light.normal is not None:
                weight *= max(0.0, float(light.normal @ -l))
        nl = float(n @ l)
        colour = mat["k_d"] * max(nl, 0.0)
        if nl > 0.0:
            if mat["blinn"]:
                h = l + v
                length = float(np.linalg.norm(h))
                base = float(n @ h) / length if length > 1e-12 else 0.0
                norm = (mat["n"] + 8) / 8
            else:
                r = 2.0 * nl * n - l
                base = float(r @ v)
                norm = (mat["n"] + 2) / 2
            lobe = max(base, 0.0) ** mat["n"]
            if mat["physical"]:
                lobe *= norm * nl
            colour = colour + mat["k_s"] * lobe
        L = L + weight * light.intensity * colour
    return L


unit_vectors = (
    st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda x: math.sqrt(sum(c * c for c in x)) > 1e-3).map(unit)
)
positions = st.tuples(*[st.floats(-3, 3)] * 3).map(np.array)
colours = st.tuples(*[st.floats(0, 2)] * 3).map(np.array)


@st.composite
def lights_strategy(draw):
    kind = draw(st.sampled_from(["directional", "point", "spot", "area-sample"]))
    intensity = draw(colours)
    if kind == "directional":
        return Light("directional", intensity, direction=draw(unit_vectors))
    attenuation_c = draw(st.sampled_from([(0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.3, 0.5, 0.2)]))
    common = dict(
        position=draw(positions) + np.array([0, 0, 4.0]), attenuation=attenuation_c, clamp=draw(st.booleans())
    )
    if kind == "point":
        return Light("point", intensity, **common)
    if kind == "area-sample":
        return Light("point", intensity, normal=draw(unit_vectors), **common)
    cutoff = draw(st.floats(5.0, 90.0))
    falloff = draw(st.sampled_from(["warn", "linear"]))
    return Light(
        "spot",
        intensity,
        direction=draw(unit_vectors),
        cutoff=cutoff,
        falloff=falloff,
        exponent=draw(st.sampled_from([0.0, 1.0, 3.5])) if falloff == "warn" else 0.0,
        beam_width=cutoff * draw(st.floats(0.0, 1.0)),
        **common,
    )


materials_strategy = st.fixed_dictionaries(
    {
        "k_a": colours.map(lambda c: c / 2),
        "k_d": colours.map(lambda c: c / 2),
        "k_s": st.one_of(st.just(np.zeros(3)), colours.map(lambda c: c / 2)),
        "n": st.sampled_from([0.0, 1.0, 2.0, 7.3, 50.0]),
        "blinn": st.booleans(),
        "physical": st.booleans(),
    }
)


def _near_discontinuity(p, n, v, lights) -> bool:
    """True where rounding could flip a branch of the model (terminator, spot edges, h = 0)."""
    for light in lights:
        if light.kind == "directional":
            l = -light.direction
        else:
            to_light = light.position - p
            if np.linalg.norm(to_light) < 1e-6:
                return True
            l = unit(to_light)
            if light.kind == "spot":
                theta = math.degrees(math.acos(max(-1.0, min(1.0, float(-l @ light.direction)))))
                if min(abs(theta - light.cutoff), abs(theta - light.beam_width)) < 1e-6:
                    return True
        if abs(float(n @ l)) < 1e-9 or np.linalg.norm(l + v) < 1e-6:
            return True
    return False


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    points=st.lists(
        st.tuples(positions, unit_vectors, unit_vectors, st.integers(0, 2), st.booleans()),
        min_size=1,
        max_size=6,
    ),
    mats=st.lists(materials_strategy, min_size=3, max_size=3),
    lights=st.lists(lights_strategy(), min_size=0, max_size=3),
    ambient=colours,
)
def test_matches_scalar_reference_and_is_finite_non_negative(points, mats, lights, ambient):
    p = np.array([q[0] for q in points])
    n = np.array([q[1] for q in points])
    v = np.array([q[2] for q in points])
    mid = np.array([q[3] for q in points])
    flip = np.array([q[4] for q in points])
    n_lit = np.where(flip[:, None], -n, n)
    for i in range(len(points)):
        assume(not _near_discontinuity(p[i], n_lit[i], v[i], lights))
    L = illuminate(p, n, v, mid, table(*mats), tuple(lights), ambient, two_sided_flip=flip)
    assert L.shape == (len(points), 3) and np.all(np.isfinite(L)) and np.all(L >= 0)
    for i in range(len(points)):
        expected = _reference_radiance(p[i], n_lit[i], v[i], mats[mid[i]], lights, ambient)
        np.testing.assert_allclose(L[i], expected, rtol=1e-9, atol=1e-12)


def _rotation(axis, angle):
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    t = 1 - c
    return np.array(
        [
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
        ]
    )


def _rotate_light(light: Light, R: np.ndarray) -> Light:
    from dataclasses import replace

    return replace(
        light,
        position=None if light.position is None else R @ light.position,
        direction=None if light.direction is None else R @ light.direction,
        normal=None if light.normal is None else R @ light.normal,
    )


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    points=st.lists(st.tuples(positions, unit_vectors, unit_vectors), min_size=1, max_size=5),
    mat=materials_strategy,
    lights=st.lists(lights_strategy(), min_size=1, max_size=3),
    axis=unit_vectors,
    angle=st.floats(0, 2 * math.pi),
    scale=st.floats(0.0, 10.0),
)
def test_rotation_invariance_and_linearity_in_I_p(points, mat, lights, axis, angle, scale):
    p = np.array([q[0] for q in points])
    n = np.array([q[1] for q in points])
    v = np.array([q[2] for q in points])
    for i in range(len(points)):
        assume(not _near_discontinuity(p[i], n[i], v[i], lights))
    mats = table(mat)
    mid = np.zeros(len(points), int)
    ambient = np.array([0.3, 0.2, 0.1])
    L = illuminate(p, n, v, mid, mats, tuple(lights), ambient)
    R = _rotation(axis, angle)
    rotated = illuminate(
        p @ R.T, n @ R.T, v @ R.T, mid, mats, tuple(_rotate_light(light, R) for light in lights), ambient
    )
    np.testing.assert_allclose(rotated, L, rtol=1e-7, atol=1e-10)
    from dataclasses import replace

    scaled = illuminate(
        p,
        n,
        v,
        mid,
        mats,
        tuple(replace(light, intensity=light.intensity * scale) for light in lights),
        ambient,
    )
    ambient_part = np.asarray(mat["k_a"]) * ambient
    np.testing.assert_allclose(scaled - ambient_part, scale * (L - ambient_part), rtol=1e-9, atol=1e-12)
