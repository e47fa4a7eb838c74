"""The tasks of a distributed report (:mod:`comparison.distributed.cluster`), without Dask.

Each task is a module-level function of picklable arguments that can run alone on any worker
process of any machine that sees the same cache directory: the unit of work is one stage of one
scene that does not need the others' memory.

=============  ========================================================  =====================
task           what it does                                              sends back
=============  ========================================================  =====================
reference      one converged reference (integrator at its spp) into the  its cache key
               reference cache (an EXR, written atomically)
inputs         the GI reference (read from the cache) and the emitter    (H, W, 3) float64,
               mask the sweep points are measured against                (H, W) bool or None
sweep          one chunk of timed sweep configurations (rasterizer       (SweepPoint, (H, W, 3)
               settings or reference rungs), one timed task per worker   image) per item
               at a time (the ``timing`` worker resource); the chunk is
               checkpointed in the cache, so a re-run after Ctrl-C
               resumes mid-scene
finish         secondary metrics of the sweep into the sweep cache,      the typed SceneResult
               then :func:`comparison.report.scene.report_scene` (every
               reference and the sweep are cache hits) into a scratch
               folder; the finished folder is kept in the cache
stability      one study of the Stability page (an empirical sweep or a  StabilityEntry
study          reference noise case), checkpointed in the cache with
               its chart
stability      the Stability page from its studies (a study whose task   StabilityResult
               failed is redone here), into a scratch folder and the
               cache
global models  the analysis of the global models page (after its         GlobalModels
               scene's finish: its references and radiosity solutions
               are cache hits); the client writes the page
=============  ========================================================  =====================

Images travel through the cache, not through the scheduler: the client restores each finished
folder from ``<cache>/comparison/scenes/<inputs hash>/`` (:func:`comparison.report.run.run_report`
with ``computed``), so only the cache has to be shared by the machines, not the output folder.

A task never raises an ordinary exception: :func:`run_task` returns it in the outcome, and a task
whose inputs failed skips its work. The finish task then still runs ``report_scene``, which redoes
the failing part (a scene file that does not load, a reference that raises) and records the scene
as failed with its traceback, the way the in-process run does: one place decides what "failed"
means, and a failing scene never stops the batch.
"""

from __future__ import annotations

import os
import platform
import re
import shutil
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localillum.hashing import stable_hash
from localillum.parallel import THREADS_ENV
from localillum.scene import Scene
from localillum.scenefile import load_scene

from ..analysis.global_models import GlobalModels, analyse_global_models
from ..analysis.scene import sweep_inputs
from ..report.cache import StageCheckpoints
from ..report.run import environment
from ..report.scene import References, SceneJob, report_scene, scene_inputs_hash, sweep_cache_file
from ..report.stability import report_stability, run_stability_study
from ..results.layout import STABILITY_DIR
from ..results.scene import SceneResult
from ..results.stability import StabilityEntry, StabilityResult
from ..study.config import ReportConfig
from ..study.variants import resized_scene
from ..sweep.cost import engine_for
from ..sweep.measure import SweepItem, finish_sweep, measure_sweep_item, sweep_cache_points

__all__ = [
    "TaskOutcome",
    "configure_worker",
    "finish_task",
    "global_models_task",
    "inputs_task",
    "reference_task",
    "run_task",
    "stability_study_task",
    "stability_task",
    "sweep_task",
]


@dataclass(frozen=True)
class TaskOutcome:
    """What a task sends back: its value (None when it raised), the traceback when it raised, the
    wall seconds it ran and where (host name, process id)."""

    value: Any
    error: str | None
    seconds: float
    host: str
    pid: int

    @property
    def ok(self) -> bool:
        return self.error is None


