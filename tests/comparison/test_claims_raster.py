"""The claims whose measures need only the rasterizer: each rule on the claim's own scene and on a
scene where its verdict flips (issue 21, scope 1), from real renders at a few dozen pixels."""

from __future__ import annotations

import time

import numpy as np
import pytest
from support.claims import builtin, context, edited, verdict

from comparison.artefact_measures.lecture import depth_step, z_fighting_fraction
from comparison.course.claims import CONTRARY, PREDICTED, WITHIN_NOISE, judge
from comparison.course.registry import CLAIMS_BY_KEY
from comparison.course.shading_measures import close_up, highlight_area
from comparison.course.speedup import SpeedUp, paired_speedup
from localillum.camera import camera_position
from localillum.culling import facing
from localillum.database import build_world
from localillum.settings import RenderSettings


def test_attenuation_blowup_flips_with_the_inverse_square_law(tmp_path):
    result, measured = verdict(
        "empirical_attenuation_bounded", context(builtin("attenuation_clamped", 48), tmp_path)
    )
    assert result == PREDICTED and measured.value < 5
    result, measured = verdict("empirical_attenuation_bounded", context(builtin("attenuation", 48), tmp_path))
    assert result == CONTRARY and measured.value > 100  # 1/d^2: about (1 / 0.05)^2 = 400


def _black_haze(table):
    table["depth_cue"]["colour"] = [0.0, 0.0, 0.0]
    table["background"] = [0.0, 0.0, 0.0]


def test_distant_objects_get_darker_only_with_a_dark_cue_colour(tmp_path):
    scene = builtin("depth_cueing", 64)
    result, measured = verdict("distant_darker", context(scene, tmp_path))
    assert result == CONTRARY and measured.value > 1  # the scene's light haze: far spheres lighter
    result, measured = verdict("distant_darker", context(edited(scene, "black haze", _black_haze), tmp_path))
    assert result == PREDICTED and measured.value < 0.9


def _boxes(table):
    # planar faces under a directional light: flat and Gouraud shading are the same, steps at the
    # creases only (the lecture's Mach bands are flat shading's on curved surfaces)
    for shape, x in zip(table["shapes"], (-1.3, 1.3), strict=True):
        shape.update(
            type="box",
            transform=[
                {"scale": [0.7, 0.7, 0.7]},
                {"rotate": {"axis": [1.0, 1.0, 0.0], "angle": 35.0}},
                {"translate": [x, 0.0, 0.0]},
            ],
        )
        for key in ("center", "radius", "p0", "p1"):
            shape.pop(key, None)
    table["lights"] = [{"type": "directional", "direction": [-0.4, -0.5, -1.0], "intensity": 1.0}]


def test_mach_bands_are_flat_shading_s_own_only_on_curved_surfaces(tmp_path):
    scene = builtin("shading_lowpoly", 64)
    result, measured = verdict("flat_mach_bands", context(scene, tmp_path))
    assert result == PREDICTED
    boxes = edited(scene, "boxes", _boxes)
    result, measured = verdict("flat_mach_bands", context(boxes, tmp_path))
    assert result == CONTRARY and abs(measured.value - 1.0) < 0.2


