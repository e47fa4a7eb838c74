"""The whole empirical pipeline against closed forms, and its invariants (determinism, finite
output for degenerate input, culling, interpolation modes)."""

import dataclasses

import numpy as np
import pytest
from support.pinhole import camera_directions, pixel_centres

from localillum import RenderSettings, parse_scene, render
from localillum.database import build_world


def sphere_scene(width=48, height=48, light=None, material=None, **camera):
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 0.0, 4.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 40,
                "width": width,
                "height": height,
                **camera,
            },
            "materials": {"m": material or {"k_d": 0.8, "k_a": 0.8}},
            "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
            "lights": [light or {"type": "point", "position": [2.0, 2.0, 3.0], "intensity": 5.0}],
        }
    )


def ray_sphere(scene):
    """Exact hit points and normals of the unit sphere for every pixel-centre ray."""
    cam = scene.camera
    d = camera_directions(cam, pixel_centres(cam.width, cam.height))
    o = cam.origin
    b = d @ o
    disc = b * b - (o @ o - 1.0)
    t = -b - np.sqrt(np.maximum(disc, 0))
    p = o + t[..., None] * d
    return disc > 0, p, p  # normal of the unit sphere = position


def test_lambert_sphere_matches_closed_form_per_pixel():
    scene = sphere_scene()
    image = render(scene, RenderSettings(shading="phong", tessellation=256))
    hit, p, n = ray_sphere(scene)
    to_light = np.array([2.0, 2.0, 3.0]) - p
    dist = np.linalg.norm(to_light, axis=-1)
    cos = np.maximum(np.einsum("hwc,hwc->hw", n, to_light) / dist, 0)
    expected = 0.8 * 5.0 * cos / dist**2
    # Interior pixels only: at the silhouette the inscribed polygon and the sphere cover
    # different pixels.
    interior = hit & (np.einsum("hwc,c->hw", n, [0, 0, 1.0]) > 0.3)
    assert np.array_equal(image.coverage[interior], np.ones(interior.sum(), bool))
    error = np.abs(image.radiance[..., 0] - expected)[interior]
    # Tessellation 256: positions lie within 1 - cos(pi/256) ~ 7.5e-5 of the sphere.
    assert error.max() < 2e-3 * expected.max(), error.max()


def test_render_is_bit_for_bit_repeatable():
    scene = sphere_scene(material={"k_d": 0.5, "k_s": 0.4, "shininess": 30})
    for shading in ("flat", "gouraud", "phong"):
        a = render(scene, RenderSettings(shading=shading, tessellation=24, threads=1))
        b = render(scene, RenderSettings(shading=shading, tessellation=24, max_fragments=4096, threads=2))
        for field in ("radiance", "depth", "normal", "face", "shape_id"):
            assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), (shading, field)


def test_shading_modes_agree_on_a_plane_under_a_directional_light():
    scene = parse_scene(
        {
            "camera": {"origin": [0, 0, 3], "target": [0, 0, 0], "fov": 50, "width": 24, "height": 24},
            "materials": {"m": {"k_d": 0.6, "k_a": 0.2}},
            "shapes": [{"type": "rectangle", "material": "m"}],
            "lights": [
                {"type": "directional", "direction": [1, -1, -2], "intensity": 2.0},
                {"type": "ambient", "intensity": 0.5},
            ],
        }
    )
    cos = 2 / np.sqrt(6)
    expected = 0.2 * 0.5 + 0.6 * 2.0 * cos
    for shading in ("flat", "gouraud", "phong"):
        image = render(scene, RenderSettings(shading=shading, tessellation=8))
        np.testing.assert_allclose(image.radiance[image.coverage], expected, rtol=1e-12 + 1e-6)


def test_gouraud_misses_a_highlight_inside_a_large_triangle_phong_does_not():
    # A mirror-direction highlight in the middle of a single large quad: Gouraud only sees the
    # (dark) corners; Phong shading finds the peak k_s I_p (the closed form at the mirror point).
    scene = parse_scene(
        {
            "camera": {"origin": [0, 0, 3], "target": [0, 0, 0], "fov": 50, "width": 33, "height": 33},
            "materials": {"m": {"k_d": 0.0, "k_s": 1.0, "shininess": 200}},
            "shapes": [{"type": "rectangle", "material": "m"}],
            "lights": [{"type": "point", "position": [0, 0, 3], "intensity": 9.0, "attenuation": [1, 0, 0]}],
        }
    )
    phong = render(scene, RenderSettings(shading="phong", tessellation=4))
    gouraud = render(scene, RenderSettings(shading="gouraud", tessellation=4))
    assert phong.radiance[16, 16, 0] == pytest.approx(9.0, rel=1e-6)
    assert gouraud.radiance[..., 0].max() < 1e-3 * 9.0


