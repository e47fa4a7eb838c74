"""``localillum report --workers N`` (issue 15): the report's tasks on a local Dask cluster of two
worker processes give the numbers of the in-process run (timings aside), survive a worker killed
mid-task (SIGKILL), stop on Ctrl-C and resume, and the reference cache takes concurrent writers
of one key. The in-process baseline runs through the command line in a fresh interpreter, which
must not load Dask."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from comparison.distributed.cluster import critical_path, run_distributed_report, start_cluster
from comparison.study.config import quick_config
from comparison.sweep.measure import timing_machines_note
from comparison.sweep.points import SweepPoint
from comparison.sweep.timing import Timing

distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]
SCENE = "lambert_sphere"
BROKEN = (
    "[camera]\norigin = [0, 0, 4]\ntarget = [0, 0, 0]\nfov = 40\n[materials.m]\nk_d = 0.8\nshinyness = 3\n"
)
#: Keys whose values are times (or depend on where and when they were measured).
TIMING_KEYS = {"seconds", "timing", "timings", "samples", "cache_hit", "host"}


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def _strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _numbers(results: Path) -> dict[str, Any]:
    """The results of one scene that do not depend on timings."""
    data = json.loads(results.read_text())
    kept = {
        k: _strip(data[k])
        for k in (
            "status",
            "metrics",
            "gap",
            "ambient",
            "ambient_shadowed",
            "artefacts",
            "exposure",
            "triangles",
            "excluded_pixels",
            "images",
        )
    }
    points = data["sweep"]["points"]
    kept["sweep_relmse"] = {p["label"]: p["relmse"] for p in points}
    kept["sweep_params"] = [p["params"] for p in points]
    kept["noise_floor"] = data["sweep"]["noise_floor_relmse"]
    kept["total_relmse"] = data["headline"]["total_relmse"]
    kept["fractions"] = data["headline"]["fractions"]
    return kept


def _secondary(results: Path) -> dict[str, dict[str, Any]]:
    """Secondary metrics by sweep label (only the points the timings picked have them)."""
    return {
        p["label"]: p["metrics"] for p in json.loads(results.read_text())["sweep"]["points"] if p["metrics"]
    }


@pytest.fixture(scope="module")
def scenes(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    broken = tmp_path_factory.mktemp("scenes") / "broken.toml"
    broken.write_text(BROKEN)
    return [SCENE, str(broken)]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory: pytest.TempPathFactory, scenes: list[str]) -> Path:
    """The in-process run, through the command line, in an interpreter that must not load Dask."""
    root = tmp_path_factory.mktemp("inprocess")
    argv = [
        "report",
        "--quick",
        "--size",
        "32",
        "--out",
        str(root / "out"),
        "--cache",
        str(root / "cache"),
        "--scenes",
        *scenes,
    ]
    probe = (
        "import json, sys; from localillum_cli.main import main; rc = main(sys.argv[1:]); "
        "print(json.dumps({'rc': rc, 'dask': sorted(m for m in sys.modules "
        "if m.split('.')[0] in ('dask', 'distributed'))}))"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe, *argv],
        capture_output=True,
        text=True,
        env=_env(),
        cwd=root,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    status = json.loads(done.stdout.strip().splitlines()[-1])
    assert status == {"rc": 1, "dask": []}  # rc 1: the broken scene failed, as it should
    return root / "out"


@pytest.fixture(scope="module")
def client() -> Any:
    cluster = start_cluster(2, dashboard_address=":0")
    with distributed.Client(cluster) as connected:
        yield connected
    cluster.close()


def _assert_same_report(out: Path, baseline: Path) -> None:
    ours, theirs = out / SCENE / "results.json", baseline / SCENE / "results.json"
    assert _numbers(ours) == _numbers(theirs)
    a, b = _secondary(ours), _secondary(theirs)
    shared = sorted(set(a) & set(b))
    assert shared  # at least each renderer's most accurate point has them in both runs
    assert {k: a[k] for k in shared} == {k: b[k] for k in shared}
    broken = json.loads((out / "broken" / "results.json").read_text())
    assert broken["status"] == "failed"
    assert broken["error"] == json.loads((baseline / "broken" / "results.json").read_text())["error"]
    index = json.loads((out / "index.json").read_text())
    assert {row["scene"]: row["status"] for row in index["scenes"]} == {SCENE: "ok", "broken": "failed"}
    assert json.loads((out / "stability" / "results.json").read_text())["status"] == "ok"


@pytest.mark.slow
def test_two_workers_give_the_in_process_numbers(
    client: Any, baseline: Path, scenes: list[str], tmp_path: Path
) -> None:
    rc = run_distributed_report(
        quick_config(size=32), scenes, tmp_path / "out", tmp_path / "cache", client=client
    )
    assert rc == 1  # the broken scene is recorded as failed, the batch went on
    _assert_same_report(tmp_path / "out", baseline)
    timings = [
        p["timing"]
        for p in json.loads((tmp_path / "out" / SCENE / "results.json").read_text())["sweep"]["points"]
    ]
    assert {t["host"] for t in timings} == {os.uname().nodename}


@pytest.mark.slow
def test_a_worker_killed_mid_task_is_replaced_and_the_numbers_hold(
    client: Any, baseline: Path, scenes: list[str], tmp_path: Path
) -> None:
    result: dict[str, int] = {}
    run = threading.Thread(
        target=lambda: result.update(
            rc=run_distributed_report(
                quick_config(size=32), scenes, tmp_path / "out", tmp_path / "cache", client=client
            )
        )
    )
    run.start()
    victim = None
    deadline = time.monotonic() + 240
    while victim is None and time.monotonic() < deadline and run.is_alive():
        for address, keys in client.processing().items():
            if any(str(k).startswith(f"finish-{SCENE}") for k in keys):
                victim = address
        time.sleep(0.05)
    assert victim is not None, "the finish task was never seen running"
    time.sleep(0.5)  # the finish task runs for seconds: kill it in the middle
    pid = client.run(os.getpid, workers=[victim])[victim]
    assert pid != os.getpid()
    os.kill(pid, signal.SIGKILL)
    run.join(timeout=300)
    assert not run.is_alive()
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert result["rc"] == 1
    _assert_same_report(tmp_path / "out", baseline)
    client.wait_for_workers(2, timeout=60)  # the nanny started a new worker in its place


@pytest.mark.slow
def test_ctrl_c_stops_the_cluster_and_a_rerun_resumes(client: Any, baseline: Path, tmp_path: Path) -> None:
    cache, out = tmp_path / "cache", tmp_path / "out"
    argv = [
        sys.executable,
        "-m",
        "localillum_cli",
        "report",
        "--quick",
        "--size",
        "32",
        "--workers",
        "2",
        "--scenes",
        SCENE,
        "--out",
        str(out),
        "--cache",
        str(cache),
    ]
    process = subprocess.Popen(
        argv,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=_env(),
        cwd=tmp_path,
        start_new_session=True,
    )
    deadline = time.monotonic() + 240
    while not list(cache.glob("*/*.exr")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.1)
    written = {p: p.stat().st_mtime_ns for p in cache.glob("*/*.exr")}
    assert written, "no reference was written before the deadline"
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr[-3000:]
    assert "Dask dashboard http" in stderr and "tasks (cluster)" in stderr
    assert "the cluster is stopped" in stderr
    assert _group_gone(process.pid, seconds=20.0), _group_members(process.pid)  # no worker left behind
    assert not (out / SCENE / "results.json").exists()
    assert run_distributed_report(quick_config(size=32), [SCENE], out, cache, client=client) == 0
    assert all(p.stat().st_mtime_ns == m for p, m in written.items())  # references reused, not redone
    assert _numbers(out / SCENE / "results.json") == _numbers(baseline / SCENE / "results.json")


def _group_members(group: int) -> list[str]:
    import psutil  # lazy: installed with distributed, needed by this test only

    members = []
    for proc in psutil.process_iter(["pid", "cmdline"]):
        try:
            if os.getpgid(proc.info["pid"]) == group:
                members.append(" ".join(proc.info["cmdline"] or [])[:200])
        except (ProcessLookupError, PermissionError):
            continue
    return members


def _group_gone(group: int, seconds: float) -> bool:
    """Whether every process of the group has exited within ``seconds`` (workers get the nanny's
    4 s to close before it kills them)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            os.killpg(group, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.2)
    return False


