"""The spot cutoff boundary, with a point exactly at the cutoff angle in floating point.

Conventions (``localillum/illumination.py``): the Warn (OpenGL) spot lights a point whose angle
to the axis is <= cutoff (OpenGL: the spot factor is 0 only where the angle is *greater* than the
cutoff), so a point exactly at the cutoff gets cos(theta)^exponent. The linear falloff (Mitsuba's
``spot``) is continuous and 0 where theta >= cutoff, so exactly at the cutoff it is 0.

Construction: the light sits at (1, 2, 3) and points down -z; the lit point p0 = (-2, 2, -1) is
the first vertex of a flat-shaded triangle (``flat_at = "first"``), so p0 itself is lit. The
vector to the light is (3, 0, 4) exactly, d = 5 exactly, and cos(theta) = 4 * (1/5) is the double
0.8 (times 4 is exact). The cutoff c is the double for which cos(radians(c)) is that same 0.8 (found
by stepping through neighbouring doubles), so the comparison is decided at exact equality.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum import RenderSettings, parse_scene, render

LIGHT = (1.0, 2.0, 3.0)
P0 = (-2.0, 2.0, -1.0)
NORMAL = (0.6, 0.0, 0.8)  # unit, toward the light: n.l = 1
COS_THETA = 4.0 * (1.0 / 5.0)
SETTINGS = RenderSettings(shading="flat", flat_at="first", culling=False, threads=1)


def _cos_of_degrees(c: float) -> float:
    return math.cos(math.radians(c))


def exact_cutoff() -> float:
    """A double c with cos(radians(c)) == 0.8 (the double) both in math and NumPy."""
    start = math.degrees(math.acos(COS_THETA))
    for direction in (math.inf, -math.inf):
        c = start
        for _ in range(64):
            if _cos_of_degrees(c) == COS_THETA and float(np.cos(np.radians(c))) == COS_THETA:
                return c
            c = math.nextafter(c, direction)
    raise AssertionError("no double cutoff with cos == 0.8 near acos(0.8)")


def cutoff_just_inside_cos() -> float:
    """The largest double cutoff below exact_cutoff() whose cosine is > 0.8 (theta > cutoff)."""
    c = exact_cutoff()
    while _cos_of_degrees(c) <= COS_THETA:
        c = math.nextafter(c, 0.0)
    return c


def render_spot(tmp_path: Path, **spot: object) -> float:
    """The flat colour (red channel) of the triangle lit at P0 by the spot."""
    x, y, z = P0
    (tmp_path / "tri.obj").write_text(
        f"v {x} {y} {z}\nv {x + 2} {y} {z}\nv {x} {y + 2} {z}\n"
        f"vn {NORMAL[0]} {NORMAL[1]} {NORMAL[2]}\nf 1//1 2//1 3//1\n"
    )
    raw = {
        "camera": {
            "origin": [-1.5, 2.5, 6.0],
            "target": [-1.5, 2.5, -1.0],
            "fov": 40.0,
            "width": 16,
            "height": 16,
        },
        "materials": {"white": {"k_d": 1.0}},
        "shapes": [{"type": "mesh", "file": "tri.obj", "material": "white"}],
        "lights": [
            {"type": "spot", "position": list(LIGHT), "direction": [0.0, 0.0, -1.0], "intensity": 1.0, **spot}
        ],
    }
    image = render(parse_scene(raw, base_dir=tmp_path), SETTINGS)
    covered = np.isfinite(image.depth)
    assert covered.sum() > 10
    values = image.radiance[covered][:, 0]
    assert np.all(values == values[0])  # flat: one colour
    return float(values[0])


def test_construction_is_exact() -> None:
    to_light = np.subtract(LIGHT, P0)
    assert to_light.tolist() == [3.0, 0.0, 4.0]
    assert math.sqrt(float(to_light @ to_light)) == 5.0
    assert COS_THETA == 0.8
    assert _cos_of_degrees(exact_cutoff()) == COS_THETA
    assert _cos_of_degrees(cutoff_just_inside_cos()) > COS_THETA


def test_warn_spot_lights_a_point_exactly_at_the_cutoff(tmp_path: Path) -> None:
    exponent = 2.0
    value = render_spot(tmp_path, cutoff=exact_cutoff(), exponent=exponent)
    # L = k_d I_p (n.l) / d^2 * cos(theta)^exponent, with n.l = 1, d = 5.
    expected = 1.0 / 25.0 * COS_THETA**exponent
    assert value == pytest.approx(expected, rel=1e-6)


def test_warn_spot_is_dark_just_outside_the_cutoff(tmp_path: Path) -> None:
    assert render_spot(tmp_path, cutoff=cutoff_just_inside_cos(), exponent=2.0) == 0.0


@pytest.mark.parametrize("beam_fraction", [0.5, 0.9])
def test_linear_spot_is_zero_exactly_at_the_cutoff(tmp_path: Path, beam_fraction: float) -> None:
    cutoff = exact_cutoff()
    value = render_spot(tmp_path, cutoff=cutoff, falloff="linear", beam_width=beam_fraction * cutoff)
    assert value == 0.0


def test_linear_spot_inside_the_ring(tmp_path: Path) -> None:
    # theta = acos(0.8) at the half-way angle between beam_width and cutoff: factor 1/2.
    theta = math.degrees(math.acos(COS_THETA))
    value = render_spot(tmp_path, cutoff=theta + 5.0, falloff="linear", beam_width=theta - 5.0)
    assert value == pytest.approx(0.5 / 25.0, rel=1e-6)


def test_linear_spot_is_one_exactly_at_the_beam_width(tmp_path: Path) -> None:
    cutoff = exact_cutoff()
    value = render_spot(tmp_path, cutoff=cutoff + 10.0, falloff="linear", beam_width=cutoff)
    assert value == pytest.approx(1.0 / 25.0, rel=1e-6)
