"""Radiosity solver, meshing, storage, cache and render setting (``localillum.radiosity``)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import localillum.radiosity.precompute as precompute_module
import localillum.radiosity.solver as solver_module
from localillum import RenderSettings, render
from localillum.database import build_world
from localillum.radiosity.direct import direct_light
from localillum.radiosity.formfactors import HemicubeRows
from localillum.radiosity.patches import build_patches, subdivision_levels
from localillum.radiosity.precompute import FORMAT, load_or_precompute, precompute, solution_key
from localillum.radiosity.reciprocity import ReciprocalRows
from localillum.radiosity.solver import solve
from localillum.radiosity.storage import (
    DisplayMap,
    gouraud_lookup,
    light_maps,
    lightmap_lookup,
    vertex_radiance,
)
from localillum.scenefile import parse_scene

CAMERA = {"origin": [0.0, 0.0, 0.0], "target": [0.0, 0.0, -1.0], "fov": 60.0, "width": 16, "height": 16}


def box_scene(rho: float = 0.5, light: bool = False) -> dict:
    raw = {
        "camera": dict(CAMERA),
        "materials": {"wall": {"k_d": rho, "normalization": "physical"}},
        "shapes": [
            {
                "type": "box",
                "material": "wall",
                "flip_normals": True,
                "transform": [{"scale": [1.0, 0.7, 0.5]}],
            }
        ],
        "lights": [],
    }
    if light:
        raw["lights"] = [
            {
                "type": "area",
                "radiance": [3.0, 2.0, 1.0],
                "transform": [
                    {"scale": 0.2},
                    {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                    {"translate": [0.0, 0.69, 0.0]},
                ],
            }
        ]
    return raw


def _box_patches(raw: dict, count: int):
    world = build_world(parse_scene(raw), RenderSettings(tessellation=4))
    return world, build_patches(world, patches=count)


# ---- meshing -----------------------------------------------------------------------------------


def test_patches_tile_their_parent_triangles():
    world, patches = _box_patches(box_scene(), 300)
    assert 150 < patches.count <= 300
    parent_area = np.zeros(world.triangle_count)
    np.add.at(parent_area, np.asarray(patches.parent), np.asarray(patches.area))
    p = world.p_world[world.faces]
    expected = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    np.testing.assert_allclose(parent_area, expected, rtol=1e-12)
    # same winding as the parent: the normals agree
    n_parent = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (np.einsum("pc,pc->p", np.asarray(patches.normal_world), n_parent[patches.parent]) > 0).all()
    np.testing.assert_array_equal(patches.rho, 0.5)


def test_max_edge_meshing_bounds_every_edge():
    world, _ = _box_patches(box_scene(), 1)
    patches = build_patches(world, max_edge=0.3)
    corners = np.asarray(patches.p_world)[np.asarray(patches.faces)]
    edges = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)
    assert edges.max() <= 0.3 + 1e-12
    levels = subdivision_levels(world, max_edge=0.3)
    assert patches.count == int((levels**2).sum())


def test_area_lights_are_emitting_patches():
    _, patches = _box_patches(box_scene(light=True), 400)
    emitting = np.asarray(patches.emission).any(axis=1)
    assert emitting.any()
    np.testing.assert_array_equal(
        np.asarray(patches.emission)[emitting], np.broadcast_to([3.0, 2.0, 1.0], (emitting.sum(), 3))
    )
    np.testing.assert_allclose(np.asarray(patches.area)[emitting].sum(), 0.4 * 0.4, rtol=1e-12)
    np.testing.assert_array_equal(np.asarray(patches.rho)[emitting], 0.0)


# ---- the solver --------------------------------------------------------------------------------


@pytest.mark.parametrize("solver", ["jacobi", "gauss_seidel", "progressive"])
def test_uniform_enclosure_converges_to_e_over_one_minus_rho(solver):
    rho, emitted = 0.6, np.array([1.0, 2.0, 0.5])
    world, patches = _box_patches(box_scene(rho), 96)
    patches = replace(patches, emission=np.broadcast_to(emitted, (patches.count, 3)).copy())
    solution = solve(patches, ReciprocalRows(HemicubeRows(patches, world, 32)), solver=solver, tolerance=1e-9)
    expected = emitted / (1.0 - rho)
    error = np.abs(solution.radiance / expected - 1.0)
    print(f"\n{solver}: {solution.iterations} iterations, max |L / (E / (1 - rho)) - 1| = {error.max():.2e}")
    assert solution.converged
    # Reciprocal, conservative rows (rows sum to 1 in a closed box): the uniform answer is the
    # fixed point of shooting and gathering alike.
    assert error.max() < 1e-7


def test_shooting_with_raw_hemicube_rows_is_off_where_patches_differ_in_size():
    # Why the solver shoots with reciprocal rows: with the raw rows of the shooters' hemicubes a
    # uniform enclosure is not uniform (small patches cover few cells of a large shooter's
    # hemicube). Measured 9 % on this mesh; the reciprocal rows give 1e-7 (test above).
    rho, emitted = 0.6, np.array([1.0, 1.0, 1.0])
    world, patches = _box_patches(box_scene(rho), 96)
    patches = replace(patches, emission=np.broadcast_to(emitted, (patches.count, 3)).copy())
    solution = solve(patches, HemicubeRows(patches, world, 32), solver="progressive", tolerance=1e-9)
    error = np.abs(solution.radiance / (emitted / (1.0 - rho)) - 1.0)
    assert error.max() > 0.02


def test_energy_balance_at_convergence():
    world, patches = _box_patches(box_scene(0.7, light=True), 200)
    rows = HemicubeRows(patches, world, 32)
    solution = solve(patches, rows, solver="progressive", tolerance=1e-5)
    emitted = math.pi * (np.asarray(patches.emission) * np.asarray(patches.area)[:, None]).sum(axis=0)
    np.testing.assert_allclose(solution.input_power, emitted, rtol=1e-12)
    balance = np.abs(solution.absorbed_power - emitted) / emitted
    print(
        f"\nemitted {emitted}, absorbed {solution.absorbed_power}, escaped {solution.escaped_power}, "
        f"unshot {solution.unshot_power}; |absorbed - emitted| / emitted = {balance}"
    )
    assert solution.converged and (balance < 1e-3).all()
    assert solution.energy_error < 1e-9  # the book-keeping itself closes exactly
    # The history is the unshot fraction: it ends below the tolerance and never grows.
    assert solution.history[-1] < 1e-5 and (np.diff(solution.history) <= 1e-15).all()


def test_gathering_refuses_a_matrix_that_does_not_fit(monkeypatch):
    world, patches = _box_patches(box_scene(), 48)
    monkeypatch.setattr(solver_module, "MAX_MATRIX_PATCHES", 10)
    with pytest.raises(ValueError, match="at most 10 patches"):
        solve(patches, HemicubeRows(patches, world, 8), solver="jacobi")


def _triangle_solid_angle(eye: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Van Oosterom & Strackee (1983): the solid angle of triangles tri (N, 3, 3) seen from eye."""
    r = tri - eye
    length = np.linalg.norm(r, axis=2)
    triple = np.einsum("nc,nc->n", r[:, 0], np.cross(r[:, 1], r[:, 2]))
    dots = (
        length[:, 0] * length[:, 1] * length[:, 2]
        + np.einsum("nc,nc->n", r[:, 0], r[:, 1]) * length[:, 2]
        + np.einsum("nc,nc->n", r[:, 0], r[:, 2]) * length[:, 1]
        + np.einsum("nc,nc->n", r[:, 1], r[:, 2]) * length[:, 0]
    )
    return np.abs(2.0 * np.arctan2(triple, dots))


