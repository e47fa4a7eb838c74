"""A scene's environment map (``[environment]``, ``localillum.latlong``) on the raster side: closed forms.

(a) the ambient constant is the solid-angle mean (closed form for a 3-row map, and a brute-force
quadrature of the documented interpolation); (b) a mirror sphere in an empty scene under a constant
map reflects exactly k_m x scale x the map, and the camera sees scale x the map behind it; (c) one
bright texel seen in a flat mirror lands at the pixel the documented convention predicts; (d) bad
maps and keys are refused naming the file and the key; (e) hashes follow the map's bytes.
Mitsuba's own ``envmap`` is checked against the lookup in ``tests/reference/test_reference_environment.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum.imageio import write_exr
from localillum.latlong import lookup, mean_weights, solid_angle_mean
from localillum.render import render
from localillum.scene import SceneError
from localillum.scenefile import load_scene, parse_scene, scene_table
from localillum.settings import RenderSettings


def _texel_direction(j: int, i: int, width: int, height: int) -> np.ndarray:
    """The map-frame direction of texel (row i, column j), written from the convention:
    u = (j + 1/2) / W, v = i / (H - 1), d = (sin phi sin theta, cos theta, -cos phi sin theta)."""
    phi = 2.0 * math.pi * (j + 0.5) / width
    theta = math.pi * i / (height - 1)
    return np.array([math.sin(phi) * math.sin(theta), math.cos(theta), -math.cos(phi) * math.sin(theta)])


def _write(path: Path, texels: np.ndarray) -> Path:
    write_exr(path, {"RGB": np.asarray(texels, np.float32)})
    return path


def _table(tmp_path: Path, environment: dict, shapes: list, materials: dict, **camera: object) -> dict:
    cam = {"origin": [0.0, 0.0, 3.0], "target": [0.0, 0.0, 0.0], "fov": 40.0, "width": 32, "height": 32}
    cam.update(camera)
    return {"camera": cam, "materials": materials, "shapes": shapes, "environment": environment}


def _interior(mask: np.ndarray) -> np.ndarray:
    """Pixels of ``mask`` whose 3 x 3 neighbourhood (clamped at the border) is in ``mask``."""
    padded = np.pad(mask, 1, mode="edge")
    h, w = mask.shape
    return np.all([padded[dy : dy + h, dx : dx + w] for dy in range(3) for dx in range(3)], axis=0)


def _scene(tmp_path: Path, table: dict):
    return parse_scene(table, str(tmp_path / "scene.toml"), tmp_path)


# -------------------------------------------------------------------------- (a) the ambient constant


def test_three_row_map_mean_is_the_closed_form_solid_angle_mean() -> None:
    # Rows at theta = 0, pi/2, pi, linear in theta between them: the top and bottom rows weigh
    # (1/2) int_0^(pi/2) (1 - 2 theta / pi) sin theta = (1 - 2/pi) / 2 each, the middle 2/pi.
    rows = np.array([4.0, 1.0, 0.5])
    texels = np.repeat(rows[:, None, None], 5, axis=1).repeat(3, axis=2)
    expected = (1.0 - 2.0 / math.pi) / 2.0 * (4.0 + 0.5) + 2.0 / math.pi * 1.0
    np.testing.assert_allclose(solid_angle_mean(texels), expected, rtol=1e-12)
    # Neither the plain texel mean nor the trapezoid in theta is the solid-angle mean.
    assert abs(texels.mean() - expected) > 0.1 and abs((4.0 / 4 + 1.0 / 2 + 0.5 / 4) - expected) > 0.1


@pytest.mark.parametrize("height", [3, 8, 33])
def test_mean_weights_integrate_the_documented_interpolation(height: int) -> None:
    """Brute force: the row function linear in theta between rows at i pi / (H - 1), times
    sin(theta) / 2, integrated with the trapezoid rule on 200001 points, for each row's hat."""
    theta = np.linspace(0.0, math.pi, 200001)
    nodes = np.arange(height) * math.pi / (height - 1)
    for i in range(height):
        hat = np.interp(theta, nodes, np.eye(height)[i])
        expected = 0.5 * np.trapezoid(hat * np.sin(theta), theta)
        assert mean_weights(height)[i] == pytest.approx(expected, rel=1e-6)
    assert mean_weights(height).sum() == pytest.approx(1.0, rel=1e-12)


