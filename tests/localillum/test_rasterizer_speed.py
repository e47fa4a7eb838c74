"""The restructured rasterizer (per-triangle setup in block order, edge tests as broadcast
comparisons, depth-only resolution for light views) and the light views' per-vertex culling
against the implementations they replaced, kept as oracles: the same bits, for every array.

``tests/support/rasterizer_v1.py`` is the rasterizer of commit 89bf1ce verbatim; the side-plane
test and the cube-face reachability of that commit are copied below. Each comparison is exact
(``assert_array_equal`` on float arrays compares bits up to the sign of zero; the depth and
weight arrays are compared as raw bytes too).
"""

from __future__ import annotations

import numpy as np
import pytest
from support.rasterizer_v1 import rasterize_v1

from localillum import RenderSettings, parse_scene
from localillum.clipping import clip_triangles
from localillum.database import build_world
from localillum.lightview import _inside_side_planes
from localillum.projection import ScreenTriangles, to_clip, to_raster
from localillum.rasterizer import rasterize, rasterize_depth
from localillum.shadow_lookup import _dominant_face
from localillum.shadow_maps import unreached_cube_faces


def random_screen(rng: np.random.Generator, width: int, height: int, count: int) -> ScreenTriangles:
    """Triangles of every size class (sub-pixel to larger than the viewport, so the int64 edge
    range and the viewport's clamped boxes are reached), crossing the borders, with exact depth
    ties (repeated triangles), vertices on pixel centres, a third of them "clipped" (weights not
    the identity), depth and 1/w varying across each."""
    scale = rng.choice(
        [0.6, 3.0, 12.0, 40.0, 1.5 * max(width, height)], size=count, p=[0.3, 0.3, 0.2, 0.15, 0.05]
    )
    centre = rng.uniform([-20.0, -20.0], [width + 20.0, height + 20.0], size=(count, 2))
    xy = centre[:, None, :] + scale[:, None, None] * rng.uniform(-1.0, 1.0, size=(count, 3, 2))
    xy[: count // 10] = np.round(xy[: count // 10] - 0.5) + 0.5  # corners on pixel centres
    # Larger triangles lie farther on average, so that small ones stay visible in front of them.
    z = np.clip(rng.uniform(0.0, 0.6, size=(count, 3)) + 0.4 * (scale / scale.max())[:, None], 0.0, 1.0)
    inv_w = rng.uniform(0.1, 10.0, size=(count, 3))
    repeat = rng.integers(0, count, size=count // 8)  # exact copies: ties broken by the index
    xy[-repeat.size :], z[-repeat.size :], inv_w[-repeat.size :] = xy[repeat], z[repeat], inv_w[repeat]
    z[: count // 20] = 0.5  # one plane: coplanar ties across triangles
    weights = np.broadcast_to(np.eye(3), (count, 3, 3)).copy()
    clipped = rng.random(count) < 0.3
    weights[clipped] = rng.dirichlet([1.0, 1.0, 1.0], size=(int(clipped.sum()), 3))
    fixed = np.rint(xy * 256.0).astype(np.int64)
    return ScreenTriangles(fixed, xy, z, inv_w, rng.integers(0, 10 * count, size=count), weights)


def assert_same(fragments, expected) -> None:
    for name in ("pixel", "face", "clipped", "depth"):
        got, want = getattr(fragments, name), getattr(expected, name)
        np.testing.assert_array_equal(got, want, err_msg=name)
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes(), name
    if hasattr(fragments, "bary"):
        assert fragments.bary.tobytes() == expected.bary.tobytes(), "bary"


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("perspective", [True, False])
def test_fragments_are_bit_for_bit_those_of_the_first_rasterizer(seed, perspective):
    rng = np.random.default_rng(seed)
    width, height = (97, 61) if seed != 2 else (700, 45)  # seed 2: 1000-pixel triangles, int64 sums
    screen = random_screen(rng, width, height, 600)
    expected = rasterize_v1(screen, width, height, perspective=perspective)
    assert np.unique(expected.face).size > 100 and expected.pixel.size > width * height // 2
    for threads, max_fragments in ((1, 1 << 20), (3, 1 << 20), (2, 300)):
        got = rasterize(
            screen, width, height, perspective=perspective, threads=threads, max_fragments=max_fragments
        )
        assert_same(got, expected)


@pytest.mark.parametrize("seed", [3, 4])
def test_depth_only_pass_is_the_full_pass_without_weights(seed):
    rng = np.random.default_rng(seed)
    screen = random_screen(rng, 80, 72, 500)
    expected = rasterize_v1(screen, 80, 72, perspective=True)
    for threads in (1, 2):
        got = rasterize_depth(screen, 80, 72, threads=threads, max_fragments=1 << 12)
        assert not hasattr(got, "bary")
        assert_same(got, expected)


def test_a_camera_inside_the_scene_clips_and_rasterizes_as_before():
    # The camera stands on a tessellated floor that runs behind it and beside a sphere it
    # nearly touches: the near plane cuts triangles (weights not the identity, 1/w over orders
    # of magnitude), the guard band others.
    scene = parse_scene(
        {
            "camera": {
                "origin": [0.0, 0.02, 0.0],
                "target": [0.3, 0.0, -2.0],
                "fov": 100,
                "width": 120,
                "height": 90,
            },
            "materials": {"m": {"k_d": 0.5}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"scale": [6.0, 6.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                },
                {"type": "sphere", "material": "m", "center": [0.35, 0.3, -0.3], "radius": 0.31},
            ],
            "lights": [{"type": "ambient", "intensity": 1.0}],
        }
    )
    world = build_world(scene, RenderSettings(tessellation=48))
    vertices = to_clip(world.p_world, scene.camera)
    clipped = clip_triangles(vertices.p_clip, world.faces, np.arange(world.faces.shape[0]))
    assert np.any(clipped.weights != np.eye(3))
    for offset in ((0.0, 0.0), (0.25, -0.125)):
        screen = to_raster(clipped.p_clip, clipped.source_face, clipped.weights, scene.camera, offset)
        for perspective in (True, False):
            expected = rasterize_v1(screen, 120, 90, perspective=perspective)
            assert_same(rasterize(screen, 120, 90, perspective=perspective, threads=2), expected)
        assert_same(rasterize_depth(screen, 120, 90), rasterize_v1(screen, 120, 90))


def inside_side_planes_v1(p_clip, faces, face_ids):
    """``lightview._inside_side_planes`` of commit 89bf1ce (corners gathered per face)."""
    if face_ids.size == 0:
        return face_ids
    corners = [p_clip[faces[face_ids, k]] for k in range(3)]
    outside = np.zeros(face_ids.size, dtype=bool)
    for axis in (0, 1):
        above, below = (np.ones(face_ids.size, dtype=bool) for _ in range(2))
        for corner in corners:
            above &= corner[:, axis] > corner[:, 3]
            below &= corner[:, axis] < -corner[:, 3]
        outside |= above | below
    return face_ids[~outside]


def test_side_plane_culling_keeps_exactly_the_faces_it_kept():
    rng = np.random.default_rng(5)
    p_clip = rng.uniform(-3.0, 3.0, size=(400, 4))
    p_clip[:80, 0] = p_clip[:80, 3]  # on the planes x = w, x = -w, y = w, y = -w
    p_clip[80:160, 0] = -p_clip[80:160, 3]
    p_clip[160:240, 1] = p_clip[160:240, 3]
    p_clip[240:300, 1] = -p_clip[240:300, 3]
    p_clip[300:310] = np.nan
    p_clip[310:320, 0] = np.inf
    faces = rng.integers(0, 400, size=(5000, 3))
    faces[:2000] = rng.integers(0, 320, size=(2000, 3))  # many triangles of on-plane vertices
    face_ids = np.sort(rng.choice(5000, size=3000, replace=False))
    expected = inside_side_planes_v1(p_clip, faces, face_ids)
    assert 300 < expected.size < 2900
    np.testing.assert_array_equal(_inside_side_planes(p_clip, faces, face_ids), expected)
    assert _inside_side_planes(p_clip, faces, face_ids[:0]).size == 0


def unreached_cube_faces_v1(world, faces, position, cube_from_world):
    """``shadow_maps.unreached_cube_faces`` of commit 89bf1ce (per triangle corner)."""
    if faces.size == 0:
        return tuple(range(6))
    local = (world.p_world[world.faces[faces]] - position) @ cube_from_world.T
    slack = 1e-9 * np.abs(local).max(axis=2)
    unreached = []
    for index in range(6):
        axis, sign = divmod(index, 2)
        main = (-1.0 if sign else 1.0) * local[..., axis]
        reach = np.ones(faces.size, dtype=bool)
        for other in (b for b in range(3) if b != axis):
            for side in (1.0, -1.0):
                inside = main + side * local[..., other] >= -slack
                reach &= inside[:, 0] | inside[:, 1] | inside[:, 2]
        if not reach.any():
            unreached.append(index)
    return tuple(unreached)


def test_unreached_cube_faces_are_those_of_the_per_corner_test():
    scene = parse_scene(
        {
            "camera": {"origin": [0, 1, 4], "target": [0, 0, 0], "fov": 40, "width": 8, "height": 8},
            "materials": {"m": {"k_d": 0.5}},
            "shapes": [
                {
                    "type": "box",
                    "material": "m",
                    "transform": [{"scale": 0.5}, {"translate": [0.6, 0.5, 0.2]}],
                },
                {"type": "sphere", "material": "m", "center": [-1.0, 0.3, 0.4], "radius": 0.3},
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"scale": [3.0, 3.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                },
            ],
            "lights": [{"type": "ambient", "intensity": 1.0}],
        }
    )
    world = build_world(scene, RenderSettings(tessellation=12))
    rng = np.random.default_rng(6)
    rotations = [np.eye(3), np.linalg.qr(rng.normal(size=(3, 3)))[0]]
    seen = set()
    for position in ([0.6, 0.5, 0.2], [0.0, 1.0, 0.0], [0.6, 1.0, 0.2], [-1.0, 0.3, 0.4], world.p_world[5]):
        for rotation in rotations:
            for faces in (
                np.arange(world.faces.shape[0]),
                np.flatnonzero(world.face_shape == 0),
                np.arange(3),
            ):
                expected = unreached_cube_faces_v1(world, faces, np.asarray(position), rotation)
                assert unreached_cube_faces(world, faces, np.asarray(position), rotation) == expected
                seen.add(len(expected))
    assert len(seen) >= 3  # none, some and most faces unreached among the cases


def test_dominant_face_is_argmax_with_its_ties():
    rng = np.random.default_rng(8)
    local = rng.normal(size=(5000, 3))
    local[:2000] = rng.integers(-2, 3, size=(2000, 3)).astype(float)  # exact ties and zeros
    local[:40] *= -0.0
    axis = np.argmax(np.abs(local), axis=1)
    expected = 2 * axis + (local[np.arange(local.shape[0]), axis] < 0)
    got = _dominant_face(local)
    assert got.dtype == np.int8
    np.testing.assert_array_equal(got, expected)


def test_no_triangle_or_none_on_screen_gives_no_fragment():
    # A light view's face that sees nothing rasterizes zero triangles (or only ones off screen):
    # every per-triangle table is empty then.
    rng = np.random.default_rng(10)
    offscreen = random_screen(rng, 32, 32, 40)
    shifted = ScreenTriangles(
        offscreen.xy_fixed + 256 * 1000,
        offscreen.xy_raster + 1000.0,
        offscreen.z_ndc,
        offscreen.inv_w,
        offscreen.source_face,
        offscreen.weights,
    )
    empty = ScreenTriangles(
        *(
            np.asarray(a)[:0]
            for a in (
                offscreen.xy_fixed,
                offscreen.xy_raster,
                offscreen.z_ndc,
                offscreen.inv_w,
                offscreen.source_face,
                offscreen.weights,
            )
        )
    )
    for screen in (shifted, empty):
        for threads in (1, 2):
            assert rasterize(screen, 32, 32, threads=threads).pixel.size == 0
            assert rasterize_depth(screen, 32, 32, threads=threads).pixel.size == 0


def test_facing_is_the_cross_product_test_bit_for_bit():
    """``culling.facing`` writes np.cross out (no operand copies); the sign of n . (eye - p0) must
    be that of np.cross + einsum for every face, the eye on planes and vertices included."""
    from localillum.culling import facing

    rng = np.random.default_rng(12)
    p = rng.normal(size=(300, 3)) * 10.0 ** rng.integers(-3, 3, size=(300, 1))
    faces = rng.integers(0, 300, size=(4000, 3))
    faces[:50, 1] = faces[:50, 0]  # degenerate
    for eye in [*rng.normal(size=(6, 3)), p[7], p[faces[60]].mean(axis=0), np.zeros(3)]:
        p0 = p[faces[:, 0]]
        n = np.cross(p[faces[:, 1]] - p0, p[faces[:, 2]] - p0)
        expected = np.einsum("ij,ij->i", n, eye - p0) > 0
        np.testing.assert_array_equal(facing(p, faces, eye), expected)
