"""The GI reference's noise target (issue 12, item 6; ``comparison.sweep.noise_target.converged_gi``): the spp
is raised 4x at a time while the noise is above the target, and the distributed run's sweep inputs
score against the same raised reference as the in-process analysis."""

from __future__ import annotations

import itertools

import numpy as np

from comparison.analysis.scene import sweep_inputs
from comparison.report.scene import References
from comparison.study.config import quick_config
from comparison.study.variants import physical_scene, resized_scene
from comparison.sweep.noise_target import converged_gi
from localillum import scenes
from localillum.render import render
from localillum.scenefile import load_scene


def _setup(tmp_path, **changes):
    config = quick_config(24).replace(gi_spp=16, max_gi_spp=256, **changes)
    scene = resized_scene(load_scene(scenes.path("lambert_sphere")), config.size)
    return scene, config, References(tmp_path, progress=False)


def _chain_images(scene, config):
    physical, _ = physical_scene(scene)
    return [
        render(scene, config.chosen_for(scene)).radiance,
        render(scene, config.fine).radiance,
        render(physical, config.fine).radiance,
    ]


def test_a_met_target_keeps_the_first_spp(tmp_path):
    scene, config, references = _setup(tmp_path, noise_target_fraction=1e9)
    _, history, candidates = converged_gi(scene, config, references, _chain_images(scene, config), None)
    assert [spp for spp, _ in history] == [16]
    assert len(candidates) >= 5 and all(np.isfinite(candidates))  # 3 chain images + likely best


def test_a_missed_target_raises_the_spp_4x_at_a_time_and_the_noise_falls(tmp_path):
    scene, config, references = _setup(tmp_path, noise_target_fraction=1e-9)
    _, history, _ = converged_gi(scene, config, references, _chain_images(scene, config), None)
    assert [spp for spp, _ in history] == [16, 64, 256]  # stops at max_gi_spp
    levels = [level for _, level in history]
    # noise of a mean of n samples ~ 1/n: each 4x step lowers it by about 4
    assert all(2.0 < a / b < 8.0 for a, b in itertools.pairwise(levels))


def test_the_distributed_sweep_inputs_use_the_raised_reference(tmp_path):
    scene, config, references = _setup(tmp_path, noise_target_fraction=1e-9)
    gi, history, _ = converged_gi(scene, config, references, _chain_images(scene, config), None)
    truth, _ = sweep_inputs(scene, config, references)
    assert history[-1][0] == 256
    np.testing.assert_array_equal(truth, np.asarray(gi.radiance, np.float64))
