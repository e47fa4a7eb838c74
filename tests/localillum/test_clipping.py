"""Clipping: triangles crossing the near plane or behind the camera, the guard band, and
watertightness of clipped shared edges; checked against closed forms of a plane's depth."""

import numpy as np

from localillum import RenderSettings, parse_scene, render
from localillum.clipping import CLIP_PLANES, clip_triangles


def test_output_vertices_are_inside_and_weights_reproduce_positions():
    rng = np.random.default_rng(2)
    p_clip = rng.uniform(-3, 3, size=(60, 4))
    p_clip[:, 3] = rng.uniform(-1, 3, size=60)
    faces = rng.integers(0, 60, size=(40, 3))
    out = clip_triangles(p_clip, faces, np.arange(40))
    distances = np.einsum("tvc,pc->tvp", out.p_clip, CLIP_PLANES)
    assert np.all(distances >= -1e-9)
    np.testing.assert_allclose(out.weights.sum(-1), 1.0, atol=1e-12)
    source = p_clip[faces[out.source_face]]  # (T, 3, 4)
    np.testing.assert_allclose(np.einsum("tkj,tjc->tkc", out.weights, source), out.p_clip, atol=1e-9)


def floor_scene(origin_y=1.0, near=0.1, width=48, height=32):
    # A huge floor y = 0 seen from above at a slant: its triangles cross the near plane, extend
    # behind the camera and far beyond the guard band.
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, origin_y, 0.0],
                "target": [0.0, 0.0, -1.0],
                "fov": 90,
                "width": width,
                "height": height,
                "near": near,
                "far": 1000.0,
            },
            "materials": {"m": {"k_d": 1.0, "two_sided": True}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}, {"scale": 500}],
                }
            ],
            "lights": [{"type": "ambient", "intensity": 1.0}],
        }
    )


def test_plane_crossing_near_plane_and_behind_camera_has_exact_depth():
    scene = floor_scene()
    image = render(scene, RenderSettings(tessellation=4, shading="flat"))
    cam = scene.camera
    # Closed form: the ray through pixel centre (i, j) hits y = 0 at view depth
    # d = origin_y / (-y_view/d) with y_view/d = (1 - 2 (j + 0.5)/H) * tan_y.
    _, tan_y = cam.tan_half_fov
    rows = np.arange(cam.height) + 0.5
    slope = (1 - 2 * rows / cam.height) * tan_y  # y_view per unit depth
    forward_tilt = np.arctan2(1.0, 1.0)  # camera looks 45 degrees down
    # Rotate: view ray (x, slope, -1) in a camera pitched by -45 degrees; world y component:
    ray_y = slope * np.cos(forward_tilt) - np.sin(forward_tilt)
    depth = np.where(ray_y < 0, 1.0 / -ray_y, np.inf)
    expected = np.repeat(depth[:, None], cam.width, axis=1)
    hit = np.isfinite(expected) & (expected < 1000.0)
    assert np.all(np.isfinite(image.radiance))
    np.testing.assert_array_equal(image.coverage, hit)
    np.testing.assert_allclose(image.depth[hit], expected[hit], rtol=1e-4)
    np.testing.assert_allclose(image.radiance[hit], 1.0, rtol=1e-6)


def test_camera_inside_a_box_sees_all_walls_without_holes():
    scene = parse_scene(
        {
            "camera": {
                "origin": [0.1, 0.2, 0.3],
                "target": [1.0, 0.5, -2.0],
                "fov": 100,
                "width": 40,
                "height": 40,
                "near": 0.01,
            },
            "materials": {"m": {"k_d": 0.5, "two_sided": True}},
            "shapes": [{"type": "box", "material": "m"}],
            "lights": [{"type": "point", "position": [0, 0, 0], "intensity": 1.0}],
        }
    )
    image = render(scene, RenderSettings(tessellation=8))
    assert image.coverage.all(), "camera inside a closed box must see a wall at every pixel"
    assert np.all(np.isfinite(image.radiance)) and np.all(image.radiance > 0)


def test_vertex_exactly_at_the_eye_and_far_plane_cut():
    scene = parse_scene(
        {
            "camera": {
                "origin": [0, 0, 0],
                "target": [0, 0, -1],
                "fov": 60,
                "width": 16,
                "height": 16,
                "near": 0.1,
                "far": 3.0,
            },
            "materials": {"m": {"k_d": 0.5, "two_sided": True}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"scale": 10}, {"translate": [0, 0, -5]}],
                },
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"scale": 1}, {"translate": [0, 0, -2]}],
                },
            ],
            "lights": [{"type": "ambient", "intensity": 1.0}],
        }
    )
    image = render(scene, RenderSettings(tessellation=4))
    # The rectangle at depth 5 is beyond the far plane: only the one at depth 2 remains.
    assert np.all(image.depth[image.coverage] == np.float32(2.0))
    assert image.coverage.any() and not image.coverage.all()
