"""Raster shadows (``localillum.shadows``) against closed forms: the umbra of a disk under a point
light, a box's shadow under a directional light, vertex visibility against a ray cast written
here, no acne on lit surfaces with the default bias, determinism, shadowed specular."""

import math

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import Delaunay
from support.oracle import segment_visibility_oracle

from localillum import RenderSettings, parse_scene, render
from localillum.database import build_world
from localillum.illumination import illuminate
from localillum.lights import expand_lights
from localillum.shadows import build_shadow_map, build_shadowing, map_visibility

LIGHT_H, DISK_H, DISK_R = 3.0, 1.0, 0.6
UMBRA_R = DISK_R * LIGHT_H / (LIGHT_H - DISK_H)  # similar triangles: 0.9
FLOOR = {
    "type": "rectangle",
    "material": "floor",
    "transform": [{"scale": [3.0, 3.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
}
DISK = {
    "type": "disk",
    "material": "occluder",
    "transform": [
        {"scale": DISK_R},
        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
        {"translate": [0.0, DISK_H, 0.0]},
    ],
}


def scene_of(shapes, lights, camera=None, floor=None):
    return parse_scene(
        {
            "camera": camera
            or {"origin": [0.0, 5.0, 4.0], "target": [0.0, 0.0, 0.0], "fov": 45, "width": 160, "height": 120},
            "materials": {
                "floor": floor or {"k_d": 0.8, "normalization": "physical"},
                "occluder": {"k_d": 0.5, "normalization": "physical"},
            },
            "shapes": shapes,
            "lights": lights,
        }
    )


def floor_points(image, scene):
    """World points (H, W, 3) of the floor pixels (y = 0) from the camera rays, and their mask."""
    cam = scene.camera
    tan_x, tan_y = cam.tan_half_fov
    i, j = np.meshgrid(np.arange(cam.width) + 0.5, np.arange(cam.height) + 0.5)
    f = cam.target - cam.origin
    f = f / np.linalg.norm(f)
    right = np.cross(f, cam.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    d = (
        f
        + ((2 * i / cam.width - 1) * tan_x)[..., None] * right
        + ((1 - 2 * j / cam.height) * tan_y)[..., None] * up
    )
    t = -cam.origin[1] / d[..., 1]
    return cam.origin + t[..., None] * d, image.shape_id == 0


def band_of(mask, pixels):
    return ndimage.binary_dilation(mask, iterations=pixels) & ~ndimage.binary_erosion(mask, iterations=pixels)


@pytest.mark.parametrize("mode", ["map", "vertex_phong"])
def test_point_light_umbra_of_a_disk_is_the_projected_disk(mode):
    scene = scene_of([FLOOR, DISK], [{"type": "point", "position": [0.0, LIGHT_H, 0.0], "intensity": 5.0}])
    if mode == "map":
        settings = RenderSettings(shadows="map", shadow_map_resolution=1024, tessellation=64)
    else:
        settings = RenderSettings(shadows="vertex", tessellation=128)
    image = render(scene, settings)
    p, floor = floor_points(image, scene)
    r = np.hypot(p[..., 0], p[..., 2])
    umbra = r < UMBRA_R
    excluded = band_of(floor, 1) | ~floor
    if mode == "map":
        excluded |= band_of(umbra, 2)  # the 2-pixel band of the shadow edge
    else:
        # Interpolated vertex visibility is exact (0 or 1) only where a whole floor cell (32 x 32
        # cells of 18.75 cm) is on one side of the edge: exclude one cell diagonal around it.
        excluded |= np.abs(r - UMBRA_R) < 6.0 / 32 * math.sqrt(2.0)
    dark = image.radiance.max(axis=2) <= 1e-6
    test = ~excluded
    assert (umbra & test).sum() > 300 and (~umbra & test).sum() > 3000
    assert np.all(dark[umbra & test]), f"{(~dark[umbra & test]).sum()} lit pixels inside the umbra"
    assert not np.any(dark[~umbra & test]), f"{dark[~umbra & test].sum()} dark pixels outside"


def test_directional_shadow_of_a_box_is_its_projection():
    direction = np.array([-0.5, -1.0, -0.3])
    box = {
        "type": "box",
        "material": "occluder",
        "transform": [
            {"scale": [0.4, 0.3, 0.5]},
            {"rotate": {"axis": [0, 1, 0], "angle": 30}},
            {"translate": [0.3, 0.9, -0.2]},
        ],
    }
    scene = scene_of(
        [FLOOR, box], [{"type": "directional", "direction": direction.tolist(), "intensity": 1.0}]
    )
    settings = RenderSettings(tessellation=16)
    world = build_world(scene, settings)
    light = expand_lights(scene, settings)[0]
    shadow_map = build_shadow_map(world, light, 1024)
    # The box's corners projected along the light onto y = 0; the shadow is their convex hull.
    corners = world.p_world[np.unique(world.faces[world.face_shape == 1])]
    shadow = corners - (corners[:, 1] / direction[1])[:, None] * direction
    hull = Delaunay(shadow[:, [0, 2]])
    g = np.linspace(-2.5, 2.5, 401)
    x, z = np.meshgrid(g, g)
    p = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    n = np.tile([0.0, 1.0, 0.0], (p.shape[0], 1))
    visible = map_visibility(shadow_map, p, n)
    inside = hull.find_simplex(p[:, [0, 2]]) >= 0
    # Distance to the hull boundary, in texels (of the orthographic map): exclude 2 texels.
    texel = shadow_map.views[0].texel_size(np.zeros(1))[0]
    grid_in = inside.reshape(x.shape)
    step = g[1] - g[0]
    band = band_of(grid_in, math.ceil(2 * texel / step) + 1).ravel()
    assert (inside & ~band).sum() > 2000
    assert np.all(visible[inside & ~band] == 0.0)
    assert np.all(visible[~inside & ~band] == 1.0)


def test_vertex_visibility_matches_a_ray_cast_written_here():
    light = [1.0, LIGHT_H, 0.5]
    scene = scene_of([FLOOR, DISK], [{"type": "point", "position": light, "intensity": 5.0}])
    settings = RenderSettings(shadows="vertex", tessellation=128)
    world = build_world(scene, settings)
    lights = expand_lights(scene, settings)
    floor_faces = np.flatnonzero(world.face_shape == 0)
    shadowing = build_shadowing(world, lights, settings, floor_faces)
    vertices = np.unique(world.faces[floor_faces])
    expected = segment_visibility_oracle(world, world.p_world[vertices], np.array(light))
    got = shadowing.vertex_visible[vertices, 0]
    assert 20 < (~expected).sum() < vertices.size - 20  # both lit and shadowed vertices
    np.testing.assert_array_equal(got, expected.astype(float))
    # At a vertex the interpolated visibility is the vertex's own.
    owner = floor_faces[np.argmax(world.faces[floor_faces] == vertices[5], axis=0).max()]
    at = shadowing.visibility(world.p_world[world.faces[owner]], np.repeat(owner, 3))
    np.testing.assert_array_equal(at[:, 0], shadowing.vertex_visible[world.faces[owner], 0])


@pytest.mark.parametrize(
    "light",
    [
        {"type": "point", "position": [1.5, 2.5, 1.5], "intensity": 6.0},
        {"type": "point", "position": [3.0, 0.8, 0.0], "intensity": 6.0},  # ~70 degrees incidence
        {"type": "directional", "direction": [-0.5, -1.0, -0.6], "intensity": 0.7},
        {"type": "directional", "direction": [-1.0, -0.3, 0.0], "intensity": 0.7},
        {
            "type": "spot",
            "position": [0.5, 2.5, 0.5],
            "direction": [0.0, -1.0, 0.0],
            "cutoff": 40.0,
            "falloff": "linear",
            "beam_width": 20.0,
            "intensity": 3.0,
        },
    ],
)
def test_no_shadow_acne_with_the_default_bias(light):
    """A lit plane and a lit sphere cast nothing on themselves: the shadow-mapped image equals the
    unshadowed one bit for bit on the plane and wherever the sphere faces the light."""
    sphere = {"type": "sphere", "material": "occluder", "center": [5.0, 0.75, -5.0], "radius": 0.75}
    scene = scene_of([FLOOR], [light])
    plain = render(scene, RenderSettings(tessellation=32))
    shadowed = render(scene, RenderSettings(tessellation=32, shadows="map", shadow_map_resolution=512))
    np.testing.assert_array_equal(shadowed.radiance, plain.radiance)
    # The check has power: without any bias the plane shadows itself (acne).
    unbiased = render(
        scene,
        RenderSettings(
            tessellation=32,
            shadows="map",
            shadow_map_resolution=512,
            shadow_bias_constant=0.0,
            shadow_bias_slope=0.0,
        ),
    )
    assert (unbiased.radiance != plain.radiance).any(axis=2).mean() > 0.05
    # Sphere alone, camera on it: self-shadowing only where it faces away from the light.
    camera = {"origin": [5.0, 2.0, -2.0], "target": [5.0, 0.75, -5.0], "fov": 40, "width": 96, "height": 96}
    scene = scene_of([sphere], [light], camera=camera)
    plain = render(scene, RenderSettings(tessellation=48))
    shadowed = render(scene, RenderSettings(tessellation=48, shadows="map", shadow_map_resolution=512))
    covered = plain.shape_id >= 0
    assert covered.sum() > 2000
    # n.l > ~0.25 (diffuse: radiance ~ n.l): away from the terminator, where a facet can face
    # away from the light while its interpolated normal does not (a real polygonal shadow).
    lit = covered & (plain.radiance.max(axis=2) > 0.25 * plain.radiance.max())
    np.testing.assert_array_equal(shadowed.radiance[lit], plain.radiance[lit])


def test_shadowed_light_gives_no_highlight():
    """Shadowed lights contribute neither diffuse nor specular: visibility 0 leaves ambient only."""
    scene = scene_of(
        [FLOOR],
        [{"type": "point", "position": [0.0, 1.0, 0.0], "intensity": 5.0}],
        floor={"k_d": 0.5, "k_s": 0.5, "k_a": 0.2, "shininess": 10.0},
    )
    world = build_world(scene, RenderSettings())
    lights = expand_lights(scene, RenderSettings())
    p = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.1]])
    n = np.tile([0.0, 1.0, 0.0], (2, 1))
    v = np.tile([0.0, 1.0, 0.0], (2, 1))
    mid = np.zeros(2, dtype=np.int64)
    ambient = np.array([0.1, 0.1, 0.1])
    full = illuminate(p, n, v, mid, world.materials, lights, ambient)
    none = illuminate(p, n, v, mid, world.materials, lights, ambient, visibility=np.zeros((2, 1)))
    half = illuminate(p, n, v, mid, world.materials, lights, ambient, visibility=np.full((2, 1), 0.5))
    np.testing.assert_allclose(none, 0.2 * 0.1)
    np.testing.assert_allclose(half - none, 0.5 * (full - none), rtol=1e-12)
    with pytest.raises(ValueError, match="visibility"):
        illuminate(p, n, v, mid, world.materials, lights, ambient, visibility=np.zeros((2, 2)))


@pytest.mark.parametrize("mode", ["map", "vertex"])
def test_shadows_are_deterministic_for_any_thread_count(mode):
    scene = scene_of(
        [FLOOR, DISK],
        [
            {"type": "point", "position": [0.5, LIGHT_H, 0.2], "intensity": 5.0},
            {"type": "directional", "direction": [0.3, -1.0, 0.2], "intensity": 0.5},
        ],
    )
    images = [
        render(scene, RenderSettings(shadows=mode, shadow_map_resolution=256, tessellation=32, threads=t))
        for t in (1, 2)
    ]
    np.testing.assert_array_equal(images[0].radiance, images[1].radiance)


def test_shadow_settings_are_validated():
    for bad in (
        {"shadows": "soft"},
        {"shadow_map_resolution": 8},
        {"shadow_pcf": 2},
        {"shadow_bias_constant": -1.0},
        {"shadow_bias_slope": float("nan")},
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            RenderSettings(**bad)


def test_render_command_takes_the_shadow_options(tmp_path):
    from localillum.imageio import read_exr
    from localillum_cli.main import main

    out = tmp_path / "shadowed.exr"
    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    assert (
        main(
            [
                "render",
                str(root / "scenes" / "lights_point.toml"),
                "--tessellation",
                "16",
                "--width",
                "40",
                "--height",
                "30",
                "--shadows",
                "map",
                "--shadow-map-resolution",
                "128",
                "--shadow-pcf",
                "5",
                "--shadow-bias-slope",
                "2.5",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    _, header = read_exr(out)
    settings = header["localillum_settings"]
    assert (
        settings["shadows"],
        settings["shadow_map_resolution"],
        settings["shadow_pcf"],
        settings["shadow_bias_slope"],
    ) == ("map", 128, 5, 2.5)
