"""GL frames: timings per pass kind, per-size state, environment faces texel for texel, the gate."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from localillum import RenderSettings, load_scene, render, scenes
from localillum.database import build_world
from localillum.environment import environment_maps
from peers import opengl
from peers.opengl.families import scaled
from peers.opengl.validation import agreement

REASON = opengl.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"OpenGL peer unavailable: {REASON}")


def _scene(name, size=48):
    return scaled(load_scene(scenes.path(name)), size)


def test_frame_is_light_passes_plus_camera_passes():
    scene = _scene("lights_point")
    settings = RenderSettings(tessellation=8, shadows="map", shadow_map_resolution=256)
    image = opengl.render_opengl(scene, settings, repeats=3, warmup=1)
    t = image.timings
    for key in ("frame", "frame_static", "light_passes", "readback"):
        assert len(t[f"{key}_runs"]) == 3
        assert t[key] == pytest.approx(float(np.median(t[f"{key}_runs"])))
    for whole, static, light in zip(
        t["frame_runs"], t["frame_static_runs"], t["light_passes_runs"], strict=True
    ):
        assert whole == pytest.approx(static + light, rel=1e-9, abs=1e-12)
        assert light > 0 and static > 0
    assert t["draw"] == t["frame"]
    for key in ("context", "compile", "upload", "precompute", "aux"):
        assert t[key] >= 0


def test_no_once_only_passes_without_shadows_or_mirrors():
    scene = _scene("lights_point")
    image = opengl.render_opengl(scene, RenderSettings(tessellation=8), repeats=3, warmup=1)
    t = image.timings
    # Nothing to draw once: the light-pass clock measures only an empty glFinish.
    assert t["light_passes"] < 0.2 * t["frame"]


def test_another_resolution_by_replacing_the_camera():
    scene = _scene("lights_directional", 40)
    settings = RenderSettings(tessellation=8, shadows="map", shadow_map_resolution=128, samples_per_pixel=4)
    for size in (40, 72, 40):
        camera = dataclasses.replace(scene.camera, width=size, height=size * 3 // 4)
        resized = dataclasses.replace(scene, camera=camera)
        gl = opengl.render_opengl(resized, settings)
        assert gl.radiance.shape == (size * 3 // 4, size, 3)
        assert agreement(gl, render(resized, settings)).passed


def test_environment_faces_are_the_numpy_faces_texel_for_texel():
    """GL renders each cube face of the mirror's map (``environment_pass``) as
    ``environment.render_environment`` does: same face order (lightview.CUBE_FACES), orientation
    and rows (GL bottom-up rows flipped), compared texel for texel away from id changes."""
    from peers.opengl.context import GL, current_context
    from peers.opengl.environment_pass import environment_views
    from peers.opengl.gl_view import GLView
    from peers.opengl.resources import Resources, Target

    scene = _scene("reflection_mirror")
    settings = RenderSettings(tessellation=8, environment_resolution=24)
    world = build_world(scene, settings)
    reference = next(iter(environment_maps(scene, settings, world, render).values())).faces
    context = current_context()
    views, layers = environment_views(scene, settings, world)
    assert len(views) == 6 and list(layers.values()) == [0]
    resources = Resources()
    n = settings.environment_resolution
    compared = 0
    try:
        for target in (GL.GL_CLAMP_VERTEX_COLOR, GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_CLAMP_READ_COLOR):
            GL.glClampColor(target, GL.GL_FALSE)
        for k, setup in enumerate(views):
            target = Target(
                n, n, [(resources.texture_2d(n, n), -1), (resources.texture_2d(n, n), -1)], resources
            )
            view = GLView(context, setup, resources, "glsl", {})
            view.camera_pass(target, (0.0, 0.0), 0, view.programs(aov=True), attachments=2)
            target.bind(2)
            pixels = np.empty((n, n, 4), np.float32)
            GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
            GL.glReadPixels(0, 0, n, n, GL.GL_RGBA, GL.GL_FLOAT, pixels)
            aux = np.empty((n, n, 4), np.float32)
            GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT1)
            GL.glReadPixels(0, 0, n, n, GL.GL_RGBA, GL.GL_FLOAT, aux)
            faces = np.rint(aux[::-1, :, 0]).astype(int)
            padded = np.pad(faces, 1, mode="edge")
            inside = np.ones((n, n), bool)
            for dy in range(3):
                for dx in range(3):
                    inside &= padded[dy : dy + n, dx : dx + n] == faces
            difference = np.abs(pixels[::-1, :, :3] - reference[k]).max(axis=-1)
            assert difference[inside].max() < 1e-5, k
            compared += int(inside.sum())
    finally:
        resources.release()
    assert compared > 6 * n * n // 3


def _fake(radiance, face, band=None):
    return SimpleNamespace(radiance=np.asarray(radiance, np.float32), face=np.asarray(face), band=band)


def test_gate_rule():
    face = np.zeros((12, 12), int)
    face[:, 8:] = 1  # an id change between columns 7 and 8
    base = np.full((12, 12, 3), 0.5)
    ours = _fake(base, face)
    assert agreement(_fake(base, face), ours).passed
    # An interior pixel 2e-4 off fails, 5e-5 off passes.
    for delta, passes in ((2e-4, False), (5e-5, True)):
        bad = base.copy()
        bad[4, 3, 1] += delta
        result = agreement(_fake(bad, face), ours)
        assert result.passed is passes and result.worst_pixel == (4, 3)
    # Where the ids differ the pixel is left out; next to an id change it is compared at 1 spp,
    # left out with supersampling (its other samples may see the other face).
    moved = face.copy()
    moved[5, 7] = 1
    edge = base.copy()
    edge[5, 7] += 1.0
    assert agreement(_fake(edge, moved), ours).passed
    next_to = base.copy()
    next_to[5, 7] += 1.0
    assert not agreement(_fake(next_to, face), ours).passed
    assert agreement(_fake(next_to, face), ours, samples_per_pixel=4).passed
    # In the band (dilated by 1 px) it is left out; two pixels away it is not.
    band = np.zeros((12, 12), bool)
    band[2, 2] = True
    near, far = base.copy(), base.copy()
    near[3, 3] += 1.0
    far[2, 5] += 1.0
    assert agreement(_fake(near, face, band), ours).passed
    assert not agreement(_fake(far, face, band), ours).passed
    # Relative above 1: 10 +- 5e-4 passes (5e-5 relative), 10 +- 2e-3 fails.
    bright = np.full((12, 12, 3), 10.0)
    for delta, passes in ((5e-4, True), (2e-3, False)):
        off = bright.copy()
        off[6, 2, 0] += delta
        assert agreement(_fake(off, face), _fake(bright, face)).passed is passes
    # No interior pixel: nothing was checked, so the gate does not pass.
    stripes = np.arange(12)[None, :].repeat(12, 0)
    assert not agreement(_fake(base, stripes), _fake(base, stripes), samples_per_pixel=4).passed
    assert not agreement(_fake(base, stripes), _fake(base, stripes + 1)).passed


def test_supersampling_split_over_shifted_frames(monkeypatch):
    """With a frame budget below n^2 H W samples ``localillum.render`` draws m x m shifted frames
    (``render._FRAME_SAMPLES``); GL follows the same layout (``inputs.frame_layout``)."""
    import importlib

    from peers.opengl import inputs

    numpy_render = importlib.import_module("localillum.render")  # the module, not the function

    assert inputs.FRAME_SAMPLES == numpy_render._FRAME_SAMPLES
    scene = _scene("lights_spot", 40)
    settings = RenderSettings(tessellation=8, samples_per_pixel=16)
    for budget in (1, 40 * 30 * 4):  # m = 4 (k = 1), then m = 2 (k = 2)
        monkeypatch.setattr(numpy_render, "_FRAME_SAMPLES", budget)
        monkeypatch.setattr(inputs, "FRAME_SAMPLES", budget)
        layout = inputs.frame_layout(settings, 40, 30)
        assert layout.m * layout.k == 4 and layout.m > 1
        gl = opengl.render_opengl(scene, settings)
        result = agreement(gl, render(scene, settings))
        assert result.passed and result.interior > 400, result.to_dict()


def test_mirror_lookup_in_a_smooth_environment():
    """A mirror sphere inside a lit, smoothly shaded sphere: the environment has no id change
    that matters (one smooth shape), so every mirror pixel is compared, band or not."""
    from localillum.scenefile import parse_scene

    raw = {
        "camera": {
            "origin": [0.0, 0.3, 2.2],
            "target": [0.0, 0.0, 0.0],
            "fov": 40.0,
            "width": 48,
            "height": 48,
        },
        "materials": {
            "mirror": {"k_d": [0.0, 0.0, 0.0], "k_m": [0.9, 0.9, 0.9]},
            "room": {"k_d": [0.6, 0.5, 0.4], "k_a": [0.1, 0.1, 0.1], "two_sided": True},
        },
        "shapes": [
            {"type": "sphere", "material": "mirror", "radius": 0.5},
            {"type": "sphere", "material": "room", "radius": 4.0},
        ],
        "lights": [{"type": "point", "position": [1.5, 2.0, 1.0], "intensity": 4.0}],
    }
    scene = parse_scene(raw)
    for local in (True, False):
        settings = RenderSettings(tessellation=48, environment_resolution=32, local_viewer=local)
        ours, gl = render(scene, settings), opengl.render_opengl(scene, settings)
        mirror = (ours.shape_id == 0) & (ours.face == gl.face)
        assert mirror.sum() > 300
        difference = np.abs(ours.radiance.astype(float) - gl.radiance).max(axis=-1)[mirror]
        assert difference.max() < 2e-4, (local, difference.max())


@pytest.mark.parametrize(
    ("light", "cue"),
    [
        (
            {"attenuation_power": {"a": 0.7, "n": 1.5, "b": 0.2}},
            {"mode": "power", "power": {"a": 0.05, "n": 1.3, "b": 0.6}, "colour": [0.2, 0.3, 0.4]},
        ),
        (
            {"attenuation": [0.25, 0.5, 0.25], "clamp": True},
            {"front": 1.0, "back": 9.0, "s_front": 0.9, "s_back": 0.2, "colour": 0.1},
        ),
        ({"attenuation_power": {"a": 1.0, "n": 3.0, "b": 0.0}, "clamp": True}, None),
    ],
)
def test_attenuation_laws_and_fog_modes(light, cue):
    from localillum.scenefile import parse_scene

    raw = {
        "camera": {
            "origin": [0.0, 1.0, 6.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 45.0,
            "width": 48,
            "height": 36,
        },
        "materials": {
            "m": {"k_d": [0.6, 0.5, 0.4], "k_a": [0.2, 0.2, 0.2], "k_s": [0.3, 0.3, 0.3], "shininess": 12.0}
        },
        "shapes": [
            {"type": "sphere", "material": "m", "radius": 1.0},
            {
                "type": "rectangle",
                "material": "m",
                "transform": [
                    {"scale": [6.0, 6.0, 1.0]},
                    {"rotate": {"axis": [1, 0, 0], "angle": -90}},
                    {"translate": [0, -1, 0]},
                ],
            },
        ],
        "lights": [
            {"type": "ambient", "intensity": 0.1},
            {"type": "point", "position": [1.5, 2.5, 1.5], "intensity": 3.0, **light},
            {
                "type": "spot",
                "position": [-2.0, 3.0, 1.0],
                "target": [0, 0, 0],
                "intensity": 4.0,
                "cutoff": 30.0,
                "falloff": "linear",
                "beam_width": 20.0,
                **light,
            },
        ],
    }
    if cue is not None:
        raw["depth_cue"] = cue
    scene = parse_scene(raw)
    for shading in ("gouraud", "phong"):
        settings = RenderSettings(tessellation=16, shading=shading, shadows="map", shadow_map_resolution=128)
        result = agreement(opengl.render_opengl(scene, settings), render(scene, settings))
        assert result.passed and result.interior > 800, (shading, result.to_dict())


@pytest.mark.parametrize("family", ["phong non-local", "screen"])
def test_exponent_1000_highlights_agree(family):
    """``physical_highlights`` at the report's size: the n = 1000 sphere's radiance changes by
    3.5e-4 for a barycentric change of 1e-6, so GL's float32 interpolation alone would exceed the
    gate; the precise path (double barycentrics and lobe, ``shading_glsl``) keeps it within."""
    from peers.opengl.families import BASE, render_pair

    scene = scaled(load_scene(scenes.path("physical_highlights")), 128)
    ours, gl, _ = render_pair(scene, family, BASE.replace(tessellation=16))
    result = agreement(gl, ours)
    assert result.passed and result.interior > 4000, result.to_dict()
