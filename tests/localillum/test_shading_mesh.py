"""Flat and Gouraud shading of a mesh with more faces and vertices than a triangle's three.

The one-triangle scene of ``test_shading.py`` cannot tell the number of faces from the number of
vertices or from 3 (the id ranges of the per-face and per-vertex lighting): this fan of four
triangles around an off-centre vertex, five vertices listed in a shuffled order, can. The mesh lies
in the plane z = -2 facing the camera at the origin (view frame = world frame), so the surface point
and the barycentrics of each pixel centre are known in closed form, and every expected value comes
from the illumination formula written here, not from the code under test:

    L = k_a I_a + I_p / d^2 [k_d max(n.l, 0) + [n.l > 0] k_s max(r.v, 0)^n],  r = 2 (n.l) n - l.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from localillum import RenderSettings, parse_scene, render
from localillum.database import build_world
from localillum.scene import Scene

SIZE = 16
FOV = 90.0
DEPTH = 2.0
# File order (0-based): the centre vertex is the fourth, so no face id equals a vertex id by accident.
VERTICES = np.array(
    [[-3.0, -3.0, -DEPTH], [3.0, -3.0, -DEPTH], [3.0, 3.0, -DEPTH], [0.3, -0.2, -DEPTH], [-3.0, 3.0, -DEPTH]]
)
NORMALS = np.array([[-0.3, -0.2, 1.0], [0.3, -0.1, 1.0], [0.2, 0.3, 1.0], [0.0, 0.0, 1.0], [-0.2, 0.4, 1.0]])
NORMALS = NORMALS / np.linalg.norm(NORMALS, axis=1, keepdims=True)
CENTRE = 3
FACES = np.array([[CENTRE, 0, 1], [CENTRE, 1, 2], [CENTRE, 2, 4], [CENTRE, 4, 0]])  # counter-clockwise
LIGHT = np.array([1.0, 1.5, 0.5])
I_P, I_A = 2.0, 0.2
K_A, K_D, K_S, SHININESS = 0.1, 0.6, 0.3, 10.0


def local_model(p: np.ndarray, n: np.ndarray) -> float:
    v = -p / np.linalg.norm(p)
    to_light = LIGHT - p
    d2 = float(to_light @ to_light)
    l = to_light / math.sqrt(d2)
    n_dot_l = float(n @ l)
    value = K_D * max(n_dot_l, 0.0)
    if n_dot_l > 0:
        value += K_S * max(float((2.0 * n_dot_l * n - l) @ v), 0.0) ** SHININESS
    return K_A * I_A + I_P / d2 * value


def fan_scene(tmp_path: Path) -> Scene:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in VERTICES.tolist()]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in NORMALS.tolist()]
    lines += ["f " + " ".join(f"{k + 1}//{k + 1}" for k in face) for face in FACES]
    (tmp_path / "fan.obj").write_text("\n".join(lines) + "\n")
    raw = {
        "camera": {
            "origin": [0.0, 0.0, 0.0],
            "target": [0.0, 0.0, -1.0],
            "fov": FOV,
            "width": SIZE,
            "height": SIZE,
            "near": 0.1,
        },
        "materials": {"m": {"k_a": K_A, "k_d": K_D, "k_s": K_S, "shininess": SHININESS}},
        "shapes": [{"type": "mesh", "file": "fan.obj", "material": "m"}],
        "lights": [
            {"type": "point", "position": LIGHT.tolist(), "intensity": I_P},
            {"type": "ambient", "intensity": I_A},
        ],
    }
    return parse_scene(raw, base_dir=tmp_path)


def pixels() -> Iterator[tuple[int, int, np.ndarray, int, np.ndarray]]:
    """(row, col, p_world, face, barycentrics) of pixel centres well inside one face."""
    tan_half = math.tan(math.radians(FOV) / 2.0)
    for row in range(SIZE):
        for col in range(SIZE):
            x = (2.0 * (col + 0.5) / SIZE - 1.0) * tan_half * DEPTH
            y = (1.0 - 2.0 * (row + 0.5) / SIZE) * tan_half * DEPTH
            for f, (a, b, c) in enumerate(VERTICES[FACES][:, :, :2]):
                beta, gamma = np.linalg.solve(np.array([b - a, c - a]).T, np.array([x, y]) - a)
                bary = np.array([1.0 - beta - gamma, beta, gamma])
                if bary.min() > 0.02:
                    yield row, col, np.array([x, y, -DEPTH]), f, bary


def check(radiance: np.ndarray, expected_of: Callable[[np.ndarray, int, np.ndarray], float]) -> None:
    faces_seen = set()
    for row, col, p, f, bary in pixels():
        assert radiance[row, col, 0] == pytest.approx(expected_of(p, f, bary), rel=2e-6), (row, col, f)
        faces_seen.add(f)
    assert faces_seen == {0, 1, 2, 3}


def test_gouraud_on_a_fan_interpolates_each_faces_vertex_colours(tmp_path: Path) -> None:
    image = render(fan_scene(tmp_path), RenderSettings(shading="gouraud", threads=1))
    colours = np.array([local_model(VERTICES[k], NORMALS[k]) for k in range(len(VERTICES))])
    check(image.radiance, lambda p, f, bary: float(bary @ colours[FACES[f]]))
    assert (image.face >= 0).all() and set(np.unique(image.face).tolist()) == {0, 1, 2, 3}


@pytest.mark.parametrize("flat_at", ["centroid", "first", "last"])
def test_flat_on_a_fan_lights_one_point_per_face(tmp_path: Path, flat_at: str) -> None:
    image = render(fan_scene(tmp_path), RenderSettings(shading="flat", flat_at=flat_at, threads=1))

    def expected(p: np.ndarray, f: int, bary: np.ndarray) -> float:
        if flat_at == "centroid":
            return local_model(VERTICES[FACES[f]].mean(axis=0), np.array([0.0, 0.0, 1.0]))
        k = FACES[f][0 if flat_at == "first" else 2]
        return local_model(VERTICES[k], NORMALS[k])

    check(image.radiance, expected)


def test_phong_on_a_fan_interpolates_each_faces_normals(tmp_path: Path) -> None:
    image = render(fan_scene(tmp_path), RenderSettings(shading="phong", threads=1))

    def expected(p: np.ndarray, f: int, bary: np.ndarray) -> float:
        n = bary @ NORMALS[FACES[f]]
        return local_model(p, n / np.linalg.norm(n))

    check(image.radiance, expected)


# A triangle tilted away from the camera (depths 2 to 4): screen-linear and perspective-correct
# interpolation differ, and Phong's surface point is the interpolated position under "screen" (the
# scan-line artefact) but the pixel ray's hit under "perspective".
TILTED = np.array([[-1.6, -1.6, -2.0], [2.4, -2.0, -4.0], [0.0, 2.0, -2.5]])
TILTED_NORMALS = NORMALS[[0, 1, 4]]


def tilted_scene(tmp_path: Path) -> Scene:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in TILTED.tolist()]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in TILTED_NORMALS.tolist()]
    lines.append("f 1//1 2//2 3//3")
    (tmp_path / "tilted.obj").write_text("\n".join(lines) + "\n")
    raw = {
        "camera": {
            "origin": [0.0, 0.0, 0.0],
            "target": [0.0, 0.0, -1.0],
            "fov": FOV,
            "width": SIZE,
            "height": SIZE,
            "near": 0.1,
        },
        "materials": {"m": {"k_a": K_A, "k_d": K_D, "k_s": K_S, "shininess": SHININESS}},
        "shapes": [{"type": "mesh", "file": "tilted.obj", "material": "m"}],
        "lights": [
            {"type": "point", "position": LIGHT.tolist(), "intensity": I_P},
            {"type": "ambient", "intensity": I_A},
        ],
    }
    return parse_scene(raw, base_dir=tmp_path)


@pytest.mark.parametrize("interpolation", ["screen", "perspective"])
def test_phong_surface_point_follows_the_interpolation_mode(tmp_path: Path, interpolation: str) -> None:
    image = render(
        tilted_scene(tmp_path), RenderSettings(shading="phong", interpolation=interpolation, threads=1)
    )
    tan_half = math.tan(math.radians(FOV) / 2.0)
    ndc = TILTED[:, :2] / -TILTED[:, 2:3] / tan_half  # (3, 2) projected vertices
    normal = np.cross(TILTED[1] - TILTED[0], TILTED[2] - TILTED[0])
    checked, far_apart = 0, 0
    for row in range(SIZE):
        for col in range(SIZE):
            x_ndc, y_ndc = 2.0 * (col + 0.5) / SIZE - 1.0, 1.0 - 2.0 * (row + 0.5) / SIZE
            beta, gamma = np.linalg.solve(
                np.array([ndc[1] - ndc[0], ndc[2] - ndc[0]]).T, np.array([x_ndc, y_ndc]) - ndc[0]
            )
            screen = np.array([1.0 - beta - gamma, beta, gamma])
            if screen.min() < 0.02:
                continue
            ray = np.array([x_ndc * tan_half, y_ndc * tan_half, -1.0])
            hit = ray * float(normal @ TILTED[0]) / float(normal @ ray)
            # 3D barycentrics of the hit: the perspective-correct weights.
            matrix = np.array([TILTED[1] - TILTED[0], TILTED[2] - TILTED[0]]).T
            correct = np.linalg.lstsq(matrix, hit - TILTED[0], rcond=None)[0]
            correct = np.array([1.0 - correct.sum(), *correct])
            bary = screen if interpolation == "screen" else correct
            p = bary @ TILTED if interpolation == "screen" else hit
            n = bary @ TILTED_NORMALS
            expected = local_model(p, n / np.linalg.norm(n))
            assert image.radiance[row, col, 0] == pytest.approx(expected, rel=2e-6), (row, col)
            checked += 1
            far_apart += bool(np.linalg.norm(screen @ TILTED - hit) > 0.05)
    assert checked >= 40
    assert far_apart >= 20  # the construction separates the two modes


def test_phong_falls_back_to_the_face_normal_where_vertex_normals_vanish(tmp_path: Path) -> None:
    # Zero vertex normals interpolate to zero: Phong then lights with the face normal (0, 0, 1)
    # and reports it as the pixel's normal.
    scene = fan_scene(tmp_path)
    settings = RenderSettings(shading="phong", threads=1)
    world = build_world(scene, settings)
    broken = dataclasses.replace(world, n_world=np.zeros_like(world.n_world))
    image = render(scene, settings, world=broken)
    check(image.radiance, lambda p, f, bary: local_model(p, np.array([0.0, 0.0, 1.0])))
    covered = int(image.coverage.sum())
    np.testing.assert_array_equal(image.normal[image.coverage], [[0.0, 0.0, 1.0]] * covered)
