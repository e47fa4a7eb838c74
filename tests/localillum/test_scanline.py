"""The lecture's scan-line interpolation of quads kept whole (``interpolation = "scanline"``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from localillum import scenes
from localillum.database import build_world
from localillum.render import render
from localillum.scanline import find_quads
from localillum.scene import Scene
from localillum.scenefile import load_scene, parse_scene, scene_table
from localillum.settings import RenderSettings

QUAD = "interpolation_rotated_quad"


def _scene(size: int = 64) -> Scene:
    table = scene_table(load_scene(scenes.path(QUAD)))
    table["camera"].update(width=size, height=size)
    return parse_scene(table, QUAD)


def _turned(angle: float) -> Scene:
    table = scene_table(_scene())
    for shape in table["shapes"]:
        shape["transform"] = [{"rotate": {"axis": [0.0, 0.0, 1.0], "angle": angle}}, *shape["transform"]]
    return parse_scene(table, f"{QUAD} turned {angle}")


@pytest.mark.parametrize(("tessellation", "cells"), [(4, 1), (8, 4), (16, 16)])
def test_rectangle_cells_are_found_as_quads(tessellation: int, cells: int) -> None:
    world = build_world(_scene(), RenderSettings(tessellation=tessellation))
    quads, face_quad = find_quads(world)
    assert quads.shape == (cells, 4)
    assert np.all(face_quad >= 0) and np.bincount(face_quad).tolist() == [2] * cells
    # cyclic corners: consecutive corners are cell edges (length 2 / sqrt(cells)), not diagonals
    p = world.p_world[quads]
    edges = np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2)
    np.testing.assert_allclose(edges, 2.0 / math.sqrt(cells), rtol=1e-12)


def test_head_on_quad_is_bilinear_in_the_corner_radiances() -> None:
    """One cell seen head-on: edge-then-span interpolation is bilinear interpolation of the four
    corner radiances L = k_d I_p (n.l) / d^2 = 0.8 * 0.3 * 0.35 / d^3 (physical Lambert, the
    light at (0.75, 0.75, 0.35))."""
    size = 64
    image = render(_scene(size), RenderSettings(shading="gouraud", tessellation=4, interpolation="scanline"))

    def corner(x: float, y: float) -> float:
        d = math.sqrt((x - 0.75) ** 2 + (y - 0.75) ** 2 + 0.35**2)
        return 0.8 * 0.3 * 0.35 / d**3

    c00, c10, c01, c11 = corner(-1, -1), corner(1, -1), corner(-1, 1), corner(1, 1)
    half = math.tan(math.radians(22.5)) * 3.0  # camera at z = 3, fov 45 along x
    centres = (np.arange(size) + 0.5) / size
    x = (2.0 * centres - 1.0) * half
    y = (1.0 - 2.0 * centres) * half
    X, Y = np.meshgrid(x, y)
    u, v = (X + 1.0) / 2.0, (Y + 1.0) / 2.0
    expected = c00 * (1 - u) * (1 - v) + c10 * u * (1 - v) + c01 * (1 - u) * v + c11 * u * v
    inside = (np.abs(X) < 0.97) & (np.abs(Y) < 0.97)
    got = image.radiance[..., 0].astype(np.float64)
    np.testing.assert_allclose(got[inside], expected[inside], rtol=2e-5, atol=1e-6)


def test_turning_the_quad_changes_triangles_but_not_scanline() -> None:
    """Turned by 90 degrees the square is the same, only its triangulation's diagonal flips: the
    triangulated Gouraud image changes by about |k|/6 = 0.110, the scan-line image (bilinear both
    times) does not."""
    settings = RenderSettings(shading="gouraud", tessellation=4)
    a, b = _scene(), _turned(90.0)
    for mode, low, high in (("scanline", 0.0, 1e-6), ("screen", 0.08, 0.14)):
        x = render(a, settings.replace(interpolation=mode))
        y = render(b, settings.replace(interpolation=mode))
        both = (x.face >= 0) & (y.face >= 0)
        diff = float(np.abs(x.radiance - y.radiance).mean(axis=-1)[both].mean())
        assert low <= diff <= high, (mode, diff)


def test_rolling_the_camera_makes_scanline_orientation_dependent() -> None:
    """Rolled 45 degrees (the image turns, nothing else): the triangle rasterizer's image only turns
    with it, but scan-lines now cross the quad diagonally, so its shading changes (the lecture's
    orientation dependence). Measured at the image centre column through the quad's middle."""
    scene = _scene(96)
    settings = RenderSettings(shading="gouraud", tessellation=4)
    rolled = scene.with_camera(up=np.array([math.sin(math.radians(45)), math.cos(math.radians(45)), 0.0]))
    centre = 48
    values = {}
    for mode in ("scanline", "screen"):
        still = render(scene, settings.replace(interpolation=mode)).radiance
        turned = render(rolled, settings.replace(interpolation=mode)).radiance
        values[mode] = (float(still[centre, centre, 0]), float(turned[centre, centre, 0]))
    # the quad's centre: bilinear gives the mean of the corners; the 45-degree scan-line split along
    # the horizontal diagonal gives the mean of that diagonal's two corners
    still, turned = values["scanline"]
    assert abs(still - turned) > 0.05
    assert np.all(np.isfinite(list(values["scanline"])))
