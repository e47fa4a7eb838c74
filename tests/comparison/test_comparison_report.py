"""End-to-end tests of ``localillum report`` (comparison.report.run) on tiny scenes, with real Mitsuba.

One batch of three scenes (two tiny valid ones, one deliberately broken file) is run through the
real command line at 32 x 32 with --quick; the tests then check the site, the JSON, resume (a
second run reuses finished scenes, a changed scene is redone) and that the broken scene is
reported without stopping the batch. The same batch writes the Stability page (the --quick
stability options: real rasterizer sweeps and real Mitsuba noise ladders), checked for its
charts, its strict JSON with every sweep's checks, the index entries and resume.
"""

from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from comparison import stability as st
from comparison.figures import charts
from comparison.report.run import run_report
from comparison.report.stability import SCENE_MEASURE_SWEEPS, report_stability
from comparison.results.files import read_json, to_jsonable, write_json
from comparison.study.config import QUICK_STABILITY, quick_config
from localillum_cli.main import main

BOX = """
name = "tiny_box"
description = "A tiny open box with a glossy sphere: shadows and interreflection."
[camera]
origin = [0, 1, 3.2]
target = [0, 1, 0]
fov = 45
width = 48
height = 48
[materials.white]
k_d = 0.7
[materials.red]
k_d = [0.6, 0.05, 0.05]
[materials.shiny]
k_d = 0.4
k_s = 0.5
shininess = 20
[[shapes]]
type = "rectangle"
material = "white"
transform = [{rotate = {axis = [1, 0, 0], angle = -90}}]
[[shapes]]
type = "rectangle"
material = "white"
transform = [{translate = [0, 1, -1]}]
[[shapes]]
type = "rectangle"
material = "red"
transform = [{rotate = {axis = [0, 1, 0], angle = 90}}, {translate = [-1, 1, 0]}]
[[shapes]]
type = "sphere"
material = "shiny"
center = [0.2, 0.4, 0.0]
radius = 0.4
[[lights]]
type = "point"
position = [0, 1.8, 0.6]
intensity = INTENSITY
[[lights]]
type = "ambient"
intensity = 0.05
[study]
shading = "gouraud"
tessellation = 8
tessellation_levels = [4, 8, 16]
measures = ["refinement"]
"""

SPHERE = """
name = "tiny_sphere"
[camera]
origin = [0, 0, 4]
target = [0, 0, 0]
fov = 40
width = 32
height = 32
[materials.m]
k_d = 0.8
[[shapes]]
type = "sphere"
material = "m"
[[lights]]
type = "point"
position = [2, 2, 4]
intensity = 3
[study]
measures = ["stability_grazing"]
"""

BROKEN = """
name = "broken"
[camera]
origin = [0, 0, 4]
target = [0, 0, 0]
fov = 40
[materials.m]
k_d = 0.8
shinyness = 3
[[shapes]]
type = "sphere"
material = "m"
"""


