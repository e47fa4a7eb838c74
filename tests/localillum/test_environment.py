"""Environment mapping for mirrors (localillum.environment, stage 6.5): closed forms.

(a) the lookup and the face cameras agree texel for texel; (b) a mirror inside a closed box of one
unlit colour c shows exactly k_m c; (c) a flat mirror shows the scene where the mirrored geometry
puts it (compared with a direct render of the mirrored scene); plus the scene key and hashes.
"""

from __future__ import annotations

import numpy as np
import pytest

from localillum.camera import world_from_raster
from localillum.environment import FACE_FORWARD, EnvironmentMap, environment_lookup, face_camera
from localillum.render import render
from localillum.scene import SceneError
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings


def test_each_face_colour_for_directions_dominated_by_its_axis() -> None:
    colours = np.arange(18, dtype=np.float32).reshape(6, 3) + 1.0
    faces = np.broadcast_to(colours[:, None, None, :], (6, 8, 8, 3)).copy()
    env = EnvironmentMap(faces, np.zeros(3))
    rng = np.random.default_rng(0)
    for k in range(6):
        # Directions whose largest component is FACE_FORWARD[k]'s axis and sign.
        d = rng.uniform(-0.9, 0.9, size=(50, 3))
        axis = k // 2
        d[:, axis] = 1.0 if k % 2 == 0 else -1.0
        np.testing.assert_array_equal(environment_lookup(env, d), np.broadcast_to(colours[k], (50, 3)))
    assert np.all(environment_lookup(env, np.zeros((1, 3))) == 0.0)


@pytest.mark.parametrize("n", [1, 4, 7])
def test_every_texel_is_hit_by_the_ray_through_its_centre(n: int) -> None:
    """Texel (face, j, i) holds a unique value; the direction of the face camera's ray through the
    pixel centre (i + 1/2, j + 1/2) (camera.world_from_raster) looks up exactly that texel."""
    ids = np.arange(6 * n * n, dtype=np.float32).reshape(6, n, n)
    env = EnvironmentMap(np.repeat(ids[..., None], 3, axis=3), np.array([1.0, -2.0, 3.0]))
    for k in range(6):
        camera = face_camera(env.centre_world, k, n)
        i, j = np.meshgrid(np.arange(n), np.arange(n))
        xy1 = np.stack([i.ravel() + 0.5, j.ravel() + 0.5, np.ones(n * n)], axis=1)
        d = xy1 @ world_from_raster(camera).T
        np.testing.assert_allclose(environment_lookup(env, d)[:, 0], ids[k].ravel(), atol=1e-9)
        # A mirrored face would put the first texel at the other end of the row.
        assert float(environment_lookup(env, d[:1])[0, 0]) == pytest.approx(float(ids[k, 0, 0]), abs=1e-9)


def test_face_order_is_the_documented_axes() -> None:
    for k, forward in enumerate(FACE_FORWARD):
        np.testing.assert_allclose(face_camera(np.zeros(3), k, 4).forward, forward)


