"""Issue 12, items 2, 4 and 5: the judged configuration measures the page's topic, non-monotone
refinement is explained, the budget pick is honest about noise and comparability, and the
crossover column says what it is."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from comparison.artefact_measures import first_surface_point
from comparison.artefacts import refinement_knee
from comparison.figures.charts import gap_chart
from comparison.measures.convergence import noise_level, reference_noise, smallest_error
from comparison.measures.metrics import relmse
from comparison.results.index import IndexRow
from comparison.site.cause_notes import alone_shares, cause_notes, share_cell
from comparison.site.index_page import crossover_cell
from comparison.site.stability_page import stability_rows, stability_summary
from comparison.site.sweep_notes import budget_notes, refinement_notes, timing_notes
from comparison.study.config import default_config
from comparison.study.variants import resized_scene
from comparison.sweep.budget import pick_within_budget
from comparison.sweep.points import SweepPoint, crossover, summarise
from comparison.sweep.timing import Timing
from localillum import scenes
from localillum.render import render
from localillum.scenefile import load_scene


@pytest.mark.parametrize("name", ["attenuation", "attenuation_clamped", "attenuation_empirical"])
def test_attenuation_pages_judge_the_attenuation_law(name: str) -> None:
    """Gouraud t16 put a vertex under the light: the judged image differed from fine Phong by relMSE
    4.7, an interpolation error shown as the page's headline. The judged image must be within 1 %
    of the fine per-pixel image, so that its error against the reference is the attenuation's."""
    config = default_config()
    scene = resized_scene(load_scene(scenes.path(name)), 64)
    judged = render(scene, config.chosen_for(scene)).radiance
    fine = render(scene, config.fine).radiance
    assert relmse(fine, judged).value < 0.01


