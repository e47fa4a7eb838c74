"""Checks of the closed forms and quadratures the reference tests rely on (tests/support/): quadratures
against derived closed forms, the camera model against Mitsuba's sensor.

The helpers themselves live in ``tests/support/closed_forms.py`` and ``tests/support/pinhole.py``;
nothing there imports the code under test (``reference``). They do not use
``localillum.radiometry`` either, on purpose: they are the independent formulas.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.closed_forms import blinn_norm_exact, grid_specular_albedo, phong_specular_albedo
from support.pinhole import pixel_ray_directions

# ------------------------------------------------------------------ checks of these


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0, 1000.0])
def test_phong_specular_albedo_is_one_at_normal_incidence(n):
    # (n + 2)/(2 pi) * 2 pi * integral_0^1 mu^(n+1) d mu = 1 exactly.
    assert phong_specular_albedo(n, 0.0) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("n", [1.0, 10.0, 100.0])
@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 60.0, 85.0])
def test_grid_quadrature_matches_the_1d_phong_albedo(n, theta_deg):
    theta = math.radians(theta_deg)
    one_d = phong_specular_albedo(n, theta)
    assert grid_specular_albedo("phong", n, theta) == pytest.approx(one_d, abs=2e-6)
    # Clipping only removes negative cos(theta_o): between the unclipped
    # value cos(theta_i) and 1.
    assert math.cos(theta) - 1e-9 <= one_d <= 1.0 + 1e-9


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0])
def test_grid_quadrature_matches_the_blinn_closed_form_at_normal_incidence(n):
    assert grid_specular_albedo("blinn", n, 0.0) * blinn_norm_exact(n) == pytest.approx(1.0, abs=2e-6)


def test_camera_model_matches_mitsuba_sensor():
    from reference.variant import import_mitsuba

    mi = import_mitsuba()
    origin, target, up = [0.5, -1.0, 4.0], [0.2, 0.1, 0.0], [0.0, 1.0, 0.0]
    width, height, fov = 24, 16, 40.0
    sensor = mi.load_dict(
        {
            "type": "perspective",
            "fov": fov,
            "to_world": mi.ScalarTransform4f().look_at(origin=origin, target=target, up=up),
            "film": {"type": "hdrfilm", "width": width, "height": height},
        }
    )
    rng = np.random.default_rng(1)
    film_xy = rng.uniform([0, 0], [width, height], size=(200, 2))
    expected = pixel_ray_directions(origin, target, up, fov, width, height, film_xy)
    got = []
    for x, y in film_xy:
        ray, _ = sensor.sample_ray(
            0.0, 0.5, mi.Point2f(float(x / width), float(y / height)), mi.Point2f(0.5, 0.5)
        )
        got.append(np.array(ray.d).ravel())
    np.testing.assert_allclose(np.array(got), expected, atol=2e-6)
