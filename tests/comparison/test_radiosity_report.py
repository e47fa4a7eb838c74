"""The radiosity rung in the report: sweep points with their precomputation, the radiosity image
beside the gap chain (which still telescopes), on a study that asks for it and not otherwise."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from comparison.gap.chain import ChainImage, decompose
from comparison.gap.radiosity import compare_radiosity
from comparison.measures.metrics import relmse
from comparison.study.config import ReportConfig, quick_config
from comparison.study.table import study_of
from comparison.sweep.measure import measure_sweep_item, sweep_items
from comparison.sweep.points import SweepPoint
from localillum.scenefile import parse_scene

ENCLOSURE = """
name = "tiny_room"
description = "An open-fronted diffuse box lit by a small area light: indirect light matters."
[camera]
origin = [0, 1, 3.2]
target = [0, 1, 0]
fov = 45
width = 24
height = 24
[materials.white]
k_d = 0.7
[materials.red]
k_d = [0.6, 0.05, 0.05]
[[shapes]]
type = "rectangle"
material = "white"
transform = [{rotate = {axis = [1, 0, 0], angle = -90}}]
[[shapes]]
type = "rectangle"
material = "white"
transform = [{rotate = {axis = [1, 0, 0], angle = 90}}, {translate = [0, 2, 0]}]
[[shapes]]
type = "rectangle"
material = "white"
transform = [{translate = [0, 1, -1]}]
[[shapes]]
type = "rectangle"
material = "red"
transform = [{rotate = {axis = [0, 1, 0], angle = 90}}, {translate = [-1, 1, 0]}]
[[shapes]]
type = "rectangle"
material = "white"
transform = [{rotate = {axis = [0, 1, 0], angle = -90}}, {translate = [1, 1, 0]}]
[[lights]]
type = "area"
radiance = 4.0
transform = [{scale = [0.25, 0.25, 1]}, {rotate = {axis = [1, 0, 0], angle = 90}}, {translate = [0, 1.98, 0]}]
[study]
shading = "gouraud"
tessellation = 4
tessellation_levels = [4, 8]
radiosity = RADIOSITY
"""


def _config() -> ReportConfig:
    return quick_config(size=24).replace(
        sweep_radiosity_patches=(48, 96),
        sweep_hemicube_resolutions=(16,),
        sweep_shadow_maps=((128, 1),),
        sweep_vertex_shadows=False,
        ladder_spp=(2, 4),
        gap_shadows=(128, 1),
    )


def _scene(radiosity: bool, tmp_path: Path):
    import tomllib

    text = ENCLOSURE.replace("RADIOSITY", "true" if radiosity else "false")
    return parse_scene(tomllib.loads(text), source=str(tmp_path / "tiny_room.toml"))


def test_sweep_gains_radiosity_points_only_when_the_study_asks(tmp_path):
    config = _config()
    with_, without = _scene(True, tmp_path), _scene(False, tmp_path)
    assert study_of(with_).radiosity and not study_of(without).radiosity
    items, plain = sweep_items(with_, config), sweep_items(without, config)
    extra = [i for i in items if i.params.get("indirect", "none") != "none"]
    assert [i for i in items if i not in extra] == plain
    assert not [i for i in plain if "indirect" in i.params]
    # 2 patch counts x 1 hemicube resolution x (vertex, lightmap), all of the judged configuration
    assert sorted((i.params["radiosity_patches"], i.params["indirect"]) for i in extra) == [
        (48, "lightmap"),
        (48, "vertex"),
        (96, "lightmap"),
        (96, "vertex"),
    ]
    assert all(
        i.renderer == "rasterizer"
        and i.params["shading"] == "gouraud"
        and i.params["tessellation"] == 4
        and i.params["hemicube_resolution"] == 16
        for i in extra
    )
    assert len({i.label for i in items}) == len(items)


def test_radiosity_point_keeps_its_precomputation_apart_and_cached(tmp_path):
    from comparison.report.scene import References

    config = _config()
    scene = _scene(True, tmp_path)
    item = next(i for i in sweep_items(scene, config) if i.params.get("indirect") == "lightmap")
    references = References(tmp_path / "cache", progress=False)
    gi = np.full((24, 24, 3), 0.1)
    point, image = measure_sweep_item(scene, config, references, item, gi, None)
    stored = list((tmp_path / "cache" / "radiosity").glob("*.npz"))
    assert len(stored) == 1
    assert point.precompute_seconds is not None and point.precompute_seconds > 0
    assert point.relmse == pytest.approx(relmse(gi, image).value, rel=1e-12)
    assert point.params["indirect"] == "lightmap" and point.timing is not None
    # a second measurement reads the solution from the cache and reports the time it took then
    again, image2 = measure_sweep_item(scene, config, references, item, gi, None)
    assert again.precompute_seconds == point.precompute_seconds
    np.testing.assert_array_equal(image, image2)
    restored = SweepPoint.from_dict(json.loads(json.dumps(point.to_dict())))
    assert restored.precompute_seconds == point.precompute_seconds
    plain = next(i for i in sweep_items(scene, config) if "indirect" not in i.params)
    assert measure_sweep_item(scene, config, references, plain, gi, None)[0].precompute_seconds is None


def _chain(rng):
    names = ("empirical", "fine_phong", "physical", "unshadowed", "raster_shadowed", "direct", "gi")
    return [ChainImage(n, n, rng.uniform(0.0, 2.0, (6, 5, 3))) for n in names]


def test_the_chain_with_the_radiosity_comparison_still_telescopes():
    rng = np.random.default_rng(3)
    chain = _chain(rng)
    exclude = np.zeros((6, 5), bool)
    exclude[0, 0] = True
    gap = decompose(chain, exclude=exclude)
    before = json.dumps(gap.to_dict(), sort_keys=True)
    i0, i4, i5 = chain[0].radiance, chain[5].radiance, chain[6].radiance
    kw = dict(label="R", settings={}, precompute_seconds=1.0, frame_seconds=0.01, exclude=exclude)
    same = compare_radiosity(gap, i0, i5, i0, **kw)
    exact = compare_radiosity(gap, i0, i5, i5, **kw)
    partial = compare_radiosity(gap, i0, i5, 0.5 * (i0 + i5), **kw)
    # the chain is unchanged and still adds up; its indirect share is the comparison's
    assert json.dumps(gap.to_dict(), sort_keys=True) == before and gap.adds_up
    assert sum(s.relmse_share for s in gap.steps) == pytest.approx(gap.total_relmse, rel=1e-12)
    assert same.indirect_share == pytest.approx(gap.step("indirect").relmse_share, rel=1e-12)
    assert same.total_relmse == pytest.approx(gap.total_relmse, rel=1e-12)
    assert same.gap_recovered == pytest.approx(0.0, abs=1e-12)
    assert same.indirect_recovered == pytest.approx(0.0, abs=1e-12)
    assert exact.relmse == 0.0 and exact.gap_recovered == 1.0 and exact.indirect_recovered == 1.0
    # halfway to the truth: half of the indirect cause (linear), three quarters of the gap (quadratic)
    assert partial.indirect_recovered == pytest.approx(0.5, rel=1e-12)
    assert partial.gap_recovered == pytest.approx(0.75, rel=1e-12)
    w = 1.0 / (i5 * i5 + 1e-2)
    e_ind = i4 - i5
    keep = ~exclude
    assert partial.indirect_residual == pytest.approx(
        float(np.mean((w * e_ind * (0.5 * (i0 - i5)))[keep])), rel=1e-12
    )


ROOM = "tiny_room"


@pytest.fixture(scope="module")
def room_report(tmp_path_factory):
    from comparison.report.run import run_report

    root = tmp_path_factory.mktemp("radreport")
    path = root / f"{ROOM}.toml"
    path.write_text(ENCLOSURE.replace("RADIOSITY", "true"))
    config = _config().replace(stability_sweeps=(), stability_references=())
    rc = run_report(config, [path], root / "site", root / "cache")
    return {"rc": rc, "out": root / "site", "cache": root / "cache", "config": config}


def _results(report):
    return json.loads((report["out"] / ROOM / "results.json").read_text(encoding="utf-8"))


def test_report_sweep_has_radiosity_points_with_their_precomputation(room_report):
    assert room_report["rc"] == 0
    points = _results(room_report)["sweep"]["points"]
    radiosity = [p for p in points if p["params"].get("indirect", "none") != "none"]
    assert len(radiosity) == 4
    assert all(p["renderer"] == "rasterizer" and p["precompute_seconds"] > 0 for p in radiosity)
    assert all(p["precompute_seconds"] is None for p in points if p not in radiosity)
    # the two displays of one solution share its precomputation (one cached solve per patch count)
    by_patches = {}
    for p in radiosity:
        by_patches.setdefault(p["params"]["radiosity_patches"], set()).add(p["precompute_seconds"])
    assert all(len(v) == 1 for v in by_patches.values())
    # the precomputations (sweep, gap comparison, course page's shot ladder) live in the cache
    assert len(list((room_report["cache"] / "radiosity").glob("*.npz"))) >= 2
    # a point's cost amortises its precomputation over the stated number of frames (issue 20)
    frames = room_report["config"].amortise_frames
    for p in radiosity:
        engine = p["costs"][p["costs"]["engine"]]
        frame = engine.get("cost", engine)
        once = frame["light_passes"] + p["precompute_seconds"]
        assert p["costs"]["amortise_frames"] == frames
        assert p["seconds"] == pytest.approx(frame["frame_static"] + once / frames, rel=1e-12)
    page = (room_report["out"] / ROOM / "index.html").read_text(encoding="utf-8")
    assert "precompute" in page and f"amortised over {frames} frames" in page


def test_report_chain_still_telescopes_beside_the_radiosity_image(room_report):
    gap = _results(room_report)["gap"]
    assert gap["adds_up"]
    assert sum(s["relmse_share"] for s in gap["steps"]) == pytest.approx(gap["total_relmse"], rel=1e-9)
    radiosity = gap["radiosity"]
    assert radiosity["total_relmse"] == pytest.approx(gap["total_relmse"], rel=1e-12)
    indirect = next(s for s in gap["steps"] if s["key"] == "indirect")
    assert radiosity["indirect_share"] == pytest.approx(indirect["relmse_share"], rel=1e-12)
    assert radiosity["indirect_recovered"] == pytest.approx(
        1 - radiosity["indirect_residual"] / radiosity["indirect_share"], rel=1e-12
    )
    # an open-fronted diffuse box: radiosity must beat the local model against GI
    assert radiosity["relmse"] < radiosity["total_relmse"]
    page = (room_report["out"] / ROOM / "index.html").read_text(encoding="utf-8")
    from comparison.site.markup import fmt, pct

    assert f"relMSE {fmt(radiosity['relmse'])} against GI" in page
    assert f"recovers {pct(radiosity['indirect_recovered'])} of the indirect cause" in page


def test_global_models_page_shows_the_numbers_of_its_result(room_report):
    from comparison.site.markup import fmt, fmt_seconds

    out = room_report["out"]
    data = json.loads((out / "global_models.json").read_text(encoding="utf-8"))
    page = (out / "global_models.html").read_text(encoding="utf-8")
    assert data["scene"] == ROOM and len(data["levels"]) == 2 and len(data["shots"]) >= 3
    for level in data["levels"]:
        assert fmt(level["relmse_vertex"]) in page and fmt(level["relmse_lightmap"]) in page
        assert fmt_seconds(level["precompute"]["total"]) in page
        parts = sum(level["precompute"][k] for k in ("patches", "direct", "form_factors", "solve", "storage"))
        assert parts <= level["precompute"]["total"] * (1 + 1e-9)
    for shot in data["shots"]:
        row = (
            f">{fmt(shot['shots'])}</td><td>{fmt(shot['unshot_fraction'])}</td><td>{fmt(shot['relmse'])}</td>"
        )
        assert row in page
    # more shots leave less unshot power; the converged solution's history is recorded
    fractions = [s["unshot_fraction"] for s in data["shots"]]
    assert fractions == sorted(fractions, reverse=True) and data["history"]
    assert data["history"][-1] == pytest.approx(fractions[-1])
    assert fmt(data["local_relmse"]) in page and "per-frame time alone" in page
    for name in ("radiosity.png", "gi.png", "error_map.png", "relmse_patches.svg", "relmse_shots.png"):
        assert (out / "global_models" / name).is_file()
    assert 'href="global_models.html"' in (out / "index.html").read_text(encoding="utf-8")


def test_no_global_models_page_without_a_radiosity_study(tmp_path):
    from comparison.report.run import resolve_scenes
    from comparison.site.global_models_page import report_global_models

    path = tmp_path / f"{ROOM}.toml"
    path.write_text(ENCLOSURE.replace("RADIOSITY", "false"))
    assert report_global_models(resolve_scenes([path]), _config(), tmp_path / "site", None) is None
    assert not (tmp_path / "site" / "global_models.html").exists()
