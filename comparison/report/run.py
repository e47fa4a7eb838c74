"""``localillum report``: render the built-in scenes with both renderers and write the report site.

Per scene (stages, each with a progress bar): load -> references (converged unshadowed, direct and
GI, from the reference cache) -> empirical chain (the rasterizer images of the gap chain) -> gap
(:mod:`comparison.gap.chain`) -> sweep (:mod:`comparison.sweep.points`, timed) -> artefacts (where the scene
calls for one and :mod:`comparison.artefacts` provides it) -> figures -> page.

Output under ``--out`` (default ``reports/latest``)::

    index.html  index.json  index.csv  stability.csv  style.css
    <scene>/index.html  <scene>/results.json  <scene>/*.png  <scene>/*.svg
    stability/index.html  stability/results.json  stability/*.png  stability/*.svg

After the scenes, the Stability page (:mod:`comparison.report.stability`): the stability sweeps
of :mod:`comparison.stability` with ``ReportConfig.stability`` (smaller under ``--quick``), with
the same resume, cache and failure behaviour as a scene.

Batch behaviour:

- resume: ``<scene>/results.json`` is written atomically, last; a scene whose results file says
  ``ok`` with the same inputs hash (scene content incl. meshes, report options, source of the
  project's packages, Mitsuba version and variant) is skipped and its results reused. An
  interrupted run therefore resumes at the first unfinished scene. Each finished scene's folder is
  also kept in the cache directory (``<cache>/comparison/scenes/<inputs hash>/``) and its timed
  sweep in ``<cache>/comparison/sweep-*.json``, so a report into a new ``--out`` with a warm cache
  copies unchanged scenes instead of recomputing them. Inside a scene, the finished analysis
  (references, empirical chain, gap, sweep) and artefact measures are checkpointed in
  ``<cache>/comparison/checkpoints/`` (:class:`~comparison.report.cache.StageCheckpoints`), so a
  batch killed every few seconds still advances; every finished folder carries
  ``checksums.json`` and is reused (in ``--out`` or from the cache) only when it verifies;
- names: a scene's folder and links are a sanitised unique slug of its file name
  (:func:`comparison.results.layout.scene_slug`: no dot, so never ``..``), and the slug is part of
  the inputs hash (a copy of a scene under another name is not the original's cache entry);
- a scene that fails (bad file, render error...) is recorded with its traceback, gets a page and
  a row in the index, and the batch goes on; ``run_report`` returns 1 when any scene failed;
- ``--quick``: :func:`comparison.study.config.quick_config` (64 px, low spp, coarse sweep).

Every option is a field of the :class:`~comparison.study.config.ReportConfig` given to
:func:`run_report` (the image size too: ``ReportConfig.size``); results are the typed
:class:`~comparison.results.scene.SceneResult`, ``stability_results.StabilityResult`` and
``index_results.ReportIndex``.
Library code raises :class:`ReportError` (never ``SystemExit``); the command line turns it into
an exit code.
"""

from __future__ import annotations

import html
import importlib
import importlib.metadata as metadata
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from localillum import scenes as builtin_scenes
from localillum.hashing import stable_hash
from localillum.scenefile import load_scene
from reference.xmlimport.writer import read_record

from ..analysis.scene import analyse_scene
from ..artefact_measures import ArtefactContext, scene_artefacts
from ..course.context import claim_context
from ..course.scene_measures import scene_claims
from ..gap.import_cause import add_import_cause
from ..measures.baseline import BaselineError, check_baseline_dir, compare_with_baseline
from ..results.files import code_digest, read_json, write_json, write_text
from ..results.layout import STABILITY_DIR, scene_slug
from ..results.scene import RESULTS_FORMAT, SceneResult, constructed_records
from ..site import write_index, write_scene_page
from ..site.course_pages import write_raytracing_page, write_topic_pages
from ..site.global_models_page import report_global_models
from ..study.config import ReportConfig
from ..study.variants import resized_scene
from ..sweep.cost import engine_for
from .cache import StageCheckpoints, restore_folder, store_folder, verify_checksums, write_checksums
from .scene_figures import write_scene_figures
from .stability import report_stability
from .studies import run_course_studies

__all__ = [
    "RESULTS_FORMAT",
    "References",
    "ReportError",
    "SceneJob",
    "environment",
    "report_scene",
    "resolve_scenes",
    "run_report",
    "scene_inputs_hash",
    "sweep_cache_file",
    "write_scene_result",
]

REPO_ROOT = Path(__file__).resolve().parents[2]


class ReportError(Exception):
    """A report that cannot run at all (e.g. ``out`` is not a directory); one failing scene is not
    one (it is recorded and the batch goes on)."""


