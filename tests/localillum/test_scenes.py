"""The built-in scenes (scenes/*.toml): they load, build and render, and each one's stated facts hold.

The Cornell box is checked against the published Cornell data (vertices, camera) and Mitsuba's RGB
albedos and light radiance (docs/FACTS.md), written out here independently of the scene file.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum.camera import project_points
from localillum.database import build_world
from localillum.scenefile import load_scene
from localillum.settings import RenderSettings

SCENES_DIR = Path(__file__).resolve().parents[2] / "scenes"
SCENE_FILES = sorted(SCENES_DIR.glob("*.toml"))

# One scene per lecture topic (issue 5), plus documented twins.
EXPECTED = {
    "ambient_only",
    "lambert_sphere",
    "attenuation",
    "attenuation_empirical",
    "attenuation_clamped",
    "depth_cueing",
    "phong_highlights",
    "physical_highlights",
    "shading_lowpoly",
    "interpolation_silhouette",
    "interpolation_rotated_quad",
    "interpolation_steep_plane",
    "interpolation_bad_normals",
    "lights_directional",
    "lights_point",
    "lights_spot",
    "lights_spot_linear",
    "lights_coloured",
    "lights_area",
    "cornell_box",
    "heavy",
    "reflection_mirror",
}


def _scene(name):
    return load_scene(SCENES_DIR / f"{name}.toml")


def test_every_topic_has_a_scene():
    names = {path.stem for path in SCENE_FILES}
    assert names >= EXPECTED, f"missing scenes: {sorted(EXPECTED - names)}"


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
def test_scene_loads_builds_and_is_in_view(path):
    scene = load_scene(path)
    assert scene.name == path.stem
    assert len(scene.description) >= 200, "the description must say what the scene isolates and why"
    assert "Units" in scene.description
    for material in scene.materials.values():
        # k_a = k_d: the ambient term equals a constant environment on convex unoccluded objects.
        np.testing.assert_array_equal(material.k_a, material.k_d)
    world = build_world(scene, RenderSettings(tessellation=8))
    assert world.triangle_count > 0
    for array in (world.p_world, world.n_world):
        assert np.all(np.isfinite(array))
    lengths = np.linalg.norm(world.n_world, axis=1)
    np.testing.assert_allclose(lengths, 1.0, atol=1e-9)
    assert world.faces.min() >= 0 and world.faces.max() < world.p_world.shape[0]
    area_lights = sum(light.kind == "area" for light in scene.lights)
    # Area lights are drawn as emitting rectangles after the scene's shapes.
    assert set(np.unique(world.face_shape)) == set(range(len(scene.shapes) + area_lights))
    # Every shape has geometry in front of the camera and inside the image.
    xy, depth = project_points(scene.camera, world.p_world)
    inside = (
        (depth > scene.camera.near)
        & (xy[:, 0] >= 0)
        & (xy[:, 0] < scene.camera.width)
        & (xy[:, 1] >= 0)
        & (xy[:, 1] < scene.camera.height)
    )
    for index, shape in enumerate(scene.shapes):
        vertices = np.unique(world.faces[world.face_shape == index])
        assert inside[vertices].any(), f"{shape.name} is entirely outside the image"


def _sphere_triangles(n):
    """UV sphere at level n: n//2 latitude bands of n segments; the two polar bands are fans of n
    triangles, the n//2 - 2 others have 2 n: 2 n (n//2 - 1) in all."""
    return 2 * n * (n // 2 - 1)


def test_heavy_reaches_100k_triangles_at_its_stated_level():
    scene = _scene("heavy")
    spheres = sum(shape.kind == "sphere" for shape in scene.shapes)
    rectangles = sum(shape.kind == "rectangle" for shape in scene.shapes)
    assert (spheres, rectangles, len(scene.shapes)) == (30, 1, 31)
    for n in (59, 60, 64):
        expected = spheres * _sphere_triangles(n) + rectangles * 2 * (n // 4) ** 2
        assert build_world(scene, RenderSettings(tessellation=n)).triangle_count == expected
        assert str(expected) in scene.description
    assert build_world(scene, RenderSettings(tessellation=64)).triangle_count >= 100_000
    assert build_world(scene, RenderSettings(tessellation=60)).triangle_count >= 100_000
    assert build_world(scene, RenderSettings(tessellation=59)).triangle_count < 100_000


# -- Cornell box: published data (Cornell University Program of Computer Graphics, "Cornell Box Data")
CORNELL_WALLS = {
    "floor": [(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)],
    "ceiling": [(556.0, 548.8, 0.0), (556.0, 548.8, 559.2), (0.0, 548.8, 559.2), (0.0, 548.8, 0.0)],
    "back_wall": [(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2), (556.0, 548.8, 559.2)],
    "right_wall_green": [(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0), (0.0, 548.8, 559.2)],
    "left_wall_red": [(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2), (556.0, 548.8, 0.0)],
}
CORNELL_INWARD = {
    "floor": (0, 1, 0),
    "ceiling": (0, -1, 0),
    "back_wall": (0, 0, -1),
    "right_wall_green": (1, 0, 0),
    "left_wall_red": (-1, 0, 0),
}
CORNELL_SHORT_TOP = [(130.0, 65.0), (82.0, 225.0), (240.0, 272.0), (290.0, 114.0)]  # (x, z), y = 0 and 165
CORNELL_TALL_TOP = [(423.0, 247.0), (265.0, 296.0), (314.0, 456.0), (472.0, 406.0)]  # (x, z), y = 0 and 330
CORNELL_LIGHT = [(343.0, 548.8, 227.0), (343.0, 548.8, 332.0), (213.0, 548.8, 332.0), (213.0, 548.8, 227.0)]
# Mitsuba's mi.cornell_box() (docs/FACTS.md): spectra -> linear sRGB without D65 normalisation.
MITSUBA_WHITE = (0.885809, 0.698859, 0.666422)
MITSUBA_GREEN = (0.105421, 0.37798, 0.076425)
MITSUBA_RED = (0.570068, 0.0430135, 0.0443706)
MITSUBA_LIGHT_RADIANCE = (18.387, 13.9873, 6.75357)


def _corners(matrix, canonical):
    p = np.concatenate([canonical, np.ones((len(canonical), 1))], axis=1) @ matrix.T
    return p[:, :3]


def _max_matched_distance(published, corners):
    """Largest distance from a published vertex to its own corner, corners matched one to one."""
    published = np.asarray(published, dtype=np.float64)
    distance = np.linalg.norm(published[:, None, :] - corners[None, :, :], axis=2)
    nearest = distance.argmin(axis=1)
    assert len(set(nearest.tolist())) == len(published), "published vertices share a corner"
    return distance[np.arange(len(published)), nearest].max()


def test_cornell_box_walls_are_the_published_quads():
    """Issue 13: the walls are the published quads verbatim (no idealisation: exact numbers), their
    fan triangles face into the box; the red wall, 3.2 mm out of plane, is its two triangles."""
    scene = _scene("cornell_box")
    shapes = {shape.name: shape for shape in scene.shapes}
    for name, quad in CORNELL_WALLS.items():
        shape = shapes[name]
        assert shape.kind == "mesh" and shape.file is None
        np.testing.assert_array_equal(shape.vertices, quad)
        np.testing.assert_array_equal(shape.faces, [[0, 1, 2], [0, 2, 3]])
        np.testing.assert_array_equal(shape.world_from_object, np.eye(4))
        p = shape.vertices
        for face in shape.faces:
            normal = np.cross(p[face[1]] - p[face[0]], p[face[2]] - p[face[0]])
            assert np.dot(normal / np.linalg.norm(normal), CORNELL_INWARD[name]) > 0.9999, name
    red = np.asarray(CORNELL_WALLS["left_wall_red"])
    normal = np.cross(red[1] - red[0], red[3] - red[0])
    off_plane = abs(np.dot(red[2] - red[0], normal / np.linalg.norm(normal)))
    assert off_plane == pytest.approx(3.2, abs=0.01)
    # The published x extents of the far side run from 549.6 to 556.0 mm (minimax centre 552.8).
    x_extent = [corner[0] for quad in CORNELL_WALLS.values() for corner in quad if corner[0] > 500]
    assert (min(x_extent) + max(x_extent)) / 2 == pytest.approx(552.8)


@pytest.mark.parametrize(
    ("name", "top", "height"),
    [("short_block", CORNELL_SHORT_TOP, 165.0), ("tall_block", CORNELL_TALL_TOP, 330.0)],
)
def test_cornell_box_blocks_are_the_published_vertices(name, top, height):
    scene = _scene("cornell_box")
    shape = next(s for s in scene.shapes if s.name == name)
    assert shape.kind == "mesh" and shape.file is None
    published = [(x, height, z) for x, z in top] + [(x, 0.0, z) for x, z in top]
    np.testing.assert_array_equal(shape.vertices, published)
    assert shape.faces.shape == (10, 3)  # five published quads, two fan triangles each
    # Outward: every face normal points away from the block's centre.
    p = shape.vertices
    centre = p.mean(axis=0)
    for face in shape.faces:
        normal = np.cross(p[face[1]] - p[face[0]], p[face[2]] - p[face[0]])
        assert np.dot(normal, p[face].mean(axis=0) - centre) > 0, (name, face)


def test_cornell_box_materials_light_and_camera():
    scene = _scene("cornell_box")
    materials = scene.materials
    np.testing.assert_array_equal(materials["white"].k_d, MITSUBA_WHITE)
    np.testing.assert_array_equal(materials["green"].k_d, MITSUBA_GREEN)
    np.testing.assert_array_equal(materials["red"].k_d, MITSUBA_RED)
    assert all(not np.any(m.k_s) for m in materials.values())
    walls = {shape.name: shape.material for shape in scene.shapes}
    assert walls["left_wall_red"] == "red" and walls["right_wall_green"] == "green"
    assert {walls[n] for n in ("floor", "ceiling", "back_wall", "short_block", "tall_block")} == {"white"}
    (light,) = [l for l in scene.lights if l.kind != "ambient"]
    assert not any(l.kind == "ambient" for l in scene.lights)
    assert light.kind == "area"
    np.testing.assert_array_equal(light.intensity, MITSUBA_LIGHT_RADIANCE)
    square = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
    lowered = [(x, y - 1.0, z) for x, y, z in CORNELL_LIGHT]  # 1 mm below the ceiling
    assert _max_matched_distance(lowered, _corners(light.world_from_object, square)) < 1e-9
    np.testing.assert_allclose(light.normal, [0.0, -1.0, 0.0], atol=1e-12)
    camera = scene.camera
    np.testing.assert_array_equal(camera.origin, [278.0, 273.0, -800.0])
    np.testing.assert_array_equal(camera.target - camera.origin, [0.0, 0.0, 800.0])  # direction +z
    np.testing.assert_array_equal(camera.up, [0.0, 1.0, 0.0])
    # Published focal length 0.035 m on a 0.025 x 0.025 m film.
    assert camera.fov == pytest.approx(math.degrees(2 * math.atan(0.0125 / 0.035)), abs=1e-4)
    assert camera.fov_axis == "smaller"
    # Mitsuba's look-at puts +x on the image's left: the red wall is left, the green right.
    xy, _ = project_points(camera, np.array([[552.8, 274.4, 279.6], [0.0, 274.4, 279.6]]))
    assert xy[0, 0] < camera.width / 2 < xy[1, 0]


def test_twins_differ_only_where_stated():
    classic, physical = _scene("phong_highlights"), _scene("physical_highlights")
    assert sorted(m.shininess for m in classic.materials.values()) == [1.0, 10.0, 100.0, 1000.0]
    assert {m.normalization for m in classic.materials.values()} == {"classic"}
    assert {m.normalization for m in physical.materials.values()} == {"physical"}
    for a, b in zip(classic.shapes, physical.shapes, strict=True):
        np.testing.assert_array_equal(a.center, b.center)
        assert classic.materials[a.material].shininess == physical.materials[b.material].shininess
    warn, linear = _scene("lights_spot"), _scene("lights_spot_linear")
    assert [l.exponent for l in warn.lights] == [1.0, 10.0, 100.0]
    assert {l.falloff for l in warn.lights} == {"warn"} and {l.falloff for l in linear.lights} == {"linear"}
    for a, b in zip(warn.lights, linear.lights, strict=True):
        np.testing.assert_array_equal(a.position, b.position)
    physical_att, empirical, clamped = (
        _scene(n) for n in ("attenuation", "attenuation_empirical", "attenuation_clamped")
    )
    assert (physical_att.lights[0].attenuation, physical_att.lights[0].clamp) == ((0.0, 0.0, 1.0), False)
    assert (empirical.lights[0].attenuation, empirical.lights[0].clamp) == ((0.25, 0.5, 0.25), False)
    assert (clamped.lights[0].attenuation, clamped.lights[0].clamp) == ((0.25, 0.5, 0.25), True)
    # The clamp acts exactly inside d < 1: 0.25 (d + 1)^2 < 1.
    c1, c2, c3 = clamped.lights[0].attenuation
    assert c1 + c2 * 1.0 + c3 * 1.0 == pytest.approx(1.0)
    geometry = [s.world_from_object for s in _scene("lights_point").shapes]
    for name in ("lights_directional", "lights_spot", "lights_spot_linear", "lights_coloured", "lights_area"):
        for shape, matrix in zip(_scene(name).shapes, geometry, strict=True):
            np.testing.assert_array_equal(shape.world_from_object, matrix)


def test_lights_area_emitter_is_out_of_view():
    scene = _scene("lights_area")
    (light,) = scene.lights
    square = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
    xy, depth = project_points(scene.camera, _corners(light.world_from_object, square))
    assert np.all(depth > 0) and np.all(xy[:, 1] < 0), "the emitter must be above the top row"


def test_rotated_quad_twist_stated_in_description():
    # Corner radiances of the Lambert quad, L = k_d I_p cos(theta) / d^2, from the scene's numbers.
    scene = _scene("interpolation_rotated_quad")
    (light,) = scene.lights
    k_d = scene.materials["diffuse"].k_d[0]
    corners = {}
    for u in (-1.0, 1.0):
        for v in (-1.0, 1.0):
            to_light = light.position - np.array([u, v, 0.0])
            d = np.linalg.norm(to_light)
            corners[u, v] = k_d * light.intensity[0] * (to_light[2] / d) / d**2
    twist = corners[-1, -1] - corners[1, -1] - corners[-1, 1] + corners[1, 1]
    assert f"{twist:.3f}" in scene.description
    assert f"{abs(twist) / 6:.3f}" in scene.description
    assert f"{abs(twist) / 12:.3f}" in scene.description


def _render_function():
    try:
        from localillum.render import render
    except ImportError as error:  # pragma: no cover - depends on the pipeline being present
        pytest.skip(f"localillum.render is not available yet: {error}")
    return render


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
def test_scene_renders_finite_non_negative_non_empty(path):
    render = _render_function()
    scene = load_scene(path)
    scale = 32 / max(scene.camera.width, scene.camera.height)
    small = scene.with_camera(
        width=max(1, round(scene.camera.width * scale)), height=max(1, round(scene.camera.height * scale))
    )
    image = render(small, RenderSettings(tessellation=8))
    radiance = np.asarray(image.radiance)
    assert radiance.shape == (small.camera.height, small.camera.width, 3)
    assert np.all(np.isfinite(radiance))
    assert np.all(radiance >= 0)
    assert image.coverage.any()
    assert radiance[image.coverage].max() > 0