def _even_light(table):
    # a directional light along the quad's normal: every corner gets the same colour
    table["lights"] = [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": 1.0}]


@pytest.mark.parametrize("key", ["orientation_split", "orientation_scanline"])
def test_orientation_artefacts_need_corners_of_different_colour(tmp_path, key):
    scene = builtin("interpolation_rotated_quad", 48)
    assert verdict(key, context(scene, tmp_path))[0] == PREDICTED
    result, measured = verdict(key, context(edited(scene, "even light", _even_light), tmp_path))
    assert result == CONTRARY and measured.value < 1e-3


def test_perspective_dependence_vanishes_when_the_plane_faces_the_camera(tmp_path):
    scene = builtin("interpolation_steep_plane", 48)
    assert verdict("perspective_dependent", context(scene, tmp_path))[0] == PREDICTED
    # the camera straight above the plane (y up), looking down: w is the same at every vertex
    above = scene.with_camera(
        origin=np.array([0.0, 3.0, -2.0]), target=np.array([0.0, 0.0, -2.0]), up=np.array([0.0, 0.0, -1.0])
    )
    result, measured = verdict("perspective_dependent", context(above, tmp_path))
    assert result == CONTRARY and measured.value < 0.01


def test_the_non_local_viewer_shows_on_a_close_shiny_sphere(tmp_path):
    scene = builtin("lights_directional", 48)
    result, measured = verdict("nonlocal_viewer_undetectable", context(scene, tmp_path))
    assert result == PREDICTED
    near = close_up(scene, "sphere", 48).with_camera(fov=90.0)
    near = near.with_camera(
        origin=np.asarray(near.camera.target) + 0.5 * (np.asarray(near.camera.origin) - near.camera.target)
    )
    result, close = verdict("nonlocal_viewer_undetectable", context(near, tmp_path))
    assert result == CONTRARY and close.value > measured.value


def _one_shininess(table):
    for material in table["materials"].values():
        material["shininess"] = 10.0


def test_shininess_narrows_the_highlight_unless_all_spheres_share_it(tmp_path):
    scene = builtin("phong_highlights", 96)
    assert verdict("shininess_narrows", context(scene, tmp_path))[0] == PREDICTED
    result, measured = verdict(
        "shininess_narrows", context(edited(scene, "n = 10", _one_shininess), tmp_path)
    )
    assert result != PREDICTED and abs(measured.value - 1.0) < 0.2


def test_blinn_needs_four_times_the_exponent(tmp_path):
    scene = builtin("phong_highlights", 96)
    result, measured = verdict("blinn_four_n", context(scene, tmp_path))
    assert result == PREDICTED
    # the flip: Blinn-Phong at the same n has a highlight about four times the area
    rule = CLAIMS_BY_KEY["blinn_four_n"].rule
    fine = RenderSettings(shading="phong", tessellation=64)
    view = close_up(scene, "sphere_n10")
    a_blinn = measured.extra["blinn_n"]
    assert a_blinn == highlight_area(edited(view, "blinn", _blinn), fine, "sphere_n10")
    ratio = a_blinn / measured.extra["phong"]
    assert judge(rule, abs(ratio - 1.0), ratio * 2 / measured.extra["phong"]) == CONTRARY and ratio > 2.5


def _blinn(table):
    for material in table["materials"].values():
        material["specular"] = "blinn"


def test_zbuffer_rule_flips_below_one_depth_step():
    scene = builtin("heavy", 64)
    settings = RenderSettings(tessellation=8)
    rule = CLAIMS_BY_KEY["zbuffer_resolution"].rule
    depth = 6.0
    step = depth_step(depth, scene.camera.near, scene.camera.far)
    assert judge(rule, z_fighting_fraction(scene, settings, depth, 4 * step), 0.0) == PREDICTED
    assert judge(rule, z_fighting_fraction(scene, settings, depth, 0.25 * step), 0.0) == CONTRARY


def _plane_only(table):
    table["shapes"] = [s for s in table["shapes"] if s["type"] == "rectangle"]


def test_half_the_faces_of_closed_objects_face_away():
    rule = CLAIMS_BY_KEY["backface_half"].rule
    for scene, expected in (
        (builtin("heavy", 64), PREDICTED),
        (edited(builtin("heavy", 64), "floor", _plane_only), CONTRARY),
    ):
        world = build_world(scene, RenderSettings(tessellation=16))
        front = facing(world.p_world, world.faces, camera_position(scene.camera))
        assert judge(rule, float(np.mean(~front)), 0.0) == expected


def test_speed_rule_is_measurable_only_for_a_real_difference():
    rule = CLAIMS_BY_KEY["flat_faster"].rule
    slow = paired_speedup(lambda _i: time.sleep(0.004), lambda _i: time.sleep(0.001), max_seconds=1.0)
    assert judge(rule, slow.speedup, slow.noise) == PREDICTED and slow.low > 1
    same = paired_speedup(lambda _i: time.sleep(0.002), lambda _i: time.sleep(0.002), max_seconds=0.5)
    assert judge(rule, same.speedup, same.noise) == WITHIN_NOISE and same.stopped == "cap"


@pytest.mark.parametrize(
    ("speedup", "low", "high", "expected"),
    [
        (1.69, 1.62, 1.76, "faster"),
        (1.06, 1.02, 1.10, "faster"),
        (1.03, 1.01, 1.05, "no difference of 5 % or more"),  # excludes 1, within 5 %
        (0.992, 0.985, 0.9996, "no difference of 5 % or more"),  # opt6 on the first cold run
        (0.995, 0.988, 1.002, "no measurable difference"),  # opt6 on the second
        (0.90, 0.85, 0.94, "slower"),
        (0.96, 0.94, 0.98, "no difference of 5 % or more"),
    ],
)
def test_a_speed_up_within_5_percent_is_no_difference(speedup, low, high, expected):
    speed = SpeedUp(speedup, 0.01, low, high, 3.0, 12, "interval excludes 1", 1.0, 1.0)
    assert speed.direction == expected
    assert speed.statement().startswith(expected)