@dataclass(frozen=True)
class SceneJob:
    """One entry of ``--scenes``: a name and the file it resolves to (None if it did not)."""

    name: str
    path: Path | None
    problem: str | None = None


def _scene_dirs() -> list[Path]:
    dirs = [Path.cwd() / "scenes", builtin_scenes.directory()]
    unique: list[Path] = []
    for d in dirs:
        if d.resolve() not in [u.resolve() for u in unique]:
            unique.append(d)
    return unique


def resolve_scenes(names: Sequence[str | os.PathLike[str]] | None) -> list[SceneJob]:
    """``--scenes`` entries (names or files) -> jobs. Default: every ``scenes/*.toml`` (the first of
    ./scenes and the repository's scenes/ that exists), sorted by name. A job's ``name`` is its
    folder under ``--out`` and its link: a sanitised, unique slug
    (:func:`comparison.results.layout.scene_slug`), whatever the file is called."""
    if not names:
        for directory in _scene_dirs():
            files = sorted(directory.glob("*.toml"))
            if files:
                taken: list[str] = []
                for f in files:
                    taken.append(scene_slug(f.stem, taken))
                return [SceneJob(slug, f.resolve()) for slug, f in zip(taken, files, strict=True)]
        return []
    jobs: list[SceneJob] = []
    seen: list[str] = []
    for item in names:
        entry = os.fspath(item)
        candidate = Path(entry)
        path = None
        if candidate.suffix == ".toml" or candidate.exists() or os.sep in entry:
            path = candidate if candidate.is_file() else None
            name = candidate.stem
        else:
            name = entry
            for directory in _scene_dirs():
                if (directory / f"{entry}.toml").is_file():
                    path = directory / f"{entry}.toml"
                    break
        unique = scene_slug(name, seen)
        seen.append(unique)
        problem = (
            None
            if path is not None
            else (
                f"scene {entry!r} not found (looked for the file {entry!r} and for {entry}.toml in "
                + ", ".join(str(d) for d in _scene_dirs())
                + ")"
            )
        )
        jobs.append(SceneJob(unique, path.resolve() if path else None, problem))
    return jobs


def environment() -> dict[str, Any]:
    """Versions of everything that shapes the numbers (no Mitsuba import: see ``reference_info``)."""
    versions = {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
    }
    for package in (
        "numpy",
        "scipy",
        "matplotlib",
        "colour-science",
        "flip-evaluator",
        "scikit-image",
        "OpenEXR",
        "mitsuba",
        "drjit",
        "tqdm",
        "localillum",
    ):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    versions["git_commit"] = _git_commit()
    return versions


def _git_commit() -> str | None:
    head = REPO_ROOT / ".git" / "HEAD"
    try:
        ref = head.read_text().strip()
        if ref.startswith("ref: "):
            target = REPO_ROOT / ".git" / ref[5:]
            if target.is_file():
                return target.read_text().strip()
            packed = REPO_ROOT / ".git" / "packed-refs"
            for line in packed.read_text().splitlines() if packed.is_file() else []:
                if line.endswith(ref[5:]):
                    return line.split()[0]
            return None
        return ref
    except OSError:
        return None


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


def default_cache() -> Path:
    """The reference package's default cache (``$LOCALILLUM_CACHE`` or ``~/.cache/localillum``)."""
    # lazy: importing reference.cache is cheap, but keeps `comparison` importable without Mitsuba
    from reference.cache import default_cache_dir

    return default_cache_dir()


# ----------------------------------------------------------------------------------------------
# the batch


Progress = Callable[..., Any]


def _progress(iterable: Iterable[Any] | None = None, **kwargs: Any) -> Any:
    # lazy: tqdm only draws the bars of a run
    from tqdm.auto import tqdm

    kwargs.setdefault("file", sys.stderr)
    kwargs.setdefault("dynamic_ncols", True)
    kwargs.setdefault("leave", False)
    return tqdm(iterable, **kwargs)