def _strict_json(path: Path):
    def refuse(constant):
        raise ValueError(f"{path}: non-standard JSON constant {constant}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


def _run(out: Path, scenes: list[Path], cache: Path) -> tuple[int, float]:
    start = time.perf_counter()
    rc = run_report(quick_config(size=32), scenes, out, cache)
    return rc, time.perf_counter() - start


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    scenes = root / "scenes"
    scenes.mkdir()
    (scenes / "tiny_box.toml").write_text(BOX.replace("INTENSITY", "1.0"))
    (scenes / "tiny_sphere.toml").write_text(SPHERE)
    (scenes / "broken.toml").write_text(BROKEN)
    files = [scenes / "tiny_box.toml", scenes / "tiny_sphere.toml", scenes / "broken.toml"]
    out, cache = root / "site", root / "cache"
    # the image size is a ReportConfig field (it was the LOCALILLUM_REPORT_SIZE variable)
    rc1, t1 = _run(out, files, cache)
    first = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/results.json")}
    index1 = _strict_json(out / "index.json")
    rc2, t2 = _run(out, files, cache)
    index2 = _strict_json(out / "index.json")
    second = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/results.json")}
    # change one scene: it must be redone, the other reused
    (scenes / "tiny_box.toml").write_text(BOX.replace("INTENSITY", "1.5"))
    rc3, t3 = _run(out, files, cache)
    index3 = _strict_json(out / "index.json")
    # a new --out with the same (warm) cache: unchanged scenes are copied from the cache
    rc4, t4 = _run(root / "site2", files, cache)
    index4 = _strict_json(root / "site2" / "index.json")
    return {
        "root": root,
        "out": out,
        "cache": cache,
        "rc": (rc1, rc2, rc3, rc4),
        "t": (t1, t2, t3, t4),
        "index": (index1, index2, index3, index4),
        "mtimes": (first, second),
    }


def _rows(index):
    return {row["scene"]: row for row in index["scenes"]}


def test_site_files_exist(batch):
    out = batch["out"]
    for name in ("index.html", "index.json", "index.csv", "style.css"):
        assert (out / name).is_file(), name
    for scene in ("tiny_box", "tiny_sphere"):
        directory = out / scene
        for name in (
            "index.html",
            "results.json",
            "img_empirical.png",
            "img_gi.png",
            "img_unshadowed.png",
            "img_direct.png",
            "gap.png",
            "gap.svg",
            "sweep.png",
            "sweep.svg",
            "heatmaps.png",
            "steps.png",
        ):
            assert (directory / name).is_file(), f"{scene}/{name}"


def test_every_img_and_link_target_exists(batch):
    out = batch["out"]
    pages = sorted(out.rglob("*.html"))
    names = {p.relative_to(out).as_posix() for p in pages}
    # index, three scenes, stability, and the course pages (issue 21): topics, optimisations, pipeline
    assert {
        "index.html",
        "stability/index.html",
        "topics/index.html",
        "optimisations.html",
        "pipeline.html",
    } <= names
    assert len([n for n in names if n.endswith("/index.html")]) == 5  # + three scenes
    for page in pages:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r'(?:src|href)="([^"]+)"', text):
            if target.startswith(("http:", "https:")):
                pytest.fail(f"{page}: external link {target}")
            path, _, fragment = target.partition("#")
            linked = (page.parent / path) if path else page
            assert linked.exists(), f"{page}: missing {target}"
            if fragment:
                assert f'id="{fragment}"' in linked.read_text(encoding="utf-8"), f"{page}: no anchor {target}"


def test_json_is_strict_and_complete(batch):
    out = batch["out"]
    index = _strict_json(out / "index.json")
    rows = _rows(index)
    assert set(rows) == {"tiny_box", "tiny_sphere", "broken"}
    result = _strict_json(out / "tiny_box" / "results.json")
    assert result["status"] == "ok"
    # PSNR of the GI reference against itself is infinite: encoded as the string "inf"
    assert result["metrics"]["gi"]["psnr"] == "inf"
    assert result["gap"]["adds_up"] is True
    shares = sum(step["relmse_share"] for step in result["gap"]["steps"])
    assert shares == pytest.approx(result["gap"]["total_relmse"], rel=1e-6)
    renderers = {p["renderer"] for p in result["sweep"]["points"]}
    assert renderers == {"rasterizer", "reference"}
    assert result["versions"]["mitsuba"] and result["versions"]["numpy"]
    assert result["reference"]["variant"]
    assert result["artefacts"]["measures"][0]["name"] == "refinement"
    assert "failed" not in result["artefacts"]["measures"][0]
    csv_lines = (out / "index.csv").read_text().splitlines()
    assert csv_lines[0].startswith("scene,status") and len(csv_lines) == 4


def test_broken_scene_is_reported_and_the_batch_goes_on(batch):
    rc1 = batch["rc"][0]
    assert rc1 == 1  # one scene failed
    rows = _rows(batch["index"][0])
    assert rows["broken"]["status"] == "failed"
    assert "shinyness" in rows["broken"]["error"] and "broken.toml" in rows["broken"]["error"]
    assert rows["tiny_box"]["status"] == "ok" and rows["tiny_sphere"]["status"] == "ok"
    page = (batch["out"] / "broken" / "index.html").read_text()
    assert "FAILED" in page and "Traceback" in page
    index_html = (batch["out"] / "index.html").read_text()
    assert "FAILED" in index_html


