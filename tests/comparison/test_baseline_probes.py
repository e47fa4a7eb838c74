"""Issue 23, tampered and corrupt baselines (``tests/support/import_probes.baseline_inputs``,
also run by ``tools/probe_safety.py``): ``report --baseline`` never crashes at its end and never
loses its index.html; a baseline file that is not what a report writes ends the run with exit 2
and one line naming the file and key, the index's regression section lists what could not be
compared, and no tampered baseline passes."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

pytest.importorskip("mitsuba")

from comparison.measures.baseline import compare_with_baseline
from comparison.report.run import run_report
from comparison.study.config import quick_config
from tests.support.input_probes import baseline_inputs

SCENE = """
name = "probe_box"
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
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("probes")
    (root / "probe_box.toml").write_text(SCENE)
    assert run_report(quick_config(size=24), [root / "probe_box.toml"], root / "first", root / "cache") == 0
    return root


def _argv(base: Path, out: Path, baseline: Path) -> list[str]:
    return [
        "report",
        "--quick",
        "--size",
        "24",
        "--scenes",
        str(base / "probe_box.toml"),
        "--out",
        str(out),
        "--cache",
        str(base / "cache"),
        "--baseline",
        str(baseline),
    ]


@pytest.mark.parametrize("case", baseline_inputs(), ids=lambda c: c.name)
def test_tampered_baseline_is_named_and_never_passes(case, base: Path, tmp_path: Path) -> None:
    baseline = case.make(tmp_path, base / "first")
    check = compare_with_baseline(base / "first", baseline, ["probe_box"])
    assert not check.passed
    if case.expect == 2:
        assert check.input_problems and case.fragment in check.input_problems[0], check.to_json()
    else:
        assert not check.input_problems


@pytest.mark.parametrize(
    "name", ["string_total_relmse", "image_truncated", "scene_marked_failed", "image_other_size"]
)
def test_a_bad_baseline_keeps_the_index_and_exits_with_one_line(
    name: str, base: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from localillum_cli.main import main

    case = next(c for c in baseline_inputs() if c.name == name)
    baseline = case.make(tmp_path, base / "first")
    out = tmp_path / "out"
    assert main(_argv(base, out, baseline)) == case.expect
    err = capsys.readouterr().err
    index = (out / "index.html").read_text()
    assert "probe_box/index.html" in index and "FAIL" in index
    errors = [line for line in err.splitlines() if "error" in line]
    assert "Traceback" not in err and "internal error" not in err
    if case.expect == 2:
        assert len(errors) == 1 and case.fragment in errors[0] and "Could not be compared" in index


def test_local_workers_are_bounded_by_the_cores() -> None:
    pytest.importorskip("distributed")
    from comparison.distributed.cluster import WORKERS_PER_CORE, check_workers, local_worker_limit
    from comparison.report.run import ReportError

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    assert local_worker_limit() == WORKERS_PER_CORE * cores
    check_workers(1)
    check_workers(local_worker_limit())
    for bad in (0, local_worker_limit() + 1, 100000):
        with pytest.raises(ReportError, match=f"--workers {bad}: expected 1..{local_worker_limit()}"):
            check_workers(bad)
