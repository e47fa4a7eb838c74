"""``localillum report --workers N`` / ``--scheduler ADDRESS``: the report's tasks on Dask.

The in-process run (:func:`comparison.report.run_report`) stays the default and never imports
Dask; the command line imports this module only for ``--workers`` or ``--scheduler``.

The task graph (:mod:`comparison.report_tasks` says what each task does), per scene::

    reference unshadowed ─┐
    reference direct ─────┤
    reference gi ── inputs ── sweep chunk 1..k ── finish   (finish waits for all of them)

plus one stability task. A rasterizer sweep chunk holds :data:`RASTER_CHUNK` configurations, a
reference rung is a chunk of its own; every chunk is timed, so it asks for the worker resource
``timing`` (each worker has ``timing=1``): one timed task per worker at a time, never next to
another task of the same worker. Each time records the machine that measured it
(:class:`comparison.timing.Timing` ``host``); a scene page whose sweep times come from several
machines says so (:func:`comparison.analysis.timing_machines_note`). Workers of one machine still
share its cores: on a 2-core machine with 2 workers the times are those of a loaded machine.

Faults: a worker that dies (killed, out of memory) has its running task rescheduled on another
worker by the scheduler (Dask's ``distributed.scheduler.allowed-failures``, default 3 deaths per
task); references are rendered with explicit seeds and the rasterizer is deterministic, so the
numbers do not change. A scene that raises is recorded as failed, the others go on. Ctrl-C
cancels the tasks and closes the cluster; a re-run resumes from the cache (finished scenes and
every reference already written are reused).

One cache for every worker: references, sweep entries and finished folders go to the cache
directory given to :func:`run_distributed_report` (``--cache``, else ``$LOCALILLUM_CACHE``, else
``~/.cache/localillum``), a path sent to each task as it is. On a cluster of several machines it
must be a shared filesystem mounted at the same path on all of them (NFS, Lustre, ...); writes
are atomic renames, so two workers computing the same entry is harmless (the second rename wins
with identical bytes). The output folder is written by the client only.
"""

from __future__ import annotations

import math
import sys
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

# This module is the Dask part of the report: it imports Dask at the top, and is itself imported
# lazily (localillum_cli.main, only for --workers/--scheduler), so the default run never loads it.
from distributed import Client, Future, LocalCluster, as_completed

from localillum.hashing import stable_hash
from localillum.scenefile import load_scene

from .analysis import SweepItem, sweep_cache_points, sweep_items
from .config import ReportConfig
from .report import (
    References,
    ReportError,
    SceneJob,
    default_cache,
    environment,
    resolve_scenes,
    run_report,
    scene_inputs_hash,
    sweep_cache_file,
)
from .report_layout import STABILITY_DIR
from .report_results import SceneResult
from .report_tasks import (
    TaskOutcome,
    finish_task,
    inputs_task,
    reference_task,
    run_task,
    stability_task,
    sweep_task,
)
from .results import read_json
from .scene_cache import cache_entry
from .scene_variants import resized_scene
from .stability_report import stability_inputs

__all__ = [
    "RASTER_CHUNK",
    "TIMING_RESOURCE",
    "GraphSummary",
    "TaskSpec",
    "critical_path",
    "report_graph",
    "run_distributed_report",
    "start_cluster",
]

#: The worker resource a timed task asks for (one unit; every worker has one).
TIMING_RESOURCE = "timing"
#: Rasterizer sweep configurations per task (a reference rung is a task of its own).
RASTER_CHUNK = 4


@dataclass(frozen=True)
class TaskSpec:
    """One task of the graph: ``function(*args)`` run by :func:`run_task`; an argument that is a
    key of another task (``deps``) is replaced by that task's outcome (also inside tuples).
    scene: the job name it belongs to (None: the stability task). timed: needs ``timing``."""

    key: str
    function: Callable[..., Any]
    args: tuple[Any, ...]
    deps: tuple[str, ...]
    scene: str | None
    timed: bool = False


@dataclass(frozen=True)
class Dep:
    """A reference to another task's outcome inside a :class:`TaskSpec`'s arguments."""

    key: str


def _chunks(items: Sequence[SweepItem]) -> list[tuple[SweepItem, ...]]:
    raster = [i for i in items if i.renderer == "rasterizer"]
    chunks = [tuple(raster[k : k + RASTER_CHUNK]) for k in range(0, len(raster), RASTER_CHUNK)]
    return chunks + [(i,) for i in items if i.renderer != "rasterizer"]


