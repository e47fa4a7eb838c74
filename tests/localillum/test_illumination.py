"""Tests of ``localillum.illumination`` against closed forms written out independently here.

Every expected value is computed in this file from the textbook formula (``math`` on scalars, or
a scalar per-point transcription of the model in :func:`_reference_radiance`), never by calling
:func:`illuminate` a second time; the only self-comparisons are stated invariants (chunking,
linearity, rotation, the non-local-viewer shortcut).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.illumination_cases import UP, directional, point, polar, run, spot, table, unit

from localillum.database import material_table
from localillum.illumination import SPOT_FALLOFFS, attenuation, illuminate
from localillum.lights import area_light_samples, expand_lights
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings

# ----------------------------------------------------------------------------------------------
# Ambient and Lambert
# ----------------------------------------------------------------------------------------------


def test_ambient_only_is_k_a_times_I_a_per_material():
    mats = table({"k_a": [0.2, 0.4, 0.6], "k_d": 0.9}, {"k_a": [1.0, 0.5, 0.0], "k_s": 0.5})
    L = run([[0, 0, 0], [1, 2, 3], [5, 5, 5]], UP, UP, mats, [], ambient=[0.5, 1.0, 2.0], mid=[0, 1, 0])
    np.testing.assert_array_equal(L, [[0.1, 0.4, 1.2], [0.5, 0.5, 0.0], [0.1, 0.4, 1.2]])


@pytest.mark.parametrize(("x", "h"), [(0.0, 1.0), (1.0, 1.0), (3.0, 2.0), (0.5, 4.0)])
def test_lambert_point_light_cos_over_d_squared(x, h):
    # Plane z = 0, normal +z, light at height h above the origin, point at (x, 0, 0).
    d = math.hypot(x, h)
    cos_theta = h / d
    mats = table({"k_d": 0.7})
    L = run([[x, 0, 0]], UP, UP, mats, [point([0, 0, h], 2.5)])
    np.testing.assert_allclose(L[0], 0.7 * 2.5 * cos_theta / d**2, rtol=1e-14)


@pytest.mark.parametrize("theta", [0.0, 30.0, 60.0, 89.0, 90.0, 120.0])
def test_lambert_directional_cosine(theta):
    l = polar(theta, 20.0)
    mats = table({"k_d": 0.5, "k_a": 0.1})
    L = run([[0, 0, 0]], UP, UP, mats, [directional(-l, 3.0)], ambient=0.2)
    expected = 0.1 * 0.2 + 0.5 * 3.0 * max(math.cos(math.radians(theta)), 0.0)
    np.testing.assert_allclose(L[0], expected, rtol=1e-13, atol=1e-15)


def test_radiometric_mapping_identity_matches_mitsuba_lambert():
    # docs/FACTS.md: Mitsuba's diffuse under a point light of intensity I gives
    # L = (rho/pi) I cos(theta) / d^2; the empirical side with k_d = rho, I_p = I/pi,
    # f_att = 1/d^2 must give the same number. Directional: E = pi I_p.
    rho, intensity = 0.63, 5.0
    p_light = np.array([0.3, -0.4, 1.7])
    p = np.array([0.1, 0.2, 0.0])
    to_light = p_light - p
    d = float(np.linalg.norm(to_light))
    cos_theta = float(to_light[2] / d)
    mitsuba = rho / math.pi * intensity * cos_theta / d**2
    L = run([p], UP, UP, table({"k_d": rho}), [point(p_light, intensity / math.pi)])
    np.testing.assert_allclose(L[0], mitsuba, rtol=1e-14)

    irradiance = 2.0
    l = polar(40.0)
    mitsuba = rho / math.pi * irradiance * l[2]
    L = run([p], UP, UP, table({"k_d": rho}), [directional(-l, irradiance / math.pi)])
    np.testing.assert_allclose(L[0], mitsuba, rtol=1e-14)


# ----------------------------------------------------------------------------------------------
# Attenuation
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "c", [(1.0, 0.0, 0.0), (0.5, 0.25, 0.0), (0.1, 0.2, 0.3), (0.0, 0.0, 2.0), (0.0, 1.0, 0.0)]
)
@pytest.mark.parametrize("clamp", [False, True])
def test_attenuation_with_and_without_clamp(c, clamp):
    distances = np.array([0.1, 0.5, 1.0, 2.0, 7.0])
    mats = table({"k_d": 1.0})
    p = np.stack([distances, np.zeros(5), np.zeros(5)], 1)
    n = np.tile([1.0, 0.0, 0.0], (5, 1)) * -1.0  # facing the light at the origin: n.l = 1
    light = point([0, 0, 0], 1.5, attenuation=c, clamp=clamp)
    L = run(p, n, UP, mats, [light])
    for row, d in zip(L, distances, strict=True):
        f_att = 1.0 / (c[0] + c[1] * d + c[2] * d * d)
        if clamp:
            f_att = min(f_att, 1.0)
        np.testing.assert_allclose(row, 1.5 * f_att, rtol=1e-14)


def test_clamp_is_active_only_where_f_att_exceeds_one():
    light_clamped = point([0, 0, 0], attenuation=(0.0, 0.0, 1.0), clamp=True)
    d = np.array([0.25, 0.5, 1.0, 2.0, 4.0])
    f = attenuation(d, light_clamped)
    np.testing.assert_allclose(f, [1.0, 1.0, 1.0, 0.25, 0.0625], rtol=1e-15)
    f_open = attenuation(d, point([0, 0, 0], attenuation=(0.0, 0.0, 1.0), clamp=False))
    np.testing.assert_allclose(f_open, [16.0, 4.0, 1.0, 0.25, 0.0625], rtol=1e-15)


def test_directional_light_is_not_attenuated():
    mats = table({"k_d": 1.0})
    L = run([[0, 0, 0], [0, 0, -100.0]], UP, UP, mats, [directional([0, 0, -1], 0.75)])
    np.testing.assert_allclose(L, 0.75, rtol=1e-15)


# ----------------------------------------------------------------------------------------------
# Spot lights
# ----------------------------------------------------------------------------------------------


def _spot_points(angles_deg, distance=2.0):
    """Points at the given angles from the axis -z of a spot at (0, 0, 2), normals toward it."""
    directions = np.array([[math.sin(math.radians(a)), 0.0, -math.cos(math.radians(a))] for a in angles_deg])
    p = np.array([0.0, 0.0, 2.0]) + distance * directions
    return p, -directions  # n = l: n.l = 1, so L = I_p * f_att * spot


@pytest.mark.parametrize("exponent", [0.0, 1.0, 2.0, 10.0, 7.5])
def test_spot_warn_exponent_inside_and_zero_outside(exponent):
    cutoff = 30.0
    angles = [0.0, 10.0, 20.0, 29.0, cutoff - 1e-6, cutoff + 1e-6, 31.0, 60.0, 120.0]
    p, n = _spot_points(angles)
    light = spot([0, 0, 2], [0, 0, -1], 4.0, cutoff=cutoff, exponent=exponent, falloff="warn")
    L = run(p, n, UP, table({"k_d": 1.0}), [light])
    for row, a in zip(L, angles, strict=True):
        expected = 4.0 / 4.0 * (math.cos(math.radians(a)) ** exponent if a <= cutoff else 0.0)
        np.testing.assert_allclose(row, expected, rtol=1e-12, atol=0.0)


def test_spot_warn_cutoff_180_is_no_restriction_as_in_opengl():
    p, n = _spot_points([0.0, 100.0, 170.0])
    light = spot([0, 0, 2], [0, 0, -1], 1.0, cutoff=180.0, exponent=3.0)
    L = run(p, n, UP, table({"k_d": 1.0}), [light])
    np.testing.assert_allclose(L, 0.25, rtol=1e-14)


def test_spot_linear_falloff_beam_midpoint_cutoff():
    cutoff, beam = 40.0, 20.0
    angles = [0.0, 10.0, beam, 25.0, 30.0, 35.0, cutoff, 45.0, 90.0]
    expected = [1.0, 1.0, 1.0, 0.75, 0.5, 0.25, 0.0, 0.0, 0.0]
    p, n = _spot_points(angles)
    light = spot([0, 0, 2], [0, 0, -1], 4.0, cutoff=cutoff, beam_width=beam, falloff="linear")
    L = run(p, n, UP, table({"k_d": 1.0}), [light])
    np.testing.assert_allclose(L[:, 0], expected, rtol=1e-12, atol=1e-12)


def test_spot_linear_beam_equal_to_cutoff_is_a_hard_edge():
    p, n = _spot_points([10.0, 19.999, 20.001, 30.0])
    light = spot([0, 0, 2], [0, 0, -1], 4.0, cutoff=20.0, beam_width=20.0, falloff="linear")
    L = run(p, n, UP, table({"k_d": 1.0}), [light])
    np.testing.assert_allclose(L[:, 0], [1.0, 1.0, 0.0, 0.0], rtol=1e-12)
    assert set(SPOT_FALLOFFS) == {"warn", "linear"}


# ----------------------------------------------------------------------------------------------
# Specular: Phong, Blinn, classic and physical
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shininess", [1.0, 10.0, 64.0, 1000.0, 12.3])
def test_phong_peak_at_mirror_direction_is_k_s_I_p(shininess):
    l = polar(35.0, 10.0)
    mirror = polar(35.0, 190.0)  # r = 2 (n.l) n - l
    mats = table({"k_s": 0.6, "n": shininess})
    L = run([[0, 0, 0]], UP, mirror, mats, [directional(-l, 2.0)])
    np.testing.assert_allclose(L[0], 0.6 * 2.0, rtol=1e-13)
    # Away from the mirror direction the lobe is exactly cos^n of the angle to it.
    for off in (1.0, 5.0, 20.0):
        v = polar(35.0 + off, 190.0)
        L_off = run([[0, 0, 0]], UP, v, mats, [directional(-l, 2.0)])
        np.testing.assert_allclose(
            L_off[0], 1.2 * math.cos(math.radians(off)) ** shininess, rtol=1e-11, atol=1e-300
        )
        assert np.all(L_off[0] < L[0]) or shininess == 0.0


def test_blinn_peak_at_h_equal_n_and_closed_form_elsewhere():
    l = polar(50.0, 0.0)
    mats = table({"k_s": 0.5, "n": 20.0, "blinn": True})
    L = run([[0, 0, 0]], UP, polar(50.0, 180.0), mats, [directional(-l, 1.0)])
    np.testing.assert_allclose(L[0], 0.5, rtol=1e-13)
    v = unit([0.3, -0.2, 0.9])
    h = unit(l + v)
    L = run([[0, 0, 0]], UP, v, mats, [directional(-l, 1.0)])
    np.testing.assert_allclose(L[0], 0.5 * h[2] ** 20, rtol=1e-12)


def test_blinn_with_constant_viewer_uses_one_half_vector_with_same_values():
    l = unit([0.4, 0.1, 0.8])
    v = unit([-0.2, 0.3, 1.0])
    mats = table({"k_s": 0.8, "k_d": 0.1, "n": 7.0, "blinn": True})
    normals = np.array([unit([0.1, 0.2, 1.0]), unit([-0.5, 0.0, 1.0]), UP, unit([1, 1, -1])])
    p = np.zeros((4, 3))
    L = illuminate(
        p, normals, None, np.zeros(4, int), mats, (directional(-l, 1.5),), np.zeros(3), v_constant=v
    )
    h = unit(l + v)
    for row, n in zip(L, normals, strict=True):
        nl = float(n @ l)
        expected = 1.5 * (0.1 * max(nl, 0.0) + (0.8 * max(float(n @ h), 0.0) ** 7 if nl > 0 else 0.0))
        np.testing.assert_allclose(row, expected, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("shininess", [0.0, 1.0, 8.0, 100.0])
def test_physical_phong_equals_modified_phong_brdf_times_irradiance(shininess):
    # Lafortune & Willems: f = k_d/pi + k_s (n+2)/(2 pi) cos^n(alpha); with a point light of
    # intensity I = pi I_p: L = f * I cos(theta_i) / d^2.
    k_d, k_s, i_p = 0.3, 0.5, 0.8
    p_light = np.array([0.5, 0.2, 1.5])
    v = unit([-0.3, 0.1, 1.0])
    n = unit([0.1, 0.05, 1.0])
    l = unit(p_light)
    d2 = float(p_light @ p_light)
    r = 2 * float(n @ l) * n - l
    cos_alpha = max(float(r @ v), 0.0)
    f = k_d / math.pi + k_s * (shininess + 2) / (2 * math.pi) * cos_alpha**shininess
    expected = f * math.pi * i_p * float(n @ l) / d2
    mats = table({"k_d": k_d, "k_s": k_s, "n": shininess, "physical": True})
    L = run([[0, 0, 0]], n, v, mats, [point(p_light, i_p)])
    np.testing.assert_allclose(L[0], expected, rtol=1e-12)


@pytest.mark.parametrize("shininess", [0.0, 1.0, 8.0, 100.0])
def test_physical_blinn_equals_normalised_blinn_phong_brdf(shininess):
    # f = k_d/pi + k_s (n+8)/(8 pi) cos^n(theta_h), E = pi I_p cos(theta_i) (directional).
    k_d, k_s, i_p = 0.2, 0.7, 1.3
    l = unit([0.6, -0.1, 0.8])
    v = unit([-0.2, 0.25, 1.0])
    n = unit([0.05, 0.0, 1.0])
    h = unit(l + v)
    f = k_d / math.pi + k_s * (shininess + 8) / (8 * math.pi) * max(float(n @ h), 0.0) ** shininess
    expected = f * math.pi * i_p * float(n @ l)
    mats = table({"k_d": k_d, "k_s": k_s, "n": shininess, "physical": True, "blinn": True})
    L = run([[0, 0, 0]], n, v, mats, [directional(-l, i_p)])
    np.testing.assert_allclose(L[0], expected, rtol=1e-12)


def test_physical_normalisation_values_at_the_mirror_direction():
    # At r = v the lobe is k_s (n+2)/2 (n.l) I_p for Phong, k_s (n+8)/8 (n.l) I_p for Blinn.
    theta = 25.0
    l, mirror = polar(theta, 0.0), polar(theta, 180.0)
    cos_i = math.cos(math.radians(theta))
    for shininess in (0.0, 2.0, 30.0):
        for blinn, norm in ((False, (shininess + 2) / 2), (True, (shininess + 8) / 8)):
            mats = table({"k_s": 0.4, "n": shininess, "physical": True, "blinn": blinn})
            L = run([[0, 0, 0]], UP, mirror, mats, [directional(-l, 1.0)])
            np.testing.assert_allclose(L[0], 0.4 * norm * cos_i, rtol=1e-13)


@pytest.mark.parametrize("blinn", [False, True])
@pytest.mark.parametrize("physical", [False, True])
@pytest.mark.parametrize("shininess", [0.0, 1.0, 30.0])
def test_no_specular_on_the_unlit_side(blinn, physical, shininess):
    # Light just below the horizon (n.l < 0); the viewer placed where r.v > 0 and n.h > 0.
    l = polar(95.0, 0.0)
    v = polar(60.0, 180.0)
    mats = table({"k_a": 0.3, "k_d": 0.5, "k_s": 0.5, "n": shininess, "blinn": blinn, "physical": physical})
    L = run([[0, 0, 0]], UP, v, mats, [directional(-l, 1.0)], ambient=1.0)
    r = 2 * float(UP @ l) * UP - l
    assert float(r @ v) > 0 and float(unit(l + v) @ UP) > 0  # the lobe would be non-zero
    np.testing.assert_array_equal(L[0], 0.3)


_OBLIQUE = polar(60.0, 0.0)
_P0 = np.array([0.1, 0.0, 0.0])


@pytest.mark.parametrize(
    "light",
    [
        directional(-_OBLIQUE, 1.0),
        point(_P0 + 2.0 * _OBLIQUE, 1.0, attenuation=(0.5, 0.3, 0.2)),
        spot(
            _P0 + 2.0 * _OBLIQUE,
            unit(-_OBLIQUE + [0.0, 0.3, 0.0]),
            1.0,
            cutoff=45.0,
            exponent=2.0,
            attenuation=(0.5, 0.3, 0.2),
        ),
    ],
)
def test_shininess_zero_gives_k_s_even_where_the_base_clamps_to_zero(light):
    # n = 0: (.)^0 = 1 on the whole lit side, also where r.v < 0 (not Mesa's (n.l)^(n.l) with an
    # attenuated or spot light). v = l, so r.v = cos(120 deg) < 0.
    mats = table({"k_s": 0.25, "n": 0.0})
    L = run([_P0], UP, _OBLIQUE, mats, [light])
    l = _OBLIQUE
    r = 2 * l[2] * UP - l
    assert float(r @ _OBLIQUE) < 0
    f_att = 1.0 if light.kind == "directional" else 1.0 / (0.5 + 0.3 * 2.0 + 0.2 * 4.0)
    spot_factor = float(-l @ light.direction) ** 2 if light.kind == "spot" else 1.0
    np.testing.assert_allclose(L[0], 0.25 * f_att * spot_factor, rtol=1e-13)


def test_coloured_lights_act_per_channel():
    l = polar(30.0)
    mats = table({"k_d": [0.2, 0.4, 0.8], "k_s": [0.5, 0.25, 0.1], "n": 4.0})
    v = polar(10.0, 180.0)
    L = run([[0, 0, 0]], UP, v, mats, [directional(-l, [1.0, 0.5, 2.0])])
    r = 2 * l[2] * UP - l
    lobe = float(r @ v) ** 4
    expected = np.array([1.0, 0.5, 2.0]) * (
        np.array([0.2, 0.4, 0.8]) * l[2] + np.array([0.5, 0.25, 0.1]) * lobe
    )
    np.testing.assert_allclose(L[0], expected, rtol=1e-13)


def test_multiple_lights_add():
    mats = table({"k_a": 0.5, "k_d": 0.6, "k_s": 0.3, "n": 5.0})
    p = np.array([0.2, -0.1, 0.0])
    v = unit([0.1, 0.2, 1.0])
    lights = [
        point([1.0, 0.0, 2.0], [1.0, 0.8, 0.6]),
        directional([0.3, 0.0, -1.0], 0.5),
        spot([0.0, 0.0, 3.0], [0, 0, -1], 2.0, cutoff=30.0, exponent=1.0),
    ]
    L = run([p], UP, v, mats, lights, ambient=0.1)
    expected = np.full(3, 0.05)
    for light in lights:
        if light.kind == "directional":
            l, f = -light.direction, 1.0
        else:
            to_light = light.position - p
            d2 = float(to_light @ to_light)
            l, f = to_light / math.sqrt(d2), 1.0 / d2
            if light.kind == "spot":
                f *= float(-l @ light.direction)
        r = 2 * float(UP @ l) * UP - l
        expected = expected + f * light.intensity * (0.6 * l[2] + 0.3 * max(float(r @ v), 0) ** 5)
    np.testing.assert_allclose(L[0], expected, rtol=1e-13)


def test_two_sided_flip_lights_the_back_side_with_minus_n():
    mats = table({"k_d": 0.5, "k_s": 0.5, "n": 3.0, "two_sided": True})
    l = polar(20.0)
    v = polar(40.0, 180.0)
    back = -UP  # the stored normal faces away from light and viewer
    p = np.zeros((2, 3))
    L = illuminate(
        p,
        np.array([back, back]),
        np.array([v, v]),
        np.zeros(2, int),
        mats,
        (directional(-l, 1.0),),
        np.zeros(3),
        two_sided_flip=np.array([True, False]),
    )
    r = 2 * l[2] * UP - l
    np.testing.assert_allclose(L[0], 0.5 * l[2] + 0.5 * float(r @ v) ** 3, rtol=1e-13)
    np.testing.assert_array_equal(L[1], 0.0)


def test_specular_skipped_for_k_s_zero_materials_in_a_mixed_batch():
    mats = table({"k_d": 0.5}, {"k_s": 1.0, "n": 2.0}, {"k_s": 1.0, "n": 2.0, "blinn": True})
    l = polar(45.0)
    v = polar(45.0, 180.0)
    L = run(np.zeros((3, 3)), UP, v, mats, [directional(-l, 1.0)], mid=[0, 1, 2])
    cos45 = math.cos(math.radians(45.0))
    np.testing.assert_allclose(L, [[0.5 * cos45] * 3, [1.0] * 3, [1.0] * 3], rtol=1e-13)


# ----------------------------------------------------------------------------------------------
# Area-light samples
# ----------------------------------------------------------------------------------------------


def test_area_light_sample_cosine_lobe_and_zero_behind_the_emitter():
    # A point sample at z = 2 emitting downwards (normal -z).
    sample = point([0, 0, 2.0], 1.0, normal=np.array([0.0, 0.0, -1.0]))
    mats = table({"k_d": 1.0})
    p = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 4.0]])
    n = np.array([UP, UP, -UP])  # the last point is above the emitter, facing it
    L = run(p, n, UP, mats, [sample])
    d2 = 5.0
    cos_e = cos_i = 2.0 / math.sqrt(d2)
    np.testing.assert_allclose(L[0], cos_e * cos_i / d2, rtol=1e-14)
    np.testing.assert_allclose(L[1], 0.25, rtol=1e-14)
    np.testing.assert_array_equal(L[2], 0.0)


def test_expanded_area_light_matches_point_sample_sum():
    scene = parse_scene(
        {
            "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40},
            "materials": {"white": {"k_d": 0.8, "k_a": 0.0}},
            "shapes": [{"type": "rectangle", "material": "white"}],
            "lights": [
                {
                    "type": "area",
                    "radiance": 2.0,
                    "transform": [
                        {"scale": 0.5},
                        {"rotate": {"axis": [1, 0, 0], "angle": 180}},
                        {"translate": [0, 0, 2]},
                    ],
                }
            ],
        }
    )
    lights = expand_lights(scene, RenderSettings(area_light_samples=2))
    assert len(lights) == 4 and all(l.normal is not None for l in lights)
    mats = material_table(scene)
    p = np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 0.0], [0.0, 0.0, 3.0]])
    n = np.array([UP, UP, -UP])
    L = run(p, n, UP, mats, lights)
    # Closed form: each cell (area 0.25) at (+-0.25, +-0.25, 2) with I_p = L_e A_cell / pi.
    i_p = 2.0 * 0.25 / math.pi
    for row, q in zip(L[:2], p[:2], strict=True):
        expected = 0.0
        for cx in (-0.25, 0.25):
            for cy in (-0.25, 0.25):
                to_light = np.array([cx, cy, 2.0]) - q
                d2 = float(to_light @ to_light)
                cos = 2.0 / math.sqrt(d2)  # both the emitter's and the receiver's cosine
                expected += 0.8 * i_p * cos * cos / d2
        np.testing.assert_allclose(row, expected, rtol=1e-13)
    np.testing.assert_array_equal(L[2], 0.0)  # behind the one-sided emitter
    assert area_light_samples(scene.lights[0], 3)[0].normal is not None
