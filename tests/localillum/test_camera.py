"""Camera convention: our projection against Mitsuba's pinhole model, written out independently
from docs/FACTS.md (look_at with left = normalize(up x f), up' = f x left, fov along x by default,
pixel centres at +0.5, row 0 at the top). No Mitsuba import is needed for this formula; the
reference tests check the same alignment against Mitsuba renders."""

import numpy as np
import pytest
from support.pinhole import look_at_frame, tan_half_fov

from localillum.camera import clip_from_view, project_points, view_from_world
from localillum.scenefile import parse_scene


def mitsuba_pinhole(origin, target, up, fov_deg, fov_axis, width, height, p):
    f, right, up2 = look_at_frame(origin, target, up)
    d = p - origin
    x_cam, y_cam, z_cam = d @ -right, d @ up2, d @ f  # x_cam along left = -right
    tan_x, tan_y = tan_half_fov(fov_deg, fov_axis, width, height)
    # +left is towards the image's left edge (smaller column), +up towards row 0.
    col = width / 2 * (1 - (x_cam / z_cam) / tan_x)
    row = height / 2 * (1 - (y_cam / z_cam) / tan_y)
    return np.stack([col, row], axis=-1), z_cam


def camera(fov_axis, width=160, height=90):
    return parse_scene(
        {
            "camera": {
                "origin": [1.0, 2.0, 5.0],
                "target": [0.2, -0.1, 0.0],
                "up": [0.1, 1.0, 0.0],
                "fov": 47.0,
                "fov_axis": fov_axis,
                "width": width,
                "height": height,
            }
        }
    ).camera


@pytest.mark.parametrize("fov_axis", ["x", "y", "smaller", "larger"])
def test_projection_matches_mitsuba_pinhole(fov_axis):
    cam = camera(fov_axis)
    axis = {"x": "x", "y": "y", "smaller": "y", "larger": "x"}[fov_axis]
    rng = np.random.default_rng(0)
    p = rng.uniform(-2, 2, size=(50, 3))
    xy, depth = project_points(cam, p)
    expected, z = mitsuba_pinhole(cam.origin, cam.target, cam.up, cam.fov, axis, cam.width, cam.height, p)
    np.testing.assert_allclose(xy, expected, atol=1e-9)
    np.testing.assert_allclose(depth, z, rtol=1e-12)


def test_target_projects_to_image_centre_and_frames_are_right_handed():
    cam = camera("x", 64, 48)
    xy, _ = project_points(cam, cam.target[None])
    np.testing.assert_allclose(xy[0], [32.0, 24.0], atol=1e-9)
    view = view_from_world(cam)
    assert np.linalg.det(view[:3, :3]) == pytest.approx(1.0)
    forward = (cam.target - cam.origin) / np.linalg.norm(cam.target - cam.origin)
    np.testing.assert_allclose(view[:3, :3] @ forward, [0, 0, -1], atol=1e-12)


def test_clip_depth_range_is_zero_to_one():
    cam = parse_scene(
        {"camera": {"origin": [0, 0, 0], "target": [0, 0, -1], "fov": 60, "near": 0.5, "far": 20.0}}
    ).camera
    clip = clip_from_view(cam)
    for d, expected in ((0.5, 0.0), (20.0, 1.0)):
        p = clip @ np.array([0.0, 0.0, -d, 1.0])
        assert p[2] / p[3] == pytest.approx(expected)
        assert p[3] == pytest.approx(d)
