"""Shading (flat, Gouraud, Phong) through ``render`` on one hand-made triangle.

The camera sits at the origin looking down -z (view frame = world frame); the triangle lies in the
plane z = -2, so the surface point seen through pixel centre (i, j) is known in closed form:
p = (x_ndc tan, y_ndc tan, -1) * 2. Every expected value is computed here from the formulas of the
illumination model (classic Phong / Blinn, ``docs/CONVENTIONS.md``), not from the code under test:

    L = k_a I_a + I_p / d^2 [k_d max(n.l, 0) + [n.l > 0] k_s max(r.v, 0)^n],  r = 2 (n.l) n - l.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum import RenderSettings, parse_scene, render

SIZE = 12
FOV = 90.0
DEPTH = 2.0
VERTICES = np.array([[-3.0, -3.0, -DEPTH], [3.0, -3.0, -DEPTH], [0.0, 3.0, -DEPTH]])
NORMALS = np.array([[-0.3, -0.2, 1.0], [0.3, -0.1, 1.0], [0.0, 0.4, 1.0]])
NORMALS = NORMALS / np.linalg.norm(NORMALS, axis=1, keepdims=True)
LIGHT = np.array([1.0, 1.0, 0.0])
I_P, I_A = 2.0, 0.2
K_A, K_D, K_S, SHININESS = 0.1, 0.6, 0.3, 10.0


def local_model(
    p: np.ndarray, n: np.ndarray, v: np.ndarray, light: np.ndarray = LIGHT, blinn: bool = False
) -> float:
    to_light = light - p
    d2 = float(to_light @ to_light)
    l = to_light / math.sqrt(d2)
    n_dot_l = float(n @ l)
    value = K_D * max(n_dot_l, 0.0)
    if n_dot_l > 0:
        if blinn:
            h = (l + v) / np.linalg.norm(l + v)
            base = float(n @ h)
        else:
            base = float((2.0 * n_dot_l * n - l) @ v)
        value += K_S * max(base, 0.0) ** SHININESS
    return K_A * I_A + I_P / d2 * value


def scene(
    tmp_path: Path,
    *,
    order: tuple[int, int, int] = (0, 1, 2),
    normal_sign: float = 1.0,
    normals: np.ndarray = NORMALS,
    light: np.ndarray = LIGHT,
    two_sided: bool = False,
    specular: str = "phong",
):
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in VERTICES]
    lines += [f"vn {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in normal_sign * normals]
    a, b, c = (k + 1 for k in order)
    lines.append(f"f {a}//{a} {b}//{b} {c}//{c}")
    (tmp_path / "tri.obj").write_text("\n".join(lines) + "\n")
    raw = {
        "camera": {
            "origin": [0.0, 0.0, 0.0],
            "target": [0.0, 0.0, -1.0],
            "fov": FOV,
            "width": SIZE,
            "height": SIZE,
            "near": 0.1,
        },
        "materials": {
            "m": {
                "k_a": K_A,
                "k_d": K_D,
                "k_s": K_S,
                "shininess": SHININESS,
                "specular": specular,
                "two_sided": two_sided,
            }
        },
        "shapes": [{"type": "mesh", "file": "tri.obj", "material": "m"}],
        "lights": [
            {"type": "point", "position": light.tolist(), "intensity": I_P},
            {"type": "ambient", "intensity": I_A},
        ],
    }
    return parse_scene(raw, base_dir=tmp_path)


def pixels():
    """(row, col, p_world, barycentrics) of pixel centres well inside the triangle."""
    tan_half = math.tan(math.radians(FOV) / 2.0)
    a, b, c = VERTICES[:, :2]
    matrix = np.array([b - a, c - a]).T
    for row in range(SIZE):
        for col in range(SIZE):
            x = (2.0 * (col + 0.5) / SIZE - 1.0) * tan_half * DEPTH
            y = (1.0 - 2.0 * (row + 0.5) / SIZE) * tan_half * DEPTH
            beta, gamma = np.linalg.solve(matrix, np.array([x, y]) - a)
            bary = np.array([1.0 - beta - gamma, beta, gamma])
            if bary.min() > 0.02:
                yield row, col, np.array([x, y, -DEPTH]), bary


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def check(image, expected_of) -> None:
    count = 0
    for row, col, p, bary in pixels():
        assert image.radiance[row, col, 0] == pytest.approx(expected_of(p, bary), rel=2e-6), (row, col)
        count += 1
    assert count >= 40


def test_phong_interpolates_and_renormalises_the_normal(tmp_path: Path) -> None:
    image = render(scene(tmp_path), RenderSettings(shading="phong", threads=1))
    check(image, lambda p, bary: local_model(p, unit(bary @ NORMALS), unit(-p)))


def test_gouraud_interpolates_vertex_colours(tmp_path: Path) -> None:
    image = render(scene(tmp_path), RenderSettings(shading="gouraud", threads=1))
    colours = np.array([local_model(VERTICES[k], NORMALS[k], unit(-VERTICES[k])) for k in range(3)])
    check(image, lambda p, bary: float(bary @ colours))
    # The construction separates the two: Gouraud differs from Phong somewhere by > 1 %.
    phong = render(scene(tmp_path), RenderSettings(shading="phong", threads=1))
    assert np.max(np.abs(image.radiance - phong.radiance)) > 0.01 * float(phong.radiance.max())


@pytest.mark.parametrize("flat_at", ["centroid", "first", "last"])
def test_flat_lights_one_point_per_triangle(tmp_path: Path, flat_at: str) -> None:
    image = render(scene(tmp_path), RenderSettings(shading="flat", flat_at=flat_at, threads=1))
    if flat_at == "centroid":
        p = VERTICES.mean(axis=0)
        expected = local_model(p, np.array([0.0, 0.0, 1.0]), unit(-p))  # the face normal
    else:
        k = 0 if flat_at == "first" else 2
        expected = local_model(VERTICES[k], NORMALS[k], unit(-VERTICES[k]))
    check(image, lambda p, bary: expected)


def test_non_local_viewer_uses_one_view_direction(tmp_path: Path) -> None:
    image = render(scene(tmp_path), RenderSettings(shading="phong", local_viewer=False, threads=1))
    v = np.array([0.0, 0.0, 1.0])  # -forward
    check(image, lambda p, bary: local_model(p, unit(bary @ NORMALS), v))
    local = render(scene(tmp_path), RenderSettings(shading="phong", threads=1))
    assert not np.allclose(image.radiance, local.radiance, rtol=1e-3)


def test_two_sided_back_face_is_lit_with_the_flipped_normal(tmp_path: Path) -> None:
    # Wound clockwise as seen from the camera (its front faces -z) with normals to match: seen
    # from behind, a two-sided material lights it with the negated normals, i.e. as the front case.
    back = scene(tmp_path, order=(0, 2, 1), normal_sign=-1.0, two_sided=True)
    image = render(back, RenderSettings(shading="phong", culling=True, threads=1))
    check(image, lambda p, bary: local_model(p, unit(bary @ NORMALS), unit(-p)))


def test_one_sided_back_face_keeps_its_normal_or_is_culled(tmp_path: Path) -> None:
    back = scene(tmp_path, order=(0, 2, 1), normal_sign=-1.0)
    unculled = render(back, RenderSettings(shading="phong", culling=False, threads=1))
    check(unculled, lambda p, bary: K_A * I_A)  # n.l < 0 everywhere: ambient only
    culled = render(back, RenderSettings(shading="phong", culling=True, threads=1))
    assert not np.isfinite(culled.depth).any()


@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_no_specular_where_the_light_is_behind_the_surface(tmp_path: Path, specular: str) -> None:
    # The light is behind the plane (z = -2.5 < -2): n.l < 0 at every point. Blinn's n.h is still
    # positive there (h = normalize(l + v) with v toward the camera), so only the n.l > 0 gate
    # keeps the highlight away: L = k_a I_a.
    light = np.array([3.0, 0.0, -2.5])
    flat_normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    lit_behind = scene(tmp_path, normals=flat_normals, light=light, specular=specular)
    image = render(lit_behind, RenderSettings(shading="phong", threads=1))
    p = np.array([0.0, 0.0, -DEPTH])
    l, v = unit(light - p), unit(-p)
    assert float(np.array([0.0, 0.0, 1.0]) @ unit(l + v)) > 0.1  # the gate matters
    check(image, lambda p, bary: K_A * I_A)


def test_gouraud_two_sided_back_face_lights_vertices_with_flipped_normals(tmp_path: Path) -> None:
    # As the Phong case above, but the vertex colours are computed once per corner with the
    # negated file normals (= NORMALS) and then interpolated.
    back = scene(tmp_path, order=(0, 2, 1), normal_sign=-1.0, two_sided=True)
    image = render(back, RenderSettings(shading="gouraud", culling=True, threads=1))
    colours = np.array([local_model(VERTICES[k], NORMALS[k], unit(-VERTICES[k])) for k in range(3)])
    check(image, lambda p, bary: float(bary @ colours))
