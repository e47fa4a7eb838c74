"""The noise floors of the sweep (``summarise(..., noise_floor=...)``) and of the artefact
measures (``refinement_knee(..., noise_floor=...)``, ``ArtefactContext.noise``), on constructed
inputs whose answers are derived by hand in the comments."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from comparison.artefact_measures import ArtefactContext
from comparison.artefacts import refinement_knee
from comparison.sweep.points import SweepPoint, summarise
from localillum import RenderSettings
from reference.render import Reference
from reference.translate import Mapping

# Errors that fall by a factor 4 per doubling of the level: the gain per doubling is
# 1 - 1/4 = 0.75 >= min_gain = 0.1 at every step, so without a noise floor the knee is not reached.
LEVELS = [4, 8, 16, 32]
ERRORS = [0.4, 0.1, 0.025, 0.00625]


def test_knee_without_noise_floor_is_not_reached() -> None:
    knee = refinement_knee(LEVELS, ERRORS)
    assert (knee.level, knee.index, knee.reached, knee.reason) == (32.0, 3, False, "not reached")
    np.testing.assert_allclose(knee.gain_per_doubling, [0.75, 0.75, 0.75])


@pytest.mark.parametrize(
    ("floor", "level", "index"),
    [
        (0.025, 16.0, 2),  # e(16) = 0.025 <= floor (the floor is inclusive)
        (0.0249, 32.0, 3),  # e(16) > floor, e(32) = 0.00625 <= floor
        (0.5, 4.0, 0),  # already the coarsest level is below the floor
        (0.1, 8.0, 1),
    ],
)
def test_knee_stops_at_the_first_level_at_or_below_the_noise_floor(
    floor: float, level: float, index: int
) -> None:
    knee = refinement_knee(LEVELS, ERRORS, noise_floor=floor)
    assert (knee.level, knee.index, knee.reached, knee.reason) == (level, index, True, "noise floor")


def test_noise_floor_below_every_error_changes_nothing() -> None:
    knee = refinement_knee(LEVELS, ERRORS, noise_floor=0.006)
    assert (knee.level, knee.reached) == (32.0, False)


def test_gain_rule_still_applies_above_the_floor() -> None:
    # 4 -> 8 removes 75 %, 8 -> 16 only 1 - 0.095/0.1 = 5 % < 10 %: the knee is 8 by the gain rule,
    # before the errors ever reach the floor 0.01.
    knee = refinement_knee(LEVELS, [0.4, 0.1, 0.095, 0.09], noise_floor=0.01)
    assert (knee.level, knee.reason) == (8.0, "gain below threshold")


def sweep_points() -> list[SweepPoint]:
    # (seconds, relMSE): b dominates c; the Pareto front is a, b, d; the cheapest point within the
    # budget 0.25 is b (t = 2, e = 0.2).
    return [
        SweepPoint("rasterizer", "a", {}, 1.0, 0.5),
        SweepPoint("rasterizer", "b", {}, 2.0, 0.2),
        SweepPoint("rasterizer", "c", {}, 3.0, 0.3),
        SweepPoint("reference", "d", {"spp": 4}, 4.0, 0.05),
    ]


@pytest.mark.parametrize("floor", [0.0, 0.1, 0.3])
def test_sweep_records_the_noise_floor_without_changing_the_choice(floor: float) -> None:
    result = summarise(sweep_points(), 0.25, noise_floor=floor)
    assert result.noise_floor_relmse == floor
    assert result.to_dict()["noise_floor_relmse"] == floor
    assert result.front == (0, 1, 3)
    assert result.pick == 1
    assert result.crossover == summarise(sweep_points(), 0.25).crossover


@pytest.mark.parametrize("floor", [-0.1, math.nan, math.inf])
def test_sweep_refuses_a_noise_floor_that_is_not_a_relmse(floor: float) -> None:
    with pytest.raises(ValueError, match="noise_floor"):
        summarise(sweep_points(), 0.25, noise_floor=floor)


def reference_image(radiance: np.ndarray, variance: np.ndarray) -> Reference:
    return Reference(
        radiance=radiance,
        variance_of_mean=variance,
        coverage=np.ones(radiance.shape[:2], np.float32),
        spp=16,
        seed=0,
        batches=4,
        integrator="unshadowed",
        variant="scalar_rgb",
        mitsuba_version="test",
        scene_hash="",
        key="",
        seconds=0.0,
        mapping=Mapping(entries=()),
    )


def test_artefact_noise_is_the_mean_relative_variance() -> None:
    # noise = mean(Var / (L^2 + 0.01)). Pixel 0: L = 0, Var = 0.001 -> 0.001 / 0.01 = 0.1.
    # Pixel 1: L = 0.3, Var = 0.02 -> 0.02 / (0.09 + 0.01) = 0.2. Mean over both: 0.15;
    # excluding pixel 1: 0.1.
    radiance = np.array([[[0.0] * 3, [0.3] * 3]])
    variance = np.array([[[0.001] * 3, [0.02] * 3]])
    references = {"unshadowed": reference_image(radiance, variance)}
    context = ArtefactContext(
        scene=None,
        config=None,
        references=references,
        chosen=RenderSettings(),
        scene_dir=Path("."),
        original=None,
    )
    assert context.noise() == pytest.approx(0.15, rel=1e-12)
    excluded = ArtefactContext(
        scene=None,
        config=None,
        references=references,
        chosen=RenderSettings(),
        scene_dir=Path("."),
        original=None,
        exclude=np.array([[False, True]]),
    )
    assert excluded.noise() == pytest.approx(0.1, rel=1e-12)
