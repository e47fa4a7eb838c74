"""One scene of ``localillum report`` (:func:`report_scene`), for the whole run
(:func:`comparison.report.run.run_report`) and for the distributed tasks
(:mod:`comparison.distributed.tasks`).

Per scene (stages, each with a progress bar): load -> references (converged unshadowed, direct and
GI, from the reference cache) -> empirical chain (the rasterizer images of the gap chain) -> gap
(:mod:`comparison.gap.chain`) -> sweep (:mod:`comparison.sweep.points`, timed) -> artefacts (where the scene
calls for one and :mod:`comparison.artefacts` provides it) -> figures -> page.

The scene's inputs hash (:func:`scene_inputs_hash`) keys its resume, its folder in the cache and its
timed sweep (:func:`sweep_cache_file`); :class:`References` reaches the ``reference`` package
lazily. Resume, names and failures: :mod:`comparison.report.run`.
"""

from __future__ import annotations

import html
import importlib
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from localillum.hashing import stable_hash
from localillum.scenefile import load_scene
from reference.xmlimport.writer import read_record

from ..analysis.scene import analyse_scene
from ..artefact_measures import ArtefactContext, scene_artefacts
from ..course.context import claim_context
from ..course.scene_measures import scene_claims
from ..gap.import_cause import add_import_cause
from ..results.files import code_digest, read_json, write_json, write_text
from ..results.scene import RESULTS_FORMAT, SceneResult, constructed_records
from ..site import write_scene_page
from ..study.config import ReportConfig
from ..study.variants import resized_scene
from ..sweep.cost import engine_for
from .cache import StageCheckpoints, restore_folder, store_folder, verify_checksums, write_checksums
from .scene_figures import write_scene_figures

__all__ = [
    "References",
    "SceneJob",
    "progress_bar",
    "report_scene",
    "scene_inputs_hash",
    "sweep_cache_file",
    "write_scene_result",
]


@dataclass(frozen=True)
class SceneJob:
    """One entry of ``--scenes``: a name and the file it resolves to (None if it did not)."""

    name: str
    path: Path | None
    problem: str | None = None


# ----------------------------------------------------------------------------------------------
# references


class References:
    """Access to the ``reference`` package (imported lazily: Mitsuba loads only when needed)."""

    def __init__(self, cache_dir: Path | None, progress: bool):
        self.cache_dir = cache_dir
        self.progress = progress
        self._module: Any = None
        self._prepared: dict[tuple[str, str, int, int], Any] = {}

    @property
    def module(self) -> Any:
        if self._module is None:
            # lazy: Mitsuba loads only when a reference is needed; the module, not the
            # package's render function (reference.api)
            module = importlib.import_module("reference.render")

            self._module = module
        return self._module

    def converged(self, scene: Any, integrator: str, spp: int, seed: int) -> Any:
        """A cached reference (rendered once, then read from the cache)."""
        return self.module.render_reference(
            scene, integrator, spp=spp, seed=seed, cache_dir=self.cache_dir, progress=self.progress
        )

    def uncached(self, scene: Any, integrator: str, spp: int, seed: int) -> Any:
        """A reference rendered now, bypassing the cache (what the sweep times).

        Rendered in the fewest batches ``reference.render`` allows (2): the sweep times the image,
        not the per-pixel variance estimate that more batches buy.
        """
        return self.module.render_reference(
            scene, integrator, spp=spp, seed=seed, cache_dir=None, progress=False, batches=2
        )

    def prepared(self, scene: Any, integrator: str) -> Any:
        """The scene loaded into Mitsuba for ``integrator`` (``reference.frames.PreparedReference``),
        kept for the run: the sweep times warm frames of it."""
        key = (scene.content_hash(), integrator, scene.camera.width, scene.camera.height)
        if key not in self._prepared:
            # lazy: Mitsuba loads only when a reference is needed
            frames = importlib.import_module("reference.frames")
            self._prepared.clear()  # one at a time: the ladder times one integrator's rungs in a row
            self._prepared[key] = frames.prepare(scene, integrator)
        return self._prepared[key]

    def info(self) -> dict[str, Any]:
        variant, threads = None, None
        try:
            # lazy: Mitsuba is probed here, not when comparison is imported
            from reference.frames import thread_count
            from reference.variant import select_variant

            variant = select_variant()
            threads = thread_count(variant)
        except Exception as error:  # the report still runs the rasterizer side; say why
            variant = f"unavailable: {error}"
        return {"variant": variant, "threads": threads}