def _mirror_in_box(k_m: list[float], c: list[float], **mirror_extra: object) -> dict:
    return {
        "name": "mirror_box",
        "camera": {
            "origin": [0.0, 0.5, 3.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 50.0,
            "width": 48,
            "height": 40,
        },
        "materials": {
            "mirror": {"k_d": 0.0, "k_m": k_m, **mirror_extra},
            "walls": {"k_d": c, "lighting": "unlit", "two_sided": True},
        },
        "shapes": [
            {"type": "sphere", "material": "mirror", "center": [0.2, 0.0, 0.0], "radius": 0.8},
            {"type": "box", "material": "walls", "transform": [{"scale": [6.0, 6.0, 6.0]}]},
        ],
        "lights": [{"type": "point", "position": [1.0, 2.0, 2.0], "intensity": 3.0}],
    }


@pytest.mark.parametrize(
    "settings",
    [RenderSettings(), RenderSettings(shading="flat", local_viewer=False, environment_resolution=8)],
)
def test_mirror_in_a_constant_box_shows_k_m_times_its_colour(settings: RenderSettings) -> None:
    k_m, c = [0.9, 0.5, 0.25], [0.3, 0.6, 0.8]
    image = render(parse_scene(_mirror_in_box(k_m, c), "box"), settings)
    mirror = image.shape_id == 0
    assert mirror.sum() > 200
    expected = np.asarray(k_m) * np.float32(c)
    np.testing.assert_allclose(
        image.radiance[mirror], np.broadcast_to(expected, (int(mirror.sum()), 3)), rtol=2e-7
    )
    assert "environment" in image.timings
    off = render(parse_scene(_mirror_in_box(k_m, c), "box"), settings.replace(environment_maps=False))
    assert np.all(off.radiance[mirror] == 0.0)  # k_d = k_s = 0, no ambient: the local model is black


def _flat_mirror(mirrored: bool) -> dict:
    """A 1 x 1 m mirror at z = 0 facing the camera at z = 1; unlit objects far behind the camera
    (z = +200), or (mirrored) the same objects mirrored through z = 0 and no mirror."""
    sign = -1.0 if mirrored else 1.0
    objects = [
        {"type": "sphere", "material": "red", "center": [25.0, 15.0, sign * 200.0], "radius": 20.0},
        {"type": "sphere", "material": "blue", "center": [-30.0, -5.0, sign * 200.0], "radius": 15.0},
    ]
    mirror = [{"type": "rectangle", "material": "mirror", "transform": [{"scale": [0.5, 0.5, 1.0]}]}]
    return {
        "name": "flat_mirror",
        "camera": {
            "origin": [0.0, 0.0, 1.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 50.0,
            "width": 64,
            "height": 64,
        },
        "materials": {
            "mirror": {"k_d": 0.0, "k_m": 0.8},
            "red": {"k_d": [0.9, 0.2, 0.1], "lighting": "unlit", "two_sided": True},
            "blue": {"k_d": [0.1, 0.3, 0.9], "lighting": "unlit", "two_sided": True},
        },
        "shapes": objects if mirrored else mirror + objects,
        "lights": [],
    }


def test_flat_mirror_shows_the_mirrored_scene() -> None:
    settings = RenderSettings(environment_resolution=256)
    seen = render(parse_scene(_flat_mirror(False), "mirror"), settings)
    direct = render(parse_scene(_flat_mirror(True), "mirrored"), settings)
    ids = np.pad(direct.shape_id, 1, mode="edge")
    # Pixels away from the direct image's object edges (3 x 3 neighbourhood of one id).
    stack = np.stack(
        [
            ids[1 + dy : ids.shape[0] - 1 + dy, 1 + dx : ids.shape[1] - 1 + dx]
            for dy in (-1, 0, 1)
            for dx in (-1, 0, 1)
        ]
    )
    interior = np.all(stack == direct.shape_id, axis=0) & (seen.shape_id == 0)
    assert interior.sum() > 1000
    for shape in (0, 1):  # both objects are seen in the mirror, each where the mirrored geometry is
        assert (interior & (direct.shape_id == shape)).sum() > 30
    np.testing.assert_allclose(seen.radiance[interior], 0.8 * direct.radiance[interior], rtol=1e-6, atol=1e-7)


def test_k_m_key_is_validated_and_keeps_old_hashes() -> None:
    table = _mirror_in_box([0.9, 0.5, 0.25], [0.3, 0.6, 0.8])
    with pytest.raises(SceneError, match=r"materials\.mirror.*k_m"):
        parse_scene({**table, "materials": {**table["materials"], "mirror": {"k_m": 1.5}}}, "bad.toml")
    scene = parse_scene(table, "box")
    without = {**table, "materials": {**table["materials"], "mirror": {"k_d": 0.0}}}
    assert parse_scene(without, "box").content_hash() != scene.content_hash()
    assert parse_scene(without, "box").materials["mirror"].k_m is None
    assert not scene.materials["mirror"].k_m.flags.writeable
    assert RenderSettings().to_dict() == {
        k: v
        for k, v in RenderSettings(environment_resolution=64).to_dict().items()
        if k != "environment_resolution"
    }
    assert "environment_maps" not in RenderSettings().to_dict()


def test_rendering_is_deterministic_and_finite() -> None:
    scene = parse_scene(_mirror_in_box([0.9, 0.9, 0.9], [0.5, 0.5, 0.5]), "box")
    first = render(scene, RenderSettings(threads=1))
    again = render(scene, RenderSettings(threads=2))
    assert first.radiance.tobytes() == again.radiance.tobytes()  # any thread count, bit for bit
    assert render(scene, RenderSettings(threads=1)) == first
    assert np.all(np.isfinite(first.radiance))
