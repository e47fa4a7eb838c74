"""Tests of ``localillum.illumination`` on degenerate, extreme and bad inputs (finite, documented
values or a clear error), its determinism, and depth cueing against OpenGL's linear fog."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.illumination_cases import UP, directional, point, polar, run, spot, table

from localillum.illumination import depth_cue, illuminate
from localillum.scene import DepthCue, Light

# ----------------------------------------------------------------------------------------------
# Degenerate inputs, determinism, errors
# ----------------------------------------------------------------------------------------------


def test_degenerate_inputs_give_finite_documented_values():
    mats = table(
        {"k_a": 0.5, "k_d": 0.5, "k_s": 0.5, "n": 10.0},
        {"k_a": 0.5, "k_d": 0.5, "k_s": 0.5, "n": 0.0, "blinn": True},
    )
    light_at_origin = point([0.0, 0.0, 0.0], 1.0)
    above = [point([0, 0, 1.0]), directional([0, 0, -1])]
    cases = [  # (n, v, p, lights, material, expected L with I_a = 1)
        (np.zeros(3), UP, np.zeros(3), above, 0, 0.5),  # zero normal: ambient only
        (np.zeros(3), UP, np.zeros(3), above, 1, 0.5),
        (UP, UP, np.zeros(3), [light_at_origin], 0, 0.5),  # light at the point: no contribution
        (UP, UP, np.zeros(3), [light_at_origin], 1, 0.5),
        (UP, UP, np.array([0, 0, 1e-300]), [light_at_origin], 0, 0.5),  # d < min_distance
        # zero view vector (point at the eye): diffuse 0.5, Phong r.v = 0 -> 0^10 = 0.
        (UP, np.zeros(3), np.zeros(3), [point([0, 0, 1.0])], 0, 1.0),
        # ... and Blinn: h = l, n.h = 1 -> k_s.
        (UP, np.zeros(3), np.zeros(3), [point([0, 0, 1.0])], 1, 1.5),
    ]
    for n, v, p, lights, m, expected in cases:
        L = run([p], n, v, mats, lights, ambient=1.0, mid=[m])
        np.testing.assert_allclose(L[0], expected, rtol=1e-15)
    # Blinn with l = -v (half vector undefined): n.h taken as 0, and n = 0 gives k_s.
    L = run([np.zeros(3)], UP, -polar(30.0), mats, [directional(-polar(30.0))], mid=[1])
    np.testing.assert_allclose(L[0], 0.5 * math.cos(math.radians(30.0)) + 0.5, rtol=1e-14)


def test_zero_normal_rows_are_ambient_only():
    mats = table({"k_a": 0.2, "k_d": 0.9, "k_s": 0.9, "n": 0.0})
    L = run(
        [[0, 0, 0], [1, 1, 0]],
        np.zeros(3),
        UP,
        mats,
        [point([0, 0, 1.0]), directional([1, 0, -1]), spot([0, 0, 1.0], [0, 0, -1], cutoff=90.0)],
        ambient=1.0,
    )
    np.testing.assert_array_equal(L, 0.2)


def test_extreme_values_stay_finite():
    mats = table(
        {"k_a": 0.1, "k_d": 1.0, "k_s": 1.0, "n": 1e6},
        {"k_d": 1.0, "k_s": 1.0, "n": 1e6, "physical": True, "blinn": True},
    )
    rng = np.random.default_rng(1)
    n = rng.normal(size=(200, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = rng.normal(size=(200, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    p = rng.normal(size=(200, 3)) * 1e-3
    lights = [
        point([0, 0, 0], 1e6),
        point([0, 0, 1e-6], 1.0, attenuation=(0.0, 0.0, 1e-300)),
        spot([1e3, 0, 0], [-1, 0, 0], 1.0, cutoff=1e-3, exponent=1e4),
        directional([0, 0, -1], 1e10),
    ]
    L = run(p, n, v, mats, lights, mid=rng.integers(0, 2, 200))
    assert np.all(np.isfinite(L)) and np.all(L >= 0)


def test_chunking_does_not_change_a_single_bit():
    rng = np.random.default_rng(7)
    count = 1001
    n = rng.normal(size=(count, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = rng.normal(size=(count, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    p = rng.normal(size=(count, 3))
    mats = table(
        {"k_a": 0.1, "k_d": 0.5, "k_s": 0.4, "n": 17.0},
        {"k_d": 0.3, "k_s": 0.6, "n": 2.5, "physical": True, "blinn": True},
        {"k_d": 0.7},
    )
    lights = [
        point([1, 2, 3], [1.0, 0.5, 0.2]),
        spot([0, 0, 3], [0, 0, -1], 2.0, cutoff=50.0, beam_width=20.0, falloff="linear"),
    ]
    mid = rng.integers(0, 3, count)
    flip = rng.random(count) < 0.3
    reference = run(p, n, v, mats, lights, 0.2, mid, two_sided_flip=flip)
    for chunk in (1, 7, 500, 4096):
        again = run(p, n, v, mats, lights, 0.2, mid, two_sided_flip=flip, chunk_size=chunk)
        np.testing.assert_array_equal(again, reference)


def test_a_points_result_does_not_depend_on_the_other_points():
    # Bit for bit: alone, in a single-material batch, or mixed with other materials and lights
    # of other colours (the uniform / grey shortcuts must not change the arithmetic).
    rng = np.random.default_rng(3)
    count = 64
    n = rng.normal(size=(count, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = rng.normal(size=(count, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    p = rng.normal(size=(count, 3))
    mats = table(
        {"k_a": 0.1, "k_d": 0.5, "k_s": 0.4, "n": 17.0},
        {"k_d": 0.3, "k_s": 0.6, "n": 2.5, "physical": True, "blinn": True},
        {"k_d": 0.7, "k_s": 0.2, "n": 17.0, "blinn": True},
    )
    lights = [point([1, 2, 3], 0.7), directional([0, -1, -1], 0.4)]
    mid = rng.integers(0, 3, count)
    mixed = run(p, n, v, mats, lights, 0.2, mid)
    for material in range(3):
        rows = np.flatnonzero(mid == material)
        alone = run(p[rows], n[rows], v[rows], mats, lights, 0.2, mid[rows])
        np.testing.assert_array_equal(alone, mixed[rows])
    first = run(p[:1], n[:1], v[:1], mats, lights, 0.2, mid[:1])
    np.testing.assert_array_equal(first, mixed[:1])


def test_bad_materials_raise():
    mats = table({"k_d": 1.0, "n": -1.0})
    with pytest.raises(ValueError, match=r"materials\.shininess"):
        run([[0, 0, 0]], UP, UP, mats, [point([0, 0, 1])])
    mats = table({"k_d": np.nan})
    with pytest.raises(ValueError, match=r"materials\.k_d"):
        run([[0, 0, 0]], UP, UP, mats, [point([0, 0, 1])])


@pytest.mark.parametrize("bad", ["p", "n", "v"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_inputs_raise_naming_the_argument(bad, value):
    arrays = {"p": np.zeros((4, 3)), "n": np.tile(UP, (4, 1)), "v": np.tile(UP, (4, 1))}
    arrays[bad][2, 1] = value
    with pytest.raises(ValueError, match=f"{bad}_world.*row 2"):
        illuminate(
            arrays["p"],
            arrays["n"],
            arrays["v"],
            np.zeros(4, int),
            table({"k_d": 1}),
            (point([0, 0, 1]),),
            np.zeros(3),
        )


def test_bad_arguments_raise_clear_errors():
    mats = table({"k_d": 1.0})
    p = np.zeros((2, 3))
    n = np.tile(UP, (2, 1))
    with pytest.raises(ValueError, match="material_id must be in"):
        illuminate(p, n, n, np.array([0, 1]), mats, (), np.zeros(3))
    with pytest.raises(ValueError, match="n_world must have shape"):
        illuminate(p, n[:1], n, np.zeros(2, int), mats, (), np.zeros(3))
    area = Light("area", np.ones(3), position=np.zeros(3), normal=UP)
    with pytest.raises(ValueError, match="expand area lights"):
        illuminate(p, n, n, np.zeros(2, int), mats, (area,), np.zeros(3))
    with pytest.raises(ValueError, match="ambient light goes in"):
        illuminate(p, n, n, np.zeros(2, int), mats, (Light("ambient", np.ones(3)),), np.zeros(3))
    with pytest.raises(ValueError, match="v_world is None"):
        illuminate(p, n, None, np.zeros(2, int), mats, (), np.zeros(3))
    assert illuminate(
        np.zeros((0, 3)),
        np.zeros((0, 3)),
        np.zeros((0, 3)),
        np.zeros(0, int),
        mats,
        (point([0, 0, 1]),),
        np.zeros(3),
    ).shape == (0, 3)


# ----------------------------------------------------------------------------------------------
# Depth cueing
# ----------------------------------------------------------------------------------------------


def test_depth_cue_endpoints_midpoint_and_clamping():
    cue = DepthCue(front=2.0, back=6.0, s_front=0.9, s_back=0.1, colour=np.array([0.2, 0.4, 0.6]))
    L = np.tile([1.0, 1.0, 1.0], (6, 1))
    depth = np.array([0.0, 2.0, 4.0, 6.0, 10.0, np.inf])
    out = depth_cue(L, depth, cue)
    s0 = np.array([0.9, 0.9, 0.5, 0.1, 0.1, 0.1])
    expected = s0[:, None] * 1.0 + (1 - s0)[:, None] * np.array([0.2, 0.4, 0.6])
    np.testing.assert_allclose(out, expected, rtol=1e-15)


def test_depth_cue_is_opengl_linear_fog_for_s_front_1_s_back_0():
    # GL: f = clamp((end - c) / (end - start), 0, 1), C = f C + (1 - f) C_fog.
    start, end = 1.0, 5.0
    fog = np.array([0.5, 0.6, 0.7])
    c = np.linspace(0.0, 7.0, 15)
    colour = np.stack([np.linspace(0, 1, 15)] * 3, 1)
    f = np.clip((end - c) / (end - start), 0.0, 1.0)[:, None]
    out = depth_cue(colour, c, DepthCue(front=start, back=end, colour=fog))
    np.testing.assert_allclose(out, f * colour + (1 - f) * fog, rtol=1e-14, atol=1e-16)
    image = depth_cue(np.ones((2, 3, 3)), np.full((2, 3), 3.0), DepthCue(1.0, 5.0))
    np.testing.assert_allclose(image, 0.5)
    with pytest.raises(ValueError, match="NaN"):
        depth_cue(np.ones((1, 3)), np.array([np.nan]), DepthCue(1.0, 5.0))
