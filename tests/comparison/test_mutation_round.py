"""Issue 24, item 3: tests written for the survivors of the mutation round on comparison/gap.py,
comparison/budget.py and comparison/metrics.py (docs/mutation-testing.md lists them), each on a
constructed input whose answer is derived in the comment."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from comparison.gap.chain import ChainImage, decompose, fit_ambient
from comparison.measures.metrics import METRICS, mse, silhouette_band, ssim
from comparison.sweep.budget import complexity, pick_within_budget, timing_interval


@dataclass(frozen=True)
class _Timing:
    samples: tuple[float, ...] = field(default=())


@dataclass(frozen=True)
class _Point:
    renderer: str
    params: dict[str, Any]
    seconds: float
    relmse: float
    timing: Any = None


# ---- budget -----------------------------------------------------------------------------------


def test_complexity_orders_the_models_simplest_first():
    def p(renderer="rasterizer", **params):
        return _Point(renderer, params, 1.0, 0.0)

    ladder = [
        p(shading="flat", tessellation=8),
        p(shading="flat", tessellation=16),
        p(shading="gouraud", tessellation=8),
        p(shading="phong", tessellation=8),
        p(shading="phong", tessellation=8, local_viewer=True),
        p(shading="phong", tessellation=8, local_viewer=True, area_light_samples=4),
        p(shading="toon", tessellation=8),  # an unknown shading ranks after phong
        p("reference", integrator="unshadowed", spp=16),
        p("reference", integrator="direct", spp=16),
        p("reference", integrator="gi", spp=16),
        p("reference", integrator="gi", spp=64),
    ]
    keys = [complexity(point) for point in ladder]
    assert keys == sorted(keys) and len(set(keys)) == len(keys)
    # Unknown integrators rank after gi, a missing tessellation as 0 (below any level).
    assert complexity(p("reference", integrator="new", spp=1)) > complexity(
        p("reference", integrator="gi", spp=1)
    )
    assert complexity(p(shading="flat")) < complexity(p(shading="flat", tessellation=1))


def test_the_pick_reports_ties_and_single_repeats():
    timed = _Timing((0.9, 1.1))
    points = [
        _Point("rasterizer", {"shading": "phong", "tessellation": 8}, 1.0, 0.01, timed),
        _Point("rasterizer", {"shading": "flat", "tessellation": 8}, 1.05, 0.015, _Timing((1.0, 1.1))),
        _Point("rasterizer", {"shading": "gouraud"}, 3.0, 0.01, _Timing((3.0,))),  # timed once
        _Point("reference", {"integrator": "gi", "spp": 16}, 5.0, 0.001, None),  # not timed
    ]
    pick = pick_within_budget(points, 0.02)
    # phong is fastest by median, flat's range (1.0, 1.1) overlaps phong's (0.9, 1.1): tied, and
    # flat is the simpler model.
    assert (pick.fastest, pick.index, pick.tied) == (0, 1, (0, 1))
    assert "within its timing noise" in pick.reason
    assert pick.single_repeat == (2,)  # the untimed reference is not "single repeat"
    assert timing_interval(points[2]) == (3.0, 3.0) and timing_interval(points[0]) == (0.9, 1.1)
    # Touching ranges tie (the boundary counts); the fastest alone gets the plain sentence.
    touching = [points[0], _Point("rasterizer", {"shading": "flat"}, 1.2, 0.015, _Timing((1.1, 1.3)))]
    assert pick_within_budget(touching, 0.02).tied == (0, 1)
    alone = pick_within_budget(points[:1], 0.02)
    assert alone.tied == (0,) and alone.reason == "#0 is the fastest configuration within the budget."
    # A noisy point whose range starts below the fastest's and reaches into it ties as well: the
    # overlap is low <= the fastest's high and high >= the fastest's low.
    noisy = [points[0], _Point("rasterizer", {"shading": "flat"}, 1.02, 0.015, _Timing((0.5, 1.6)))]
    assert pick_within_budget(noisy, 0.02).tied == (0, 1)


# ---- gap ----------------------------------------------------------------------------------------


def test_fractions_noise_bias_and_tolerance_of_the_chain():
    shape = (4, 5, 3)
    truth = np.full(shape, 1.0)
    # I0 = truth + 0.2, I1 = truth + 0.1: two steps of equal error 0.1; e = 0.2 everywhere;
    # w = 1 / (1 + 0.01): c_k = mean(w 0.1 * 0.2) each, fractions 1/2 each.
    chain = [ChainImage("a", "", truth + 0.2), ChainImage("b", "", truth + 0.1)]
    variance = np.full(shape, 0.04)
    gap = decompose([*chain, ChainImage("c", "", truth, variance)], steps=(("s1", ""), ("s2", "")))
    assert [s.fraction for s in gap.steps] == pytest.approx([0.5, 0.5], rel=1e-12)
    assert gap.noise_bias_relmse == pytest.approx(0.04 / 1.01, rel=1e-12)
    # No error at all: fractions 0, not NaN.
    flat = decompose([ChainImage("a", "", truth), ChainImage("b", "", truth)], steps=(("s", ""),))
    assert flat.steps[0].fraction == 0.0 and flat.adds_up
    assert decompose.__kwdefaults__["tolerance"] == 1e-6


def test_fit_ambient_recovered_fractions():
    # truth = base + 0.5 basis: without ambient relMSE = mean(w (0.5 basis)^2); the best grey
    # ambient 0.5 recovers all of it (recovered = 1); an RGB fit too.
    rng = np.random.default_rng(2)
    basis = rng.uniform(0.2, 1.0, (6, 7, 3))
    base = rng.uniform(0.0, 1.0, (6, 7, 3))
    truth = base + 0.5 * basis
    fit = fit_ambient(truth, base, basis, scene_ambient=np.zeros(3))
    assert fit.best_ambient == pytest.approx(0.5, rel=1e-12)
    assert fit.recovered == pytest.approx(1.0, abs=1e-12) and fit.recovered_rgb == pytest.approx(
        1.0, abs=1e-12
    )
    w = 1.0 / (truth**2 + 1e-2)
    assert fit.relmse_without == pytest.approx(np.mean(w * (0.5 * basis) ** 2), rel=1e-12)
    # Half the ambient's effect in the truth: a = 0.25 recovers 1 - (0.25/0.5)^2... no: the best
    # grey fit of truth = base + 0.25 basis is 0.25, error 0: recovered 1 again; with an offset
    # the ambient cannot explain (a constant 0.1), recovered = 1 - best / without < 1.
    partial = fit_ambient(base + 0.25 * basis + 0.1, base, basis, scene_ambient=np.zeros(3))
    assert 0.0 < partial.recovered < 1.0
    assert partial.recovered == pytest.approx(1.0 - partial.relmse_best / partial.relmse_without, rel=1e-12)
    assert partial.recovered_rgb == pytest.approx(
        1.0 - partial.relmse_best_rgb / partial.relmse_without, rel=1e-12
    )
    # A zero basis (no ambient term at all): the fit is 0 and nothing is recovered.
    none = fit_ambient(truth, base, np.zeros_like(basis), scene_ambient=np.zeros(3))
    assert none.best_ambient == 0.0 and none.recovered == pytest.approx(0.0, abs=1e-12)
    # An exact match without ambient: without = 0, recovered 0 (not NaN).
    same = fit_ambient(base, base, basis, scene_ambient=np.zeros(3))
    assert same.recovered == 0.0 and same.recovered_rgb == 0.0


# ---- metrics ------------------------------------------------------------------------------------


def test_metrics_refuse_empty_images_and_name_the_first_bad_pixel():
    for shape in ((0, 4, 3), (4, 0, 3)):
        with pytest.raises(ValueError, match="expected \\(H, W, 3\\)"):
            mse(np.zeros(shape), np.zeros(shape))
    bad = np.zeros((3, 4, 3))
    bad[1, 2, 0] = np.nan
    bad[2, 3, 1] = np.inf
    with pytest.raises(ValueError, match=r"2 non-finite values \(NaN/Inf\), first at \(1, 2, 0\)"):
        mse(np.zeros((3, 4, 3)), bad)


def test_ssim_with_an_exclude_counts_only_where_the_window_fits():
    rng = np.random.default_rng(3)
    truth = rng.uniform(0.0, 1.0, (16, 16, 3))
    test = np.clip(truth + rng.normal(0.0, 0.05, truth.shape), 0.0, 1.0)
    full = ssim(truth, test)
    # Excluding nothing gives scikit-image's mean (over the interior where the 7-px window fits).
    none = ssim(truth, test, exclude=np.zeros((16, 16), bool))
    assert none.value == pytest.approx(full.value, rel=1e-12)
    assert full.info["data_range"] == 1.0 and full.info["win_size"] == 7
    assert METRICS["ssim"].higher_is_better and METRICS["ssim"].uses_display


def test_a_zero_width_band_is_empty():
    ids = np.array([[0, 0, 1], [0, 1, 1]])
    assert not silhouette_band(ids, 0).any()
    assert silhouette_band(ids, 1).any()
