"""The distributed report's task graph (:mod:`comparison.distributed.cluster`), without Dask: which tasks
a report still needs, and, once they ran, what the graph's shape allows.

Per scene::

    reference unshadowed ─┐
    reference direct ─────┤
    reference gi ── inputs ── sweep chunk 1..k ── finish   (finish waits for all of them)

plus one task per stability study (each empirical sweep, each reference noise case), the
Stability page's finish, which waits for them, and the global models page's analysis, which waits
for its scene's finish. A rasterizer sweep chunk holds
:data:`RASTER_CHUNK` configurations, a reference rung is a chunk of its own; every chunk is timed
(``TaskSpec.timed``: it asks for the worker resource :data:`TIMING_RESOURCE`).

The measured graph (:func:`summarise_graph`): total work (the sum of the task seconds), the
critical path (:func:`critical_path`) and, for a given number of workers, the wall time of a
greedy list schedule of the same durations (:func:`simulated_makespan`).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from localillum.hashing import stable_hash
from localillum.scenefile import load_scene

from ..report.cache import cache_entry
from ..report.run import environment
from ..report.scene import References, SceneJob, scene_inputs_hash, sweep_cache_file
from ..report.stability import stability_inputs, stability_study_names
from ..results.files import read_json
from ..results.layout import STABILITY_DIR
from ..site.global_models_page import global_models_job
from ..study.config import ReportConfig
from ..study.variants import resized_scene
from ..sweep.cost import engine_for
from ..sweep.measure import SweepItem, sweep_cache_points, sweep_items
from .tasks import (
    TaskOutcome,
    finish_task,
    global_models_task,
    inputs_task,
    reference_task,
    stability_study_task,
    stability_task,
    sweep_task,
)

__all__ = [
    "RASTER_CHUNK",
    "TIMING_RESOURCE",
    "Dep",
    "GraphSummary",
    "TaskSpec",
    "critical_path",
    "report_graph",
    "simulated_makespan",
    "summarise_graph",
]

#: The worker resource a timed task asks for (one unit; every worker has one).
TIMING_RESOURCE = "timing"
#: Rasterizer sweep configurations per task (a reference rung is a task of its own).
RASTER_CHUNK = 4


@dataclass(frozen=True)
class TaskSpec:
    """One task of the graph: ``function(*args)`` run by :func:`comparison.distributed.tasks.run_task`;
    an argument that is a :class:`Dep` is replaced by that task's outcome (also inside tuples).
    scene: the job name it belongs to (None: the Stability page). timed: needs ``timing``."""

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
    job: SceneJob,
    scene: Any,
    config: ReportConfig,
    cache_dir: Path,
    inputs_hash: str,
    sweep_done: bool,
    run_id: str,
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
                (job, config, cache_dir, inputs_hash, chunk, inputs),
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


def _stability_tasks(config: ReportConfig, cache_dir: Path, inputs_hash: str, run_id: str) -> list[TaskSpec]:
    """One task per stability study, then the page's finish (an unknown study name: the finish
    alone, whose report_stability records the error the in-process run records)."""
    try:
        names = stability_study_names(config)
    except ValueError:
        names = []
    studies = [
        TaskSpec(
            f"stability {name}-{run_id}",
            stability_study_task,
            (config, cache_dir, inputs_hash, name),
            (),
            None,
        )
        for name in names
    ]
    done = tuple(Dep(s.key) for s in studies)
    finish = TaskSpec(
        f"stability-{run_id}",
        stability_task,
        (config, cache_dir, inputs_hash, done),
        tuple(d.key for d in done),
        None,
    )
    return [*studies, finish]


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
    """Every task a report still needs, a task after those it waits for (finished scenes and
    unloadable scenes have none: the client's :func:`comparison.report.run.run_report` pass reuses the
    first and records the second). The stability studies come last: tasks submitted earlier run
    first when several are ready, so the scenes' chains (references, inputs, sweep, finish) start
    at once and the independent studies fill the workers a chain leaves idle at the end."""
    env = environment()
    info = References(cache_dir, progress=False).info()
    tasks = []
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
        sweep_done = (
            sweep_cache_points(
                sweep_cache_file(cache_dir, inputs_hash), engine_for(config.cost_engine).describe()
            )
            is not None
        )
        tasks += _scene_tasks(job, scene, config, cache_dir, inputs_hash, sweep_done, run_id)
    chosen = global_models_job(jobs)
    if chosen is not None:
        finish = next((t for t in tasks if t.scene == chosen[0].name and t.function is finish_task), None)
        tasks.append(
            TaskSpec(
                f"global models-{run_id}",
                global_models_task,
                (chosen[0], config, cache_dir, Dep(finish.key) if finish else None),
                (finish.key,) if finish else (),
                None,
            )
        )
    stability_hash = stable_hash(stability_inputs(config, env, info))
    if not _finished(SceneJob(STABILITY_DIR, None), stability_hash, out, cache_dir):
        tasks += _stability_tasks(config, cache_dir, stability_hash, run_id)
    return tasks


@dataclass(frozen=True)
class GraphSummary:
    """The run's task graph measured: total work (sum of task seconds), the critical path (the
    longest chain of dependent tasks, its seconds and keys), the speed-up no number of workers
    can beat (total / critical), and ``makespans``: workers -> seconds of a greedy schedule of the
    measured durations on that many single-task workers (:func:`simulated_makespan`)."""

    tasks: int
    total_seconds: float
    critical_seconds: float
    critical_keys: tuple[str, ...]
    hosts: tuple[str, ...] = field(default=())
    makespans: tuple[tuple[int, float], ...] = field(default=())

    @property
    def achievable_speedup(self) -> float:
        return self.total_seconds / self.critical_seconds if self.critical_seconds > 0 else math.inf

    def speedup_on(self, workers: int) -> float:
        """total work / the simulated wall time on ``workers`` workers (inf for an empty graph)."""
        span = dict(self.makespans).get(workers)
        if span is None:
            raise KeyError(f"no simulated schedule for {workers} workers (have {dict(self.makespans)})")
        return self.total_seconds / span if span > 0 else math.inf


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


def simulated_makespan(
    seconds: Mapping[str, float], deps: Mapping[str, Sequence[str]], workers: int
) -> float:
    """Wall seconds of the DAG on ``workers`` workers that run one task at a time: a greedy list
    schedule (a free worker takes the ready task with the longest path to the end; no transfer
    or start-up costs). Bounded below by max(critical path, total / workers).

    seconds: task key -> duration (s, >= 0); deps: task key -> the keys it waits for.
    """
    if workers < 1:
        raise ValueError(f"simulated_makespan: expected >= 1 workers, got {workers}")
    users: dict[str, list[str]] = {k: [] for k in seconds}
    waiting = {k: len(deps.get(k, ())) for k in seconds}
    for key in seconds:
        for d in deps.get(key, ()):
            users[d].append(key)
    tail: dict[str, float] = {}

    def rest(key: str) -> float:  # the longest path from the start of key to the end
        if key not in tail:
            tail[key] = seconds[key] + max((rest(u) for u in users[key]), default=0.0)
        return tail[key]

    ready = [(-rest(k), k) for k in seconds if waiting[k] == 0]
    heapq.heapify(ready)
    running: list[tuple[float, str]] = []
    now = 0.0
    while ready or running:
        while ready and len(running) < workers:
            _, key = heapq.heappop(ready)
            heapq.heappush(running, (now + seconds[key], key))
        now, key = heapq.heappop(running)
        for user in users[key]:
            waiting[user] -= 1
            if waiting[user] == 0:
                heapq.heappush(ready, (-rest(user), user))
    return now


def summarise_graph(
    specs: Mapping[str, TaskSpec], outcomes: Mapping[str, TaskOutcome], workers: Sequence[int] = (2, 4)
) -> GraphSummary:
    """The :class:`GraphSummary` of a finished run, with simulated schedules on ``workers``."""
    seconds = {k: outcomes[k].seconds for k in specs}
    deps = {k: s.deps for k, s in specs.items()}
    total = sum(seconds.values())
    critical, keys = critical_path(seconds, deps)
    hosts = tuple(sorted({o.host for o in outcomes.values() if o.host != "?"}))
    spans = tuple((n, simulated_makespan(seconds, deps, n)) for n in workers)
    return GraphSummary(len(specs), total, critical, keys, hosts, spans)
