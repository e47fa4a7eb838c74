"""Issue 12, item 7: lights_spot_linear said "must match to noise" while the residual was 20x the
noise. The residual is pixel filtering (Mitsuba's box filter vs the rasterizer's centre sample):
box-filtered raster pixels match the unshadowed reference to within 3x its noise."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from comparison.measures.metrics import relmse
from comparison.study.config import default_config
from comparison.study.variants import physical_scene, resized_scene
from localillum import scenes
from localillum.render import render
from localillum.scenefile import load_scene
from reference.render import render_reference


def test_spot_linear_matches_the_reference_to_noise_once_pixels_are_box_filtered() -> None:
    config = default_config()
    scene = resized_scene(load_scene(scenes.path("lights_spot_linear")), 64)
    physical, _ = physical_scene(scene)
    ref = render_reference(scene, "unshadowed", spp=256, seed=0, progress=False)
    truth = np.asarray(ref.radiance, np.float64)
    noise = float(np.mean(np.asarray(ref.variance_of_mean, np.float64) / (truth * truth + 1e-2)))
    centre = relmse(truth, render(physical, config.fine).radiance).value
    filtered = relmse(truth, render(physical, config.fine.replace(samples_per_pixel=16)).radiance).value
    assert centre > 10 * noise  # what the page showed: far above the noise
    assert filtered < 3 * noise  # pixel filtering was the residual
