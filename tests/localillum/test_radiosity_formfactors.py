"""Hemicube form factors (``localillum.radiosity.formfactors``) against closed forms, and their
reciprocity and row sums in a closed box.

The oracles are written here from the literature (J. R. Howell, "A Catalog of Radiation Heat
Transfer Configuration Factors", cases C-11, C-14 and B-13; Siegel & Howell, "Thermal Radiation
Heat Transfer"), not computed by the code under test. The hemicube gives point-to-area factors at
patch centroids; an area-to-area factor is their area-weighted mean over the patches of the first
surface (F_12 = sum_i A_i F_i2 / A_1), which converges to the closed form as both the patches and
the hemicube are refined.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localillum import RenderSettings
from localillum.database import build_world
from localillum.radiosity.formfactors import HemicubeRows, delta_form_factors, fill_cracks
from localillum.radiosity.patches import build_patches
from localillum.radiosity.solver import solve
from localillum.scenefile import parse_scene

# ---- closed forms (the oracles) ----------------------------------------------------------------


def parallel_rectangles(a: float, b: float, c: float) -> float:
    """Howell C-11: two directly opposed parallel a x b rectangles at distance c."""
    x, y = a / c, b / c
    return (2.0 / (math.pi * x * y)) * (
        math.log(math.sqrt((1 + x * x) * (1 + y * y) / (1 + x * x + y * y)))
        + x * math.sqrt(1 + y * y) * math.atan(x / math.sqrt(1 + y * y))
        + y * math.sqrt(1 + x * x) * math.atan(y / math.sqrt(1 + x * x))
        - x * math.atan(x)
        - y * math.atan(y)
    )


def perpendicular_rectangles(l: float, w: float, h: float) -> float:
    """Howell C-14: from a w x l rectangle to an h x l rectangle sharing the edge of length l, at
    90 degrees."""
    W, H = w / l, h / l
    s = H * H + W * W
    log_term = 0.25 * math.log(
        ((1 + W * W) * (1 + H * H) / (1 + s))
        * (W * W * (1 + s) / ((1 + W * W) * s)) ** (W * W)
        * (H * H * (1 + s) / ((1 + H * H) * s)) ** (H * H)
    )
    return (1.0 / (math.pi * W)) * (
        W * math.atan(1 / W) + H * math.atan(1 / H) - math.sqrt(s) * math.atan(1 / math.sqrt(s)) + log_term
    )


def point_to_disk(h: float, r: float) -> float:
    """Howell B-13: a differential area to a parallel coaxial disk of radius r at distance h."""
    return r * r / (h * h + r * r)


def test_closed_forms_have_their_textbook_values():
    # Published table values (Incropera, Fig. 13.4/13.6): keeps a typo in the oracles from hiding.
    assert parallel_rectangles(1.0, 1.0, 1.0) == pytest.approx(0.1998, abs=2e-4)
    assert perpendicular_rectangles(1.0, 1.0, 1.0) == pytest.approx(0.2000, abs=2e-4)
    assert point_to_disk(1.0, 1.0) == 0.5


# ---- scenes ------------------------------------------------------------------------------------


def _rows(raw: dict, patches: int, resolution: int):
    scene = parse_scene(raw)
    world = build_world(scene, RenderSettings(tessellation=4))
    mesh = build_patches(world, patches=patches)
    return mesh, HemicubeRows(mesh, world, resolution)


CAMERA = {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "fov": 40.0, "width": 8, "height": 8}
MATERIAL = {"grey": {"k_d": 0.5}}


def _area_factor(mesh, rows, source: int, target: int) -> float:
    shape = np.asarray(mesh.face_shape)
    area = np.asarray(mesh.area)
    senders = np.flatnonzero(shape == source)
    total = sum(area[i] * rows(int(i))[shape == target].sum() for i in senders)
    return float(total / area[senders].sum())


def test_parallel_rectangles_match_the_closed_form():
    # Unit squares (2a = 1) facing each other at distance 1.
    raw = {
        "camera": CAMERA,
        "materials": MATERIAL,
        "shapes": [
            {"type": "rectangle", "material": "grey", "transform": [{"scale": 0.5}]},
            {
                "type": "rectangle",
                "material": "grey",
                "flip_normals": True,
                "transform": [{"scale": 0.5}, {"translate": [0.0, 0.0, 1.0]}],
            },
        ],
    }
    mesh, rows = _rows(raw, 512, 128)
    measured = _area_factor(mesh, rows, 0, 1)
    expected = parallel_rectangles(1.0, 1.0, 1.0)
    print(f"\nparallel unit squares at 1: hemicube {measured:.5f}, closed form {expected:.5f}")
    assert measured == pytest.approx(expected, rel=0.01)


def test_perpendicular_rectangles_match_the_closed_form():
    # A 1 x 1 floor (z = 0, normal +z) and a 1 x 2 wall (x = 0.5, normal -x) sharing the edge x = 0.5.
    raw = {
        "camera": CAMERA,
        "materials": MATERIAL,
        "shapes": [
            {"type": "rectangle", "material": "grey", "transform": [{"scale": 0.5}]},
            {
                "type": "rectangle",
                "material": "grey",
                "transform": [
                    {"scale": [1.0, 0.5, 1.0]},
                    {"rotate": {"axis": [0, 1, 0], "angle": -90}},
                    {"translate": [0.5, 0.0, 1.0]},
                ],
            },
        ],
    }
    mesh, rows = _rows(raw, 1024, 128)
    measured = _area_factor(mesh, rows, 0, 1)
    expected = perpendicular_rectangles(1.0, 1.0, 2.0)
    print(f"\nperpendicular 1 x 1 -> 1 x 2: hemicube {measured:.5f}, closed form {expected:.5f}")
    # The centroid (point) assumption is worst next to the shared edge: 2 % at this mesh.
    assert measured == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("height", [0.5, 1.0, 2.0])
def test_differential_area_to_disk_matches_the_closed_form(height):
    raw = {
        "camera": CAMERA,
        "materials": MATERIAL,
        "shapes": [
            {"type": "rectangle", "material": "grey", "transform": [{"scale": 1e-3}]},
            {
                "type": "disk",
                "material": "grey",
                "flip_normals": True,
                "transform": [{"translate": [0.0, 0.0, height]}],
            },
        ],
    }
    scene = parse_scene(raw)
    world = build_world(scene, RenderSettings(tessellation=512))
    mesh = build_patches(world, patches=1)
    rows = HemicubeRows(mesh, world, 256)
    shape = np.asarray(mesh.face_shape)
    sender = int(np.flatnonzero(shape == 0)[0])
    measured = float(rows(sender)[shape == 1].sum())
    # The tessellated disk is the inscribed 512-gon: its area is that of a disk of radius r_eff.
    r_eff = math.sqrt(512 * 0.5 * math.sin(2 * math.pi / 512) / math.pi)
    expected = point_to_disk(height, r_eff)
    print(f"\npoint to unit disk at {height}: hemicube {measured:.5f}, closed form {expected:.5f}")
    assert measured == pytest.approx(expected, rel=0.005)


def test_delta_form_factors_sum_to_one_and_their_raw_error_is_second_order():
    errors = [delta_form_factors(r).raw_error for r in (16, 32, 64)]
    for r in (16, 64):
        cells = delta_form_factors(r)
        assert cells.top.sum() + 4 * cells.side.sum() == pytest.approx(1.0, abs=1e-12)
    # midpoint rule: the raw error falls ~4x per doubling
    assert 3.5 < errors[0] / errors[1] < 4.5 and 3.5 < errors[1] / errors[2] < 4.5


def closed_box(patches: int, resolution: int):
    raw = {
        "camera": {
            "origin": [0.0, 0.0, 0.0],
            "target": [0.0, 0.0, -1.0],
            "fov": 40.0,
            "width": 8,
            "height": 8,
        },
        "materials": MATERIAL,
        "shapes": [
            {
                "type": "box",
                "material": "grey",
                "flip_normals": True,
                "transform": [{"scale": [1.0, 0.7, 0.5]}],
            }
        ],
    }
    return _rows(raw, patches, resolution)


def test_closed_box_rows_sum_to_one_and_are_reciprocal():
    mesh, rows = closed_box(96, 64)
    matrix = np.stack([rows(i) for i in range(mesh.count)])
    row_sums = matrix.sum(axis=1)
    print(
        f"\nclosed box, {mesh.count} patches, hemicube 64: row sums in "
        f"[{row_sums.min():.6f}, {row_sums.max():.6f}]"
    )
    # The cells sum to exactly 1 and the rasterization is watertight: a row loses at most a
    # cell or two (measured: 1.4e-4 on 8 of 88 patches, cells grazing a box edge).
    np.testing.assert_allclose(row_sums, 1.0, atol=5e-4)
    assert np.median(row_sums) == 1.0 or abs(np.median(row_sums) - 1.0) < 1e-12
    area = np.asarray(mesh.area)
    flux = area[:, None] * matrix  # A_i F_ij
    asym = np.abs(flux - flux.T)
    scale = np.maximum(flux, flux.T)
    big = scale > 1e-3 * scale.max()
    relative = asym[big] / scale[big]
    print(
        f"reciprocity |A_i F_ij - A_j F_ji| / max: median {np.median(relative):.4f}, "
        f"95th percentile {np.percentile(relative, 95):.4f}, max {relative.max():.4f}"
    )
    # The hemicube's stated error: point-at-centroid and cell aliasing (formfactors docstring);
    # at this coarse mesh (88 patches, many pairs adjacent) measured median 8 %, 95th pct. 35 %.
    assert np.median(relative) < 0.12
    assert np.percentile(relative, 95) < 0.45
    # Summed over whole faces of the box, the aliasing averages out.
    shape_face = np.asarray(mesh.parent) // 2  # tessellation 4: two world triangles per box side
    side_flux = np.zeros((6, 6))
    np.add.at(side_flux, (shape_face[:, None], shape_face[None, :]), flux)
    off = ~np.eye(6, dtype=bool)
    side_rel = np.abs(side_flux - side_flux.T)[off] / np.maximum(side_flux, side_flux.T)[off]
    print(f"reciprocity between box sides: max {side_rel.max():.4f}")
    # measured 3.4 % (the pairs of adjacent sides, where the centroid assumption is worst)
    assert side_rel.max() < 0.05


def test_a_hemicube_sees_a_light_just_below_the_ceiling():
    # The Cornell box's light hangs 1 mm below its ceiling, half a metre from the floor. The
    # hemicube's z-test compares float32 NDC depths; with a near plane of 1e-6 of the scene the
    # two were a tie that the ceiling won, and no hemicube saw the light at all.
    raw = {
        "camera": CAMERA,
        "materials": MATERIAL,
        "shapes": [
            {
                "type": "rectangle",
                "material": "grey",
                "transform": [{"scale": 0.01}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
            },
            {
                "type": "rectangle",
                "material": "grey",  # the ceiling at y = 1, facing down
                "transform": [
                    {"scale": 1.0},
                    {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                    {"translate": [0.0, 1.0, 0.0]},
                ],
            },
        ],
        "lights": [
            {
                "type": "area",
                "radiance": 1.0,
                "transform": [
                    {"scale": 0.2},
                    {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                    {"translate": [0.0, 0.998, 0.0]},
                ],
            }
        ],
    }
    scene = parse_scene(raw)
    world = build_world(scene, RenderSettings(tessellation=4))
    mesh = build_patches(world, patches=1)
    rows = HemicubeRows(mesh, world, 256)
    shape = np.asarray(mesh.face_shape)
    senders = np.flatnonzero(shape == 0)  # the floor's two triangles
    measured = float(np.mean([rows(int(i))[shape == 2].sum() for i in senders]))
    # Howell B-3 (a differential area to a parallel rectangle above one corner), four times: the
    # point under the centre of the 0.4 x 0.4 square at height h.
    x = 0.2 / 0.998
    expected = 4 * (1 / (2 * math.pi)) * 2 * x / math.sqrt(1 + x * x) * math.atan(x / math.sqrt(1 + x * x))
    print(f"\nfloor to a light 2 mm below the ceiling: hemicube {measured:.5f}, closed form {expected:.5f}")
    # Cell aliasing of a light covering ~2600 cells: a few per cent (measured +-2 % per patch).
    assert measured == pytest.approx(expected, rel=0.03)


def test_one_cell_cracks_are_closed_and_openings_kept():
    ids = np.array(
        [
            [5, -1, 5, -1, -1, 7],
            [5, 5, 5, -1, -1, 7],
            [-1, 6, -1, -1, -1, -1],
            [4, 6, 4, 4, -1, 8],
        ]
    )
    filled = fill_cracks(ids)
    expected = np.array(
        [
            [5, 5, 5, -1, -1, 7],  # (0, 1): between 5 and 5 in its row
            [5, 5, 5, -1, -1, 7],
            [5, 6, 5, -1, -1, 7],  # between 5 above and 4 below: the one above
            [4, 6, 4, 4, 4, 8],  # (3, 4): between 4 and 8 in its row: the left one
        ]
    )
    np.testing.assert_array_equal(filled, expected)  # the 2 x 2 and wider openings stay open
    assert (fill_cracks(np.full((3, 3), -1)) == -1).all()


def test_a_light_facing_a_back_side_is_absorbed_there():
    # An emitting unit square facing the back of a one-sided unit square 1 away: the parallel
    # squares' F = 0.19982 of the light's power meets the back side (absorbed, black behind), the
    # rest escapes. The light shoots from three points: their back fractions average.
    raw = {
        "camera": CAMERA,
        "materials": MATERIAL,
        "shapes": [
            {
                "type": "rectangle",
                "material": "grey",
                "transform": [{"scale": 0.5}, {"translate": [0.0, 0.0, 1.0]}],
            }
        ],
        "lights": [{"type": "area", "radiance": 1.0, "transform": [{"scale": 0.5}]}],
    }
    world = build_world(parse_scene(raw), RenderSettings(tessellation=4))
    mesh = build_patches(world, patches=32)
    solution = solve(mesh, HemicubeRows(mesh, world, 64), tolerance=1e-9)
    emitted = math.pi * 1.0 * 1.0
    print(f"\nabsorbed behind {solution.absorbed_power[0] / emitted:.5f} of the light, closed form 0.19982")
    assert solution.absorbed_power[0] / emitted == pytest.approx(parallel_rectangles(1.0, 1.0, 1.0), rel=0.02)
    np.testing.assert_allclose(solution.absorbed_power + solution.escaped_power, emitted, rtol=1e-12)
