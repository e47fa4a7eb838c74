"""The inconsistencies issue 21 (scope 6) lists, each fixed and checked: the budgets the README
states, the reference-noise flag against the headline, the crossover legend against the index's
rule, the scene descriptions against the claims that run, the constructed I3' caption and its
negative pixels, the attenuation note, the global models page on the scene page's reference with
its noise and a rate fitted over at least three points."""

from __future__ import annotations

import re

import numpy as np
import pytest

from comparison.course.registry import CLAIMS, claims_of_scene
from comparison.figures import charts
from comparison.results.scene import ChainImageRecord
from comparison.site.scene_page import _images_section, noise_line
from comparison.study.table import study_of
from localillum import scenes
from localillum.scenefile import load_scene


def test_every_builtin_scene_uses_the_readme_s_budget():
    budgets = {name: study_of(load_scene(scenes.path(name))).error_budget for name in scenes.names()}
    assert set(budgets.values()) == {0.02}, budgets  # the README: "0.02 for all scenes"


def test_a_claim_a_scene_description_names_is_measured_on_it():
    keys = {c.key for c in CLAIMS}
    for name in scenes.names():
        named = keys & set(re.findall(r"[a-z_]+", load_scene(scenes.path(name)).description))
        assert named <= {c.key for c in claims_of_scene(name)}, (name, named)
    assert "nonlocal_viewer_undetectable" in {c.key for c in claims_of_scene("lights_directional")}


def test_reference_noise_is_red_only_when_it_does_not_resolve_the_headline():
    noise = {"level": 1.4e-5, "fraction": 0.1, "smallest": 1.4e-6, "converged": False, "statement": "s"}
    resolved = noise_line({"reference_noise": noise, "headline": {"total_relmse": 0.92}})
    assert (
        'class="failed"' not in resolved
        and "resolves this page's headline" in resolved
        and "1.4e-06" in resolved
    )
    unresolved = noise_line({"reference_noise": noise, "headline": {"total_relmse": 1e-4}})
    assert 'class="failed"' in unresolved and "Reference not converged" in unresolved
    converged = noise_line(
        {"reference_noise": {**noise, "converged": True}, "headline": {"total_relmse": 1e-4}}
    )
    assert 'class="note"' in converged


def _legend(kind: str) -> list[str]:
    points = [
        {
            "label": "a",
            "renderer": "rasterizer",
            "seconds": 0.01,
            "relmse": 0.05,
            "params": {"shading": "phong"},
        },
        {
            "label": "b",
            "renderer": "reference",
            "seconds": 1.0,
            "relmse": 0.004,
            "params": {"integrator": "gi"},
        },
    ]
    sweep = {
        "points": points,
        "front": [0, 1],
        "pick": None,
        "budget": 0.02,
        "crossover": {"kind": kind, "error": 0.00493},
    }
    figure = charts.sweep_chart(sweep, "t")
    return [
        t.get_text()
        for ax in figure.axes
        for legend in [ax.get_legend()]
        if legend
        for t in legend.get_texts()
    ]


def test_the_speed_chart_names_a_crossover_only_where_the_index_does():
    assert any(t.startswith("crossover 0.00493") for t in _legend("speed"))
    floor = _legend("floor")
    assert not any(t.startswith("crossover") for t in floor) and any(
        "no crossover (floor)" in t for t in floor
    )


def test_the_constructed_image_is_not_timed_and_its_negative_pixels_are_named():
    record = ChainImageRecord(
        "raster_shadowed", "I3'", "img_raster_shadowed.png", None, negative_fraction=0.021
    )
    again = ChainImageRecord.from_json("raster_shadowed", record.to_json())
    assert again == record
    strip = _images_section(
        {"images": {"raster_shadowed": record.to_json()}, "size": [64, 64], "ambient": {}}
    )
    caption = strip[strip.index("I3&#x27;") :]
    assert "constructed, not rendered" in caption and "2.1%" in caption and "magenta" in caption
    assert " ms" not in caption.split("</figure>")[0]