def test_resume_skips_finished_scenes(batch):
    first, second = batch["mtimes"]
    rows = _rows(batch["index"][1])
    assert rows["tiny_box"]["skipped"] and rows["tiny_sphere"]["skipped"]
    assert not rows["broken"]["skipped"]  # failed scenes are retried
    # finished scenes' results were not rewritten (the marker: their files' modification times)
    assert first["tiny_box"] == second["tiny_box"] and first["tiny_sphere"] == second["tiny_sphere"]


def test_new_out_with_warm_cache_reuses_scenes(batch):
    rows = _rows(batch["index"][3])
    assert rows["tiny_box"]["skipped"] and rows["tiny_sphere"]["skipped"]
    site2 = batch["root"] / "site2"
    # the copied scene is the changed one (third run), byte for byte, with its page and images
    copied = (site2 / "tiny_box" / "results.json").read_bytes()
    assert copied == (batch["out"] / "tiny_box" / "results.json").read_bytes()
    assert rows["tiny_box"]["total_relmse"] == _rows(batch["index"][2])["tiny_box"]["total_relmse"]
    for name in ("index.html", "img_gi.png", "sweep.svg"):
        assert (site2 / "tiny_box" / name).is_file()


def test_changed_scene_is_redone(batch):
    rows = _rows(batch["index"][2])
    assert not rows["tiny_box"]["skipped"] and rows["tiny_sphere"]["skipped"]
    assert rows["tiny_box"]["status"] == "ok"
    assert rows["tiny_box"]["total_relmse"] != _rows(batch["index"][0])["tiny_box"]["total_relmse"]


def test_svg_is_reproducible(batch, tmp_path):
    result = read_json(batch["out"] / "tiny_box" / "results.json")
    stems = [tmp_path / "a", tmp_path / "b"]
    for stem in stems:
        charts.save_figure(charts.sweep_chart(result["sweep"], "t"), stem)
    a, b = (stem.with_suffix(".svg").read_bytes() for stem in stems)
    assert a == b
    assert b"<dc:date>" not in a


def test_json_encoding_of_non_finite_values(tmp_path):
    encoded = to_jsonable(
        {"a": math.inf, "b": -math.inf, "c": math.nan, "d": np.float32(1.5), "e": np.arange(2), "f": (1, 2)}
    )
    assert encoded == {"a": "inf", "b": "-inf", "c": None, "d": 1.5, "e": [0, 1], "f": [1, 2]}
    write_json(tmp_path / "x.json", {"v": math.inf})
    assert _strict_json(tmp_path / "x.json") == {"v": "inf"}
    (tmp_path / "bad.json").write_text('{"v": 1')
    assert read_json(tmp_path / "bad.json") is None  # a truncated file counts as absent


def test_unknown_scene_name_is_bad_input_and_writes_nothing(batch, tmp_path, capsys):
    # issue 23: an unknown name is an input error (exit 2, one line naming it), not a failed scene
    rc = main(
        [
            "report",
            "--quick",
            "--size",
            "16",
            "--out",
            str(tmp_path / "o"),
            "--cache",
            str(batch["cache"]),
            "--scenes",
            "no_such_scene_anywhere",
        ]
    )
    assert rc == 2
    assert "no_such_scene_anywhere" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------------------- stability


