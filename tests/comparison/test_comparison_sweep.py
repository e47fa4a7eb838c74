"""Tests for comparison.sweep.points and comparison.sweep.timing: Pareto front, budget pick, crossover, grid.

The expected fronts, picks and crossover levels are worked out by hand from the point sets, and the
Pareto front is also checked against the definition by brute force.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from comparison.study.config import ReportConfig, quick_config
from comparison.sweep.points import (
    SweepPoint,
    cheapest_within_budget,
    crossover,
    pareto_front,
    rasterizer_grid,
    summarise,
)
from comparison.sweep.timing import time_call
from localillum.scenefile import parse_scene

TIMES = [1.0, 2.0, 3.0, 4.0, 0.5, 2.0, 5.0, 4.0]
ERRORS = [10.0, 5.0, 7.0, 1.0, 20.0, 5.0, 1.0, 3.0]


def test_pareto_front_on_a_hand_made_set():
    # (0.5, 20) (1, 10) (2, 5) (4, 1) are non-dominated; (2, 5) at index 5 duplicates index 1;
    # (3, 7) is dominated by (2, 5); (5, 1) and (4, 3) by (4, 1).
    assert pareto_front(TIMES, ERRORS) == [4, 0, 1, 3]


def _dominates(p, q):
    return p[0] <= q[0] and p[1] <= q[1] and (p[0] < q[0] or p[1] < q[1])


@pytest.mark.parametrize("seed", range(5))
def test_pareto_front_matches_the_definition(seed):
    rng = np.random.default_rng(seed)
    times = np.round(rng.uniform(0, 10, 30), 1)  # rounding makes ties likely
    errors = np.round(rng.uniform(0, 10, 30), 1)
    points = list(zip(times, errors, strict=True))
    front = set(pareto_front(times, errors))
    for i, p in enumerate(points):
        dominated = any(_dominates(q, p) for q in points)
        duplicate_earlier = any(points[j] == p for j in range(i))
        assert (i in front) == (not dominated and not duplicate_earlier)


def test_cheapest_within_budget():
    assert cheapest_within_budget(TIMES, ERRORS, 5.0) == 1  # (2, 5): index 1 before its twin 5
    assert cheapest_within_budget(TIMES, ERRORS, 3.0) == 3  # (4, 1) and (4, 3) tie on time: lower error
    assert cheapest_within_budget(TIMES, ERRORS, 0.99) is None
    assert cheapest_within_budget(TIMES, ERRORS, 100.0) == 4
    assert cheapest_within_budget(TIMES, ERRORS, 0.5) is None


def test_cheapest_within_budget_prefers_lower_error_on_equal_time():
    assert cheapest_within_budget([1.0, 1.0], [0.2, 0.1], 0.5) == 1


def _points(rast, ref):
    pts = [SweepPoint("rasterizer", f"r{i}", {"shading": "phong"}, t, e) for i, (t, e) in enumerate(rast)]
    pts += [
        SweepPoint("reference", f"m{i}", {"integrator": "gi", "spp": 4**i}, t, e)
        for i, (t, e) in enumerate(ref)
    ]
    return pts


def test_crossover_where_the_rasterizer_floors():
    # Rasterizer: fast, but never better than 0.05. Reference: error = 0.1 / t.
    rast = [(0.01, 0.5), (0.02, 0.1), (0.05, 0.05)]
    ref = [(0.1, 1.0), (0.4, 0.25), (1.6, 0.0625), (6.4, 0.015625)]
    c = crossover(_points(rast, ref))
    # Levels (largest first): 1.0 0.5 0.25 0.1 0.0625 0.05 0.015625. The reference is at least as
    # fast first at 0.015625 (rasterizer cannot reach it at all).
    assert c.error == pytest.approx(0.015625)
    assert c.rasterizer_seconds_at is None
    assert c.reference_seconds_at == pytest.approx(6.4)
    assert c.rasterizer_floor == pytest.approx(0.05)
    # log-log interpolation between (1.6, 0.0625) and (6.4, 0.015625) at 0.05: error ~ 0.1/t -> 2 s
    assert c.reference_seconds_for_floor == pytest.approx(2.0, rel=1e-9)
    assert "only the reference" in c.statement


def test_crossover_where_the_reference_is_faster():
    rast = [(1.0, 0.5), (3.0, 0.05)]  # slow rasterizer (heavy scene)
    ref = [(0.1, 1.0), (0.4, 0.25), (1.6, 0.04)]
    c = crossover(_points(rast, ref))
    # At 0.5: t_ref = 0.4 <= t_rast = 1.0 -> reference faster already at 0.5; at 1.0 rasterizer
    # (1.0 s) is slower than the reference (0.1 s) too: the reference wins at every level.
    assert c.error == pytest.approx(1.0)
    assert "at least as fast" in c.statement


def test_crossover_between_two_finite_times():
    rast = [(0.01, 0.3), (0.5, 0.02)]
    ref = [(0.1, 0.4), (0.2, 0.1), (0.8, 0.01)]
    c = crossover(_points(rast, ref))
    # 0.4: rast 0.01 < 0.1; 0.3: rast 0.01 < 0.2; 0.1: rast 0.5 > ref 0.2 -> e* = 0.1
    assert c.error == pytest.approx(0.1)
    assert c.rasterizer_seconds_at == pytest.approx(0.5)
    assert c.reference_seconds_at == pytest.approx(0.2)


def test_crossover_never():
    rast = [(0.01, 0.001)]
    ref = [(0.1, 0.5), (1.0, 0.05)]
    c = crossover(_points(rast, ref))
    assert c.error is None
    assert c.reference_seconds_for_floor is None


def test_summarise_picks_and_serialises():
    rast = [(0.01, 0.3), (0.5, 0.02)]
    ref = [(0.1, 0.4), (0.2, 0.1), (0.8, 0.01)]
    result = summarise(_points(rast, ref), budget=0.05, noise_floor=1e-4)
    assert result.points[result.pick].label == "r1"  # 0.5 s beats the 0.8 s reference rung
    data = result.to_dict()
    assert data["pick_label"] == "r1"
    assert data["front"] == [0, 3, 1, 4]  # r0, m1, r1, m2 by time; m0 (0.1, 0.4) is dominated by r0
    assert SweepPoint.from_dict(data["points"][0]).label == "r0"


def test_rasterizer_grid_size_and_area_samples():
    config = ReportConfig()
    plain = parse_scene(
        {
            "camera": {"origin": [0, 0, 3], "target": [0, 0, 0], "fov": 40},
            "materials": {"m": {}},
            "shapes": [{"type": "sphere", "material": "m"}],
            "lights": [{"type": "point", "position": [0, 0, 3], "intensity": 1}],
        }
    )
    grid = rasterizer_grid(config, plain)
    levels = config.sweep_levels(plain)
    # the study defaults of comparison.study.table.Study are 4..128 (6 levels): 5 are kept, ends included
    assert len(levels) == config.max_sweep_levels == 5 and levels[0] == 4 and levels[-1] == 128
    assert set(levels) <= {4, 8, 16, 32, 64, 128}
    base = [(label, params) for label, params in grid if "samples_per_pixel" not in params]
    assert len(base) == len(config.sweep_shading) * len(levels) * len(config.sweep_local_viewer)
    assert len({label for label, _ in grid}) == len(grid)
    # samples_per_pixel rungs above 1: the Phong, local-viewer configuration at every level
    supersampled = [params for _, params in grid if "samples_per_pixel" in params]
    assert len(supersampled) == len(levels) * (len(config.sweep_samples_per_pixel) - 1)
    assert all(
        p["shading"] == "phong" and p["local_viewer"] and p["samples_per_pixel"] > 1 for p in supersampled
    )
    assert {p["tessellation"] for p in supersampled} == set(levels)
    area = parse_scene(
        {
            "camera": {"origin": [0, 0, 3], "target": [0, 0, 0], "fov": 40},
            "materials": {"m": {}},
            "shapes": [{"type": "sphere", "material": "m"}],
            "lights": [{"type": "area", "radiance": 1, "transform": [{"translate": [0, 0, 2]}]}],
        }
    )
    grid_area = rasterizer_grid(config, area)
    assert len([g for g in grid_area if "samples_per_pixel" not in g[1]]) == len(base) * len(
        config.sweep_area_samples
    )
    assert all("area_light_samples" in params for _, params in grid_area)
    quick = rasterizer_grid(quick_config(), plain)
    assert len(quick) < len(grid)


def test_time_call_protocol():
    calls = []
    result, timing = time_call(lambda: calls.append(1) or len(calls), repeats=3, warmup=2)
    assert len(calls) == 5 and result == 5
    assert len(timing.samples) == 3 and timing.warmup == 2
    assert timing.seconds == sorted(timing.samples)[1]
    with pytest.raises(ValueError):
        time_call(lambda: None, repeats=0)


def _named(name, study=None):
    raw = {
        "name": name,
        "camera": {"origin": [0, 0, 3], "target": [0, 0, 0], "fov": 40},
        "materials": {"m": {}},
        "shapes": [{"type": "sphere", "material": "m"}],
    }
    if study:
        raw["study"] = study
    return parse_scene(raw)


def test_budget_and_study():
    config = ReportConfig(scene_budgets=(("a", 0.5),))
    assert config.budget_for(_named("a", {"error_budget": 0.1})) == 0.5  # report override wins
    assert config.budget_for(_named("b", {"error_budget": 0.1})) == 0.1  # else the scene's study
    assert config.budget_for(_named("c")) == 0.02  # the parser's default
    assert config.digest() != ReportConfig().digest()
    scene = _named(
        "d",
        {
            "shading": "flat",
            "tessellation": 6,
            "normals": "face",
            "tessellation_levels": [3, 4, 6, 8, 12, 16, 32, 64, 128, 256],
        },
    )
    chosen = config.chosen_for(scene)
    assert (chosen.shading, chosen.tessellation, chosen.normals) == ("flat", 6, "face")
    levels = config.sweep_levels(scene)
    assert len(levels) == config.max_sweep_levels and levels[0] == 3 and levels[-1] == 256
    assert quick_config().sweep_levels(scene) == (3, 256)


def test_points_must_be_finite():
    with pytest.raises(ValueError, match="finite"):
        pareto_front([1.0, float("nan")], [1.0, 2.0])
    for perm in itertools.permutations(range(3)):
        t = np.array([1.0, 2.0, 3.0])[list(perm)]
        e = np.array([3.0, 2.0, 1.0])[list(perm)]
        assert sorted(pareto_front(t, e)) == [0, 1, 2]