def run_task(function: Callable[..., Any], *args: Any) -> TaskOutcome:
    """Run ``function(*args)`` on a worker, timed; an exception is returned, not raised."""
    # A worker's progress bars would be drawn into the client's terminal (a local cluster's
    # workers share its stderr): the client draws one bar over the cluster's tasks instead.
    os.environ["TQDM_DISABLE"] = "1"
    start = time.perf_counter()
    try:
        value, error = function(*args), None
    except Exception:  # recorded by the finish task (module docstring)
        value, error = None, traceback.format_exc()
    return TaskOutcome(value, error, time.perf_counter() - start, platform.node(), os.getpid())


def configure_worker(threads: int) -> None:
    """Set up a worker process before its first task: ``threads`` (>= 1) rasterizer threads
    (``$LOCALILLUM_THREADS``, what ``RenderSettings.threads`` 0 means) and Dr.Jit threads, and
    Mitsuba imported with its variant selected (so that no task pays for it). The numbers do not
    depend on the thread counts (the rasterizer's chunks and Mitsuba's seeded samples are fixed)."""
    os.environ[THREADS_ENV] = str(threads)
    try:
        from reference.variant import set_thread_count  # lazy: a worker may run no reference at all

        set_thread_count(threads)  # Mitsuba imported, its variant selected; at least 2 threads
    except Exception:  # no usable Mitsuba: the reference tasks report it themselves
        return


def _scene(job: SceneJob, config: ReportConfig) -> Scene:
    if job.path is None:
        raise FileNotFoundError(job.problem)
    return resized_scene(load_scene(job.path), config.size)


def reference_task(job: SceneJob, config: ReportConfig, cache_dir: Path, integrator: str, spp: int) -> str:
    """Render (or find) one converged reference of the scene into the cache; its key."""
    references = References(cache_dir, progress=False)
    return str(references.converged(_scene(job, config), integrator, spp, config.seed).key)


def inputs_task(
    job: SceneJob, config: ReportConfig, cache_dir: Path, gi: TaskOutcome
) -> tuple[np.ndarray, np.ndarray | None]:
    """The GI reference and the emitter mask (:func:`comparison.analysis.scene.sweep_inputs`)."""
    if not gi.ok:
        raise RuntimeError("the GI reference failed")
    return sweep_inputs(_scene(job, config), config, References(cache_dir, progress=False))


def _chunk_stage(items: tuple[SweepItem, ...]) -> str:
    """The checkpoint name of a sweep chunk: its configurations and the machine that times them
    (times are per machine, as the sweep cache's are)."""
    return f"sweep-{stable_hash([[i.renderer, i.label, i.params] for i in items] + [platform.node()])[:24]}"


def sweep_task(
    job: SceneJob,
    config: ReportConfig,
    cache_dir: Path,
    inputs_hash: str,
    items: tuple[SweepItem, ...],
    inputs: TaskOutcome,
) -> list[tuple[Any, np.ndarray]]:
    """Time and measure a chunk of sweep configurations (points without secondary metrics).

    The measured chunk is kept among the scene's stage checkpoints (``inputs_hash``: the scene's,
    :class:`comparison.report.cache.StageCheckpoints`, atomic, cleared when the scene finishes), so
    a run stopped mid-scene re-times only the chunks that had not finished."""
    if not inputs.ok:
        raise RuntimeError("the sweep's inputs failed")
    checkpoints = StageCheckpoints(cache_dir, inputs_hash)
    stage = _chunk_stage(items)
    kept = checkpoints.load(stage)
    if isinstance(kept, list) and len(kept) == len(items):
        return kept
    scene = _scene(job, config)
    gi, exclude = inputs.value
    references = References(cache_dir, progress=False)
    measured = [measure_sweep_item(scene, config, references, item, gi, exclude) for item in items]
    checkpoints.save(stage, measured)
    return measured


