"""Issue 23: ``report --workers N`` stops on SIGTERM whenever it arrives, while the local cluster
starts or while it runs: exit 130, one line, no traceback (Dask's exit hook used to fail on a
half-started cluster), and no worker process left behind. (The Mitsuba variant probe, a short subprocess of the
planning thread, may still finish after the exit.)"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[2]


def _workers(pid: int) -> list[int]:
    """The worker processes (multiprocessing children: Dask's nannies) of process ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                command = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if int(fields[1]) == pid and b"multiprocessing.spawn" in command:
                found.append(int(entry.name))
    return found


@pytest.mark.slow
@pytest.mark.parametrize("delay", [1.5, 4.0], ids=["while_starting", "later"])
def test_sigterm_stops_the_local_cluster_without_a_traceback(tmp_path: Path, delay: float) -> None:
    workers = min(4, 2 * (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 2))
    env = dict(os.environ, PYTHONPATH=str(ROOT), LOCALILLUM_CACHE=str(tmp_path / "cache"))
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "localillum_cli",
            "report",
            "--quick",
            "--size",
            "24",
            "--scenes",
            str(ROOT / "scenes" / "lambert_sphere.toml"),
            "--workers",
            str(workers),
            "--out",
            str(tmp_path / "out"),
            "--cache",
            str(tmp_path / "cache"),
        ],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(delay)
    children = _workers(process.pid)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    assert "localillum report: interrupted" in err.splitlines()
    deadline = time.monotonic() + 15.0
    alive = children
    while alive and time.monotonic() < deadline:
        time.sleep(0.5)
        alive = [pid for pid in children if Path(f"/proc/{pid}").exists()]
    assert alive == [], f"worker processes left: {alive}"


@pytest.mark.slow
def test_a_signal_while_the_cluster_starts_is_held_until_it_can_be_closed() -> None:
    # In-process and deterministic: SIGTERM 0.2 s into start_cluster (which takes seconds to
    # spawn its workers), with the command line's handler (SIGTERM raised as KeyboardInterrupt).
    import multiprocessing
    import threading

    from comparison.distributed.cluster import start_cluster

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGTERM))
    started = time.monotonic()
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            start_cluster(2, dashboard_address=None)
    finally:
        timer.cancel()
        signal.signal(signal.SIGTERM, previous)
    assert time.monotonic() - started > 0.2  # the signal came while it started
    deadline = time.monotonic() + 15.0
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert multiprocessing.active_children() == []  # the cluster was closed, not abandoned
