"""The radiosity's storage, meshing and refinement against closed forms (issue 24): the vertex rule
at unequal patch areas, T-vertices, a linear field through the light map, display maps refused,
the patch ladder below the display's triangle count, an empty scene, the refinement's error
estimate, and emitters meshed by their distance to the receivers (brute force). The closed cubes,
lit floors and Howell's squares: ``test_radiosity_closed_forms.py``."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from localillum import RenderSettings, render
from localillum.database import build_world
from localillum.radiosity.direct import direct_light
from localillum.radiosity.formfactors import HemicubeRows
from localillum.radiosity.patches import build_patches, patches_from, radiosity_world, split_patches
from localillum.radiosity.precompute import load_or_precompute, precompute
from localillum.radiosity.solver import solve
from localillum.radiosity.storage import (
    DisplayMap,
    display_map,
    light_maps,
    lightmap_lookup,
    vertex_radiance,
)
from localillum.scenefile import parse_scene
from tests.support.radiosity_scenes import area_cube as _area_cube
from tests.support.radiosity_scenes import floor_scene as _floor_scene

# ---- storage ---------------------------------------------------------------------------------------


def _plane_world(tessellation: int = 4):
    raw = _floor_scene({"type": "point", "position": [0.0, 1.0, 0.0], "intensity": 1.0})
    raw["shapes"][0] = {
        "type": "mesh",
        "material": "floor",
        "vertices": [[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 0.0, -1.0]],
        "faces": [[0, 1, 2, 3]],
    }
    scene = parse_scene(raw)
    settings = RenderSettings(tessellation=tessellation)
    return scene, build_world(scene, settings), radiosity_world(scene, settings)


def test_vertex_radiance_is_the_area_weighted_mean_of_unequal_patches():
    _, _, source = _plane_world()
    patches = build_patches(source, patches=8)
    # Cut two patches: the vertices they share with their neighbours see patches of two sizes.
    patches = split_patches(patches, source, np.arange(patches.count) < 2)
    rng = np.random.default_rng(3)
    reflected = rng.random((patches.count, 3))
    stored = vertex_radiance(patches, reflected)  # no world: no T-vertex interpolation
    faces = np.asarray(patches.faces)
    area = np.asarray(patches.area)
    unequal = 0
    for vertex in range(patches.p_world.shape[0]):
        around = np.flatnonzero((faces == vertex).any(axis=1))
        if np.ptp(area[around]) > 1e-9:
            unequal += 1
        expected = (area[around, None] * reflected[around]).sum(axis=0) / area[around].sum()
        np.testing.assert_allclose(stored.values[vertex], expected, rtol=1e-12)
    assert unequal >= 3


def test_t_vertices_are_interpolated_along_the_edge_they_sit_on():
    _, _, source = _plane_world()
    patches = build_patches(source, patches=32)
    patches = split_patches(patches, source, np.arange(patches.count) % 3 == 0)
    patches = split_patches(patches, source, np.arange(patches.count) % 5 == 0)  # T-vertices on T-edges
    rng = np.random.default_rng(4)
    reflected = rng.random((patches.count, 3))
    stored = vertex_radiance(patches, reflected, source)
    p = np.asarray(patches.p_world)
    faces = np.asarray(patches.faces)
    found = 0
    for a, b in {tuple(sorted((f[k], f[(k + 1) % 3]))) for f in faces for k in range(3)}:
        middle = np.flatnonzero(np.linalg.norm(p - 0.5 * (p[a] + p[b]), axis=1) < 1e-12)
        if middle.size:
            np.testing.assert_allclose(
                stored.values[middle[0]], 0.5 * (stored.values[a] + stored.values[b]), rtol=1e-12
            )
            found += 1
    assert found >= 10  # the split patches' midpoints on their neighbours' edges


def test_a_linear_field_comes_back_through_the_light_maps():
    _, display, source = _plane_world(tessellation=16)  # display: each polygon triangle in 16
    mapping = display_map(display, source)
    assert display.triangle_count == 16 * source.triangle_count
    patches = build_patches(source, patches=50)
    gradient = np.array([[0.3, -0.2, 0.1], [0.05, 0.0, 0.4], [-0.1, 0.25, 0.0]])
    values = np.asarray(patches.p_world) @ gradient + np.array([1.0, 2.0, 0.5])
    stored = vertex_radiance(patches, np.zeros((patches.count, 3)))
    stored = type(stored)(values, np.asarray(patches.faces))
    r = 8
    maps = light_maps(patches, stored, mapping, r)
    rng = np.random.default_rng(5)
    face = rng.integers(0, display.triangle_count, size=4000)
    bary = rng.dirichlet(np.ones(3), size=4000)
    # Keep points whose four bilinear texel centres lie inside the triangle (s + t <= 1).
    x, y = bary[:, 1] * r - 0.5, bary[:, 2] * r - 0.5
    a, b = np.floor(x), np.floor(y)
    inside = (a >= 0) & (b >= 0) & ((a + 1.5) / r + (b + 1.5) / r <= 1.0)
    face, bary = face[inside], bary[inside]
    assert face.size > 500
    points = np.einsum("nk,nkc->nc", bary, display.p_world[display.faces[face]])
    expected = points @ gradient + np.array([1.0, 2.0, 0.5])
    np.testing.assert_allclose(lightmap_lookup(maps, face, bary), expected, rtol=1e-5, atol=1e-6)
    # Through the identity map of the radiosity world itself, too.
    identity = DisplayMap(
        np.arange(source.triangle_count), np.broadcast_to(np.eye(3), (source.triangle_count, 3, 3))
    )
    own = light_maps(patches, stored, identity, r)
    f = np.zeros(face.size, dtype=np.int64)
    pts = np.einsum("nk,kc->nc", bary, source.p_world[source.faces[0]])
    np.testing.assert_allclose(
        lightmap_lookup(own, f, bary), pts @ gradient + [1.0, 2.0, 0.5], rtol=1e-5, atol=1e-6
    )


def test_a_display_world_that_does_not_refine_the_radiosity_world_is_refused():
    _, display, source = _plane_world(tessellation=16)
    # One display triangle short: 31 is not a multiple of the radiosity world's 2.
    other = replace(
        display,
        faces=display.faces[:-1],
        face_material=display.face_material[:-1],
        face_shape=display.face_shape[:-1],
    )
    with pytest.raises(ValueError, match="does not refine"):
        display_map(other, source)
    with pytest.raises(ValueError, match="does not refine"):
        display_map(source, display)  # coarser than the radiosity world
    # Two display triangles of a shape the radiosity world does not have (30 stay a multiple of 2).
    stray = replace(display, face_shape=np.concatenate([display.face_shape[:-2], [1, 1]]).astype(np.int32))
    with pytest.raises(ValueError, match="does not refine"):
        display_map(stray, source)


def test_the_patch_ladder_does_not_collapse_below_the_display_triangles():
    _, display, source = _plane_world(tessellation=64)  # 2 polygon triangles, 512 displayed
    assert display.triangle_count == 512
    counts = [build_patches(source, patches=target).count for target in (32, 64, 128, 256)]
    print(f"\npatch ladder 32/64/128/256 on a polygon drawn as 512 triangles: {counts}")
    assert counts == sorted(set(counts)) and all(
        0.5 * t <= c <= t for c, t in zip(counts, (32, 64, 128, 256), strict=True)
    )
    # And the stored mesh rebuilds to the same patches.
    patches = build_patches(source, patches=64)
    again = patches_from(source, patches.parent, patches.bary)
    np.testing.assert_array_equal(again.faces, patches.faces)


def test_an_empty_scene_gives_a_black_image_not_a_crash(tmp_path):
    raw = {
        "camera": {
            "origin": [0.0, 0.0, 0.0],
            "target": [0.0, 0.0, -1.0],
            "fov": 60.0,
            "width": 8,
            "height": 8,
        },
        "lights": [{"type": "point", "position": [0.0, 1.0, 0.0], "intensity": 1.0}],
    }
    scene = parse_scene(raw)
    settings = RenderSettings(indirect="vertex", radiosity_refinement=0.5)
    baked = precompute(scene, settings)
    assert baked.patches.count == 0 and baked.stats["converged"]
    assert baked.reflected.shape == (0, 3) and baked.vertex.values.shape == (0, 3)
    empty = solve(baked.patches, HemicubeRows(baked.patches, baked.world, 8))
    assert empty.radiance.shape == empty.incident.shape == (0, 3) and empty.iterations == 0
    cached = load_or_precompute(scene, settings, tmp_path)
    assert load_or_precompute(scene, settings, tmp_path).stats.get("cache_hit") and cached.patches.count == 0
    for mode in ("vertex", "lightmap"):
        image = render(scene, settings.replace(indirect=mode), radiosity=None)
        assert np.isfinite(image.radiance).all() and image.radiance.max() == 0.0


# ---- refinement ------------------------------------------------------------------------------------


def test_the_error_estimate_is_zero_on_a_linear_field_and_marks_a_jump():
    from localillum.radiosity.refinement import error_estimate, refine, rounds

    _, _, source = _plane_world()
    patches = build_patches(source, patches=128)
    c = np.asarray(patches.centroid_world)
    # A linear field (in x): the area-weighted vertex values reproduce it at interior vertices, and
    # the Gouraud field's patch means equal the patch values there.
    linear = np.repeat((1.0 + 0.3 * c[:, 0])[:, None], 3, axis=1)
    estimate = error_estimate(patches, linear)
    corners = np.asarray(patches.p_world)[np.asarray(patches.faces)]
    interior = np.abs(corners[:, :, [0, 2]]).max(axis=(1, 2)) < 0.99
    assert interior.sum() > 20 and estimate[interior].max() < 1e-20
    # A jump at x = 0.1 (a shadow edge): the patches it crosses or touches score highest.
    jump = np.repeat(np.where(c[:, 0] < 0.1, 0.05, 1.0)[:, None], 3, axis=1)
    estimate = error_estimate(patches, jump)
    top = np.argsort(-estimate)[:10]
    assert np.abs(c[top, 0] - 0.1).max() < 0.35
    refined = refine(patches, source, jump, 5)
    assert refined.count == patches.count + 3 * 5
    np.testing.assert_allclose(np.asarray(refined.area).sum(), np.asarray(patches.area).sum(), rtol=1e-12)
    # The rounds put the refinement's share of the target in two rounds of splits (3 patches
    # each), and the whole target uniform when not one split fits.
    assert rounds(300, 0.0) == (300, [])
    assert rounds(300, 0.5) == (150, [25, 25])
    assert rounds(301, 0.2) == (241, [10, 10])
    assert rounds(10, 0.5) == (5, [1])
    assert rounds(4, 0.5) == (4, [])
    # The relative change has a floor of a tenth of the mean: a dark region's tiny absolute jump
    # (0.001 -> 0.002 at x = -0.6) ranks below a bright one's (1.0 -> 1.5 at x = 0.6).
    x = c[:, 0]
    field = np.where(x < 0.0, np.where(x < -0.6, 0.001, 0.002), np.where(x < 0.6, 1.0, 1.5))
    estimate = error_estimate(patches, np.repeat(field[:, None], 3, axis=1))
    span = corners[:, :, 0]

    def crossing(at: float) -> np.ndarray:
        return (span.min(axis=1) < at) & (span.max(axis=1) > at)

    assert crossing(-0.6).any() and crossing(0.6).any()
    assert estimate[crossing(-0.6)].max() < 0.1 * estimate[crossing(0.6)].max()


# ---- emitter meshing by distance (mutation round) --------------------------------------------------


def _light_over_floor(height: float, offset=(0.0, 0.0), floor: float = 1.0) -> dict:
    raw = _floor_scene({"type": "point", "position": [0.0, 1.0, 0.0], "intensity": 1.0})
    raw["shapes"][0]["transform"] = [{"scale": floor}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}]
    raw["lights"] = [
        {
            "type": "area",
            "radiance": 1.0,
            "transform": [
                {"scale": 0.25},  # a 0.5 x 0.5 light facing down
                {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                {"translate": [offset[0], height, offset[1]]},
            ],
        }
    ]
    return raw


def _nearest_floor_distance(source, points: np.ndarray, emitting: np.ndarray) -> np.ndarray:
    """Brute force: the distance from each point to a fine sampling of the receiving triangles."""
    g = np.linspace(0.0, 1.0, 301)
    u, v = np.meshgrid(g, g, indexing="ij")
    keep = u + v <= 1.0
    corners = source.p_world[source.faces][~emitting]
    samples = np.concatenate(
        [t[0] + u[keep, None] * (t[1] - t[0]) + v[keep, None] * (t[2] - t[0]) for t in corners]
    )
    return np.array([np.linalg.norm(samples - p, axis=1).min() for p in points])


@pytest.mark.parametrize(
    ("height", "offset", "floor"),
    [
        (0.5, (0.0, 0.0), 1.0),  # right above: the distance is the height
        (2.0, (0.0, 0.0), 0.3),  # above a small floor (its triangles' cross products below 1)
        (0.3, (1.6, 0.0), 1.0),  # beside the floor: its nearest point on an edge
        (0.3, (1.6, 1.6), 1.0),  # past its corner: its nearest point a vertex
        (0.05, (0.1, -0.15), 0.3),  # just above a small floor, off its diagonal
        (0.2, (0.8, 0.8), 0.3),  # past a small floor's corner (edges shorter than 1)
        (0.05, (0.65, 0.0), 0.3),  # beside a small floor: the nearest point inside a short edge
    ],
)
def test_the_light_is_meshed_by_its_distance_to_the_receivers(height, offset, floor):
    from localillum.radiosity.patches import emitter_levels

    diagonal = math.sqrt(0.5)  # the light's triangles' longest edge
    source = radiosity_world(
        parse_scene(_light_over_floor(height, offset, floor)), RenderSettings(tessellation=4)
    )
    levels = emitter_levels(source, 0.5, 100000)
    emitting = levels > 0
    assert emitting.sum() == 2
    centroids = source.p_world[source.faces][emitting].mean(axis=1)
    distance = _nearest_floor_distance(source, centroids, emitting)
    # The brute force samples the floor: its distances are at most a sample spacing too long.
    spacing = 2.0 * floor * math.sqrt(2.0) / 300
    for level, d in zip(levels[emitting], distance, strict=True):
        assert level in {math.ceil(diagonal / (0.5 * x) - 1e-9) for x in (d, d - spacing)}, (level, d)


def test_without_the_distance_rule_a_light_is_meshed_like_a_receiver():
    raw = _light_over_floor(1.0)
    light = raw["lights"][0]
    as_receiver = dict(
        raw,
        lights=[],
        shapes=[*raw["shapes"], {"type": "rectangle", "material": "floor", "transform": light["transform"]}],
    )
    settings = RenderSettings(tessellation=4)
    for target in (8, 64, 200):
        light_mesh = build_patches(radiosity_world(parse_scene(raw), settings), patches=target)
        plain_mesh = build_patches(radiosity_world(parse_scene(as_receiver), settings), patches=target)
        assert int(light_mesh.emitting.sum()) == int((np.asarray(plain_mesh.face_shape) == 1).sum())


def test_the_light_touching_a_receiver_is_capped():
    from localillum.radiosity.patches import emitter_levels

    source = radiosity_world(parse_scene(_area_cube(0.5)), RenderSettings(tessellation=4))
    # The ceiling light shares its edges with the walls: at distance 0 the rule asks for an
    # infinite mesh; the cap decides: the largest common n with 2 n^2 <= cap.
    for cap, n in ((18, 3), (17, 2), (20, 3)):
        levels = emitter_levels(source, 0.5, cap)
        assert sorted(levels[levels > 0].tolist()) == [n, n], cap


def test_a_scene_of_a_light_alone_is_meshed():
    raw = _light_over_floor(1.0)
    raw["shapes"] = []
    baked = precompute(
        parse_scene(raw), RenderSettings(tessellation=4, radiosity_patches=32, hemicube_resolution=8)
    )
    assert baked.patches.count >= 2 and baked.patches.emitting.all()
    assert np.isfinite(baked.reflected).all() and (baked.reflected == 0).all()


def test_a_point_light_of_constant_attenuation_delivers_its_model():
    # f_att = 1 (attenuation [1, 0, 0]): the model's irradiance is pi I_p cos(theta), no 1/d^2;
    # integrated over the 2 x 2 floor from 1.5 above the centre: pi I_p integral h / r dA,
    # by a fine midpoint rule here.
    light = {"type": "point", "position": [0.0, 1.5, 0.0], "intensity": 2.0, "attenuation": [1.0, 0.0, 0.0]}
    scene = parse_scene(_floor_scene(light))
    settings = RenderSettings(tessellation=4, radiosity_patches=64, hemicube_resolution=8)
    source = radiosity_world(scene, settings)
    patches = build_patches(source, patches=64)
    shot = direct_light(patches, source, tuple(scene.lights), 512)
    received = float((shot.irradiance[:, 0] * np.asarray(patches.area)).sum())
    x = (np.arange(1000) + 0.5) / 1000 * 2.0 - 1.0
    xx, zz = np.meshgrid(x, x)
    expected = math.pi * 2.0 * float((1.5 / np.sqrt(xx**2 + zz**2 + 1.5**2)).sum()) * (2.0 / 1000) ** 2
    assert received == pytest.approx(expected, rel=1e-3)


def test_the_error_estimate_scales_with_area_only_and_stays_finite():
    from localillum.radiosity.refinement import error_estimate, refine

    def plane(size: float):
        raw = _floor_scene({"type": "point", "position": [0.0, 1.0, 0.0], "intensity": 1.0})
        raw["shapes"][0]["transform"] = [{"scale": size}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}]
        source = radiosity_world(parse_scene(raw), RenderSettings(tessellation=4))
        return source, build_patches(source, patches=128)

    def field(patches, size):
        x = np.asarray(patches.centroid_world)[:, 0] / size  # the same pattern on both planes
        # Mostly bright, a dark quarter (x < -0.5) with its own small jump at x = -0.8.
        value = np.where(x < -0.5, np.where(x < -0.8, 0.2, 0.3), 1.0)
        return np.repeat(value[:, None], 3, axis=1)

    (small_world, small), (_, big) = plane(1.0), plane(2.0)
    e_small, e_big = error_estimate(small, field(small, 1.0)), error_estimate(big, field(big, 2.0))
    # Relative, weighted by area: the plane twice the size scores exactly 4 times more.
    np.testing.assert_allclose(e_big, 4.0 * e_small, rtol=1e-9)
    # The dark quarter's own jump counts (its relative change has the floor 0.1 mean, not more).
    x = np.asarray(small.centroid_world)[:, 0]
    assert e_small[(x < -0.65) & (x > -0.95)].max() > 0.0
    # All black: nothing to refine, and nothing not finite.
    black = error_estimate(small, np.zeros((small.count, 3)))
    assert np.isfinite(black).all() and (black == 0).all()
    assert refine(small, small_world, field(small, 1.0), 0) is small


def test_the_error_estimate_is_zero_on_emitters_and_never_negative():
    from localillum.radiosity.refinement import error_estimate

    source = radiosity_world(parse_scene(_area_cube(0.5)), RenderSettings(tessellation=4))
    patches = build_patches(source, patches=128)
    emitting = np.asarray(patches.emitting)
    assert emitting.any() and (~emitting).any()
    reflected = np.random.default_rng(3).uniform(0.0, 2.0, (patches.count, 3))
    estimate = error_estimate(patches, reflected)
    assert estimate.shape == (patches.count,) and (estimate >= 0).all()
    assert (estimate[emitting] == 0).all() and (estimate[~emitting] > 0).any()