@pytest.mark.parametrize("name", ["interpolation_silhouette"])
def test_a_rate_needs_three_points(name, tmp_path):
    pytest.importorskip("mitsuba")
    from support.claims import builtin, context

    from comparison.artefact_measures.context import ArtefactContext
    from comparison.artefact_measures.interpolation import silhouette

    ctx = context(builtin(name, 32), tmp_path, ("unshadowed",), 8)
    artefact = ArtefactContext(ctx.scene, ctx.config, ctx.refs, ctx.chosen, ctx.scene_dir, ctx.scene)
    result = silhouette(artefact)
    usable = [m for m in result["values"]["mismatched"] if m > 0]
    if len(usable) >= 3:
        assert result["values"]["fit"] is not None and "fitted over the" in result["headline"]
    else:
        assert result["values"]["fit"] is None and "at least three" in result["headline"]


def test_the_attenuation_note_explains_gouraud_s_worst_row(tmp_path):
    pytest.importorskip("mitsuba")
    from support.claims import builtin, context

    from comparison.artefact_measures.context import ArtefactContext
    from comparison.artefact_measures.lights import attenuation_note

    ctx = context(builtin("attenuation", 48), tmp_path, ("unshadowed",), 16)
    note = attenuation_note(
        ArtefactContext(ctx.scene, ctx.config, ctx.refs, ctx.chosen, ctx.scene_dir, ctx.scene)
    )
    rows = note["table"]["rows"]
    worst = max(rows, key=lambda r: r[3])
    # the worst Gouraud level is one with a vertex close under the light (f_att = 1/d^2 large there)
    assert worst[2] == pytest.approx(1.0 / worst[1] ** 2) and worst[2] >= np.median([r[2] for r in rows])
    assert any(f"tessellation {worst[0]}" in n and "f_att" in n for n in note["notes"])


def test_global_models_scores_against_the_scene_page_s_reference(tmp_path):
    pytest.importorskip("mitsuba")
    from comparison.analysis.global_models import analyse_global_models
    from comparison.analysis.scene import emitter_mask
    from comparison.report.scene import References
    from comparison.site.global_models_page import write_global_models_page
    from comparison.study.config import quick_config
    from comparison.study.variants import physical_scene, resized_scene
    from comparison.sweep.noise_target import converged_gi
    from localillum.render import render

    scene = resized_scene(load_scene(scenes.path("cornell_box")), 24)
    # a low starting spp, so that the noise target raises it: the page must follow it
    config = quick_config(size=24).replace(gi_spp=4, max_gi_spp=64, sweep_radiosity_patches=(128, 512))
    references = References(tmp_path / "cache", progress=False)
    exclude = emitter_mask(render(scene, config.fine), scene)
    physical, _ = physical_scene(scene)
    rasters = [
        render(s, c).radiance
        for s, c in ((scene, config.chosen_for(scene)), (scene, config.fine), (physical, config.fine))
    ]
    page_gi, history, _ = converged_gi(scene, config, references, rasters, exclude)
    result = analyse_global_models(scene, config, references)
    assert result.gi_spp == page_gi.spp > config.gi_spp
    assert result.gi_noise == pytest.approx(history[-1][1])
    assert result.rate is None  # fewer than three patch counts: no rate (a two-point slope is no fit)
    text = write_global_models_page(result, tmp_path / "site", config.tonemap).read_text()
    assert f"{page_gi.spp} spp" in text and "its noise adds" in text and "No rate fitted" in text


def _level(patches: int, error: float):
    from comparison.analysis.global_models import PatchLevel

    return PatchLevel(patches, patches, 1, True, error, error, 0.0, 0.0, {})


def test_a_patch_rate_is_fitted_over_three_counts_or_not_at_all():
    from comparison.analysis.global_models import patch_rate

    assert patch_rate([_level(100, 0.04), _level(200, 0.02)]) is None
    assert patch_rate([_level(100, 0.04), _level(200, 0.02), _level(200, 0.021)]) is None
    assert patch_rate([_level(100, 0.04), _level(200, 0.02), _level(400, 0.01)]) == pytest.approx(-1.0)