def _scene_tasks(
    job: SceneJob, scene: Any, config: ReportConfig, cache_dir: Path, sweep_done: bool, run_id: str
) -> list[TaskSpec]:
    """The tasks of one scene (module docstring); without the sweep when its cache entry exists."""

    def key(stage: str) -> str:
        return f"{stage}-{job.name}-{run_id}"

    refs = [
        TaskSpec(
            key(f"reference {integrator}"),
            reference_task,
            (job, config, cache_dir, integrator, spp),
            (),
            job.name,
        )
        for integrator, spp in (
            ("gi", config.gi_spp),
            ("direct", config.direct_spp),
            ("unshadowed", config.unshadowed_spp),
        )
    ]
    tasks = list(refs)
    inputs: Dep | None = None
    chunks: list[Dep] = []
    if not sweep_done:
        inputs_spec = TaskSpec(
            key("inputs"), inputs_task, (job, config, cache_dir, Dep(refs[0].key)), (refs[0].key,), job.name
        )
        tasks.append(inputs_spec)
        inputs = Dep(inputs_spec.key)
        for n, chunk in enumerate(_chunks(sweep_items(scene, config))):
            spec = TaskSpec(
                key(f"sweep {n}"),
                sweep_task,
                (job, config, cache_dir, chunk, inputs),
                (inputs.key,),
                job.name,
                timed=True,
            )
            tasks.append(spec)
            chunks.append(Dep(spec.key))
    waits = tuple(Dep(t.key) for t in refs)
    tasks.append(
        TaskSpec(
            key("finish"),
            finish_task,
            (job, config, cache_dir, inputs, tuple(chunks), waits),
            tuple(d.key for d in (*chunks, *waits)) + ((inputs.key,) if inputs else ()),
            job.name,
        )
    )
    return tasks


def _finished(job: SceneJob, inputs_hash: str, out: Path, cache_dir: Path) -> bool:
    """Whether the scene is finished in ``out`` or the cache (run_report then reuses it)."""
    for folder in (out / job.name, cache_entry(cache_dir, inputs_hash)):
        data = read_json(folder / "results.json") if folder is not None else None
        if data and data.get("status") == "ok" and data.get("inputs_hash") == inputs_hash:
            return True
    return False


def report_graph(
    config: ReportConfig, jobs: Sequence[SceneJob], out: Path, cache_dir: Path, run_id: str
) -> list[TaskSpec]:
    """Every task a report still needs (finished scenes and unloadable scenes have none: the
    client's :func:`run_report` pass reuses the first and records the second)."""
    env = environment()
    info = References(cache_dir, progress=False).info()
    tasks = []
    stability = STABILITY_DIR
    if not _finished(
        SceneJob(stability, None), stable_hash(stability_inputs(config, env, info)), out, cache_dir
    ):
        tasks.append(TaskSpec(f"stability-{run_id}", stability_task, (config, cache_dir), (), None))
    for job in jobs:
        if job.path is None:
            continue
        try:
            scene = resized_scene(load_scene(job.path), config.size)
        except Exception:  # recorded by the in-process pass, which fails the same way
            continue
        inputs_hash = scene_inputs_hash(job.name, scene, config, env, info)
        if _finished(job, inputs_hash, out, cache_dir):
            continue
        sweep_done = sweep_cache_points(sweep_cache_file(cache_dir, inputs_hash)) is not None
        tasks += _scene_tasks(job, scene, config, cache_dir, sweep_done, run_id)
    return tasks


@dataclass(frozen=True)
class GraphSummary:
    """The run's task graph measured: total work (sum of task seconds), the critical path (the
    longest chain of dependent tasks, its seconds and keys) and the speed-up no number of workers
    can beat, total / critical."""

    tasks: int
    total_seconds: float
    critical_seconds: float
    critical_keys: tuple[str, ...]
    hosts: tuple[str, ...] = field(default=())

    @property
    def achievable_speedup(self) -> float:
        return self.total_seconds / self.critical_seconds if self.critical_seconds > 0 else math.inf