def _timed(label: str, renderer: str, params: dict, samples: tuple[float, ...], error: float) -> SweepPoint:
    ordered = sorted(samples)
    return SweepPoint(
        renderer,
        label,
        params,
        ordered[len(ordered) // 2],
        error,
        {},
        Timing(ordered[len(ordered) // 2], samples, 1),
    )


def test_pick_prefers_the_simpler_model_within_timing_noise() -> None:
    local = _timed(
        "phong t8 local",
        "rasterizer",
        {"shading": "phong", "tessellation": 8, "local_viewer": True},
        (0.0100, 0.0102, 0.0107),
        0.01,
    )
    nonlocal_ = _timed(
        "phong t8 non-local",
        "rasterizer",
        {"shading": "phong", "tessellation": 8, "local_viewer": False},
        (0.0101, 0.0103, 0.0109),
        0.01,
    )
    slow = _timed(
        "phong t64 local",
        "rasterizer",
        {"shading": "phong", "tessellation": 64, "local_viewer": True},
        (0.05, 0.051, 0.052),
        0.001,
    )
    pick = pick_within_budget([local, nonlocal_, slow], 0.02, ["a", "b", "c"])
    assert pick.fastest == 0 and pick.index == 1 and set(pick.tied) == {0, 1}
    assert "within its timing noise" in pick.reason
    # apart by more than the noise: the fastest stays the pick
    far = _timed(
        "phong t8 non-local",
        "rasterizer",
        {"shading": "phong", "tessellation": 8, "local_viewer": False},
        (0.0200, 0.0201, 0.0202),
        0.01,
    )
    assert pick_within_budget([local, far], 0.02).index == 0


def _result(
    points: list[SweepPoint], budget: float, mapping: list[list[str]] | None = None, shading: str = "gouraud"
) -> dict:
    sweep = summarise(points, budget).to_dict()
    return {
        "sweep": sweep,
        "settings": {"chosen": {"shading": shading}},
        "images": {"gi": {"label": "GI", "png": "img_gi.png", "mapping": mapping or []}},
    }


def test_page_says_when_the_rasterizer_cannot_meet_the_budget() -> None:
    points = [
        _timed(
            "gouraud t4 local", "rasterizer", {"shading": "gouraud", "tessellation": 4}, (0.01, 0.011), 0.5
        ),
        _timed("gi 64 spp", "reference", {"integrator": "gi", "spp": 64}, (0.3, 0.31), 0.001),
    ]
    text = budget_notes(_result(points, 0.02))
    assert "No rasterizer configuration meets the budget" in text and "gouraud t4 local" in text


def test_page_says_when_mitsuba_renders_another_model() -> None:
    points = [_timed("gi 64 spp", "reference", {"integrator": "gi", "spp": 64}, (0.3, 0.31), 0.001)]
    mapping = [["point light attenuation", "not represented", "clamped: Mitsuba renders 1/d^2"]]
    assert "Not comparable" in budget_notes(_result(points, 0.02, mapping))
    assert "Not comparable" not in budget_notes(_result(points, 0.02, []))


def test_timing_notes_flag_single_repeats_and_non_monotone_spp() -> None:
    points = [
        _timed("gi 32 spp", "reference", {"integrator": "gi", "spp": 32}, (0.246,), 0.01),
        _timed("gi 64 spp", "reference", {"integrator": "gi", "spp": 64}, (0.172, 0.18), 0.005),
    ]
    text = timing_notes(_result(points, 0.02))
    assert "timed once" in text and "not monotone in spp" in text


def test_non_monotone_refinement_is_explained() -> None:
    errors = {4: 0.18, 8: 287.0, 16: 4.72, 32: 0.5}
    points = [
        _timed(
            f"gouraud t{t} local",
            "rasterizer",
            {"shading": "gouraud", "tessellation": t, "local_viewer": True},
            (0.01, 0.011),
            e,
        )
        for t, e in errors.items()
    ]
    text = refinement_notes(_result(points, 0.02))
    assert "Refining does not always help" in text and "t4 0.18" in text
    monotone = [
        _timed(
            f"gouraud t{t} local",
            "rasterizer",
            {"shading": "gouraud", "tessellation": t},
            (0.01, 0.011),
            1.0 / t,
        )
        for t in (4, 8, 16)
    ]
    assert refinement_notes(_result(monotone, 0.02)) == ""


def test_crossover_below_the_rasterizer_floor_is_not_a_crossover() -> None:
    """Mitsuba's cheapest rung (0.00027) was shown as the crossover when the rasterizer was faster
    at every level it reaches."""
    rast = [SweepPoint("rasterizer", "r", {}, 0.01, 0.004)]
    ref = [
        SweepPoint("reference", "m0", {"integrator": "gi", "spp": 2}, 0.2, 0.00027),
        SweepPoint("reference", "m1", {"integrator": "gi", "spp": 4}, 0.4, 0.0001),
    ]
    c = crossover(rast + ref)
    assert c.kind == "floor" and c.error == pytest.approx(0.00027)
    cell = crossover_cell(
        IndexRow(
            {
                "crossover_kind": c.kind,
                "crossover_relmse": None,
                "rasterizer_floor_relmse": c.rasterizer_floor,
            }
        )
    )
    assert cell.startswith("none") and "0.004" in cell
    never = crossover([SweepPoint("rasterizer", "r", {}, 0.01, 0.00001), ref[0]])
    assert never.kind == "never"
    assert "faster at every measured level" in crossover_cell(IndexRow({"crossover_kind": "never"}))
    speed = crossover([SweepPoint("rasterizer", "r", {}, 0.5, 0.02), *ref])
    assert speed.kind in ("speed", "always")


def _step(label: str, fraction: float, standalone: float, noise: float) -> dict:
    return {"label": label, "fraction": fraction, "standalone_relmse": standalone, "noise_relmse": noise}


def test_shares_outside_0_100_are_explained_with_an_order_independent_view() -> None:
    """ambient_only: shadows 131 %, indirect -33 % were shown without a word."""
    gap = {
        "steps": [
            _step("interpolation", 0.02, 0.001, 0.0),
            _step("shadows", 1.31, 0.08, 1e-4),
            _step("indirect", -0.33, 0.02, 1e-4),
        ]
    }
    text = cause_notes(gap)
    assert "Shares outside 0&ndash;100 %" in text and "131.0%" in text and "Each cause alone" in text
    shares = alone_shares([0.001, 0.08, 0.02])
    assert sum(shares) == pytest.approx(1.0) and all(0 <= s <= 1 for s in shares)
    assert "Shares outside" not in cause_notes(
        {"steps": [_step("a", 0.4, 1.0, 0.0), _step("b", 0.6, 1.0, 0.0)]}
    )
    # a step within 2x its Monte Carlo noise is shown as noise, not as a cause
    assert "noise" in share_cell(_step("shadows", 0.3, 0.0015, 0.0014))
    assert "noise" not in share_cell(_step("shadows", 0.3, 0.015, 0.0014))


def test_chain_share_is_the_shapley_value_of_its_differences() -> None:
    """What the page claims of c_k: brute-force Shapley over every order of the e_k equals c_k."""
    rng = np.random.default_rng(3)
    e = rng.normal(size=(3, 50))
    w = rng.uniform(0.5, 2.0, 50)
    total = e.sum(axis=0)

    def value(subset: tuple[int, ...]) -> float:
        return float(np.mean(w * e[list(subset)].sum(axis=0) ** 2)) if subset else 0.0

    for k in range(3):
        phi = 0.0
        for order in itertools.permutations(range(3)):
            before = tuple(order[: order.index(k)])
            phi += value((*before, k)) - value(before)
        phi /= math.factorial(3)
        assert phi == pytest.approx(float(np.mean(w * e[k] * total)), rel=1e-12)


def test_reference_noise_target() -> None:
    """The GI reference's noise level against the smallest error the page reports."""
    image = np.full((4, 4, 3), 0.9)
    variance = np.full((4, 4, 3), 1e-4)
    level = noise_level(image, variance)
    assert level == pytest.approx(1e-4 / 0.82)
    assert smallest_error([0.5, None, 0.0, math.inf, 0.0017]) == 0.0017
    # interpolation_steep_plane: the raster's best 0.0017 at a reference noise of 0.0014
    flagged = reference_noise(256, 0.0014, 0.0017, 0.1, [(256, 0.0014)])
    assert not flagged.converged and "misses" in flagged.statement()
    assert reference_noise(4096, 0.0001, 0.0017, 0.1, [(256, 0.0014), (4096, 0.0001)]).converged


def test_gap_chart_keeps_the_tallest_bar_and_its_label() -> None:
    """ambient_only: the running sum overshoots the total (shadows 131 %), the tallest bar's label
    was clipped. The axis must leave room above the highest running sum."""
    steps = [
        {"label": n, "relmse_share": v, "mean_signed": v / 10}
        for n, v in (
            ("interpolation", 0.0),
            ("brdf", 0.01),
            ("mapping", 0.0),
            ("shadows", 0.131),
            ("indirect", -0.041),
        )
    ]
    figure = gap_chart({"steps": steps, "total_relmse": 0.1, "total_mean_signed": 0.01}, None, "t")
    low, high = figure.axes[0].get_ylim()
    peak = 0.141
    assert high >= peak + 0.15 * (peak - 0.0) and low <= 0.0


def test_refinement_knee_looks_past_a_plateau() -> None:
    """shading_lowpoly: flat "stopped paying" at t4 (t4 -> t8 gains nothing) though t64-t128 are
    10-36x better. The knee must be a level after which no finer level pays."""
    levels = [4, 8, 16, 32, 64, 128]
    errors = [0.36, 0.36, 0.2, 0.1, 0.036, 0.01]
    knee = refinement_knee(levels, errors)
    assert knee.reached is False and knee.level == 128.0
    plateau = refinement_knee(levels, [0.4, 0.1, 0.099, 0.098, 0.0975, 0.097])
    assert (plateau.level, plateau.reason) == (8.0, "gain below threshold")


def test_light_distance_sweep_starts_outside_the_sphere() -> None:
    """lights_point: the camera target (0, 0.3, 0) lies inside the sphere (centre (0, 0.75, 0),
    radius 0.75); the distances are measured from the sphere's surface towards the light."""
    scene = load_scene(scenes.path("lights_point"))
    light = np.asarray(scene.lights[0].position, np.float64)
    target = np.asarray(scene.camera.target, np.float64)
    anchor = first_surface_point(scene, light, target, default_config().fine)
    centre = np.array([0.0, 0.75, 0.0])
    assert np.linalg.norm(target - centre) < 0.75  # the old anchor: inside
    assert abs(np.linalg.norm(anchor - centre) - 0.75) < 1e-3  # on the (tessellated) surface
    axis = (light - anchor) / np.linalg.norm(light - anchor)
    for d in (1e-3, 1e-2, 1e-1, 1.0):
        assert np.linalg.norm(anchor + d * axis - centre) > 0.75 - 1e-4


def test_untrusted_reference_is_not_a_pass() -> None:
    """The Stability page marked a small-area GI reference "pass" while saying it was not
    trustworthy at 65536 spp."""
    entry = {
        "name": "noise_small_area_gi",
        "side": "reference",
        "title": "t",
        "checks": [{"name": "variance ~ 1/spp", "passed": True}],
        "trustworthy_spp": None,
        "max_spp": 65536,
    }
    trusted = dict(entry, name="trusted", trustworthy_spp=16384)
    text = stability_summary(stability_rows({"sweeps": [entry, trusted]}), "stability/index.html")
    first, second = text.split("trusted</a>")[0], text.split("trusted</a>")[1]
    assert "reference not trustworthy" in first and "reference not trustworthy" not in second