def test_screen_linear_interpolation_differs_only_under_perspective():
    def plane(tilt):
        return parse_scene(
            {
                "camera": {"origin": [0, 0, 2], "target": [0, 0, 0], "fov": 60, "width": 32, "height": 32},
                "materials": {"m": {"k_d": 0.9, "two_sided": True}},
                "shapes": [
                    {
                        "type": "rectangle",
                        "material": "m",
                        "transform": [{"scale": 3}, {"rotate": {"axis": [1, 0, 0], "angle": tilt}}],
                    }
                ],
                "lights": [{"type": "point", "position": [0, 0.2, 0.6], "intensity": 2.0}],
            }
        )

    for tilt, differs in ((0.0, False), (-70.0, True)):
        scene = plane(tilt)
        a = render(scene, RenderSettings(shading="gouraud", tessellation=4, interpolation="perspective"))
        b = render(scene, RenderSettings(shading="gouraud", tessellation=4, interpolation="screen"))
        difference = np.abs(a.radiance - b.radiance).max() / a.radiance.max()
        assert (difference > 0.05) == differs, (tilt, difference)
        assert differs or difference == 0.0


def test_culling_changes_work_not_the_image_of_a_closed_object():
    scene = sphere_scene(material={"k_d": 0.5, "k_s": 0.3, "shininess": 10})
    on = render(scene, RenderSettings(tessellation=32, culling=True))
    off = render(scene, RenderSettings(tessellation=32, culling=False))
    np.testing.assert_array_equal(on.radiance, off.radiance)
    # A single triangle seen from behind disappears with culling on (one-sided material).
    back = parse_scene(
        {
            "camera": {"origin": [0, 0, -3], "target": [0, 0, 0], "fov": 50, "width": 16, "height": 16},
            "materials": {"m": {"k_d": 0.5}, "two": {"k_d": 0.5, "two_sided": True}},
            "shapes": [{"type": "rectangle", "material": "m"}],
            "lights": [{"type": "ambient", "intensity": 1.0}],
        }
    )
    assert not render(back, RenderSettings(culling=True)).coverage.any()
    assert render(back, RenderSettings(culling=False)).coverage.any()


def test_two_sided_material_is_lit_from_behind_with_the_flipped_normal():
    scene = parse_scene(
        {
            "camera": {"origin": [0, 0, -3], "target": [0, 0, 0], "fov": 50, "width": 16, "height": 16},
            "materials": {"m": {"k_d": 0.5, "two_sided": True}},
            "shapes": [{"type": "rectangle", "material": "m"}],
            "lights": [{"type": "directional", "direction": [0, 0, 1], "intensity": 1.0}],
        }
    )
    image = render(scene, RenderSettings(shading="phong", tessellation=4))
    np.testing.assert_allclose(image.radiance[image.coverage], 0.5)
    np.testing.assert_allclose(image.normal[image.coverage], [[0, 0, -1]] * image.coverage.sum())


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_degenerate_nan_and_zero_normal_geometry_gives_finite_pixels(shading):
    scene = sphere_scene(material={"k_d": 0.5, "k_s": 0.5, "shininess": 5})
    settings = RenderSettings(shading=shading, tessellation=16)
    world = build_world(scene, settings)
    p, n, faces = world.p_world.copy(), world.n_world.copy(), world.faces.copy()
    p[faces[0, 0]] = np.nan  # a NaN vertex
    p[faces[1, 1]] = np.inf  # an infinite vertex
    n[faces[2]] = 0.0  # zero normals
    faces[3] = [faces[3, 0], faces[3, 0], faces[3, 1]]  # degenerate (repeated vertex)
    p[faces[4, 2]] = p[faces[4, 0]] + 1e-9 * (p[faces[4, 1]] - p[faces[4, 0]])  # sliver
    broken = dataclasses.replace(world, p_world=p, n_world=n, faces=faces)
    image = render(scene, settings, world=broken)
    assert np.all(np.isfinite(image.radiance))
    assert np.all(np.isfinite(image.normal))
    assert image.coverage.sum() > 0.5 * render(scene, settings).coverage.sum()


def test_light_inside_the_surface_and_extreme_distances_stay_finite():
    for position in ([0.0, 0.0, 1.0], [0.0, 0.0, 1e-3 + 1.0], [0.0, 0.0, 1e3]):
        scene = sphere_scene(light={"type": "point", "position": position, "intensity": 1.0})
        image = render(scene, RenderSettings(tessellation=16))
        assert np.all(np.isfinite(image.radiance))


def test_area_light_is_drawn_as_an_emitting_rectangle_front_side_only():
    def scene(camera_z):
        return parse_scene(
            {
                "camera": {
                    "origin": [0, 0, camera_z],
                    "target": [0, 0, 0],
                    "fov": 40,
                    "width": 16,
                    "height": 16,
                },
                "lights": [{"type": "area", "radiance": [3.0, 2.0, 1.0], "transform": [{"scale": 0.5}]}],
            }
        )

    front = render(scene(3.0), RenderSettings())
    np.testing.assert_array_equal(front.radiance[8, 8], [3.0, 2.0, 1.0])
    assert front.shape_id[8, 8] == 0  # first id after the (zero) scene shapes
    back = render(scene(-3.0), RenderSettings())
    assert not back.coverage.any()  # one-sided: culled from behind, emits nothing backwards