def critical_path(
    seconds: Mapping[str, float], deps: Mapping[str, Sequence[str]]
) -> tuple[float, tuple[str, ...]]:
    """Longest path through a DAG: (its summed ``seconds``, its keys from first to last).

    seconds: task key -> duration (s, >= 0); deps: task key -> the keys it waits for (every key
    of seconds appears; unknown dependencies raise KeyError).
    """
    finish: dict[str, float] = {}
    before: dict[str, str | None] = {}

    def visit(key: str) -> float:
        if key not in finish:
            prior = [(visit(d), d) for d in deps.get(key, ())]
            best = max(prior) if prior else (0.0, None)
            finish[key], before[key] = best[0] + seconds[key], best[1]
        return finish[key]

    for key in seconds:
        visit(key)
    if not finish:
        return 0.0, ()
    top = max(finish, key=lambda k: finish[k])
    end = finish[top]
    last: str | None = top
    path = []
    while last is not None:
        path.append(last)
        last = before[last]
    return end, tuple(reversed(path))


def start_cluster(workers: int, dashboard_address: str | None = ":8787") -> LocalCluster:
    """A local cluster of ``workers`` single-threaded worker processes, each with one ``timing``."""
    if workers < 1:
        raise ReportError(f"--workers: expected >= 1 worker processes, got {workers}")
    return LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        resources={TIMING_RESOURCE: 1},
        dashboard_address=dashboard_address,
    )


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


def summarise_graph(specs: Mapping[str, TaskSpec], outcomes: Mapping[str, TaskOutcome]) -> GraphSummary:
    """The :class:`GraphSummary` of a finished run."""
    seconds = {k: outcomes[k].seconds for k in specs}
    total = sum(seconds.values())
    critical, keys = critical_path(seconds, {k: s.deps for k, s in specs.items()})
    hosts = tuple(sorted({o.host for o in outcomes.values() if o.host != "?"}))
    return GraphSummary(len(specs), total, critical, keys, hosts)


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
) -> int:
    """:func:`comparison.report.run_report` with the scenes' stages as tasks on a Dask cluster:
    ``workers`` local worker processes, or the scheduler at ``scheduler``, or an existing
    ``client``. Same output and return value as the in-process run (module docstring)."""
    if sum(x is not None for x in (workers, scheduler, client)) != 1:
        raise ReportError("give exactly one of --workers N and --scheduler ADDRESS")
    out, cache_dir = Path(out), Path(cache) if cache is not None else default_cache()
    started = time.perf_counter()
    own_cluster = start_cluster(workers, dashboard_address) if workers is not None else None
    own_client = None
    if client is None:
        own_client = client = Client(own_cluster if own_cluster is not None else scheduler)
    futures: dict[str, Future] = {}
    try:
        _check_resources(client)
        print(
            f"localillum report: Dask dashboard {client.dashboard_link} ({len(client.nthreads())} workers, "
            f"{time.perf_counter() - started:.1f} s to connect)",
            file=sys.stderr,
        )
        jobs = [
            replace(j, name=f"{j.name}_scene") if j.name == STABILITY_DIR else j
            for j in resolve_scenes(scenes)
        ]
        tasks = report_graph(config, jobs, out, cache_dir, uuid.uuid4().hex[:8])
        print(
            f"localillum report: {len(tasks)} tasks planned ({time.perf_counter() - started:.1f} s)",
            file=sys.stderr,
        )
        specs = {t.key: t for t in tasks}
        futures = _submit(client, tasks)
        outcomes = _collect(futures, specs)
        summary = summarise_graph(specs, outcomes)
    except KeyboardInterrupt:
        client.cancel(list(futures.values()))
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
    print(
        f"localillum report: task graph: {summary.tasks} tasks, total work {summary.total_seconds:.1f} s, "
        f"critical path {summary.critical_seconds:.1f} s ({len(summary.critical_keys)} tasks: "
        f"{' -> '.join(k.rsplit('-', 1)[0] for k in summary.critical_keys)}), achievable speed-up "
        f"{summary.achievable_speedup:.2f}x; cluster wall {computed:.1f} s on "
        f"{', '.join(summary.hosts) or '-'}",
        file=sys.stderr,
    )
    status = run_report(
        config, scenes, out, cache_dir, computed=_scene_results(jobs, specs, outcomes, config)
    )
    print(
        f"localillum report: {time.perf_counter() - started:.1f} s in all with the cluster", file=sys.stderr
    )
    return status
