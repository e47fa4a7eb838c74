"""Light views (``localillum.lightview``) against closed forms: depths of a plane, the footprint of a
box, a cube map around a point inside a sphere, the matrices' invariant, determinism."""

import math

import numpy as np
import pytest

from localillum import RenderSettings, parse_scene
from localillum.database import build_world
from localillum.lightview import (
    CUBE_FACES,
    cube_views,
    directional_view,
    perspective_view,
    render_view,
    spot_view,
)

CAMERA = {"origin": [0.0, 0.0, 5.0], "target": [0.0, 0.0, 0.0], "fov": 40, "width": 16, "height": 16}


def world_of(shapes, tessellation=32):
    scene = parse_scene(
        {
            "camera": CAMERA,
            "materials": {"m": {"k_d": 0.5}},
            "shapes": shapes,
            "lights": [{"type": "ambient", "intensity": 1.0}],
        }
    )
    return build_world(scene, RenderSettings(tessellation=tessellation))


FLOOR = {
    "type": "rectangle",
    "material": "m",
    "transform": [{"scale": [3.0, 3.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
}


def texel_centres(view):
    j, i = np.meshgrid(np.arange(view.height) + 0.5, np.arange(view.width) + 0.5, indexing="ij")
    return np.stack([i.ravel(), j.ravel()], axis=1)


def test_perspective_depth_of_a_plane_is_the_ray_plane_distance():
    world = world_of([FLOOR])
    eye = np.array([0.3, 2.0, 0.4])
    view = perspective_view(world, eye, [0.2, -1.0, 0.1], [0, 0, 1], math.tan(math.radians(30)), 64)
    # Independent ray: from the eye through texel (i, j) of a square frustum of half-angle 30 deg.
    forward = np.array([0.2, -1.0, 0.1]) / np.linalg.norm([0.2, -1.0, 0.1])
    right = np.cross(forward, [0, 0, 1])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    xy = texel_centres(view)
    t = math.tan(math.radians(30))
    u = (2 * xy[:, 0] / 64 - 1) * t
    v = (1 - 2 * xy[:, 1] / 64) * t
    direction = forward + u[:, None] * right + v[:, None] * up  # unit component along forward
    d_expected = eye[1] / -direction[:, 1]  # the floor is y = 0
    hit = eye + d_expected[:, None] * direction
    inside = (np.abs(hit[:, 0]) < 2.99) & (np.abs(hit[:, 2]) < 2.99)
    depth = view.depth.ravel()
    assert inside.sum() > 3000
    np.testing.assert_allclose(depth[inside], d_expected[inside], rtol=1e-9)
    assert np.all(view.face.ravel()[inside] >= 0)
    outside = (np.abs(hit[:, 0]) > 3.01) | (np.abs(hit[:, 2]) > 3.01)
    assert np.all(np.isinf(depth[outside])) and np.all(view.face.ravel()[outside] == -1)


def test_matrices_invariant_texel_rays_hit_the_stored_face_and_project_back():
    world = world_of([FLOOR, {"type": "sphere", "material": "m", "center": [0, 0.8, 0], "radius": 0.7}])
    views = [
        perspective_view(world, [1.0, 3.0, 1.5], [-0.3, -1, -0.5], [0, 1, 0], 0.8, 48),
        directional_view(world, [-0.5, -1.0, -0.6], 48),
        spot_view(world, [0.0, 2.5, 0.0], [0, -1, 0], 20.0, 48),
    ]
    for view in views:
        xy = texel_centres(view)
        covered = view.face.ravel() >= 0
        origin, direction = view.texel_rays(xy[covered])
        p = origin + view.depth.ravel()[covered, None] * direction
        # The point lies in the plane of its face ...
        f = world.faces[view.face.ravel()[covered]]
        a, b, c = (world.p_world[f[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        assert np.abs(np.einsum("ij,ij->i", p - a, n)).max() < 1e-9
        # ... and projects back onto the texel centre at the stored depth.
        xy_back, d_back = view.project(p)
        np.testing.assert_allclose(xy_back, xy[covered], atol=1e-7)
        np.testing.assert_allclose(d_back, view.depth.ravel()[covered], rtol=1e-12)
        assert np.all((d_back >= view.near) & (d_back <= view.far))
        assert not view.depth.flags.writeable and not view.face.flags.writeable


def test_orthographic_footprint_of_a_box_is_its_projection():
    box = {"type": "box", "material": "m", "transform": [{"scale": [0.5, 0.3, 0.8]}]}
    world = world_of([box])
    view = directional_view(world, [0.0, -1.0, 0.0], 100)
    xy = texel_centres(view)
    origin, direction = view.texel_rays(xy)
    # Straight down: the footprint is the rectangle |x| <= 0.5, |z| <= 0.8 (lateral origin).
    x, z = origin[:, 0], origin[:, 2]
    covered = view.face.ravel() >= 0
    texel = view.texel_size(np.zeros(1))[0]
    clearly_in = (np.abs(x) < 0.5 - texel) & (np.abs(z) < 0.8 - texel)
    clearly_out = (np.abs(x) > 0.5 + texel) | (np.abs(z) > 0.8 + texel)
    assert clearly_in.sum() > 1000 and np.all(covered[clearly_in]) and not np.any(covered[clearly_out])
    # Its depth is the top face y = 0.3 seen from above.
    top = origin[clearly_in] + view.depth.ravel()[clearly_in, None] * direction[clearly_in]
    np.testing.assert_allclose(top[:, 1], 0.3, atol=1e-9)


def test_cube_map_covers_every_direction_inside_a_sphere():
    world = world_of([{"type": "sphere", "material": "m", "radius": 2.0}], tessellation=48)
    centre = np.array([0.3, -0.2, 0.1])
    views = cube_views(world, centre, 32, margin_texels=0)
    assert len(views) == len(CUBE_FACES) == 6
    for view in views:
        assert np.all(view.face >= 0)  # the enclosing sphere is seen everywhere
        origin, direction = view.texel_rays(texel_centres(view))
        p = origin + view.depth.ravel()[:, None] * direction
        # Polygonal sphere: between the inscribed (cos(pi/48)-ish) and the circumscribed radius.
        r = np.linalg.norm(p, axis=1)
        assert r.max() <= 2.0 + 1e-9 and r.min() >= 2.0 * math.cos(math.pi / 48) ** 2 - 1e-9
    # 90-degree faces with no margin: a direction belongs to the face of its dominant axis.
    assert views[0].project(centre[None] + [[1.0, 0.2, -0.3]])[1][0] == pytest.approx(1.0)
    skipped = cube_views(world, centre, 8, skip=(5,))
    assert skipped[5] is None and all(v is not None for v in skipped[:5])


def test_light_views_are_deterministic_for_any_thread_count():
    world = world_of([FLOOR, {"type": "sphere", "material": "m", "center": [0, 0.8, 0], "radius": 0.7}])
    a = perspective_view(world, [1.0, 3.0, 1.5], [-0.3, -1, -0.5], [0, 1, 0], 0.8, 96, threads=1)
    b = perspective_view(world, [1.0, 3.0, 1.5], [-0.3, -1, -0.5], [0, 1, 0], 0.8, 96, threads=2)
    np.testing.assert_array_equal(a.depth, b.depth)
    np.testing.assert_array_equal(a.face, b.face)


def test_bad_arguments_are_refused():
    world = world_of([FLOOR])
    with pytest.raises(ValueError, match="tan_half_fov"):
        perspective_view(world, [0, 1, 0], [0, -1, 0], [0, 0, 1], 0.0, 8)
    with pytest.raises(ValueError, match="cutoff"):
        spot_view(world, [0, 1, 0], [0, -1, 0], 95.0, 8)
    with pytest.raises(ValueError, match="resolution"):
        render_view(world, np.eye(4), np.eye(4), "orthographic", 0, 8, 0.1, 1.0)


def test_cube_faces_rendered_in_parallel_are_the_sequential_faces():
    """cube_views renders whole faces per worker thread: any thread count gives the same faces,
    and a worker's face never waits on the pool it runs in (4 threads over 2 faces deadlocked
    when each face asked the same 2-worker pool for its own scan)."""
    import threading

    world = world_of([FLOOR, {"type": "sphere", "material": "m", "center": [0, 0.8, 0], "radius": 0.7}])
    eye = np.array([0.4, 2.0, 0.3])
    expected = cube_views(world, eye, 48, threads=1)
    for threads, skip in ((2, ()), (4, (0, 1, 2, 3))):
        result: list = []
        worker = threading.Thread(
            target=lambda out=result, t=threads, s=skip: out.append(
                cube_views(world, eye, 48, threads=t, skip=s)
            ),
            daemon=True,
        )
        worker.start()
        worker.join(timeout=120)
        assert result, f"cube_views(threads={threads}) did not finish"
        for index, (got, want) in enumerate(zip(result[0], expected, strict=True)):
            if index in skip:
                assert got is None
                continue
            np.testing.assert_array_equal(got.depth, want.depth)
            np.testing.assert_array_equal(got.face, want.face)