def run_report(
    config: ReportConfig,
    scenes: Sequence[str | os.PathLike[str]] | None,
    out: str | os.PathLike[str],
    cache: str | os.PathLike[str] | None = None,
    computed: Mapping[str, SceneResult] | None = None,
    baseline: str | os.PathLike[str] | None = None,
    global_models: Any = None,
) -> int:
    """Run the report of ``scenes`` (names or files; None: every built-in scene) into ``out``,
    with references and finished folders cached under ``cache`` (None: :func:`default_cache`).

    computed: results of scenes (by job name) computed elsewhere (:mod:`comparison.distributed.cluster`):
    a failed one is written as it is, a finished one is restored from ``cache`` (where its worker
    kept its folder) keeping the worker's reuse flags. global_models: the
    :class:`comparison.analysis.global_models.GlobalModels` of the global models page computed elsewhere
    (None: computed here).

    Returns 0 when every scene and the Stability page succeeded, 1 when any failed (the report is
    written either way; a failed stability *check* is a result, not a failure). ``baseline``: a
    previous report directory; each scene is compared with it (:mod:`comparison.measures.baseline`), the
    index lists the failures first, and any failure returns 1. Raises
    :class:`ReportError` when ``out`` cannot be a directory.
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as error:
        raise ReportError(f"report output {out}: not a directory ({error})") from None
    if baseline is not None:
        try:
            check_baseline_dir(Path(baseline), out)
        except BaselineError as error:
            raise ReportError(str(error)) from None
    cache_dir = Path(cache) if cache is not None else default_cache()
    jobs = resolve_scenes(scenes)
    env = environment()
    references = References(cache_dir, progress=True)
    started = time.perf_counter()
    # The Stability page has its own folder: scene_slug never gives a scene that name.
    results = []
    bar = _progress(jobs, desc="scenes", unit="scene", leave=True)
    for job in bar:
        bar.set_postfix_str(job.name)
        done = (computed or {}).get(job.name)
        if done is not None and not done.ok:
            results.append(write_scene_result(out / job.name, done))
            continue
        result = report_scene(job, config, out, references, env)
        if done is not None and result.skipped:
            result = replace(result, skipped=done.skipped, restored_from_cache=done.restored_from_cache)
        results.append(result)
    stability = report_stability(
        config, out, references.cache_dir, env, references.info(), progress=_progress
    )
    report_global_models(jobs, config, out, references, analysed=global_models)
    course = _course_pages(config, out, references.cache_dir, results)
    check = None
    if baseline is not None:
        try:
            check = compare_with_baseline(out, Path(baseline), [r.scene for r in results])
        except FileNotFoundError as error:
            raise ReportError(str(error)) from None
        write_json(out / "baseline.json", check.to_json())
    write_index(
        out, results, config, env, seconds=time.perf_counter() - started, stability=stability, baseline=check
    )
    failed = [r.scene for r in results if not r.ok]
    skipped = sum(1 for r in results if r.skipped)
    print(
        f"localillum report: {len(results) - len(failed)} of {len(results)} scenes ok "
        f"({skipped} unchanged, reused); stability sweeps {stability.status}"
        f"{' (unchanged, reused)' if stability.skipped else ''}; course pages {course}; "
        f"{time.perf_counter() - started:.1f} s -> {out / 'index.html'}",
        file=sys.stderr,
    )
    if failed:
        print(f"localillum report: failed: {', '.join(failed)} (tracebacks on their pages)", file=sys.stderr)
    if stability.status != "ok":
        print(
            f"localillum report: stability: {stability.error} (see {out / STABILITY_DIR / 'index.html'})",
            file=sys.stderr,
        )
    if check is not None and check.input_problems:
        problems = check.input_problems
        raise ReportError(
            f"--baseline {baseline}: {len(problems)} file(s) could not be compared, the first: "
            f"{problems[0]} (the report is written; its regression section lists them all)"
        )
    if check is not None and not check.passed:
        print(
            "localillum report: regression against "
            + str(baseline)
            + ": failed: "
            + ", ".join(s.scene for s in check.scenes if not s.passed),
            file=sys.stderr,
        )
    return 1 if failed or stability.status != "ok" or (check is not None and not check.passed) else 0


def _course_pages(
    config: ReportConfig, out: Path, cache_dir: Path | None, results: Sequence[SceneResult]
) -> str:
    """The report-level course studies (optimisations, pipeline: comparison.report.studies) and the
    topic pages; a failure is written as a page and reported, the report goes on. Returns a few
    words for the summary line."""
    try:
        course = run_course_studies(config, out, cache_dir)
        status = "reused" if course.get("reused") else f"{float(course.get('seconds', 0.0)):.0f} s"
    except Exception as error:  # a failed study must not lose the report
        course = {"claims": {}, "error": f"{type(error).__name__}: {error}"}
        write_text(
            out / "optimisations.html",
            f"<pre>course studies failed:\n{html.escape(traceback.format_exc())}</pre>",
        )
        status = f"FAILED ({course['error']})"
    write_raytracing_page(out, results)
    write_topic_pages(out, results, course)
    return status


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
    bar = _progress(total=len(stages), desc=job.name, unit="stage")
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