def test_stability_page_images_and_strict_json(batch):
    directory = batch["out"] / "stability"
    page = (directory / "index.html").read_text(encoding="utf-8")
    result = _strict_json(directory / "results.json")
    assert result["status"] == "ok", result.get("error")
    names = [entry["name"] for entry in result["sweeps"]]
    expected = [*st.EMPIRICAL_SWEEPS, "noise_phong1000_point", "noise_small_area_gi"]
    assert names == expected
    for entry in result["sweeps"]:
        # every sweep has its chart files, its section and its checks table on the page
        for kind in ("png", "svg"):
            path = directory / entry["figure"][kind]
            assert path.is_file() and path.stat().st_size > 1000, path
        assert f'<img class="chart" src="{entry["figure"]["png"]}"' in page
        assert f'id="sweep-{entry["name"]}"' in page
        assert entry["checks"], entry["name"]
        for check in entry["checks"]:
            assert set(check) == {"name", "passed", "measured", "bound", "rule"}
            assert isinstance(check["passed"], bool) and check["rule"]
        assert entry["passed"] == all(c["passed"] for c in entry["checks"])
        assert entry["headline"]
    assert page.count('<th class="l">check</th>') == len(expected)
    png = (directory / "shininess.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # the reference side records the trust ladder and its verdict, within the --quick ladder
    for entry in result["sweeps"][-2:]:
        assert entry["side"] == "reference" and entry["max_spp"] == QUICK_STABILITY.max_spp
        rungs = entry["trust"]["rungs"]
        assert rungs and rungs[0]["spp"] == QUICK_STABILITY.spp_ladder[0]
        trusted = [r["spp"] for r in rungs if r["trustworthy"]]
        assert entry["trustworthy_spp"] == (trusted[0] if trusted else None)
        assert ("trustworthy at" in page) or ("not trustworthy up to" in page)


def test_stability_in_the_index_json_and_csv(batch):
    out = batch["out"]
    index = _strict_json(out / "index.json")
    entry = index["stability"]
    assert entry["status"] == "ok" and entry["page"] == "stability/index.html"
    results = _strict_json(out / "stability" / "results.json")
    by_name = {s["sweep"]: s for s in entry["sweeps"]}
    assert set(by_name) == {s["name"] for s in results["sweeps"]}
    for sweep in results["sweeps"]:
        assert by_name[sweep["name"]]["checks"] == sweep["checks"]
        assert by_name[sweep["name"]]["status"] == ("pass" if sweep["passed"] else "fail")
    lines = (out / "stability.csv").read_text().splitlines()
    assert lines[0].startswith("sweep,side,title,status,checks") and len(lines) == 1 + len(results["sweeps"])
    assert 'href="stability/index.html"' in (out / "index.html").read_text()


def test_scene_with_a_stability_measure_links_to_the_sweep(batch):
    page = (batch["out"] / "tiny_sphere" / "index.html").read_text()
    for name in SCENE_MEASURE_SWEEPS["stability_grazing"]:
        assert f'href="../stability/index.html#sweep-{name}"' in page
    assert "../stability/index.html#" not in (batch["out"] / "tiny_box" / "index.html").read_text()


def test_stability_resumes_and_is_restored_from_the_cache(batch):
    rows = [index["stability"] for index in batch["index"]]
    assert not rows[0]["skipped"]
    assert rows[1]["skipped"] and rows[2]["skipped"] and rows[3]["skipped"]
    site2 = batch["root"] / "site2" / "stability"
    assert (site2 / "results.json").read_bytes() == (batch["out"] / "stability" / "results.json").read_bytes()
    assert (site2 / "tessellation.svg").is_file() and (site2 / "index.html").is_file()


def test_stability_chart_svg_is_reproducible(tmp_path):
    stems = [tmp_path / "a", tmp_path / "b"]
    for stem in stems:
        charts.save_figure(charts.stability_chart(st.robustness_cases(QUICK_STABILITY)), stem)
    a, b = (stem.with_suffix(".svg").read_bytes() for stem in stems)
    assert a == b and b"<dc:date>" not in a


def test_a_failing_stability_sweep_is_reported_and_the_others_still_run(tmp_path):
    from comparison.report.run import environment

    config = quick_config().replace(stability_sweeps=("robustness",), stability_references=("no_such_case",))
    result = report_stability(
        config, tmp_path, tmp_path / "cache", environment(), {"variant": None}
    ).to_json()
    assert result["status"] == "failed" and "noise_no_such_case" in result["error"]
    ok, failed = result["sweeps"]
    assert ok["name"] == "robustness" and ok["checks"] and "error" not in ok
    assert "no_such_case" in failed["error"] and "Traceback" in failed["traceback"]
    page = (tmp_path / "stability" / "index.html").read_text()
    assert "FAILED" in page and "no_such_case" in page and 'src="robustness.png"' in page
    assert _strict_json(tmp_path / "stability" / "results.json")["status"] == "failed"
    assert not (tmp_path / "cache" / "comparison").exists()  # a failed page is not cached
