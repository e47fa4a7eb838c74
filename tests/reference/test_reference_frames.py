"""Warm Mitsuba frames (reference.frames): what the report's speed axis times for the physical side."""

from __future__ import annotations

import numpy as np
import pytest

from localillum import load_scene
from localillum.scenes import path as scene_path
from reference.frames import prepare, thread_count
from reference.render import render_reference


@pytest.fixture(scope="module")
def small_sphere():
    scene = load_scene(scene_path("lambert_sphere"))
    return scene.with_camera(width=24, height=24)


def test_a_frame_is_repeatable_per_seed(small_sphere):
    prepared = prepare(small_sphere, "direct")
    first = prepared.render(4, 7)
    assert first.shape == (24, 24, 3) and first.dtype == np.float64 and np.isfinite(first).all()
    assert np.array_equal(first, prepared.render(4, 7))
    assert not np.array_equal(first, prepared.render(4, 8))
    assert prepared.load_seconds > 0 and prepared.variant


def test_frames_converge_to_the_reference_of_the_same_scene(small_sphere):
    """The mean of many frames is an unbiased estimate of the cached reference's radiance: a
    per-pixel z-test against the reference's measured variance (plus the frames' own)."""
    reference = render_reference(small_sphere, "direct", spp=256, seed=1, cache_dir=None, progress=False)
    prepared = prepare(small_sphere, "direct")
    frames = np.stack([prepared.render(16, 100 + k) for k in range(16)])
    mean = frames.mean(axis=0)
    variance = frames.var(axis=0, ddof=1) / len(frames) + reference.variance_of_mean
    lit = variance > 0
    z = np.abs(mean - reference.radiance)[lit] / np.sqrt(variance[lit])
    assert lit.sum() > 100
    assert np.mean(z < 4.0) > 0.995
    # and a wrong scene is seen: a frame of the sphere at half the light is rejected
    assert np.mean((np.abs(0.5 * mean - reference.radiance)[lit] / np.sqrt(variance[lit])) < 4.0) < 0.5


def test_bad_arguments_are_refused(small_sphere):
    prepared = prepare(small_sphere, "direct")
    with pytest.raises(ValueError, match="spp"):
        prepared.render(0, 1)


def test_thread_count_of_the_llvm_variant():
    count = thread_count("llvm_ad_rgb")
    assert isinstance(count, int) and count >= 1