def _write_many(scene_name: str, cache: str, barrier: Any, rounds: int) -> None:
    from localillum import scenes as builtin
    from localillum.scenefile import load_scene
    from reference.cache import store_reference
    from reference.render import render_reference

    scene = load_scene(builtin.path(scene_name)).with_camera(width=16, height=16)
    barrier.wait()
    for _ in range(rounds):  # compute the same key again and again, and write it
        store_reference(
            cache, render_reference(scene, "direct", spp=4, seed=3, cache_dir=None, progress=False)
        )


@pytest.mark.slow
def test_concurrent_writers_of_one_cache_key(tmp_path: Path) -> None:
    from localillum import scenes as builtin
    from localillum.scenefile import load_scene
    from reference.cache import CacheWarning, cache_path, load_reference
    from reference.render import render_reference

    scene = load_scene(builtin.path(SCENE)).with_camera(width=16, height=16)
    expected = render_reference(scene, "direct", spp=4, seed=3, cache_dir=None, progress=False)
    context = multiprocessing.get_context("spawn")
    barrier = context.Barrier(3)
    writers = [
        context.Process(target=_write_many, args=(SCENE, str(tmp_path), barrier, 40)) for _ in range(2)
    ]
    for writer in writers:
        writer.start()
    barrier.wait(timeout=120)
    reads = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", CacheWarning)  # a torn file would be a warning: fail on it
        while any(w.is_alive() for w in writers):
            got = load_reference(tmp_path, expected.key, scene)
            if got is not None:
                np.testing.assert_array_equal(got.radiance, expected.radiance)
                reads += 1
    for writer in writers:
        writer.join()
        assert writer.exitcode == 0
    final = load_reference(tmp_path, expected.key, scene)
    assert final is not None and reads > 0
    np.testing.assert_array_equal(final.radiance, expected.radiance)
    np.testing.assert_array_equal(final.variance_of_mean, expected.variance_of_mean)
    assert [p.name for p in cache_path(tmp_path, expected.key).parent.iterdir()] == [f"{expected.key}.exr"]


def test_critical_path_of_a_small_graph() -> None:
    seconds = {"a": 2.0, "b": 5.0, "c": 3.0, "d": 1.0, "e": 4.0}
    deps = {"c": ("a", "b"), "d": ("c",)}
    assert critical_path(seconds, deps) == (9.0, ("b", "c", "d"))
    assert critical_path({}, {}) == (0.0, ())


def test_times_of_several_machines_are_flagged() -> None:
    def point(host: str | None) -> SweepPoint:
        return SweepPoint("rasterizer", f"p {host}", {}, 1.0, 0.1, {}, Timing(1.0, (1.0,), 1, host))

    assert timing_machines_note([point("a"), point("a"), point(None)]) is None
    note = timing_machines_note([point("b"), point("a")])
    assert note is not None and "2 machines (a, b;" in note