def finish_task(
    job: SceneJob,
    config: ReportConfig,
    cache_dir: Path,
    inputs: TaskOutcome | None,
    chunks: tuple[TaskOutcome, ...],
    references_done: tuple[TaskOutcome, ...],
) -> SceneResult:
    """Keep the sweep (``chunks``, measured against ``inputs``; None: the sweep cache has it
    already) in the sweep cache, then run the scene's analysis and pages (every reference of
    ``references_done`` and the sweep are cache hits) into a scratch folder; the finished folder
    goes into the cache. Returns the typed results (status "failed" with the traceback when it
    failed)."""
    del references_done  # waited for only: report_scene reads those references from the cache
    env = environment()
    references = References(cache_dir, progress=False)
    if inputs is not None and inputs.ok and all(chunk.ok for chunk in chunks):
        scene = _scene(job, config)
        inputs_hash = scene_inputs_hash(job.name, scene, config, env, references.info())
        sweep_cache = sweep_cache_file(cache_dir, inputs_hash)
        if sweep_cache_points(sweep_cache, engine_for(config.cost_engine).describe()) is None:
            gi, exclude = inputs.value
            measured = [m for chunk in chunks for m in chunk.value]
            finish_sweep(scene, config, measured, gi, sweep_cache, exclude, cache_dir)
    scratch = Path(tempfile.mkdtemp(prefix="localillum-task-"))
    try:
        return report_scene(job, config, scratch, references, env)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _study_stage(name: str) -> str:
    return "study-" + re.sub(r"[^A-Za-z0-9_]", "_", name)


def stability_study_task(
    config: ReportConfig, cache_dir: Path, stability_hash: str, name: str
) -> tuple[StabilityEntry, dict[str, bytes]]:
    """One study of the Stability page (:func:`comparison.report.stability.run_stability_study`):
    its entry and its chart files (name -> bytes). A finished study (no error) is checkpointed
    under the page's inputs hash ``stability_hash``, so a re-run after Ctrl-C does not redo it."""
    checkpoints = StageCheckpoints(cache_dir, f"stability-{stability_hash}")
    stage = _study_stage(name)
    kept = checkpoints.load(stage)
    if isinstance(kept, tuple) and len(kept) == 2:
        data, files = kept
        return StabilityEntry.from_json(data), dict(files)
    scratch = Path(tempfile.mkdtemp(prefix="localillum-task-"))
    try:
        entry = run_stability_study(config, name, scratch)
        files = {f.name: f.read_bytes() for f in sorted(scratch.iterdir()) if f.is_file()}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    data = entry.to_json()
    if entry.error is None:
        checkpoints.save(stage, (data, files))
    # the entry as a resumed run reads it back, so that both runs write the same page
    return StabilityEntry.from_json(data), files


def stability_task(
    config: ReportConfig, cache_dir: Path, stability_hash: str, studies: tuple[TaskOutcome, ...]
) -> StabilityResult:
    """The Stability page from its studies (a study whose task failed is run here again, so the
    page records its error as the in-process run does) into a scratch folder; kept in the cache
    when it succeeded, and the studies' checkpoints are then dropped."""
    references = References(cache_dir, progress=False)
    scratch = Path(tempfile.mkdtemp(prefix="localillum-task-"))
    try:
        directory = scratch / STABILITY_DIR
        directory.mkdir(parents=True)
        entries = {}
        for study in studies:
            if study.ok:
                entry, files = study.value
                for file_name, data in files.items():
                    (directory / file_name).write_bytes(data)
                entries[entry.name] = entry
        result = report_stability(
            config, scratch, cache_dir, environment(), references.info(), studies=entries
        )
        if result.status == "ok":
            StageCheckpoints(cache_dir, f"stability-{stability_hash}").clear()
        return result
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def global_models_task(
    job: SceneJob, config: ReportConfig, cache_dir: Path, scene_done: TaskOutcome | None
) -> GlobalModels:
    """The global models page's analysis of the job's scene (resized as the report draws it)
    from the cache, after ``scene_done`` (its finish task; None: the scene was finished before)."""
    del scene_done  # waited for only: its references and radiosity solutions are in the cache
    return analyse_global_models(_scene(job, config), config, References(cache_dir, progress=False))
