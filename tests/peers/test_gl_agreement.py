"""The validation gate per configuration family on every built-in scene: GL agrees with NumPy.

Each family of ``peers.opengl.families`` (the sweep's configurations, CI-sized: tessellation 8,
2 x 2 area samples, 256^2 shadow maps, 64 px on the long side) is rendered by both engines from
the same precomputed inputs on every built-in scene where it applies, and the gate
(``peers.opengl.validation.agreement``) must pass. About 50 s on 2 shared cores.
"""

from __future__ import annotations

import pytest

from localillum import load_scene, scenes
from peers import opengl
from peers.opengl.families import BASE, FAMILIES, applies, render_pair, scaled
from peers.opengl.validation import agreement

REASON = opengl.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"OpenGL peer unavailable: {REASON}")

SIZE = 64


def _cases():
    cases = []
    for name in scenes.names():
        scene = load_scene(scenes.path(name))
        cases += [(name, family) for family in FAMILIES if applies(family, scene)]
    return cases


_SCENES: dict[str, object] = {}


def _scene(name):
    if name not in _SCENES:
        _SCENES[name] = scaled(load_scene(scenes.path(name)), SIZE)
    return _SCENES[name]


@pytest.mark.parametrize(("scene_name", "family"), _cases())
def test_gl_agrees_with_numpy(scene_name, family):
    ours, gl, _ = render_pair(_scene(scene_name), family)
    result = agreement(gl, ours)
    assert result.passed, f"{scene_name} / {family}: {result.to_dict()}"
    # Something was compared: at least 16 interior pixels (the Cornell box's Gouraud shadow-map
    # triangles touch shadow edges at their corners, so most of that image is band).
    assert result.interior >= 16, result.to_dict()


def test_every_family_is_checked_somewhere():
    covered = {family for _, family in _cases()}
    assert covered == set(FAMILIES)
    assert len(_cases()) > 300  # 22 scenes x the families that apply to each


def test_scanline_is_refused_everywhere_with_its_reason():
    for name in scenes.names():
        scene = _scene(name)
        settings = BASE.replace(interpolation="scanline")
        reason = opengl.unsupported_reason(scene, settings)
        assert reason is not None and "scan-line" in reason
        with pytest.raises(opengl.GLUnsupported, match="scan-line"):
            opengl.render_opengl(scene, settings)