def test_scene_ambient_adds_the_scaled_mean_and_lights_a_diffuse_sphere(tmp_path: Path) -> None:
    rows = np.array([[3.0, 1.0, 2.0], [1.0, 1.0, 1.0], [0.5, 0.25, 0.0]])
    _write(tmp_path / "rows.exr", np.repeat(rows[:, None, :], 4, axis=1))
    mean = (1.0 - 2.0 / math.pi) / 2.0 * (rows[0] + rows[2]) + 2.0 / math.pi * rows[1]
    table = _table(
        tmp_path,
        {"map": "rows.exr", "scale": 2.0, "visible": False},
        [{"type": "sphere", "material": "white", "radius": 1.0}],
        {"white": {"k_d": 0.5}},
    )
    table["lights"] = [{"type": "ambient", "intensity": [0.1, 0.2, 0.3]}]
    scene = _scene(tmp_path, table)
    np.testing.assert_allclose(scene.ambient, [0.1, 0.2, 0.3] + 2.0 * mean, rtol=1e-12)
    image = render(scene, RenderSettings(shading="phong"))
    sphere = image.shape_id == 0
    assert sphere.sum() > 300  # k_d I_a on every pixel: no other light, k_s = 0
    np.testing.assert_allclose(
        image.radiance[sphere], np.broadcast_to(0.5 * scene.ambient, (sphere.sum(), 3)), rtol=2e-7
    )
    assert np.all(image.radiance[~sphere] == 0.0)  # not visible: the (default, black) background


# ------------------------------------------------------------------------ (b) constant map, mirrors


@pytest.mark.parametrize("settings", [RenderSettings(), RenderSettings(shading="flat", samples_per_pixel=4)])
def test_mirror_sphere_under_a_constant_map_reflects_k_m_times_it(tmp_path: Path, settings) -> None:
    value = np.array([0.5, 0.25, 0.75])
    _write(tmp_path / "constant.exr", np.broadcast_to(value, (6, 12, 3)))
    k_m = np.array([0.9, 0.8, 0.7])
    table = _table(
        tmp_path,
        {"map": "constant.exr", "scale": 2.0, "transform": [{"rotate": {"axis": [1, 2, 3], "angle": 40}}]},
        [{"type": "sphere", "material": "chrome", "radius": 0.8}],
        {"chrome": {"k_d": 0.0, "k_m": k_m.tolist()}},
    )
    image = render(_scene(tmp_path, table), settings)
    inside, empty = _interior(image.shape_id == 0), _interior(image.shape_id < 0)  # away from the edge
    assert inside.sum() > 200 and empty.sum() > 200
    np.testing.assert_allclose(
        image.radiance[inside], np.broadcast_to(k_m * 2.0 * value, (inside.sum(), 3)), rtol=2e-7
    )
    np.testing.assert_allclose(
        image.radiance[empty], np.broadcast_to(2.0 * value, (empty.sum(), 3)), rtol=2e-7
    )


def test_hidden_map_is_still_seen_by_mirrors_and_background_is_the_constant(tmp_path: Path) -> None:
    _write(tmp_path / "constant.exr", np.full((4, 8, 3), 0.5))
    table = _table(
        tmp_path,
        {"map": "constant.exr", "visible": False},
        [{"type": "sphere", "material": "chrome", "radius": 1.0}],
        {"chrome": {"k_d": 0.0, "k_m": 1.0}},
    )
    table["background"] = [0.1, 0.2, 0.3]
    image = render(_scene(tmp_path, table))
    np.testing.assert_allclose(image.radiance[16, 16], [0.5, 0.5, 0.5], rtol=2e-7)
    np.testing.assert_allclose(image.radiance[0, 0], [0.1, 0.2, 0.3], rtol=2e-7)


