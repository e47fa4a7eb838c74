"""comparison.course.optimisations: the highlight shift measure and a small study's invariants."""

import json

import numpy as np

from comparison.course.optimisations import OPTIMISATIONS, highlight_shift, measure_optimisations
from localillum import RenderSettings, scenes
from localillum.scenefile import load_scene


def test_highlight_shift_is_the_distance_between_the_peaks():
    a, b = np.zeros((20, 30, 3)), np.zeros((20, 30, 3))
    a[4, 5] = 1.0
    b[7, 9] = 1.0
    assert highlight_shift(a, b, np.ones((20, 30), bool)) == 5.0


def test_small_study_keeps_the_image_where_the_lecture_says_so():
    scene = load_scene(scenes.path("heavy")).with_camera(width=48, height=32)
    study = measure_optimisations(scene, RenderSettings(tessellation=8), frames=30, max_seconds=0.5)
    rows = {r.key: r for r in study.rows}
    assert [r.number for r in study.rows] == [o.number for o in OPTIMISATIONS]
    for key in ("light_constants", "one_sided", "zero_specular", "static_lighting", "prenormalised_normals"):
        assert rows[key].max_abs <= 1e-5, key  # float32 output of float64 sums that agree to 1e-12
    assert rows["non_local_viewer"].max_abs > 1e-3 and rows["non_local_viewer"].highlight_shift_px is not None
    assert rows["flat"].relmse > 0
    for r in study.rows:  # every speed-up carries its interval, from at least the first look's pairs
        assert r.speed.low <= r.speedup <= r.speed.high and r.speed.pairs >= 6, r.key
    json.dumps(study.to_json())
