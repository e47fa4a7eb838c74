"""Budgets that see the artefact (issue 21, item 2): comparison.sweep.topic_budget and the pick's rule."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from comparison.study.config import ReportConfig
from comparison.study.table import BUDGET_MEASURES, parse_study, study_of
from comparison.study.variants import resized_scene
from comparison.sweep.budget import pick_within_budget, within_budget
from comparison.sweep.points import SweepPoint, summarise
from comparison.sweep.timing import Timing
from comparison.sweep.topic_budget import (
    TOPIC_MEASURES,
    TopicMasks,
    highlight_peak_error,
    mach_band_strength,
    topic_errors,
)
from localillum import load_scene, render
from localillum.scene import SceneError
from localillum.scenes import path as scene_path


@dataclass(frozen=True)
class Point:
    renderer: str
    params: dict
    seconds: float
    relmse: float
    timing: object = None
    topic_error: float | None = None
    label: str = field(default="")


def test_measure_names_agree_with_the_study_parser():
    assert set(TOPIC_MEASURES) == set(BUDGET_MEASURES)


def test_within_budget_needs_both_relmse_and_topic():
    assert within_budget(Point("rasterizer", {}, 1.0, 0.01, topic_error=0.5), 0.02) is True  # no limit
    assert within_budget(Point("rasterizer", {}, 1.0, 0.01, topic_error=0.5), 0.02, 0.1) is False
    assert within_budget(Point("rasterizer", {}, 1.0, 0.01, topic_error=0.1), 0.02, 0.1) is True  # at it
    assert within_budget(Point("rasterizer", {}, 1.0, 0.03, topic_error=0.0), 0.02, 0.1) is False
    assert within_budget(Point("rasterizer", {}, 1.0, 0.01, topic_error=None), 0.02, 0.1) is False


def test_pick_skips_a_faster_point_that_misses_the_artefact():
    points = [
        Point("rasterizer", {"shading": "gouraud", "tessellation": 8}, 0.001, 0.015, topic_error=0.65),
        Point("rasterizer", {"shading": "phong", "tessellation": 8}, 0.004, 0.013, topic_error=0.05),
        Point("reference", {"integrator": "gi", "spp": 2}, 0.010, 0.001, topic_error=0.06),
    ]
    assert pick_within_budget(points, 0.02).index == 0  # relMSE alone takes the dim Gouraud
    assert pick_within_budget(points, 0.02, topic_limit=0.1).index == 1
    assert pick_within_budget(points, 0.02, topic_limit=0.01).index is None


def test_summarise_records_the_topic_budget_and_who_meets_it():
    t = Timing(0.0, (), 0)
    points = [
        SweepPoint("rasterizer", "a", {"shading": "gouraud"}, 0.001, 0.01, {}, t, topic_error=0.6),
        SweepPoint("rasterizer", "b", {"shading": "phong"}, 0.002, 0.01, {}, t, topic_error=0.02),
        SweepPoint("reference", "c", {"integrator": "gi", "spp": 2}, 0.003, 0.001, {}, t, topic_error=0.5),
    ]
    result = summarise(points, 0.02, topic=("highlight_peak", 0.1))
    assert result.pick == 1
    assert result.in_budget == (1,)
    data = result.to_dict()
    assert data["topic_budget"] == {"measure": "highlight_peak", "limit": 0.1}
    assert SweepPoint.from_dict(points[0].to_dict()).topic_error == 0.6


def _glossy_mask(shape=(9, 9)):
    mask = np.zeros(shape, dtype=bool)
    mask[1:-1, 1:-1] = True
    return TopicMasks((mask,), 4, np.ones(shape[1], dtype=bool))


def _lobe(peak: float, background: float = 0.1, shape=(9, 9)) -> np.ndarray:
    y, x = np.mgrid[: shape[0], : shape[1]]
    lum = background + peak * np.exp(-((y - 4.0) ** 2 + (x - 4.0) ** 2) / 4.0)
    return np.repeat(lum[..., None], 3, axis=2)  # grey: luminance = the value


def test_highlight_peak_error_of_a_dimmed_lobe_is_its_dimming():
    truth = _lobe(1.0)
    dim = 0.1 + 0.35 * (truth - 0.1)  # the lobe at 35 % above the same background
    masks = _glossy_mask()
    assert highlight_peak_error(truth, truth, masks) == 0.0
    # 3 x 3 averages of both, ratio of the peaks: (0.1 + 0.35 a) / (0.1 + a) with a the lobe's mean
    a = float(
        np.exp(-((np.arange(3) - 1.0) ** 2)[:, None] / 4.0 - ((np.arange(3) - 1.0) ** 2)[None] / 4.0).mean()
    )
    expected = 1.0 - (0.1 + 0.35 * a) / (0.1 + a)
    assert highlight_peak_error(truth, dim, masks) == pytest.approx(expected, rel=1e-12)


def test_highlight_peak_error_averages_a_one_pixel_spike_over_3x3():
    # A spike in one pixel (a noisy sample, or a sub-pixel peak at a pixel centre) counts 1/9.
    truth = np.full((9, 9, 3), 0.5)
    spiky = truth.copy()
    spiky[4, 4] = 0.5 + 0.9
    assert highlight_peak_error(truth, spiky, _glossy_mask()) == pytest.approx(0.9 / 9 / 0.5, rel=1e-12)


def test_highlight_peak_error_without_a_lit_glossy_shape_is_none():
    black = np.zeros((9, 9, 3))
    assert highlight_peak_error(black, black, _glossy_mask()) is None
    assert highlight_peak_error(black, black, TopicMasks((), 4, np.ones(9, dtype=bool))) is None


def test_mach_band_strength_sees_a_step_and_not_a_ramp():
    ramp = np.repeat(np.linspace(0.2, 0.8, 32)[None, :, None], 3, axis=2).repeat(5, axis=0)
    masks = TopicMasks((), 2, np.ones(32, dtype=bool))
    assert mach_band_strength(ramp, ramp, masks) == pytest.approx(0.0, abs=1e-12)
    step = ramp.copy()
    step[:, 16:] += 0.1
    assert mach_band_strength(ramp, step, masks) > 0.01


def test_study_reads_the_topic_budget_and_refuses_bad_tables():
    study = parse_study("s.toml", {"budget_measure": "highlight_peak", "budget_limit": 0.1})
    assert (study.budget_measure, study.budget_limit) == ("highlight_peak", 0.1)
    assert parse_study("s.toml", {}).budget_measure is None
    for table, key in (
        ({"budget_measure": "highlite", "budget_limit": 0.1}, "study.budget_measure"),
        ({"budget_measure": "highlight_peak"}, "study.budget_limit"),
        ({"budget_limit": 0.1}, "study.budget_limit"),
        ({"budget_measure": "highlight_peak", "budget_limit": 0.0}, "study.budget_limit"),
    ):
        with pytest.raises(SceneError, match=key.replace(".", r"\.")):
            parse_study("s.toml", table)


def test_phong_highlights_budget_rejects_gouraud_whose_highlight_is_missed():
    """On the scene itself (fine Phong as the stand-in truth, no Mitsuba): Gouraud at the coarse
    levels misses the highlight by more than half, Phong at the same level does not, and yet both
    are within the relMSE budget of the scene."""
    scene = resized_scene(load_scene(scene_path("phong_highlights")), 64)
    config = ReportConfig(size=64)
    study = study_of(scene)
    assert study.budget_measure == "highlight_peak" and study.budget_limit == 0.1
    truth = render(scene, config.fine).radiance
    images = [
        render(scene, config.chosen_for(scene).replace(shading=shading, tessellation=8)).radiance
        for shading in ("gouraud", "phong")
    ]
    gouraud, phong = topic_errors(scene, config, images, truth)
    assert gouraud > 0.4 > study.budget_limit
    assert phong < study.budget_limit