# --------------------------------------------------------------- (c) one bright texel, a flat mirror


def test_one_bright_texel_appears_in_a_flat_mirror_where_the_convention_puts_it(tmp_path: Path) -> None:
    width, height, j, i = 32, 17, 17, 7
    texels = np.zeros((height, width, 3))
    texels[i, j] = 100.0
    _write(tmp_path / "spot.exr", texels)
    table = _table(
        tmp_path,
        {"map": "spot.exr", "visible": False},
        [{"type": "rectangle", "material": "chrome", "transform": [{"scale": [2.0, 2.0, 1.0]}]}],
        {"chrome": {"k_d": 0.0, "k_m": 0.5}},
        origin=[0.0, 0.0, 1.0],
        fov=60.0,
        width=65,
        height=65,
    )
    image = render(_scene(tmp_path, table), RenderSettings(environment_resolution=256))
    # The camera looks down -z with right = +x, up = +y; the ray (a, b, -1) meets the mirror z = 0
    # and leaves along (a, b, 1): it sees the texel where (a, b, 1) is parallel to its direction t.
    t = _texel_direction(j, i, width, height)
    a, b = t[0] / t[2], t[1] / t[2]
    tan = math.tan(math.radians(30.0))
    column = int((a / tan + 1.0) * 65 / 2.0)
    row = int((1.0 - b / tan) * 65 / 2.0)
    assert (row, column) == (20, 15)  # the worked example of the docstring's convention
    luminance = image.radiance.sum(axis=2)
    assert np.unravel_index(np.argmax(luminance), luminance.shape) == (row, column)
    assert image.radiance[row, column, 0] > 0.5 * 0.5 * 100.0  # the tent's top: most of the texel
    assert np.all(image.radiance[:5, :5] == 0.0)  # far from it, the map is black


def test_lookup_reads_texel_centres_and_wraps_the_seam() -> None:
    rng = np.random.default_rng(3)
    width, height = 6, 5
    texels = rng.uniform(0.0, 1.0, (height, width, 3))
    d = np.array([_texel_direction(j, i, width, height) for i in range(1, height - 1) for j in range(width)])
    expected = np.array([texels[i, j] for i in range(1, height - 1) for j in range(width)])
    np.testing.assert_allclose(lookup(texels, d), expected, rtol=1e-12, atol=1e-12)
    # u = 0 (the -z direction) lies halfway between the last column and the first.
    seam = np.array([[0.0, 0.0, -1.0]])
    np.testing.assert_allclose(lookup(texels, seam)[0], 0.5 * (texels[2, -1] + texels[2, 0]), rtol=1e-12)


# ------------------------------------------------------------------------------- (d) bad input


def _bad(tmp_path: Path, environment: dict, **extra: object) -> str:
    table = _table(tmp_path, environment, [], {})
    table.update(extra)
    path = tmp_path / "scene.toml"
    with pytest.raises(SceneError) as info:
        parse_scene(table, str(path), tmp_path)
    return str(info.value)