def test_point_light_first_shot_is_its_solid_angle_on_each_patch_with_shadows():
    raw = {
        "camera": dict(CAMERA, origin=[0.0, 3.0, 3.0], target=[0.0, 0.0, 0.0]),
        "materials": {"floor": {"k_d": 0.5}},
        "shapes": [
            {
                "type": "rectangle",
                "material": "floor",
                "transform": [{"scale": 2.0}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
            },
            {
                "type": "rectangle",
                "material": "floor",  # a blocker above x < 0
                "transform": [
                    {"scale": [0.5, 0.5, 1.0]},
                    {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                    {"translate": [-1.0, 1.0, 0.0]},
                ],
            },
        ],
        "lights": [{"type": "point", "position": [0.0, 2.0, 0.0], "intensity": 4.0}],
    }
    scene = parse_scene(raw)
    settings = RenderSettings(tessellation=4)
    world = build_world(scene, settings)
    patches = build_patches(world, patches=800)
    shot = direct_light(patches, world, tuple(scene.lights), 1024)
    floor = np.asarray(patches.face_shape) == 0
    c = np.asarray(patches.centroid_world)
    corners = np.asarray(patches.p_world)[np.asarray(patches.faces)]
    # The closed form: a point light of I = pi I_p puts I Omega on a patch of solid angle Omega.
    closed = math.pi * 4.0 * _triangle_solid_angle(np.array([0.0, 2.0, 0.0]), corners) / patches.area
    lit = floor & (c[:, 0] > 0.3)
    error = np.abs(shot.irradiance[lit, 0] / closed[lit] - 1.0)
    print(f"\nfirst shot on lit floor patches vs I Omega / A: max {error.max():.1e}, mean {error.mean():.1e}")
    # The cells' aliasing at each patch's outline (far, grazing patches cover few cells: measured
    # max 1.6 %, mean 1.9e-3). With the light's cube map aligned to the world axes whole rows of
    # cell centres fell on the floor's diagonal edges and went to one side: mean 1.8 %.
    assert error.max() < 0.03 and error.mean() < 3e-3
    # The blocker (x in [-1.5, -0.5], z in [-0.5, 0.5] at height 1) casts x in [-3, -1],
    # z in [-1, 1] onto the floor from the light at height 2: deep inside, nothing arrives.
    dark = floor & (c[:, 0] > -1.8) & (c[:, 0] < -1.2) & (np.abs(c[:, 2]) < 0.6)
    assert dark.any() and (shot.irradiance[dark] == 0.0).all()
    # The books: what the light sends (4 pi I) is received, absorbed behind or escapes.
    np.testing.assert_allclose(shot.emitted, 4.0 * math.pi * math.pi * 4.0, rtol=1e-12)
    np.testing.assert_allclose(shot.received + shot.back + shot.escaped, shot.emitted, rtol=1e-12)


# ---- storage -----------------------------------------------------------------------------------


def _identity_map(world) -> DisplayMap:
    return DisplayMap(
        np.arange(world.triangle_count), np.broadcast_to(np.eye(3), (world.triangle_count, 3, 3))
    )


def test_vertex_values_and_light_maps_reproduce_a_constant_and_the_gouraud_field():
    world, patches = _box_patches(box_scene(), 200)
    stored = vertex_radiance(patches, np.full((patches.count, 3), 0.25))
    np.testing.assert_allclose(stored.values, 0.25, rtol=1e-12)
    maps = light_maps(patches, stored, _identity_map(world), 6)
    rng = np.random.default_rng(0)
    b = rng.dirichlet(np.ones(3), size=500)
    faces = rng.integers(0, world.triangle_count, size=500)
    np.testing.assert_allclose(lightmap_lookup(maps, faces, b), 0.25, rtol=1e-6)
    # Texel centres inside a triangle hold the Gouraud field at that point.
    values = rng.random((patches.p_world.shape[0], 3))
    stored = replace(stored, values=values)
    maps = light_maps(patches, stored, _identity_map(world), 8)
    parent = np.asarray(patches.parent)
    s = (np.arange(8) + 0.5) / 8
    checked = 0
    for patch in range(0, patches.count, 7):
        tri = int(parent[patch])
        corners = np.asarray(patches.bary)[patch]  # (3, 3) barycentrics in the parent
        centre = corners.mean(axis=0)
        a, bb = np.rint(centre[1] * 8 - 0.5).astype(int), np.rint(centre[2] * 8 - 0.5).astype(int)
        point = np.array([1 - s[a] - s[bb], s[a], s[bb]])
        if point[0] < 0:
            continue
        w = np.linalg.solve(corners.T, point)  # barycentrics of the texel centre in this patch
        if (w < -1e-12).any():
            continue
        expected = w @ values[np.asarray(patches.faces)[patch]]
        np.testing.assert_allclose(maps.texels[tri, a, bb], expected, rtol=1e-5)
        np.testing.assert_allclose(
            gouraud_lookup(stored, np.array([patch]), w[None])[0], expected, rtol=1e-12
        )
        checked += 1
    assert checked > 5


def test_cache_key_depends_on_solver_settings_not_on_the_camera(tmp_path, monkeypatch):
    scene = parse_scene(box_scene(light=True))
    settings = RenderSettings(
        tessellation=4, radiosity_patches=48, hemicube_resolution=16, radiosity_tolerance=1e-2
    )
    key = solution_key(scene, settings)
    assert solution_key(scene.with_camera(width=64, height=32), settings) == key
    assert solution_key(scene, settings.replace(shading="flat", indirect="vertex")) == key
    assert solution_key(scene, settings.replace(hemicube_resolution=32)) != key
    assert solution_key(scene, settings.replace(radiosity_patches=64)) != key
    assert solution_key(scene, settings.replace(radiosity_refinement=0.5)) != key
    assert solution_key(scene, settings.replace(radiosity_emitter_ratio=0.25)) != key
    # A change of the method bumps the format version, and with it every key: no stale reuse.
    monkeypatch.setattr(precompute_module, "FORMAT", FORMAT + 1)
    assert solution_key(scene, settings) != key
    monkeypatch.undo()
    first = load_or_precompute(scene, settings, tmp_path)
    assert list((tmp_path / "radiosity").glob("*.npz")) == [tmp_path / "radiosity" / f"{key}.npz"]
    second = load_or_precompute(scene, settings, tmp_path)
    assert second.stats.get("cache_hit") and not first.stats.get("cache_hit")
    np.testing.assert_array_equal(first.reflected, second.reflected)
    np.testing.assert_array_equal(first.lightmap.texels, second.lightmap.texels)


def test_precomputation_and_frames_are_deterministic():
    scene = parse_scene(box_scene(light=True))
    settings = RenderSettings(
        tessellation=4,
        radiosity_patches=64,
        hemicube_resolution=16,
        radiosity_tolerance=1e-3,
        indirect="vertex",
    )
    a, b = precompute(scene, settings), precompute(scene, settings)
    assert a.reflected.tobytes() == b.reflected.tobytes()
    for mode in ("vertex", "lightmap"):
        one = render(scene, settings.replace(indirect=mode, threads=1), radiosity=a)
        two = render(scene, settings.replace(indirect=mode, threads=2), radiosity=b)
        assert one.radiance.tobytes() == two.radiance.tobytes()
        assert np.isfinite(one.radiance).all() and one.radiance.max() > 0


def test_settings_refuse_bad_radiosity_options():
    for change, message in (
        ({"indirect": "texture"}, "indirect"),
        ({"radiosity_solver": "newton"}, "radiosity_solver"),
        ({"hemicube_resolution": 33}, "even"),
        ({"radiosity_patches": 0}, "radiosity_patches"),
        ({"radiosity_tolerance": 0.0}, "radiosity_tolerance"),
        ({"radiosity_max_edge": -1.0}, "radiosity_max_edge"),
        ({"lightmap_resolution": 0}, "lightmap_resolution"),
    ):
        with pytest.raises(ValueError, match=message):
            RenderSettings(**change)


def test_render_refuses_a_solution_of_other_settings():
    scene = parse_scene(box_scene(light=True))
    settings = RenderSettings(
        tessellation=4,
        radiosity_patches=32,
        hemicube_resolution=8,
        radiosity_tolerance=1e-2,
        indirect="vertex",
    )
    baked = precompute(scene, settings)
    render(scene, settings.replace(shading="flat"), radiosity=baked)  # display settings: fine
    with pytest.raises(ValueError, match="another scene or other solver settings"):
        render(scene, settings.replace(radiosity_patches=64), radiosity=baked)


# ---- solver edge cases (mutation round of issue 24) ---------------------------------------------


@pytest.mark.parametrize("solver", ["jacobi", "gauss_seidel", "progressive"])
def test_every_solver_closes_its_books_with_an_area_light(solver):
    world, patches = _box_patches(box_scene(0.7, light=True), 96)
    solution = solve(patches, ReciprocalRows(HemicubeRows(patches, world, 16)), solver=solver, tolerance=1e-4)
    assert solution.converged
    assert solution.energy_error < 1e-9
    assert solution.unshot_power.shape == (3,) and solution.absorbed_power.shape == (3,)
    # The convergence measure is a fraction of the input power: below 1 from the first step on,
    # and below the tolerance at the end.
    assert 0.0 < solution.history[0] < 1.0 and solution.history[-1] < 1e-4


def test_a_scene_without_light_converges_at_once():
    world, patches = _box_patches(box_scene(0.5), 48)
    solution = solve(patches, HemicubeRows(patches, world, 8))
    assert solution.converged and solution.iterations == 0
    assert (solution.radiance == 0).all() and solution.energy_error == 0.0


def test_a_bare_irradiance_counts_as_emitted_power():
    world, patches = _box_patches(box_scene(0.5), 48)
    irradiance = np.full((patches.count, 3), [1.0, 2.0, 3.0])
    solution = solve(patches, ReciprocalRows(HemicubeRows(patches, world, 8)), irradiance, tolerance=1e-6)
    power = (irradiance * np.asarray(patches.area)[:, None]).sum(axis=0)
    np.testing.assert_allclose(solution.input_power, power, rtol=1e-12)
    np.testing.assert_allclose(solution.escaped_power, 0.0, atol=1e-9 * power.max())
    assert solution.energy_error < 1e-9
    with pytest.raises(ValueError, match="finite values >= 0"):
        solve(patches, HemicubeRows(patches, world, 8), -irradiance)


@pytest.mark.parametrize("solver", ["progressive", "gauss_seidel"])
def test_a_degenerate_patch_stays_finite(solver):
    # Scene files refuse zero-area faces, but tessellation can make them (a cone's apex): a
    # world triangle with three collinear corners inside the lit box.
    world = build_world(parse_scene(box_scene(0.6, light=True)), RenderSettings(tessellation=4))
    extra = np.array([[0.1, 0.1, 0.1], [0.2, 0.2, 0.2], [0.3, 0.3, 0.3]])
    v = world.p_world.shape[0]
    world = replace(
        world,
        p_world=np.concatenate([world.p_world, extra]),
        n_world=np.concatenate([world.n_world, np.tile([0.0, 1.0, 0.0], (3, 1))]),
        faces=np.concatenate([world.faces, [[v, v + 1, v + 2]]]),
        face_material=np.concatenate([world.face_material, [0]]).astype(np.int32),
        face_shape=np.concatenate([world.face_shape, [0]]).astype(np.int32),
    )
    patches = build_patches(world, patches=96)
    assert (np.asarray(patches.area) == 0).any()
    solution = solve(patches, ReciprocalRows(HemicubeRows(patches, world, 8)), solver=solver, tolerance=1e-4)
    assert np.isfinite(solution.radiance).all() and solution.energy_error < 1e-9


def test_precompute_meshes_the_light_by_distance_and_reports_its_rounds(tmp_path):
    scene = parse_scene(box_scene(0.5, light=True))
    settings = RenderSettings(
        tessellation=4, radiosity_patches=200, hemicube_resolution=8, radiosity_tolerance=1e-2
    )
    baked = precompute(scene, settings)
    # The light (0.4 x 0.4, 0.2 below the ceiling's receivers... its nearest receiver in front
    # is 1.4 below) keeps the distance rule's mesh, not the budget's 2 triangles.
    assert int(baked.patches.emitting.sum()) > 2
    assert baked.stats["refinement_hemicubes"] == 0
    assert baked.stats["final_fraction"] == baked.stats["history"][-1] < 1e-2
    refined = precompute(scene, settings.replace(radiosity_refinement=0.5))
    assert refined.stats["refinement_hemicubes"] > 0
    # A refined mesh comes back from the cache as it was computed.
    first = load_or_precompute(scene, settings.replace(radiosity_refinement=0.5), tmp_path)
    again = load_or_precompute(scene, settings.replace(radiosity_refinement=0.5), tmp_path)
    assert again.stats.get("cache_hit")
    np.testing.assert_array_equal(again.patches.faces, first.patches.faces)
    np.testing.assert_array_equal(again.vertex.values, first.vertex.values)


class _Unpickled(Exception):
    pass


class _Trap:
    """Unpickling this object raises: a cache entry that gets unpickled fails the test."""

    def __reduce__(self):
        return (_raise_unpickled, ())


def _raise_unpickled():
    raise _Unpickled("a radiosity cache entry was unpickled")


@pytest.mark.parametrize("damage", ["pickled", "truncated", "not a zip", "missing array", "stats not JSON"])
def test_a_damaged_cache_entry_is_recomputed_and_never_unpickled(tmp_path, damage):
    scene = parse_scene(box_scene(light=True))
    settings = RenderSettings(
        tessellation=4, radiosity_patches=48, hemicube_resolution=16, radiosity_tolerance=1e-2
    )
    fresh = load_or_precompute(scene, settings, tmp_path)
    path = tmp_path / "radiosity" / f"{solution_key(scene, settings)}.npz"
    good = path.read_bytes()
    if damage == "pickled":
        np.savez(path, reflected=np.array([_Trap()], dtype=object), parent=np.zeros(1), bary=np.zeros(1))
    elif damage == "truncated":
        path.write_bytes(good[: len(good) // 2])
    elif damage == "not a zip":
        path.write_text("not an npz")
    elif damage == "missing array":
        np.savez(path, reflected=fresh.reflected)
    else:
        np.savez(
            path,
            reflected=fresh.reflected,
            parent=np.asarray(fresh.patches.parent),
            bary=np.asarray(fresh.patches.bary),
            stats=np.array("{not json"),
        )
    again = load_or_precompute(scene, settings, tmp_path)
    assert not again.stats.get("cache_hit")
    assert again.reflected.tobytes() == fresh.reflected.tobytes()
    # Replaced by the recomputed entry, which the next run reuses.
    third = load_or_precompute(scene, settings, tmp_path)
    assert third.stats.get("cache_hit") and third.reflected.tobytes() == fresh.reflected.tobytes()
