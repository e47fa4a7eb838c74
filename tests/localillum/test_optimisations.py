"""The lecture's lighting optimisations 1-8: each gives the unoptimised image where the claim says it
must (exactly or to a stated tolerance), differs where it must not hold (scaled models, open meshes),
and really skips its work (counted calls, absent stages), never a timed assertion."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import localillum.illumination as illumination
import localillum.light_loop as light_loop
import localillum.shading as shading
from localillum import RenderSettings, SceneError, parse_scene, render
from localillum.database import build_world
from localillum.illumination import attenuation, depth_cue, illuminate
from localillum.scene import DepthCue, Light
from localillum.static_lighting import precompute_static_lighting


def scene_dict(materials=None, shapes=None, lights=None, camera=None, **extra):
    return {
        "camera": {
            "origin": [0.0, 0.5, 4.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 45,
            "width": 40,
            "height": 40,
            **(camera or {}),
        },
        "materials": materials or {"m": {"k_d": 0.6, "k_s": 0.4, "shininess": 30.0}},
        "shapes": shapes or [{"type": "sphere", "material": "m", "radius": 1.0}],
        "lights": lights
        or [
            {"type": "directional", "direction": [-1.0, -1.0, -1.0], "intensity": 1.5},
            {"type": "point", "position": [2.0, 2.0, 3.0], "intensity": [4.0, 3.0, 2.0]},
            {
                "type": "spot",
                "position": [0.0, 3.0, 1.0],
                "target": [0.0, 0.0, 0.0],
                "cutoff": 25.0,
                "exponent": 4.0,
                "intensity": 6.0,
            },
            {"type": "ambient", "intensity": 0.1},
        ],
        **extra,
    }


def counting(monkeypatch, module, name):
    """Wrap module.name (the real function still runs) and count its calls and points."""
    real = getattr(module, name)
    calls = []

    def wrapper(*args, **kwargs):
        calls.append(np.asarray(args[0]).shape[0] if args and hasattr(args[0], "shape") else 0)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapper)
    return calls


# -- 1: is lighting needed? -----------------------------------------------------------------------


def test_lighting_modes_give_their_closed_forms_without_lighting(monkeypatch):
    materials = {
        "u": {"k_d": [0.2, 0.4, 0.6], "k_s": 0.3, "lighting": "unlit"},
        "a": {"k_d": 0.5, "k_a": [0.3, 0.2, 0.1], "lighting": "ambient"},
    }
    shapes = [
        {"type": "sphere", "material": "u", "radius": 0.6, "center": [-0.8, 0.0, 0.0]},
        {"type": "sphere", "material": "a", "radius": 0.6, "center": [0.8, 0.0, 0.0]},
    ]
    scene = parse_scene(scene_dict(materials, shapes))
    calls = counting(monkeypatch, shading, "illuminate")
    image = render(scene, RenderSettings(tessellation=24))
    assert calls == []  # no material needs the lighting model
    shape = image.shape_id
    np.testing.assert_array_equal(
        image.radiance[shape == 0],
        np.broadcast_to(np.float32([0.2, 0.4, 0.6]), image.radiance[shape == 0].shape),
    )
    np.testing.assert_allclose(
        image.radiance[shape == 1],
        np.broadcast_to(np.float32([0.03, 0.02, 0.01]), image.radiance[shape == 1].shape),
        rtol=1e-6,
    )
    assert (shape == 0).sum() > 50 and (shape == 1).sum() > 50


def test_baked_equals_gouraud_for_a_diffuse_material_and_bakes_once_per_render():
    diffuse = {"k_d": [0.7, 0.5, 0.3], "k_s": 0.0}
    full = parse_scene(scene_dict({"m": diffuse}))
    baked = parse_scene(scene_dict({"m": {**diffuse, "lighting": "baked"}}))
    settings = RenderSettings(shading="phong", tessellation=24)
    reference = render(full, settings.replace(shading="gouraud"))
    image = render(baked, settings)  # baked colours are interpolated whatever the shading mode
    np.testing.assert_allclose(image.radiance, reference.radiance, rtol=1e-6, atol=1e-7)
    assert "bake" in image.timings and "bake" not in reference.timings


def test_lighting_key_is_validated_with_file_and_key():
    with pytest.raises(SceneError, match=r"materials\.m\.lighting.*full, unlit, baked, ambient"):
        parse_scene(scene_dict({"m": {"k_d": 0.5, "lighting": "baked_once"}}), source="x.toml")


# -- 2 and 7: light constants, zero specular ---------------------------------------------------------


def _points(count=500, seed=3):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, (count, 3))
    n = rng.normal(size=(count, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return p, n


@pytest.mark.parametrize("blinn", [False, True])
@pytest.mark.parametrize("falloff", ["warn", "linear"])
def test_light_constants_off_gives_the_same_radiance(blinn, falloff):
    scene = parse_scene(
        scene_dict(
            {"m": {"k_d": 0.5, "k_s": 0.5, "shininess": 20.0, "specular": "blinn" if blinn else "phong"}}
        )
    )
    world = build_world(scene, RenderSettings(tessellation=8))
    lights = [light for light in scene.lights if light.kind != "ambient"]
    lights[2] = Light(
        **{
            **lights[2].__dict__,
            "falloff": falloff,
            "exponent": 0.0 if falloff == "linear" else 4.0,
            "beam_width": 10.0,
        }
    )
    p, n = _points()
    mats = np.zeros(p.shape[0], dtype=np.int64)
    v = np.array([0.0, 0.0, 1.0])
    args = (p, n, None, mats, world.materials, tuple(lights), scene.ambient)
    fast = illuminate(*args, v_constant=v)
    slow = illuminate(*args, v_constant=v, light_constants=False)
    # Bit for bit except Blinn's h, which the unoptimised path forms per point (rounding only).
    if blinn:
        np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-15)
    else:
        np.testing.assert_array_equal(fast, slow)


def test_spot_in_cone_early_out_evaluates_the_falloff_inside_the_cone_only(monkeypatch):
    spot = Light(
        kind="spot",
        intensity=np.ones(3),
        position=np.array([0.0, 0.0, 3.0]),
        direction=np.array([0.0, 0.0, -1.0]),
        cutoff=10.0,
        exponent=2.0,
    )
    p, n = _points(1000)
    scene = parse_scene(scene_dict())
    world = build_world(scene, RenderSettings(tessellation=8))
    sizes = []
    real = illumination.SPOT_FALLOFFS["warn"]
    monkeypatch.setitem(
        illumination.SPOT_FALLOFFS, "warn", lambda cos, light: sizes.append(cos.size) or real(cos, light)
    )
    args = (p, n, None, np.zeros(1000, np.int64), world.materials, (spot,), np.zeros(3))
    fast = illuminate(*args, v_constant=np.array([0.0, 0.0, 1.0]))
    slow = illuminate(*args, v_constant=np.array([0.0, 0.0, 1.0]), light_constants=False)
    np.testing.assert_array_equal(fast, slow)
    inside = np.count_nonzero(
        (np.array([0, 0, 3.0]) - p)[:, 2] / np.linalg.norm(np.array([0, 0, 3.0]) - p, axis=1)
        >= np.cos(np.radians(10.0))
    )
    assert sizes == [inside, 1000] and 0 < inside < 500


def test_zero_specular_is_skipped_and_changes_nothing(monkeypatch):
    lights = [light for light in scene_dict()["lights"] if light["type"] != "spot"]  # no cos^n falloff
    scene = parse_scene(scene_dict({"m": {"k_d": 0.6, "k_s": 0.0, "shininess": 30.0}}, lights=lights))
    settings = RenderSettings(tessellation=16)
    calls = counting(monkeypatch, light_loop, "power")  # the specular lobe's power
    skipped = render(scene, settings)
    assert calls == []  # no specular lobe raised to n
    full = render(scene, settings.replace(skip_zero_specular=False))
    assert len(calls) > 0
    np.testing.assert_array_equal(skipped.radiance, full.radiance)


def test_grey_lights_and_directional_constants_render_the_same_image():
    scene = parse_scene(scene_dict())
    settings = RenderSettings(tessellation=16, local_viewer=False)
    np.testing.assert_array_equal(
        render(scene, settings).radiance, render(scene, settings.replace(light_constants=False)).radiance
    )


# -- 4: pre-normalised normals ------------------------------------------------------------------------


def test_prenormalised_normals_hold_under_rotation_and_break_under_non_uniform_scale():
    rotated = [
        {"type": "sphere", "material": "m", "transform": [{"rotate": {"axis": [1, 1, 0], "angle": 30}}]}
    ]
    scaled = [{"type": "sphere", "material": "m", "transform": [{"scale": [1.0, 0.4, 1.0]}]}]
    settings = RenderSettings(shading="gouraud", tessellation=24)
    on = settings.replace(prenormalised_normals=True)
    for shapes, holds in ((rotated, True), (scaled, False)):
        scene = parse_scene(scene_dict(shapes=shapes))
        lengths = np.linalg.norm(build_world(scene, on).n_world, axis=1)
        a, b = render(scene, settings).radiance, render(scene, on).radiance
        if holds:
            np.testing.assert_allclose(lengths, 1.0, rtol=1e-12)
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
        else:
            assert lengths.max() > 2.0  # not renormalised: the work was really skipped
            assert np.abs(a - b).max() > 0.05


# -- 6: one-sided lighting ------------------------------------------------------------------------------


def test_one_sided_lighting_keeps_closed_meshes_and_darkens_open_ones(monkeypatch):
    closed = parse_scene(scene_dict())
    settings = RenderSettings(tessellation=16, shading="gouraud")
    one = settings.replace(one_sided_lighting=True)
    np.testing.assert_array_equal(render(closed, settings).radiance, render(closed, one).radiance)
    tube = parse_scene(
        scene_dict(
            {"m": {"k_d": 0.6, "k_s": 0.0, "two_sided": True}},
            [{"type": "cylinder", "material": "m", "p0": [0, -1, 0], "p1": [0, 1, 0], "radius": 0.8}],
            camera={"origin": [0.0, 2.5, 2.5]},
        )
    )
    calls = counting(monkeypatch, shading, "illuminate")
    both = render(tube, settings)
    points_both = sum(calls)
    calls.clear()
    single = render(tube, one)
    assert sum(calls) < points_both  # the second (flipped) Gouraud pass is gone
    back = (both.face >= 0) & (single.radiance.sum(axis=2) < both.radiance.sum(axis=2) - 1e-3)
    assert back.sum() > 20  # the inside of the open tube lost its (two-sided) light
    np.testing.assert_allclose(single.radiance[back], 0.06, rtol=1e-5)  # k_a I_a only


# -- 8: precomputed static lighting ---------------------------------------------------------------------


@pytest.mark.parametrize("shadows", ["none", "vertex"])
def test_static_lighting_matches_full_gouraud_on_a_camera_path(monkeypatch, shadows):
    floor = {
        "type": "rectangle",
        "material": "f",
        "transform": [{"scale": 3}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}, {"translate": [0, -1, 0]}],
    }
    materials = {"m": {"k_d": 0.6, "k_s": 0.4, "shininess": 30.0}, "f": {"k_d": 0.7}}
    base = scene_dict(materials, [{"type": "sphere", "material": "m", "radius": 0.7}, floor])
    settings = RenderSettings(shading="gouraud", tessellation=12, shadows=shadows)
    static = precompute_static_lighting(parse_scene(base), settings)
    for angle in (0.0, 0.7, 1.9):
        camera = {"origin": [4 * np.sin(angle), 1.5, 4 * np.cos(angle)]}
        scene = parse_scene({**base, "camera": {**base["camera"], **camera}})
        calls = counting(monkeypatch, illumination, "illuminate_chunk")
        frame = render(scene, settings, static=static)
        assert "shadows" not in frame.timings  # the vertex visibility was stored once
        monkeypatch.undo()
        full = render(scene, settings)
        np.testing.assert_allclose(frame.radiance, full.radiance, rtol=1e-5, atol=1e-6)
        assert calls  # the specular term is still evaluated per frame ...
    moved = parse_scene({**base, "lights": base["lights"][:1]})
    with pytest.raises(ValueError, match="only the camera may change"):
        render(moved, settings, static=static)


def test_static_lighting_with_diffuse_materials_skips_the_light_loop(monkeypatch):
    scene = parse_scene(scene_dict({"m": {"k_d": 0.6}}))
    settings = RenderSettings(shading="phong", tessellation=12)
    static = precompute_static_lighting(scene, settings)
    calls = counting(monkeypatch, illumination, "illuminate_chunk")
    render(scene, settings, static=static)
    assert calls == []  # ... but not when no material has a specular term


# -- the lecture's general falloff I / (a d^n + b) -------------------------------------------------------


def test_power_attenuation_with_a_negative_integer_exponent_terminates():
    # Scene files refuse n < 0, but Light is public: vector_math.power's binary exponentiation looped
    # forever on a negative integer (-1 >> 1 == -1). Run in a child process so that a hang fails.
    code = (
        "import json; import numpy as np; from localillum.illumination import attenuation; "
        "from localillum.scene import Light; "
        "light = Light(kind='point', intensity=np.ones(3), position=np.zeros(3), "
        "attenuation_power=(1.0, -2.0, 0.0)); "
        "print(json.dumps(attenuation(np.array([0.5, 2.0, 3.0]), light).tolist()))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=30,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])},
    )
    assert done.returncode == 0, done.stderr
    # 1 / (1 * d^-2 + 0) = d^2
    np.testing.assert_allclose(json.loads(done.stdout), [0.25, 4.0, 9.0], rtol=1e-15)


def test_power_attenuation_closed_forms_and_inverse_square_equivalence():
    d = np.array([0.5, 1.0, 2.0, 7.0])
    light = Light(
        kind="point", intensity=np.ones(3), position=np.zeros(3), attenuation_power=(0.5, 1.5, 0.25)
    )
    np.testing.assert_allclose(attenuation(d, light), 1.0 / (0.5 * d**1.5 + 0.25), rtol=1e-15)
    square = Light(
        kind="point", intensity=np.ones(3), position=np.zeros(3), attenuation_power=(1.0, 2.0, 0.0)
    )
    np.testing.assert_allclose(attenuation(d, square), 1.0 / d**2, rtol=1e-15)
    scene = parse_scene(
        scene_dict(
            lights=[
                {
                    "type": "point",
                    "position": [2.0, 2.0, 3.0],
                    "intensity": 4.0,
                    "attenuation_power": {"a": 2.0, "n": 1.0, "b": 0.5},
                }
            ]
        )
    )
    assert scene.lights[0].attenuation_power == (2.0, 1.0, 0.5)
    with pytest.raises(SceneError, match=r"lights\[0\]\.attenuation_power.*not both"):
        parse_scene(
            scene_dict(
                lights=[
                    {
                        "type": "point",
                        "position": [0, 0, 3],
                        "intensity": 1.0,
                        "attenuation": [0, 0, 1],
                        "attenuation_power": {"a": 1.0},
                    }
                ]
            )
        )


def test_power_fog_closed_form_and_scene_key():
    L = np.full((4, 3), 2.0)
    depth = np.array([0.0, 1.0, 3.0, np.inf])
    cue = DepthCue(0.0, 1.0, colour=np.array([0.5, 0.5, 0.5]), power=(0.2, 2.0, 1.0))
    s0 = np.minimum(1.0, 1.0 / (0.2 * depth**2 + 1.0))
    expected = np.repeat(s0[:, None] * 2.0 + (1 - s0)[:, None] * 0.5, 3, axis=1)
    np.testing.assert_allclose(depth_cue(L, depth, cue), expected, rtol=1e-14)
    scene = parse_scene(scene_dict(depth_cue={"mode": "power", "power": {"a": 0.2, "n": 2.0, "b": 1.0}}))
    assert scene.depth_cue.power == (0.2, 2.0, 1.0)


def test_new_fields_at_their_defaults_keep_the_scene_hash():
    # The reference cache is keyed by the scene hash: a scene that does not use the new keys must
    # hash as before (this value was printed by main before these fields existed).
    scene = parse_scene(scene_dict())
    explicit = parse_scene(scene_dict({"m": {"k_d": 0.6, "k_s": 0.4, "shininess": 30.0, "lighting": "full"}}))
    assert scene.content_hash() == explicit.content_hash()
    assert scene.content_hash() == OLD_HASH


OLD_HASH = "9f3b2b4bf8e7b492c99c9ba70dc02bda67ed0ee6e729b1ae87836a44345620f7"