def test_bad_maps_are_refused_naming_the_file_and_the_key(tmp_path: Path) -> None:
    scene = str(tmp_path / "scene.toml")
    message = _bad(tmp_path, {"map": "absent.exr"})
    assert (
        message.startswith(f"{scene}: environment.map: ")
        and "absent.exr" in message
        and "does not exist" in message
    )
    write_exr(tmp_path / "grey.exr", {"Y": np.ones((4, 8), np.float32)})
    message = _bad(tmp_path, {"map": "grey.exr"})
    assert (
        "environment.map" in message and "grey.exr" in message and "exactly the channels R, G, B" in message
    )
    write_exr(
        tmp_path / "rgba.exr", {"RGB": np.ones((4, 8, 3), np.float32), "A": np.ones((4, 8), np.float32)}
    )
    assert "got A, RGB" in _bad(tmp_path, {"map": "rgba.exr"})
    texels = np.ones((4, 8, 3), np.float32)
    texels[2, 5, 1] = np.nan
    texels[3, 1, 0] = np.inf
    _write(tmp_path / "nan.exr", texels)
    message = _bad(tmp_path, {"map": "nan.exr"})
    assert "nan.exr" in message and "2 texel(s) are not finite" in message and "row 2, column 5" in message
    _write(tmp_path / "negative.exr", -texels.clip(0, 1))
    assert "negative" in _bad(tmp_path, {"map": "negative.exr"})
    _write(tmp_path / "tiny.exr", np.ones((2, 2, 3)))
    assert "at least 2 x 3 texels, got 2 x 2" in _bad(tmp_path, {"map": "tiny.exr"})
    (tmp_path / "sky.hdr").write_bytes(b"#?RADIANCE\n")
    assert "expected an OpenEXR file" in _bad(tmp_path, {"map": "sky.hdr"})
    (tmp_path / "broken.exr").write_bytes(b"not an exr")
    assert "broken.exr" in _bad(tmp_path, {"map": "broken.exr"})


def test_bad_environment_keys_are_refused(tmp_path: Path) -> None:
    _write(tmp_path / "ok.exr", np.ones((4, 8, 3)))
    assert "environment.transform: expected a rotation" in _bad(
        tmp_path, {"map": "ok.exr", "transform": [{"scale": 2.0}]}
    )
    assert "environment.transform: expected no translation" in _bad(
        tmp_path, {"map": "ok.exr", "transform": [{"translate": [0, 1, 0]}]}
    )
    assert "environment.scale" in _bad(tmp_path, {"map": "ok.exr", "scale": -1.0})
    assert "environment.scale" in _bad(tmp_path, {"map": "ok.exr", "scale": 1e30})
    assert "environment.sacle: unknown key" in _bad(tmp_path, {"map": "ok.exr", "sacle": 2.0})
    assert "environment.map: missing required key" in _bad(tmp_path, {"scale": 2.0})
    assert ": background: expected no background with a visible [environment]" in _bad(
        tmp_path, {"map": "ok.exr"}, background=[0.1, 0.1, 0.1]
    )


# ------------------------------------------------------------------------------------ (e) hashes


def test_content_hash_follows_the_map_bytes_and_the_scene_file_round_trips(tmp_path: Path) -> None:
    _write(tmp_path / "sky.exr", np.ones((4, 8, 3)))
    table = _table(tmp_path, {"map": "sky.exr", "scale": 1.5}, [], {})
    (tmp_path / "scene.toml").write_text(
        '[camera]\norigin = [0, 0, 3]\ntarget = [0, 0, 0]\nfov = 40\n\n[environment]\nmap = "sky.exr"\nscale = 1.5\n'
    )
    first = load_scene(tmp_path / "scene.toml")
    assert first.environment is not None and first.environment == _scene(tmp_path, table).environment
    assert not first.environment.texels.flags.writeable
    assert parse_scene(scene_table(first), "again", tmp_path) == first
    no_map = {k: v for k, v in table.items() if k != "environment"}
    assert "environment" not in _scene(tmp_path, no_map).content()  # older scene hashes stay as they were
    scaled = _scene(tmp_path, {**table, "environment": {"map": "sky.exr", "scale": 2.0}})
    assert scaled.content_hash() != _scene(tmp_path, table).content_hash()
    _write(tmp_path / "sky.exr", np.full((4, 8, 3), 1.0 + 2.0**-10))  # same path, other bytes
    assert load_scene(tmp_path / "scene.toml").content_hash() != first.content_hash()
