"""Regression mode (issue 12, scope 4): ``localillum report --baseline DIR`` z-tests every image
of each scene against a previous report, lists failures first, highlights changed numbers and
exits non-zero on a failure."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from comparison.measures.baseline import changed_numbers, compare_scene
from comparison.report.run import ReportError, run_report
from comparison.study.config import quick_config
from localillum.imageio import read_exr, write_exr
from localillum_cli.main import main

SCENE = """
name = "baseline_box"
[camera]
origin = [0, 1, 3.2]
target = [0, 1, 0]
fov = 45
[materials.white]
k_d = 0.7
[[shapes]]
type = "rectangle"
material = "white"
transform = [{rotate = {axis = [1, 0, 0], angle = -90}}]
[[shapes]]
type = "sphere"
material = "white"
center = [0.2, 0.4, 0.0]
radius = 0.4
[[lights]]
type = "point"
position = [0, 1.8, 0.6]
intensity = 1.0
"""


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("baseline")
    (root / "baseline_box.toml").write_text(SCENE)
    (root / "baseline_dim.toml").write_text(
        SCENE.replace("baseline_box", "baseline_dim").replace("intensity = 1.0", "intensity = 0.5")
    )
    scenes = [root / "baseline_dim.toml", root / "baseline_box.toml"]
    assert run_report(quick_config(size=24), scenes, root / "first", root / "cache") == 0
    return root


def test_unchanged_report_passes(reports: Path) -> None:
    rc = run_report(
        quick_config(size=24),
        [reports / "baseline_dim.toml", reports / "baseline_box.toml"],
        reports / "second",
        reports / "cache",
        baseline=reports / "first",
    )
    assert rc == 0
    check = json.loads((reports / "second" / "baseline.json").read_text())
    assert check["passed"] and len(check["scenes"]) == 2 and check["scenes"][0]["images"]
    assert all(i["passed"] for i in check["scenes"][0]["images"])
    assert "every scene passes" in (reports / "second" / "index.html").read_text()


def test_changed_image_fails_first_on_the_index_and_exits_non_zero(reports: Path) -> None:
    tampered = reports / "tampered"
    shutil.copytree(reports / "first", tampered)
    exr = tampered / "baseline_box" / "img_empirical.exr"
    rgb = read_exr(exr)[0]["RGB"]
    write_exr(exr, {"RGB": rgb * 1.05 + 0.01})
    out = reports / "third"
    rc = main(
        [
            "report",
            "--quick",
            "--size",
            "24",
            "--scenes",
            str(reports / "baseline_dim.toml"),
            str(reports / "baseline_box.toml"),
            "--out",
            str(out),
            "--cache",
            str(reports / "cache"),
            "--baseline",
            str(tampered),
        ]
    )
    assert rc == 1
    check = json.loads((out / "baseline.json").read_text())
    by_scene = {s["scene"]: s for s in check["scenes"]}
    assert not by_scene["baseline_box"]["passed"] and by_scene["baseline_dim"]["passed"]
    failed = [i["image"] for i in by_scene["baseline_box"]["images"] if not i["passed"]]
    assert failed == ["empirical"]
    index = (out / "index.html").read_text()
    table = index[index.index('id="scenes"') :]
    # listed second on the command line, shown first: the failure
    assert table.index("baseline_box/index.html") < table.index("baseline_dim/index.html")
    assert "FAIL" in table and "z-test failed: empirical" in table


def test_reference_noise_is_accepted_and_a_shift_is_not(tmp_path: Path) -> None:
    """Two independent noisy renders of the same mean pass the two-variance z-test; a shift of 5
    standard deviations fails it."""
    rng = np.random.default_rng(1)
    mean = rng.uniform(0.2, 0.8, (32, 32, 3))
    variance = np.full_like(mean, 1e-4)
    for name, offset in (("a", 0.0), ("b", 0.0), ("c", 5 * np.sqrt(2e-4))):
        folder = tmp_path / name / "s"
        folder.mkdir(parents=True)
        image = mean + offset + rng.normal(0.0, 1e-2, mean.shape)
        write_exr(folder / "img_gi.exr", {"RGB": image})
        write_exr(folder / "var_gi.exr", {"RGB": variance})
        (folder / "results.json").write_text(json.dumps({"status": "ok", "headline": {"total_relmse": 0.1}}))
        (folder / "viewer.json").write_text(json.dumps({"images": [{"name": "gi"}]}))
    assert compare_scene(tmp_path / "b" / "s", tmp_path / "a" / "s", "s").passed
    assert not compare_scene(tmp_path / "c" / "s", tmp_path / "a" / "s", "s").passed


def test_changed_numbers_and_a_missing_baseline(tmp_path: Path) -> None:
    old = {"total_relmse": 0.1, "pick": "phong t8 local", "pick_seconds": 0.010, "fractions": {"brdf": 0.5}}
    new = {"total_relmse": 0.1, "pick": "phong t16 local", "pick_seconds": 0.0105, "fractions": {"brdf": 0.6}}
    keys = [k for k, _, _ in changed_numbers(old, new)]
    assert keys == ["pick", "fraction_brdf"]  # 5 % timing change is within the timing tolerance
    with pytest.raises(ReportError, match="not a report directory"):
        run_report(
            quick_config(size=24), [], tmp_path / "out", tmp_path / "cache", baseline=tmp_path / "none"
        )
