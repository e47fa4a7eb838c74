"""The distributed report's task graph (issue 15): one task per stability study, the page's
finish waiting for all of them, a finished study kept in the cache so that a re-run does not redo
it, and the page assembled from the studies equal to the in-process page (timings aside); a
finished sweep chunk kept for a re-run after Ctrl-C; the greedy schedule of a small graph."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from comparison.distributed.task_graph import critical_path, report_graph, simulated_makespan
from comparison.distributed.tasks import (
    inputs_task,
    reference_task,
    run_task,
    stability_study_task,
    stability_task,
    sweep_task,
)
from comparison.report.run import environment, resolve_scenes
from comparison.report.scene import References
from comparison.report.stability import report_stability
from comparison.study.config import quick_config

TIMING_KEYS = {"seconds", "timing", "timings", "samples", "cache_hit", "host"}


def _strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


@pytest.fixture
def worker_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """run_task sets TQDM_DISABLE as a worker process would: undone after the test, so that the
    command lines later tests start still draw their progress bars."""
    monkeypatch.setenv("TQDM_DISABLE", "1")


@pytest.mark.usefixtures("worker_env")
def test_each_stability_study_is_a_task_kept_in_the_cache(tmp_path: Path) -> None:
    config = replace(quick_config(size=32), stability_sweeps=("shininess", "sliver"), stability_references=())
    cache = tmp_path / "cache"
    tasks = report_graph(config, [], tmp_path / "out", cache, "run1")
    studies = [t for t in tasks if t.function is stability_study_task]
    finish = [t for t in tasks if t.function is stability_task]
    assert [t.args[3] for t in studies] == ["shininess", "sliver"]
    assert len(tasks) == 3 and len(finish) == 1
    assert set(finish[0].deps) == {t.key for t in studies}
    assert tasks.index(finish[0]) > max(tasks.index(t) for t in studies)  # submitted after its inputs

    outcomes = [run_task(t.function, *t.args) for t in studies]
    assert all(o.ok for o in outcomes), [o.error for o in outcomes]
    first, files = outcomes[0].value
    assert first.name == "shininess" and first.error is None
    assert first.figure is not None and {first.figure.png, first.figure.svg} <= set(files)
    # A re-run (after Ctrl-C) reads the study back: the same entry, its measured seconds included
    again = run_task(studies[0].function, *studies[0].args)
    assert again.value[0] == first and again.value[1] == files
    assert again.seconds < outcomes[0].seconds

    stability_hash = finish[0].args[2]
    assembled = run_task(stability_task, config, cache, stability_hash, tuple(outcomes))
    assert assembled.ok, assembled.error
    assert assembled.value.status == "ok"
    assert [s.name for s in assembled.value.sweeps] == ["shininess", "sliver"]
    # the page's folder is in the cache, the studies' checkpoints are gone
    assert not (cache / "comparison" / "checkpoints" / f"stability-{stability_hash}").exists()
    assert (cache / "comparison" / "scenes" / stability_hash / "results.json").is_file()

    alone = report_stability(
        config, tmp_path / "inproc", tmp_path / "cache2", environment(), References(None, False).info()
    )
    ours = json.loads((cache / "comparison" / "scenes" / stability_hash / "results.json").read_text())
    theirs = json.loads((tmp_path / "inproc" / "stability" / "results.json").read_text())
    assert alone.status == "ok"
    assert _strip(ours["sweeps"]) == _strip(theirs["sweeps"])
    assert ours["inputs_hash"] == theirs["inputs_hash"]


@pytest.mark.usefixtures("worker_env")
def test_a_finished_sweep_chunk_is_kept_for_a_rerun(tmp_path: Path) -> None:
    config, cache = quick_config(size=32), tmp_path / "cache"
    tasks = report_graph(config, resolve_scenes(["lambert_sphere"]), tmp_path / "out", cache, "run1")
    by_stage = {t.key.rsplit("-", 2)[0]: t for t in tasks if t.scene == "lambert_sphere"}
    gi = run_task(reference_task, *by_stage["reference gi"].args)
    inputs = run_task(inputs_task, *by_stage["inputs"].args[:3], gi)
    assert gi.ok and inputs.ok, (gi.error, inputs.error)
    job, _, _, inputs_hash, items, _ = by_stage["sweep 0"].args
    assert len(items) > 1
    first = run_task(sweep_task, job, config, cache, inputs_hash, items, inputs)
    again = run_task(sweep_task, job, config, cache, inputs_hash, items, inputs)
    assert first.ok and again.ok, (first.error, again.error)
    # the same points, measured times included: read back, not timed again
    assert [p for p, _ in again.value] == [p for p, _ in first.value]
    for (_, a), (_, b) in zip(again.value, first.value, strict=True):
        assert a.tobytes() == b.tobytes()
    other = run_task(sweep_task, job, config, cache, inputs_hash, items[:1], inputs)
    assert other.value[0][0].timing != first.value[0][0].timing  # another chunk: timed anew


def test_greedy_schedule_of_a_small_graph() -> None:
    seconds = {"a": 2.0, "b": 5.0, "c": 3.0, "d": 1.0, "e": 4.0}
    deps = {"c": ("a", "b"), "d": ("c",)}
    assert simulated_makespan(seconds, deps, 1) == 15.0  # one worker: the total work
    # two workers: b and a start; e takes a's worker at 2; c at 5 (after b), d at 8
    assert simulated_makespan(seconds, deps, 2) == 9.0 == critical_path(seconds, deps)[0]
    assert simulated_makespan(seconds, deps, 4) == 9.0
    chain = {"x": 1.0, "y": 1.0, "z": 1.0}
    assert simulated_makespan(chain, {}, 2) == 2.0  # three independent tasks on two workers
    assert simulated_makespan({}, {}, 4) == 0.0
