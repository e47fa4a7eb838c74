"""``localillum report --workers N`` / ``--scheduler ADDRESS``: the report's tasks on Dask.

The in-process run (:func:`comparison.report.run.run_report`) stays the default and never imports
Dask; the command line imports this module only for ``--workers`` or ``--scheduler``.

The task graph (:mod:`comparison.distributed.task_graph`; :mod:`comparison.distributed.tasks` says what each task
does): per scene its references, the sweep's inputs, its sweep chunks and its finish, plus one
task per stability study and the Stability page's finish. Every sweep chunk is timed, so it asks
for the worker resource ``timing`` (each worker has ``timing=1``): one timed task per worker at a
time, never next to another task of the same worker. Each time records the machine that measured
it (:class:`comparison.sweep.timing.Timing` ``host``); a scene page whose sweep times come from several
machines says so (:func:`comparison.sweep.measure.timing_machines_note`).

Threads: a worker runs one task at a time, and that task's rasterizer (``RenderSettings.threads``
0: ``$LOCALILLUM_THREADS``, :func:`localillum.parallel.thread_count`) and Dr.Jit use
``cores // workers on that machine`` threads (:class:`WorkerThreads`, applied to every worker,
also one the nanny restarts), so that N workers on one machine do not each start a thread per
core; BLAS/OpenMP get one thread from Dask's nanny. The same plugin imports Mitsuba and selects the
variant on all workers at once, before the first task. Workers of one machine still share its
cores: on a 2-core machine with 2 workers the times are those of a loaded machine.

Faults: a worker that dies (killed, out of memory) has its running task rescheduled on another
worker by the scheduler (Dask's ``distributed.scheduler.allowed-failures``, default 3 deaths per
task); references are rendered with explicit seeds and the rasterizer is deterministic, so the
numbers do not change. A scene that raises is recorded as failed, the others go on. Ctrl-C
cancels the tasks and closes the cluster; a re-run resumes from the cache (finished scenes, every
reference already written, every finished sweep chunk and stability study are reused).

One cache for every worker: references, sweep entries, checkpoints and finished folders go to the
cache directory given to :func:`run_distributed_report` (``--cache``, else ``$LOCALILLUM_CACHE``,
else ``~/.cache/localillum``), a path sent to each task as it is. On a cluster of several machines
it must be a shared filesystem mounted at the same path on all of them (NFS, Lustre, ...); writes
are atomic renames, so two workers computing the same entry is harmless (the second rename wins
with identical bytes). The output folder is written by the client only.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

# This module is the Dask part of the report: it imports Dask at the top, and is itself imported
# lazily (localillum_cli.main, only for --workers/--scheduler), so the default run never loads it.
from distributed import Client, Future, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin

from localillum.parallel import THREADS_ENV

from ..measures.baseline import BaselineError, check_baseline_dir
from ..report.run import ReportError, default_cache, environment, resolve_scenes, run_report
from ..report.scene import SceneJob
from ..results.layout import STABILITY_DIR
from ..results.scene import SceneResult
from ..study.config import ReportConfig
from .task_graph import (
    RASTER_CHUNK,
    TIMING_RESOURCE,
    Dep,
    GraphSummary,
    TaskSpec,
    critical_path,
    report_graph,
    simulated_makespan,
    summarise_graph,
)
from .tasks import TaskOutcome, configure_worker, finish_task, global_models_task, run_task

__all__ = [
    "RASTER_CHUNK",
    "TIMING_RESOURCE",
    "WORKERS_PER_CORE",
    "GraphSummary",
    "TaskSpec",
    "WorkerThreads",
    "check_workers",
    "critical_path",
    "local_worker_limit",
    "report_graph",
    "run_distributed_report",
    "simulated_makespan",
    "start_cluster",
    "summarise_graph",
]


class WorkerThreads(WorkerPlugin):
    """Per worker: threads = max(1, its cores // the workers on its machine), for the rasterizer
    and Dr.Jit (:func:`comparison.distributed.tasks.configure_worker`, which also warms Mitsuba up).

    per_host: host (IP) -> workers there, as counted by the client when it registers the plugin;
    a worker on a host it did not count takes all its cores. threads: a count for every worker
    instead (the client's ``$LOCALILLUM_THREADS``, when the user set it)."""

    name = "localillum-threads"

    def __init__(self, per_host: Mapping[str, int], threads: int | None = None):
        self.per_host = dict(per_host)
        self.threads = threads

    def setup(self, worker: Any) -> None:
        host = worker.address.split("://")[-1].rsplit(":", 1)[0].strip("[]")  # IPv6: [::1]:port
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        configure_worker(self.threads or max(1, cores // max(1, self.per_host.get(host, 1))))


def _configure_workers(client: Client) -> None:
    """Register :class:`WorkerThreads` (it runs on every worker at once and is awaited)."""
    per_host: dict[str, int] = {}
    for info in client.scheduler_info(n_workers=-1)["workers"].values():
        per_host[info["host"]] = per_host.get(info["host"], 0) + 1
    forced = os.environ.get(THREADS_ENV, "").strip()
    client.register_plugin(
        WorkerThreads(per_host, int(forced) if forced.isdigit() and int(forced) > 0 else None)
    )


#: Local worker processes per core at most (``--workers``): more only queue on the same cores
#: (and each process holds its own Mitsuba); a larger cluster is one ``--scheduler`` away.
WORKERS_PER_CORE = 4


def local_worker_limit() -> int:
    """The most worker processes :func:`start_cluster` starts on this machine."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return WORKERS_PER_CORE * max(1, cores)


def check_workers(workers: int) -> None:
    """Refuse a worker count outside 1..:func:`local_worker_limit` (ReportError, one line)."""
    limit = local_worker_limit()
    if not 1 <= workers <= limit:
        raise ReportError(
            f"--workers {workers}: expected 1..{limit} local worker processes ({WORKERS_PER_CORE} per "
            "core of this machine); for a larger cluster start the workers yourself and give --scheduler"
        )


def start_cluster(workers: int, dashboard_address: str | None = ":8787") -> LocalCluster:
    """A local cluster of ``workers`` single-threaded worker processes, each with one ``timing``.

    SIGINT/SIGTERM while the cluster starts: Dask cannot close a half-started cluster (its
    workers are still spawning, and its own exit hook fails on them with a traceback), so the
    signal is held until the cluster is up (a few seconds: the count is bounded by
    :func:`check_workers`), then the cluster is closed and the interrupt raised."""
    check_workers(workers)
    with _deferred_interrupts() as received:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            resources={TIMING_RESOURCE: 1},
            dashboard_address=dashboard_address,
        )
    if received:
        _silence_logs()
        cluster.close()
        raise KeyboardInterrupt
    return cluster


@contextlib.contextmanager
def _deferred_interrupts() -> Iterator[list[int]]:
    """Note SIGINT and SIGTERM instead of acting on them (main thread only); yields the list of
    the signals received. Child processes started meanwhile get the default dispositions (a
    Python handler is not inherited across exec), so they can still be stopped."""
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def note(signum: int, frame: Any) -> None:
        received.append(signum)

    previous = {number: signal.signal(number, note) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield received
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def _silence_logs() -> None:
    """Run on a worker being shut down after an interrupt: its heartbeats to the closing
    scheduler fail, and their tracebacks would only fill the user's terminal."""
    import logging

    for name in ("distributed", "asyncio", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def _quiet_shutdown(client: Client) -> None:
    """Silence Dask's logs on the workers and here before the cluster closes on an interrupt."""
    _silence_logs()
    with contextlib.suppress(Exception):  # a worker that is already gone has nothing left to say
        client.run(_silence_logs)


def _check_resources(client: Client) -> None:
    workers = client.scheduler_info(n_workers=-1)["workers"]
    if not any(w.get("resources", {}).get(TIMING_RESOURCE, 0) >= 1 for w in workers.values()):
        address = client.scheduler.address if client.scheduler is not None else "?"
        raise ReportError(
            f"scheduler {address}: no worker has the {TIMING_RESOURCE!r} "
            f"resource, so the timed sweep tasks could never run; start the workers with "
            f"`dask worker {address} --nthreads 1 --resources {TIMING_RESOURCE}=1`"
        )


def _submit(client: Client, tasks: Sequence[TaskSpec]) -> dict[str, Future]:
    futures: dict[str, Future] = {}

    def resolve(value: Any) -> Any:
        if isinstance(value, Dep):
            return futures[value.key]
        if isinstance(value, tuple):
            return tuple(resolve(v) for v in value)
        return value

    for spec in tasks:  # in dependency order: _scene_tasks lists a task after its inputs
        futures[spec.key] = client.submit(
            run_task,
            spec.function,
            *resolve(spec.args),
            key=spec.key,
            pure=False,
            resources={TIMING_RESOURCE: 1} if spec.timed else None,
        )
    return futures


def _progress(total: int) -> Any:
    # lazy: tqdm draws the bar of a run only
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="tasks (cluster)", unit="task", file=sys.stderr, dynamic_ncols=True)


def _collect(futures: Mapping[str, Future], specs: Mapping[str, TaskSpec]) -> dict[str, TaskOutcome]:
    """Wait for every task, counting them on one progress bar; a task the cluster could not run
    (its workers kept dying) becomes a failed outcome."""
    outcomes: dict[str, TaskOutcome] = {}
    bar = _progress(len(futures))
    try:
        for future in as_completed(list(futures.values())):
            try:
                outcome = future.result()
            except Exception as error:  # e.g. distributed.KilledWorker after allowed-failures deaths
                outcome = TaskOutcome(None, f"{type(error).__name__}: {error}", 0.0, "?", 0)
            outcomes[future.key] = outcome
            bar.update(1)
            bar.set_postfix_str(future.key.rsplit("-", 1)[0])
    finally:
        bar.close()
    return outcomes


def _scene_results(
    jobs: Sequence[SceneJob],
    specs: Mapping[str, TaskSpec],
    outcomes: Mapping[str, TaskOutcome],
    config: ReportConfig,
) -> dict[str, SceneResult]:
    results: dict[str, SceneResult] = {}
    for job in jobs:
        finish = next(
            (k for k, s in specs.items() if s.scene == job.name and s.function is finish_task), None
        )
        if finish is None:
            continue
        outcome = outcomes[finish]
        if outcome.ok and isinstance(outcome.value, SceneResult):
            results[job.name] = outcome.value
        else:
            results[job.name] = SceneResult(
                scene=job.name,
                source=str(job.path) if job.path else None,
                status="failed",
                versions=environment(),
                config=config.to_dict(),
                error=f"the cluster could not run the scene: {outcome.error}",
                traceback=outcome.error,
            )
    return results


def _summary_line(summary: GraphSummary, wall: float) -> str:
    chain = " -> ".join(k.rsplit("-", 1)[0] for k in summary.critical_keys)
    spans = "; ".join(
        f"{n} workers {span:.1f} s ({summary.speedup_on(n):.2f}x)" for n, span in summary.makespans
    )
    return (
        f"localillum report: task graph: {summary.tasks} tasks, total work {summary.total_seconds:.1f} s, "
        f"critical path {summary.critical_seconds:.1f} s ({len(summary.critical_keys)} tasks: {chain}); "
        f"achievable speed-up total/critical {summary.achievable_speedup:.2f}x; a greedy schedule of "
        f"these task times: {spans or '-'}; cluster wall {wall:.1f} s on {', '.join(summary.hosts) or '-'}"
    )


def run_distributed_report(
    config: ReportConfig,
    scenes: Sequence[str] | None,
    out: str | Path,
    cache: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Client | None = None,
    dashboard_address: str | None = ":8787",
    baseline: str | Path | None = None,
) -> int:
    """:func:`comparison.report.run.run_report` with the scenes' stages as tasks on a Dask cluster:
    ``workers`` local worker processes, or the scheduler at ``scheduler``, or an existing
    ``client``. Same output and return value as the in-process run (module docstring), and the
    same ``baseline`` comparison (the baseline folder is checked before the cluster starts)."""
    if sum(x is not None for x in (workers, scheduler, client)) != 1:
        raise ReportError("give exactly one of --workers N and --scheduler ADDRESS")
    if workers is not None:
        check_workers(workers)
    if baseline is not None:
        try:
            check_baseline_dir(Path(baseline), Path(out))
        except BaselineError as error:
            raise ReportError(str(error)) from None
    out, cache_dir = Path(out), Path(cache) if cache is not None else default_cache()
    started = time.perf_counter()
    jobs = [
        replace(j, name=f"{j.name}_scene") if j.name == STABILITY_DIR else j for j in resolve_scenes(scenes)
    ]
    # The plan (loading every scene, hashing its inputs, probing the Mitsuba variant) is made on
    # this process while the workers start and warm up in theirs.
    planner = ThreadPoolExecutor(max_workers=1, thread_name_prefix="localillum-plan")
    plan = planner.submit(report_graph, config, jobs, out, cache_dir, uuid.uuid4().hex[:8])
    planner.shutdown(wait=False)
    own_cluster = own_client = None
    futures: dict[str, Future] = {}
    try:
        own_cluster = start_cluster(workers, dashboard_address) if workers is not None else None
        if client is None:
            own_client = client = Client(own_cluster if own_cluster is not None else scheduler)
        _check_resources(client)
        _configure_workers(client)
        print(
            f"localillum report: Dask dashboard {client.dashboard_link} ({len(client.nthreads())} workers, "
            f"{time.perf_counter() - started:.1f} s to connect and warm up)",
            file=sys.stderr,
        )
        tasks = plan.result()
        print(
            f"localillum report: {len(tasks)} tasks planned ({time.perf_counter() - started:.1f} s)",
            file=sys.stderr,
        )
        specs = {t.key: t for t in tasks}
        futures = _submit(client, tasks)
        outcomes = _collect(futures, specs)
        summary = summarise_graph(specs, outcomes)
    except KeyboardInterrupt:
        if client is not None:
            client.cancel(list(futures.values()))
            _quiet_shutdown(client)
        print(
            "localillum report: interrupted; the cluster is stopped, a re-run resumes from the cache",
            file=sys.stderr,
        )
        raise
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
    computed = time.perf_counter() - started
    print(_summary_line(summary, computed), file=sys.stderr)
    analysed = next(
        (o.value for k, o in outcomes.items() if specs[k].function is global_models_task and o.ok), None
    )
    status = run_report(
        config,
        scenes,
        out,
        cache_dir,
        computed=_scene_results(jobs, specs, outcomes, config),
        global_models=analysed,
        baseline=baseline,
    )
    print(
        f"localillum report: {time.perf_counter() - started:.1f} s in all with the cluster", file=sys.stderr
    )
    return status