Progress = Callable[..., Any]


def progress_bar(iterable: Iterable[Any] | None = None, **kwargs: Any) -> Any:
    # lazy: tqdm only draws the bars of a run
    from tqdm.auto import tqdm

    kwargs.setdefault("file", sys.stderr)
    kwargs.setdefault("dynamic_ncols", True)
    kwargs.setdefault("leave", False)
    return tqdm(iterable, **kwargs)


def _inputs(
    name: str, scene: Any, config: ReportConfig, env: dict[str, Any], reference_info: dict[str, Any]
) -> dict[str, Any]:
    # The slug is part of the inputs: a copy of a scene under another file name is its own entry
    # (its pages link to its own folder), not the original's cached folder.
    inputs = {
        "format": RESULTS_FORMAT,
        "name": name,
        "scene_hash": scene.content_hash(),
        "config": config.digest(),
        "code": code_digest(),
        "mitsuba": env.get("mitsuba"),
        "variant": reference_info.get("variant"),
        # the engine whose frame times the sweep holds (GL may be missing on one machine)
        "raster_engine": engine_for(config.cost_engine).describe(),
    }
    imported = read_record(scene.source)  # an imported XML: every file it reads, by content
    if imported is not None:
        inputs["import"] = {"files": imported.get("files"), "params": imported.get("params")}
    return inputs


def _hash(inputs: dict[str, Any]) -> str:
    return stable_hash(inputs)


def scene_inputs_hash(
    name: str, scene: Any, config: ReportConfig, env: dict[str, Any], reference_info: dict[str, Any]
) -> str:
    """The inputs hash of one (resized) scene's results under its job name (slug): what resume and
    the caches are keyed by."""
    return _hash(_inputs(name, scene, config, env, reference_info))


def sweep_cache_file(cache_dir: str | os.PathLike[str] | None, inputs_hash: str) -> Path | None:
    """The timed sweep's cache entry of one scene on this machine (times are per machine)."""
    if cache_dir is None:
        return None
    return Path(cache_dir) / "comparison" / f"sweep-{inputs_hash}-{platform.node()}.json"


def _reused(data: dict[str, Any] | None, inputs_hash: str, from_cache: bool) -> SceneResult | None:
    """The stored results when they are finished and of the same inputs, marked as reused."""
    if not data or data.get("status") != "ok" or data.get("inputs_hash") != inputs_hash:
        return None
    return replace(SceneResult.from_json(data), skipped=True, restored_from_cache=from_cache)


def write_scene_result(scene_dir: Path, result: SceneResult) -> SceneResult:
    """Write a scene's page and ``results.json`` (last) from its typed results; returns them."""
    scene_dir.mkdir(parents=True, exist_ok=True)
    write_scene_page(scene_dir, result)
    write_json(scene_dir / "results.json", result.to_json())
    return result


