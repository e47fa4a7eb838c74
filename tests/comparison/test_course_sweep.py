"""Issue 12, item 1: the speed/accuracy sweep carries every setting of the scene's study."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from comparison.study.config import default_config, quick_config
from comparison.study.variants import resized_scene
from comparison.sweep.points import sweep_settings
from localillum import scenes
from localillum.render import render
from localillum.scenefile import load_scene


@pytest.mark.parametrize("name", scenes.names())
def test_sweep_keeps_every_study_setting(name: str) -> None:
    """Every field the grid does not vary equals the judged configuration's (normals included)."""
    config = default_config()
    scene = load_scene(scenes.path(name))
    chosen = config.chosen_for(scene)
    for label, params, settings in sweep_settings(config, scene):
        for f in dataclasses.fields(settings):
            expected = params.get(f.name, getattr(chosen, f.name))
            assert getattr(settings, f.name) == expected, (name, label, f.name)


def test_bad_normals_sweep_sees_the_averaged_normals() -> None:
    """On interpolation_bad_normals the sweep used analytic (face) normals: every configuration gave
    the same image. With the study's averaged normals, refinement changes the image."""
    config = quick_config(size=24)
    scene = resized_scene(load_scene(scenes.path("interpolation_bad_normals")), 24)
    grid = {label: settings for label, _, settings in sweep_settings(config, scene)}
    coarse = next(s for label, s in grid.items() if label.startswith("gouraud t4 "))
    fine = next(s for label, s in grid.items() if label.startswith("gouraud t128 "))
    assert coarse.normals == fine.normals == "average"
    a, b = render(scene, coarse).radiance, render(scene, fine).radiance
    assert float(np.abs(a - b).max()) > 1e-2
    faces = render(scene, coarse.replace(normals="face")).radiance
    assert float(np.abs(a - faces).max()) > 1e-2
