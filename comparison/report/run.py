"""``localillum report``: render the built-in scenes with both renderers and write the report site.

Per scene, the stages of :func:`comparison.report.scene.report_scene` (load -> references ->
empirical chain -> gap -> sweep -> artefacts -> claims -> figures -> page); this module runs them
for every scene, then the report-level pages.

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
:class:`~comparison.results.scene.SceneResult`, :class:`~comparison.results.stability.StabilityResult`
and :class:`~comparison.results.index.ReportIndex`.
Library code raises :class:`ReportError` (never ``SystemExit``); the command line turns it into
an exit code.
"""

from __future__ import annotations

import html
import importlib.metadata as metadata
import os
import platform
import sys
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from localillum import scenes as builtin_scenes

from ..measures.baseline import BaselineError, check_baseline_dir, compare_with_baseline
from ..results.files import write_json, write_text
from ..results.layout import STABILITY_DIR, scene_slug
from ..results.scene import SceneResult
from ..site import write_index
from ..site.course_pages import write_raytracing_page, write_topic_pages
from ..site.global_models_page import report_global_models
from ..study.config import ReportConfig
from .scene import References, SceneJob, progress_bar, report_scene, write_scene_result
from .stability import report_stability
from .studies import run_course_studies

__all__ = [
    "ReportError",
    "default_cache",
    "environment",
    "resolve_scenes",
    "run_report",
]

REPO_ROOT = Path(__file__).resolve().parents[2]


class ReportError(Exception):
    """A report that cannot run at all (e.g. ``out`` is not a directory); one failing scene is not
    one (it is recorded and the batch goes on)."""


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


def default_cache() -> Path:
    """The reference package's default cache (``$LOCALILLUM_CACHE`` or ``~/.cache/localillum``)."""
    # lazy: importing reference.cache is cheap, but keeps `comparison` importable without Mitsuba
    from reference.cache import default_cache_dir

    return default_cache_dir()


# ----------------------------------------------------------------------------------------------
# the batch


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
    bar = progress_bar(jobs, desc="scenes", unit="scene", leave=True)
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
        config, out, references.cache_dir, env, references.info(), progress=progress_bar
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
