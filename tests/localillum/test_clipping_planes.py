"""Near and far clipping through ``render`` on hand-made meshes, with closed-form coverage.

Issue 9, item 10: a mutant moving the near plane to z_clip >= -w (NDC z >= -1, i.e. view depth
d >= f n / (2 f - n), about near / 2) went unnoticed, because no test put geometry between near/2
and near; the trivial accept of a triangle lying exactly on the near or far plane was untested.

Conventions (``docs/CONVENTIONS.md``, ``localillum/camera.py``): the view volume is the closed set
0 <= z_clip <= w, i.e. near <= d <= far. A triangle exactly on the near plane (d = near) or exactly
on the far plane (d = far) is inside (kept and drawn, at depth near or far); one a hair outside is
rejected. The camera here sits at the origin looking down -z with near = 1, so the view transform is
the identity and z_clip = 0 (resp. w) is exact in floating point at d = near (resp. far).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum import RenderSettings, parse_scene, render

SIZE = 32
FOV = 90.0
SETTINGS = RenderSettings(shading="flat", culling=False, threads=1)


def write_obj(
    path: Path, vertices: list[tuple[float, float, float]], faces: list[tuple[int, int, int]]
) -> Path:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def mesh_scene(
    tmp_path: Path,
    vertices: list[tuple[float, float, float]],
    faces: list[tuple[int, int, int]],
    near: float,
    far: float,
):
    write_obj(tmp_path / "mesh.obj", vertices, faces)
    raw = {
        "camera": {
            "origin": [0.0, 0.0, 0.0],
            "target": [0.0, 0.0, -1.0],
            "up": [0.0, 1.0, 0.0],
            "fov": FOV,
            "width": SIZE,
            "height": SIZE,
            "near": near,
            "far": far,
        },
        "materials": {"grey": {"k_a": 1.0, "k_d": 0.0}},
        "shapes": [{"type": "mesh", "file": "mesh.obj", "material": "grey"}],
        "lights": [{"type": "ambient", "intensity": 1.0}],
    }
    return parse_scene(raw, base_dir=tmp_path)


def ndc_of_centre(index: int) -> float:
    """NDC coordinate of pixel centre ``index`` along an axis of SIZE pixels (x right; for rows
    the NDC y is the negative of this)."""
    return 2.0 * (index + 0.5) / SIZE - 1.0


def test_floor_between_half_near_and_near_is_clipped(tmp_path: Path) -> None:
    # A floor y = -h seen from above, from view depth 0.25 to 3, wider than the view at every
    # depth: pixel row j sees it at d = h / (tan * (-y_ndc)) when -y_ndc > 0. Rows whose d lies in
    # [near, 3] are covered, every column. Rows with d in (near / 2, near) are what the mutant
    # near plane at z_clip >= -w would add (it keeps d >= f n / (2 f - n) = 10/19).
    h, near, far = 0.5, 1.0, 10.0
    depth_far_edge = 3.0
    vertices = [(-4.0, -h, -0.25), (4.0, -h, -0.25), (4.0, -h, -depth_far_edge), (-4.0, -h, -depth_far_edge)]
    image = render(mesh_scene(tmp_path, vertices, [(0, 1, 2), (0, 2, 3)], near, far), SETTINGS)

    tan_half = math.tan(math.radians(FOV) / 2.0)
    expected = np.zeros((SIZE, SIZE), dtype=bool)
    expected_depth = np.full((SIZE, SIZE), np.inf)
    half_near_rows = 0
    for row in range(SIZE):
        down = ndc_of_centre(row)  # = -y_ndc of the row's centre
        if down <= 0:
            continue
        d = h / (tan_half * down)
        if near <= d <= depth_far_edge:
            expected[row] = True
            expected_depth[row] = d
        elif near / 2 < d < near:
            half_near_rows += 1
    # The construction really has geometry between near/2 and near (else the test is void).
    assert half_near_rows >= 5
    assert expected.sum() == 5 * SIZE  # rows 19..23, from the closed form above

    covered = np.isfinite(image.depth)
    np.testing.assert_array_equal(covered, expected)
    assert float(image.depth[covered].min()) >= near * (1 - 1e-6)
    np.testing.assert_allclose(image.depth[covered], expected_depth[covered], rtol=1e-5)


@pytest.mark.parametrize("plane", ["near", "far"])
def test_triangle_exactly_on_a_plane_is_accepted(tmp_path: Path, plane: str) -> None:
    # A triangle parallel to the image plane at d = near (z_clip = 0) or d = far (z_clip = w),
    # large enough to cover the whole view: the closed volume keeps it, so every pixel is
    # covered at exactly that depth.
    near, far = 1.0, 2.0
    d = near if plane == "near" else far
    vertices = [(-3.0 * d, -3.0 * d, -d), (9.0 * d, -3.0 * d, -d), (-3.0 * d, 9.0 * d, -d)]
    image = render(mesh_scene(tmp_path, vertices, [(0, 1, 2)], near, far), SETTINGS)
    assert np.isfinite(image.depth).all()
    np.testing.assert_allclose(image.depth, d, rtol=1e-6)
    np.testing.assert_allclose(image.radiance, 1.0, rtol=1e-6)


@pytest.mark.parametrize("plane", ["near", "far"])
def test_triangle_just_outside_a_plane_is_rejected(tmp_path: Path, plane: str) -> None:
    near, far = 1.0, 2.0
    d = near * (1 - 1e-9) if plane == "near" else far * (1 + 1e-9)
    vertices = [(-3.0 * d, -3.0 * d, -d), (9.0 * d, -3.0 * d, -d), (-3.0 * d, 9.0 * d, -d)]
    image = render(mesh_scene(tmp_path, vertices, [(0, 1, 2)], near, far), SETTINGS)
    assert not np.isfinite(image.depth).any()


def test_triangle_crossing_the_near_plane_keeps_its_far_part(tmp_path: Path) -> None:
    # A wall x = -1 (left of the camera), spanning depths 0.5 .. 4: with fov 90 the column of
    # pixel centre i sees it at d = 1 / (tan * (-x_ndc)); columns with d in [near, 4] are covered
    # over the rows where |y_ndc| * tan * d <= 0.9 (the wall's height is y in [-0.9, 0.9]).
    near, far = 1.0, 10.0
    vertices = [(-1.0, -0.9, -0.5), (-1.0, -0.9, -4.0), (-1.0, 0.9, -4.0), (-1.0, 0.9, -0.5)]
    image = render(mesh_scene(tmp_path, vertices, [(0, 1, 2), (0, 2, 3)], near, far), SETTINGS)
    tan_half = math.tan(math.radians(FOV) / 2.0)
    expected = np.zeros((SIZE, SIZE), dtype=bool)
    for col in range(SIZE):
        left = -ndc_of_centre(col)
        if left <= 0:
            continue
        d = 1.0 / (tan_half * left)
        if not near <= d <= 4.0:
            continue
        for row in range(SIZE):
            if abs(ndc_of_centre(row)) * tan_half * d <= 0.9:
                expected[row, col] = True
    covered = np.isfinite(image.depth)
    # The top/bottom edges project to |y_ndc| = 0.9 |x_ndc|; centres are odd multiples of 1/32,
    # and 10 (2a + 1) = 9 (2b + 1) has no integer solution, so no centre lies on an edge.
    np.testing.assert_array_equal(covered, expected)
    assert float(image.depth[covered].min()) >= near * (1 - 1e-6)
