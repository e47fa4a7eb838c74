"""A lab state and the scene it edits: every change validated, applied through the scene format,
and the rule "a physical change restarts Mitsuba, a raster-only one does not" (no Mitsuba here)."""

from __future__ import annotations

import numpy as np
import pytest

from lab.controls import LabInputError
from lab.presets import PRESETS, preset
from lab.state import (
    SceneLibrary,
    apply_changes,
    control_values,
    initial_state,
    lab_scene,
    reference_identity,
    render_settings,
)
from localillum.scene import SceneError


@pytest.fixture(scope="module")
def library() -> SceneLibrary:
    return SceneLibrary()


def _scene_after(library: SceneLibrary, name: str, changes: dict):
    state = apply_changes(library, initial_state(library, name, 64), changes)
    return state, lab_scene(library, state)


def test_material_sliders_edit_the_selected_material_only_keeping_its_colour(library) -> None:
    state, scene = _scene_after(library, "phong_highlights", {"k_d": 0.25, "k_s": 0.8, "n": 50.0})
    assert state.material == "n1"  # the first glossy material is selected
    n1, n10 = scene.materials["n1"], scene.materials["n10"]
    np.testing.assert_allclose(n1.k_d, [0.25, 0.05, 0.05])  # (0.5, 0.1, 0.1) scaled to max 0.25
    np.testing.assert_allclose(n1.k_s, [0.8] * 3)
    assert n1.shininess == 50.0
    np.testing.assert_allclose(n10.k_s, [0.4] * 3)  # the others as in the file
    assert n10.shininess == 10.0
    values = control_values(scene, state)
    assert values["k_d"] == pytest.approx(0.25) and values["n"] == 50.0 and values["material"] == "n1"
    # The edits are kept per material: switching to n10 and back shows n1's edit again.
    other = apply_changes(library, state, {"material": "n10"})
    assert control_values(lab_scene(library, other), other)["k_s"] == pytest.approx(0.4)
    back = apply_changes(library, other, {"material": "n1"})
    assert control_values(lab_scene(library, back), back)["k_s"] == pytest.approx(0.8)


def test_light_controls_kind_position_attenuation_and_spot(library) -> None:
    state, scene = _scene_after(
        library,
        "lights_point",
        {"position_y": 5.0, "attenuation": "clamped", "c1": 0.5, "c2": 0.25, "intensity": 2.0},
    )
    light = scene.lights[state.light]
    assert light.kind == "point" and light.position[1] == 5.0 and light.clamp
    assert light.attenuation == (0.5, 0.25, 1.0)
    assert float(np.max(light.intensity)) == pytest.approx(2.0)
    spot_state = apply_changes(
        library, state, {"light_kind": "spot", "spot_exponent": 20.0, "spot_cutoff": 30.0}
    )
    spot = lab_scene(library, spot_state).lights[state.light]
    assert spot.kind == "spot" and spot.exponent == 20.0 and spot.cutoff == 30.0
    # Pointing at the camera's target from where the point light was.
    target = np.asarray(scene.camera.target)
    expected = (target - light.position) / np.linalg.norm(target - light.position)
    np.testing.assert_allclose(spot.direction, expected, atol=1e-12)
    directional = lab_scene(library, apply_changes(library, state, {"light_kind": "directional"}))
    assert directional.lights[state.light].kind == "directional"
    physical = lab_scene(library, apply_changes(library, state, {"attenuation": "physical"})).lights[
        state.light
    ]
    assert physical.attenuation == (0.0, 0.0, 1.0) and not physical.clamp


def test_a_bad_message_changes_nothing(library) -> None:
    state = initial_state(library, "phong_highlights", 64)
    for changes in (
        {"k_s": 0.5, "n": -1.0},  # the second value is refused: the first is not applied either
        {"k_s": 0.5, "bogus": 1},
        {"scene": "no_such_scene"},
        {"material": "gold"},
        {"light": 3},
        {"spp": 64, "pass_spp": 64},  # one pass: no variance
        [],
        {},
    ):
        with pytest.raises(LabInputError):
            apply_changes(library, state, changes)
    assert state == initial_state(library, "phong_highlights", 64)
    ambient = initial_state(library, "ambient_only", 64)
    assert ambient.light == 0 and lab_scene(library, ambient).lights[0].kind == "ambient"
    with pytest.raises(LabInputError, match="only intensity applies"):
        apply_changes(library, ambient, {"position_x": 1.0})
    with pytest.raises(LabInputError, match="non-zero vector"):
        apply_changes(
            library,
            initial_state(library, "lights_directional", 64),
            {"direction_x": 0.0, "direction_y": 0.0, "direction_z": 0.0},
        )


def test_an_edit_the_scene_format_refuses_is_reported_with_its_key(library) -> None:
    # physical_highlights has energy-conserving materials: k_d + k_s <= 1 is the format's rule.
    with pytest.raises(SceneError, match="k_d \\+ k_s"):
        apply_changes(library, initial_state(library, "physical_highlights", 64), {"k_d": 0.9, "k_s": 0.9})


def test_only_physical_changes_change_the_reference_identity(library) -> None:
    state = initial_state(library, "phong_highlights", 64)
    base = reference_identity(lab_scene(library, state), state)
    for raster_only in (
        {"shading": "flat"},
        {"tessellation": 48},
        {"local_viewer": False},
        {"interpolation": "screen"},
        {"shadows": "map"},
        {"samples_per_pixel": 4},
        {"error_map": "ciede2000"},
        {"spp": 1024},  # the length of the same progressive render
    ):
        new = apply_changes(library, state, raster_only)
        assert reference_identity(lab_scene(library, new), new) == base, raster_only
        assert render_settings(new) != render_settings(state) or raster_only.keys() <= {"error_map", "spp"}
    for physical in (
        {"k_s": 0.5},
        {"n": 20.0},
        {"specular": "blinn"},
        {"intensity": 3.0},
        {"rung": "direct"},
        {"seed": 1},
        {"pass_spp": 8},
        {"size": 80},
    ):
        new = apply_changes(library, state, physical)
        assert reference_identity(lab_scene(library, new), new) != base, physical
    # The Cornell box's walls are inline meshes refined with the tessellation: there it is physical.
    box = initial_state(library, "cornell_box", 32)
    finer = apply_changes(library, box, {"tessellation": 32})
    assert reference_identity(lab_scene(library, finer), finer) != reference_identity(
        lab_scene(library, box), box
    )


@pytest.mark.parametrize("chosen", PRESETS, ids=lambda p: p.name)
def test_every_preset_applies(library, chosen) -> None:
    state = apply_changes(library, initial_state(library, "lambert_sphere", 64), dict(chosen.changes))
    assert state.scene == chosen.changes["scene"]
    values = control_values(lab_scene(library, state), state)
    for name, value in chosen.changes.items():
        assert values[name] == value, (chosen.name, name)
    assert chosen.question.endswith("?") and chosen.answer
    assert preset(chosen.name) is chosen
    with pytest.raises(LabInputError):
        preset("no_such_preset")