def report_scene(
    job: SceneJob, config: ReportConfig, out: Path, references: References, env: dict[str, Any]
) -> SceneResult:
    """Process one scene; never raises except KeyboardInterrupt/SystemExit. Returns its results."""
    scene_dir = out / job.name
    results_path = scene_dir / "results.json"
    stages = ["load", "references", "empirical", "gap", "sweep", "artefacts", "claims", "figures", "page"]
    bar = progress_bar(total=len(stages), desc=job.name, unit="stage")
    timings: dict[str, float] = {}
    clock = [time.perf_counter()]

    def stage(name: str) -> None:
        now = time.perf_counter()
        if timings or name != stages[0]:
            bar.update(1)
        bar.set_postfix_str(name)
        clock[0] = now

    def lap(name: str) -> None:
        now = time.perf_counter()
        timings[name] = timings.get(name, 0.0) + now - clock[0]
        clock[0] = now

    result = SceneResult(
        scene=job.name,
        source=str(job.path) if job.path else None,
        status="failed",
        versions=env,
        config=config.to_dict(),
    )
    try:
        scene_dir.mkdir(parents=True, exist_ok=True)
        stage("load")
        if job.path is None:
            raise FileNotFoundError(job.problem)
        original = load_scene(job.path)
        scene = resized_scene(original, config.size)
        result = replace(result, description=original.description, name_in_file=original.name)
        imported = read_record(job.path)  # a scene written by `localillum import`: its XML mapping
        if imported is not None:
            result = replace(
                result,
                import_source=str(imported["source"]),
                import_mapping=tuple(tuple(e) for e in imported["mapping"].to_json()["entries"]),
            )
        reference_info = references.info()
        inputs = _inputs(job.name, scene, config, env, reference_info)
        inputs_hash = _hash(inputs)
        reused = _reused(read_json(results_path), inputs_hash, from_cache=False)
        if reused is not None and verify_checksums(scene_dir):
            bar.close()
            return reused
        reused = _reused(
            restore_folder(references.cache_dir, inputs_hash, scene_dir), inputs_hash, from_cache=True
        )
        if reused is not None:
            bar.close()
            return reused
        lap("load")
        sweep_cache = sweep_cache_file(references.cache_dir, inputs_hash)
        checkpoints = StageCheckpoints(references.cache_dir, inputs_hash)
        analysis = checkpoints.load("analysis")
        if analysis is None:
            analysis = analyse_scene(
                scene, config, references, stage, lap, sweep_cache=sweep_cache, original=original
            )
            # The scene itself holds read-only mappings (not picklable); it is reloaded on resume.
            checkpoints.save("analysis", replace(analysis, scene=None, original=None))
        analysis = replace(analysis, scene=scene, original=original, images=constructed_records(analysis))
        if imported is not None:  # the original XML's renders and the chain's import cause
            analysis = add_import_cause(analysis, imported, config, references.cache_dir)
        stage("artefacts")
        # The artefact measures draw their own charts into scene_dir (comparison.artefact_measures).
        # Its checkpoint is per folder: the charts it names live in this scene_dir.
        artefacts_stage = f"artefacts-{stable_hash(str(scene_dir.resolve()))[:16]}"
        artefacts = checkpoints.load(artefacts_stage)
        if artefacts is None:
            artefacts = scene_artefacts(
                ArtefactContext(
                    scene, config, analysis.refs, analysis.chosen, scene_dir, original, analysis.exclude
                )
            )
            checkpoints.save(artefacts_stage, artefacts)
        lap("artefacts")
        stage("claims")
        # The lecture's claims measured on this scene (comparison.course); their A/B images live
        # in scene_dir, so the checkpoint is per folder, as the artefacts'.
        claims_stage = f"claims-{stable_hash(str(scene_dir.resolve()))[:16]}"
        claims = checkpoints.load(claims_stage)
        if claims is None:
            claims = scene_claims(claim_context(analysis, config, scene_dir, artefacts, references), job.name)
            checkpoints.save(claims_stage, claims)
        lap("claims")
        stage("figures")
        figures = write_scene_figures(analysis, config, scene_dir)
        lap("figures")
        result = replace(
            result,
            status="ok",
            findings=replace(analysis.findings(config, artefacts, figures), claims=tuple(claims)),
            inputs=inputs,
            inputs_hash=inputs_hash,
            reference=reference_info,
        )
    except (KeyboardInterrupt, SystemExit):
        bar.close()
        raise
    except Exception as error:  # one failing scene must not kill the batch
        result = replace(
            result,
            status="failed",
            error=f"{type(error).__name__}: {error}",
            traceback=traceback.format_exc(),
        )
    result = replace(result, timings=dict(timings), seconds=sum(timings.values()))
    try:
        stage("page")
        write_scene_page(scene_dir, result)
        lap("page")
        result = replace(result, timings=dict(timings), seconds=sum(timings.values()))
    except (KeyboardInterrupt, SystemExit):
        bar.close()
        raise
    except Exception as error:
        result = replace(
            result,
            status="failed",
            error=f"page: {type(error).__name__}: {error}",
            traceback=traceback.format_exc(),
        )
        write_text(scene_dir / "index.html", f"<pre>{html.escape(traceback.format_exc())}</pre>")
    write_checksums(scene_dir)
    write_json(results_path, result.to_json())
    if result.ok:
        store_folder(references.cache_dir, result.inputs_hash, scene_dir)
        StageCheckpoints(references.cache_dir, result.inputs_hash).clear()
    bar.close()
    return result
