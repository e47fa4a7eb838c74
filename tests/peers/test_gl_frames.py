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
    for whole, static, light in zip(t["frame_runs"], t["frame_static_runs"], t["light_passes_runs"], strict=True):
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
    reference = next(iter(environment_maps(scene, settings, world).values())).faces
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
            target = Target(n, n, [(resources.texture_2d(n, n), -1), (resources.texture_2d(n, n), -1)], resources)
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
    # At the id change (column 7 sees face 1 in its 3x3) a large difference is left out.
    edge = base.copy()
    edge[5, 7] += 1.0
    assert agreement(_fake(edge, face), ours).passed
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
    assert not agreement(_fake(base, stripes), _fake(base, stripes)).passed
