"""The radiosity against closed forms (issue 24): closed cubes with a point light and with an area
light, open scenes lit directly (L = rho H / pi), form factors of squares beside finely
tessellated geometry, the vertex rule at unequal patch areas, a linear field through the light
map, the patch ladder below the display's triangle count, and an empty scene.

The oracles are in ``tests/support/radiosity_closed_forms.py`` (Howell's catalogue, the solid
angle of a rectangle, Lambert's point-to-polygon formula and a fine-grid solver built on it),
written without the code under test. Units follow ``localillum/radiometry.py``: a point light of
empirical intensity I_p has the radiant intensity I = pi I_p [W/sr] and sends 4 pi I; in a
closed enclosure of reflectance rho everything is absorbed in the end, so the radiance leaving
the walls integrates to  integral L dA = rho / (1 - rho) * 4 pi I / pi = rho / (1 - rho) 4 pi I_p
[W/sr], whatever the geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localillum import RenderSettings
from localillum.radiosity.direct import direct_light
from localillum.radiosity.formfactors import HemicubeRows
from localillum.radiosity.patches import build_patches, radiosity_world
from localillum.radiosity.precompute import precompute
from localillum.radiosity.reciprocity import ReciprocalRows
from localillum.radiosity.solver import solve
from localillum.scenefile import parse_scene
from tests.support.radiosity_closed_forms import (
    CUBE_FACES,
    open_box_solution,
    parallel_squares,
    perpendicular_squares,
    rectangle_solid_angle,
)
from tests.support.radiosity_scenes import CAMERA, WALLS
from tests.support.radiosity_scenes import area_cube as _area_cube
from tests.support.radiosity_scenes import cube_faces_mesh as _cube_faces_mesh
from tests.support.radiosity_scenes import floor_scene as _floor_scene

LIGHT = np.array([0.3, 0.6, 0.45])  # off-centre: the faces get different shares
FACE_OF_AXIS = {
    (1, 1.0): "floor",
    (1, -1.0): "ceiling",
    (0, 1.0): "x0",
    (0, -1.0): "x1",
    (2, 1.0): "z0",
    (2, -1.0): "z1",
}


def _face_names(patches) -> np.ndarray:
    names = []
    for n in np.asarray(patches.normal_world):
        axis = int(np.argmax(np.abs(n)))
        names.append(FACE_OF_AXIS[(axis, float(np.sign(n[axis])))])
    return np.array(names)


def _face_means(patches, radiance: np.ndarray, names: list[str]) -> dict[str, float]:
    area = np.asarray(patches.area)
    faces = _face_names(patches)
    value = radiance.mean(axis=1)
    return {k: float(value[faces == k] @ area[faces == k] / area[faces == k].sum()) for k in names}


def _books(solution) -> float:
    lost = solution.input_power - solution.absorbed_power - solution.escaped_power - solution.unshot_power
    return float(np.abs(lost).max() / solution.input_power.max())


# ---- closed cube, point light ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def point_cube():
    raw = {
        "camera": CAMERA,
        "materials": {"wall": {"k_d": 0.5}},
        "shapes": [_cube_faces_mesh(list(CUBE_FACES))],
        "lights": [{"type": "point", "position": LIGHT.tolist(), "intensity": 1.0}],
    }
    scene = parse_scene(raw)
    settings = RenderSettings(
        tessellation=4, radiosity_patches=500, hemicube_resolution=64, radiosity_tolerance=1e-7
    )
    source = radiosity_world(scene, settings)
    patches = build_patches(source, patches=settings.radiosity_patches)
    shot = direct_light(patches, source, tuple(scene.lights), settings.shadow_map_resolution)
    rows = ReciprocalRows(HemicubeRows(patches, source, settings.hemicube_resolution))
    return patches, shot, solve(patches, rows, shot, tolerance=1e-7)


@pytest.mark.slow  # ~15 s: 432 hemicubes and a 10 x 10 reference grid
def test_closed_cube_with_a_point_light_meets_its_closed_forms(point_cube):
    patches, shot, solution = point_cube
    area = np.asarray(patches.area)
    assert patches.count <= 500
    # The closed form of the whole: integral L dA = rho / (1 - rho) 4 pi I_p (module docstring).
    total = float((solution.reflected.mean(axis=1) * area).sum())
    closed = 0.5 / (1.0 - 0.5) * 4.0 * math.pi * 1.0
    # The books: input = absorbed + escaped + unshot, and in a closed box all of it is absorbed.
    books = _books(solution)
    absorbed = float(np.abs(solution.absorbed_power / solution.input_power - 1.0).max())
    # The first shot per face: I Omega_face (the solid angle of each face from the light).
    faces = _face_names(patches)
    received = shot.irradiance[:, 0] * area
    first = {
        k: float(received[faces == k].sum()) / (math.pi * rectangle_solid_angle(LIGHT, *CUBE_FACES[k][:3]))
        for k in CUBE_FACES
    }
    # The whole solution per face against the fine grid with exact form factors.
    reference = open_box_solution(
        10,
        dict.fromkeys(CUBE_FACES, 0.5),
        {},
        {k: _point_irradiance(CUBE_FACES[k][3]) for k in CUBE_FACES},
    )
    means = _face_means(patches, solution.reflected, list(CUBE_FACES))
    per_face = {k: means[k] / reference[k] - 1.0 for k in CUBE_FACES}
    print(
        f"\nclosed cube, point light, {patches.count} patches: integral L dA / closed form - 1 = "
        f"{total / closed - 1:+.1e}; books {books:.1e}; absorbed / emitted - 1 = {absorbed:.1e}; "
        f"first shot per face / (I Omega) - 1: {max(abs(v - 1) for v in first.values()):.1e}; "
        f"faces vs the fine grid: {', '.join(f'{k} {v:+.1e}' for k, v in per_face.items())}"
    )
    assert abs(total / closed - 1.0) < 1e-6
    assert books < 1e-12 and absorbed < 1e-6
    assert all(abs(v - 1.0) < 1e-4 for v in first.values())
    assert all(abs(v) < 1e-3 for v in per_face.values())


def _point_irradiance(normal):
    n = np.asarray(normal, dtype=np.float64)

    def irradiance(x: np.ndarray) -> np.ndarray:
        d = LIGHT - x
        return math.pi * 1.0 * (d @ n) / np.linalg.norm(d, axis=1) ** 3

    return irradiance


# ---- closed cube, area light ------------------------------------------------------------------------


def _area_solution(rho: float, resolution: int):
    scene = parse_scene(_area_cube(rho))
    settings = RenderSettings(tessellation=4, radiosity_patches=500, radiosity_emitter_ratio=0.5)
    source = radiosity_world(scene, settings)
    patches = build_patches(source, patches=500, emitter_ratio=0.5, emitter_cap=125)
    rows = ReciprocalRows(HemicubeRows(patches, source, resolution))
    return patches, solve(patches, rows, tolerance=1e-7)


@pytest.mark.slow  # ~30 s: two solves with hemicubes of 128 cells
def test_closed_cube_with_an_area_light_meets_howell_and_the_fine_grid():
    # First shot only (black walls): each wall receives pi L_e A F, F from Howell's catalogue.
    patches, black = _area_solution(0.0, 128)
    assert patches.count <= 500
    faces = _face_names(patches)
    received = black.incident[:, 0] * np.asarray(patches.area)
    emitted = math.pi * 1.0 * 1.0
    howell = {k: perpendicular_squares(1.0, 1.0, 1.0) for k in WALLS}
    howell["floor"] = parallel_squares(1.0, 1.0, 1.0)
    first = {k: float(received[faces == k].sum()) / emitted / howell[k] - 1.0 for k in WALLS}
    # Interreflection (rho = 0.5) against the fine grid with exact form factors.
    patches, solution = _area_solution(0.5, 128)
    reference = open_box_solution(10, {**dict.fromkeys(WALLS, 0.5), "ceiling": 0.0}, {"ceiling": 1.0})
    means = _face_means(patches, solution.reflected, WALLS)
    per_face = {k: means[k] / reference[k] - 1.0 for k in WALLS}
    books = _books(solution)
    absorbed = float(np.abs(solution.absorbed_power / solution.input_power - 1.0).max())
    print(
        f"\nclosed cube, area light (the ceiling), {patches.count} patches "
        f"({int(patches.emitting.sum())} on the light): first shot / Howell - 1: "
        f"{', '.join(f'{k} {v:+.1e}' for k, v in first.items())}; faces vs the fine grid: "
        f"{', '.join(f'{k} {v:+.1e}' for k, v in per_face.items())}; books {books:.1e}, "
        f"absorbed / emitted - 1 = {absorbed:.1e}"
    )
    assert all(abs(v) < 2e-3 for v in first.values())
    assert all(abs(v) < 1e-3 for v in per_face.values())
    assert books < 1e-12 and absorbed < 1e-6


# ---- open scenes lit directly: L = rho H / pi -----------------------------------------------------


def test_a_lit_floor_reflects_rho_h_over_pi():
    rho = np.array([0.6, 0.4, 0.2])
    settings = RenderSettings(tessellation=4, radiosity_patches=200, hemicube_resolution=16)
    # Point light 1.5 above the centre of the 2 x 2 floor: H integrates to I Omega_floor.
    scene = parse_scene(_floor_scene({"type": "point", "position": [0.0, 1.5, 0.0], "intensity": 2.0}))
    baked = precompute(scene, settings)
    area = np.asarray(baked.patches.area)
    omega = rectangle_solid_angle([0.0, 1.5, 0.0], [-1.0, 0.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0])
    total = (baked.reflected * area[:, None]).sum(axis=0)
    expected = rho * (math.pi * 2.0 * omega) / math.pi
    np.testing.assert_allclose(total, expected, rtol=1e-6)
    # Directional light at 60 degrees from the normal: H = pi I_p cos(60) on every patch.
    direction = [0.0, -math.cos(math.radians(60)), -math.sin(math.radians(60))]
    scene = parse_scene(_floor_scene({"type": "directional", "direction": direction, "intensity": 3.0}))
    baked = precompute(scene, settings)
    area = np.asarray(baked.patches.area)
    expected = rho * math.pi * 3.0 * 0.5 / math.pi
    np.testing.assert_allclose(
        (baked.reflected * area[:, None]).sum(axis=0) / area.sum(), expected, rtol=2e-3
    )
    inner = np.abs(np.asarray(baked.patches.centroid_world)[:, [0, 2]]).max(axis=1) < 0.7
    np.testing.assert_allclose(
        baked.reflected[inner], np.broadcast_to(expected, (int(inner.sum()), 3)), rtol=0.03
    )
    # Nothing comes back to a single plane: the open scene's books keep what escapes.
    stats = baked.stats
    assert stats["iterations"] >= 1 and max(stats["escaped_power"]) > 0
    assert stats["energy_error"] < 1e-12


def test_a_spot_light_reflects_rho_h_over_pi_with_its_falloff():
    rho = np.array([0.6, 0.4, 0.2])
    light = {
        "type": "spot",
        "position": [0.0, 1.0, 0.0],
        "direction": [0.0, -1.0, 0.0],
        "intensity": 2.0,
        "cutoff": 60.0,
        "exponent": 4.0,
    }
    settings = RenderSettings(tessellation=4, radiosity_patches=800, hemicube_resolution=16)
    baked = precompute(parse_scene(_floor_scene(light)), settings)
    c = np.asarray(baked.patches.centroid_world)
    d = np.array([0.0, 1.0, 0.0]) - c
    r = np.linalg.norm(d, axis=1)
    cos = d[:, 1] / r
    # Warn's spot: I_p cos^n(angle to the axis) inside the cutoff; E = pi I_p cos^n cos / r^2.
    h = math.pi * 2.0 * cos**4 * cos / r**2
    inside = cos > math.cos(math.radians(50.0))
    ratio = baked.reflected[inside] / (rho * h[inside, None] / math.pi)
    print(f"\nspot: reflected / (rho H / pi) in [{ratio.min():.4f}, {ratio.max():.4f}]")
    # Centroid against patch mean: the small patches' curvature error (< 1 %).
    np.testing.assert_allclose(ratio, 1.0, atol=0.01)


# ---- form factors beside finely tessellated geometry -------------------------------------------


def _squares_scene(perpendicular: bool) -> dict:
    receiver = (
        [{"scale": 0.5}, {"rotate": {"axis": [0, 1, 0], "angle": -90}}, {"translate": [0.5, 0.5, 0.0]}]
        if perpendicular
        else [{"scale": 0.5}, {"rotate": {"axis": [0, 1, 0], "angle": 180}}, {"translate": [0.0, 0.0, 1.0]}]
    )
    emitter_to = (
        [{"scale": 0.5}, {"rotate": {"axis": [1, 0, 0], "angle": 90}}, {"translate": [0.0, 1.0, 0.0]}]
        if perpendicular
        else [{"scale": 0.5}]
    )
    return {
        "camera": {
            "origin": [0.0, 0.0, 5.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 40.0,
            "width": 8,
            "height": 8,
        },
        "materials": {"black": {"k_d": 0.0}, "grey": {"k_d": 0.5}},
        "shapes": [
            {"type": "rectangle", "material": "black", "transform": receiver},
            # ~1900 triangles far away: the patch target is below the triangle count.
            {
                "type": "sphere",
                "material": "grey",
                "transform": [{"scale": 0.3}, {"translate": [30.0, 0.0, 0.0]}],
            },
        ],
        # The emitting unit square: at z = 0 facing +z, the receiver at z = 1 facing it (parallel),
        # or at y = 1 facing down, the receiver in the plane x = 0.5 below it, facing -x, the two
        # sharing the edge x = 0.5, y = 1 (perpendicular).
        "lights": [{"type": "area", "radiance": 1.0, "transform": emitter_to}],
    }


@pytest.mark.parametrize("perpendicular", [False, True], ids=["parallel", "perpendicular"])
def test_an_area_light_beside_tessellated_geometry_meets_howell(perpendicular):
    raw = _squares_scene(perpendicular)
    settings = RenderSettings(tessellation=40, radiosity_patches=512, hemicube_resolution=64)
    scene = parse_scene(raw)
    source = radiosity_world(scene, settings)
    assert source.triangle_count > 512  # the old budget rule left the light 2 patches here
    patches = build_patches(
        source, patches=settings.radiosity_patches, emitter_ratio=settings.radiosity_emitter_ratio
    )
    # The light's shots only (its patches carry the largest unshot power): the first shot's F.
    shots = int(patches.emitting.sum())
    solution = solve(patches, HemicubeRows(patches, source, 64), max_iterations=shots)
    receiver = np.asarray(patches.face_shape) == 0
    power = float((solution.incident[receiver, 0] * np.asarray(patches.area)[receiver]).sum())
    measured = power / (math.pi * 1.0 * 1.0)
    expected = perpendicular_squares(1.0, 1.0, 1.0) if perpendicular else parallel_squares(1.0, 1.0, 1.0)
    print(
        f"\n{'perpendicular' if perpendicular else 'parallel'} unit squares beside "
        f"{source.triangle_count} triangles: {int(patches.emitting.sum())} light patches, "
        f"F = {measured:.5f}, closed form {expected:.5f} ({measured / expected - 1:+.2%})"
    )
    assert int(patches.emitting.sum()) > 2
    assert measured == pytest.approx(expected, rel=0.02)
