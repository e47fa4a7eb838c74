"""``localillum report``: render the built-in scenes with both renderers and write the report site.

Per scene (stages, each with a progress bar): load -> references (converged unshadowed, direct and
GI, from the reference cache) -> empirical chain (the rasterizer images of the gap chain) -> gap
(:mod:`comparison.gap`) -> sweep (:mod:`comparison.sweep`, timed) -> artefacts (where the scene
calls for one and :mod:`comparison.artefacts` provides it) -> figures -> page.

Output under ``--out`` (default ``reports/latest``)::

    index.html  index.json  index.csv  stability.csv  style.css
    <scene>/index.html  <scene>/results.json  <scene>/*.png  <scene>/*.svg
    stability/index.html  stability/results.json  stability/*.png  stability/*.svg

After the scenes, the Stability page (:mod:`comparison.stability_report`): the stability sweeps
of :mod:`comparison.stability` with ``ReportConfig.stability`` (smaller under ``--quick``), with
the same resume, cache and failure behaviour as a scene.

Batch behaviour:

- resume: ``<scene>/results.json`` is written atomically, last; a scene whose results file says
  ``ok`` with the same inputs hash (scene content incl. meshes, report options, source of the
  project's packages, Mitsuba version and variant) is skipped and its results reused. An
  interrupted run therefore resumes at the first unfinished scene. Each finished scene's folder is
  also kept in the cache directory (``<cache>/comparison/scenes/<inputs hash>/``) and its timed
  sweep in ``<cache>/comparison/sweep-*.json``, so a report into a new ``--out`` with a warm cache
  copies unchanged scenes instead of recomputing them;
- a scene that fails (bad file, render error...) is recorded with its traceback, gets a page and
  a row in the index, and the batch goes on; ``run_report`` returns 1 when any scene failed;
- ``--quick``: :func:`comparison.config.quick_config` (64 px, low spp, coarse sweep).

Environment: ``LOCALILLUM_REPORT_SIZE`` overrides the image size (pixels along the longer side),
e.g. for tests.
"""

from __future__ import annotations

import os
import platform
import sys
import time
import traceback
from dataclasses import dataclass, replace
from pathlib import Path

from localillum.hashing import stable_hash
from reference.xmlimport.writer import read_record

from .config import ReportConfig, default_config, quick_config
from .results import code_digest, read_json, write_json, write_text

__all__ = ["run_report", "resolve_scenes", "SceneJob", "environment", "report_scene", "RESULTS_FORMAT"]

RESULTS_FORMAT = 1
REPO_ROOT = Path(__file__).resolve().parents[1]
ENV_SIZE = "LOCALILLUM_REPORT_SIZE"


@dataclass(frozen=True)
class SceneJob:
    """One entry of ``--scenes``: a name and the file it resolves to (None if it did not)."""

    name: str
    path: Path | None
    problem: str | None = None


def _scene_dirs() -> list[Path]:
    dirs = [Path.cwd() / "scenes", REPO_ROOT / "scenes"]
    unique = []
    for d in dirs:
        if d.resolve() not in [u.resolve() for u in unique]:
            unique.append(d)
    return unique


def resolve_scenes(names: list[str] | None) -> list[SceneJob]:
    """``--scenes`` entries (names or files) -> jobs. Default: every ``scenes/*.toml`` (the first of
    ./scenes and the repository's scenes/ that exists), sorted by name."""
    if not names:
        for directory in _scene_dirs():
            files = sorted(directory.glob("*.toml"))
            if files:
                return [SceneJob(f.stem, f.resolve()) for f in files]
        return []
    jobs, seen = [], set()
    for entry in names:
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
        unique = name
        counter = 2
        while unique in seen:
            unique, counter = f"{name}_{counter}", counter + 1
        seen.add(unique)
        problem = None if path is not None else (
            f"scene {entry!r} not found (looked for the file {entry!r} and for {entry}.toml in "
            + ", ".join(str(d) for d in _scene_dirs()) + ")")
        jobs.append(SceneJob(unique, path.resolve() if path else None, problem))
    return jobs


def environment() -> dict:
    """Versions of everything that shapes the numbers (no Mitsuba import: see ``reference_info``)."""
    import importlib.metadata as metadata

    versions = {"python": sys.version.split()[0], "platform": platform.platform(),
                "machine": platform.machine(), "cpu_count": os.cpu_count()}
    for package in ("numpy", "scipy", "matplotlib", "colour-science", "flip-evaluator",
                    "scikit-image", "OpenEXR", "mitsuba", "drjit", "tqdm", "localillum"):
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
        self._module = None

    @property
    def module(self):
        if self._module is None:
            from reference import render as module

            self._module = module
        return self._module

    def converged(self, scene, integrator: str, spp: int, seed: int):
        """A cached reference (rendered once, then read from the cache)."""
        return self.module.render_reference(scene, integrator, spp=spp, seed=seed,
                                            cache_dir=self.cache_dir, progress=self.progress)

    def uncached(self, scene, integrator: str, spp: int, seed: int):
        """A reference rendered now, bypassing the cache (what the sweep times).

        Rendered in the fewest batches ``reference.render`` allows (2): the sweep times the image,
        not the per-pixel variance estimate that more batches buy.
        """
        return self.module.render_reference(scene, integrator, spp=spp, seed=seed,
                                            cache_dir=None, progress=False, batches=2)

    def info(self) -> dict:
        variant = None
        try:
            from reference.variant import select_variant

            variant = select_variant()
        except Exception as error:  # the report still runs the rasterizer side; say why
            variant = f"unavailable: {error}"
        return {"variant": variant}


def _default_cache(args_cache) -> Path:
    """``--cache``, else the reference package's default (``$LOCALILLUM_CACHE`` or
    ``~/.cache/localillum``)."""
    if args_cache is not None:
        return Path(args_cache)
    from reference.cache import default_cache_dir

    return default_cache_dir()


# ----------------------------------------------------------------------------------------------
# the batch


def _config_for(args) -> ReportConfig:
    config = quick_config() if getattr(args, "quick", False) else default_config()
    size = os.environ.get(ENV_SIZE)
    if size:
        try:
            config = config.replace(size=int(size))
        except ValueError:
            raise SystemExit(f"localillum report: {ENV_SIZE}={size!r}: expected an integer >= 8") from None
    return config


def _progress(iterable=None, **kwargs):
    from tqdm.auto import tqdm

    kwargs.setdefault("file", sys.stderr)
    kwargs.setdefault("dynamic_ncols", True)
    kwargs.setdefault("leave", False)
    return tqdm(iterable, **kwargs)


def run_report(args, config: ReportConfig | None = None) -> int:
    """Run the report for ``args.scenes`` into ``args.out`` (see the module docstring).

    Returns 0 when every scene and the Stability page succeeded, 1 when any failed (the report is
    written either way; a failed stability *check* is a result, not a failure).
    """
    config = config or _config_for(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache_dir = _default_cache(getattr(args, "cache", None))
    jobs = resolve_scenes(getattr(args, "scenes", None))
    env = environment()
    references = References(cache_dir, progress=True)
    started = time.perf_counter()
    from .stability_report import STABILITY_DIR, report_stability

    # The Stability page has its own folder: a scene of that name gets another one.
    jobs = [replace(job, name=f"{job.name}_scene") if job.name == STABILITY_DIR else job for job in jobs]
    results = []
    bar = _progress(jobs, desc="scenes", unit="scene", leave=True)
    for job in bar:
        bar.set_postfix_str(job.name)
        results.append(report_scene(job, config, out, references, env))
    stability = report_stability(config, out, references.cache_dir, env, references.info(), progress=_progress)
    from .site import write_index

    write_index(out, results, config, env, seconds=time.perf_counter() - started, stability=stability)
    failed = [r["scene"] for r in results if r.get("status") != "ok"]
    skipped = sum(1 for r in results if r.get("skipped"))
    print(f"localillum report: {len(results) - len(failed)} of {len(results)} scenes ok "
          f"({skipped} unchanged, reused); stability sweeps {stability.get('status')}"
          f"{' (unchanged, reused)' if stability.get('skipped') else ''}; "
          f"{time.perf_counter() - started:.1f} s -> {out / 'index.html'}", file=sys.stderr)
    if failed:
        print(f"localillum report: failed: {', '.join(failed)} (tracebacks on their pages)", file=sys.stderr)
    if stability.get("status") != "ok":
        print(f"localillum report: stability: {stability.get('error')} (see {out / STABILITY_DIR / 'index.html'})",
              file=sys.stderr)
    return 1 if failed or stability.get("status") != "ok" else 0


def _inputs(job: SceneJob, scene, config: ReportConfig, env: dict, reference_info: dict) -> dict:
    return {"format": RESULTS_FORMAT, "scene_hash": scene.content_hash(), "config": config.digest(),
            "code": code_digest(), "mitsuba": env.get("mitsuba"), "variant": reference_info.get("variant")}


def _hash(inputs: dict) -> str:
    return stable_hash(inputs)


def report_scene(job: SceneJob, config: ReportConfig, out: Path, references: References, env: dict) -> dict:
    """Process one scene; never raises except KeyboardInterrupt/SystemExit. Returns its results."""
    scene_dir = out / job.name
    results_path = scene_dir / "results.json"
    result = {"scene": job.name, "source": str(job.path) if job.path else None, "status": "failed",
              "format": RESULTS_FORMAT}
    stages = ["load", "references", "empirical", "gap", "sweep", "artefacts", "figures", "page"]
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

    try:
        scene_dir.mkdir(parents=True, exist_ok=True)
        stage("load")
        if job.path is None:
            raise FileNotFoundError(job.problem)
        from localillum.scenefile import load_scene

        from .scene_variants import resized_scene

        original = load_scene(job.path)
        scene = resized_scene(original, config.size)
        result.update(description=original.description, name_in_file=original.name)
        imported = read_record(job.path)  # a scene written by `localillum import`: its XML mapping
        if imported is not None:
            result.update(import_source=imported["source"],
                          import_mapping=imported["mapping"].to_json()["entries"])
        reference_info = references.info()
        inputs = _inputs(job, scene, config, env, reference_info)
        inputs_hash = _hash(inputs)
        previous = read_json(results_path)
        if (previous and previous.get("status") == "ok" and previous.get("inputs_hash") == inputs_hash
                and (scene_dir / "index.html").is_file()):
            previous["skipped"] = True
            bar.close()
            return previous
        stored = _restore_from_cache(references.cache_dir, inputs_hash, scene_dir)
        if stored is not None:
            stored["skipped"] = True
            stored["restored_from_cache"] = True
            bar.close()
            return stored
        lap("load")
        from .analysis import analyse_scene

        computed = analyse_scene(scene, config, references, scene_dir, stage, lap,
                                 sweep_key=f"{inputs_hash}-{platform.node()}", original=original)
        result.update(computed)
        result.update(status="ok", inputs=inputs, inputs_hash=inputs_hash,
                      reference=reference_info, versions=env, config=config.to_dict())
    except (KeyboardInterrupt, SystemExit):
        bar.close()
        raise
    except Exception as error:  # one failing scene must not kill the batch
        result.update(status="failed", error=f"{type(error).__name__}: {error}",
                      traceback=traceback.format_exc(), versions=env, config=config.to_dict())
    result["timings"] = timings
    result["seconds"] = sum(timings.values())
    try:
        from .site import write_scene_page

        stage("page")
        write_scene_page(scene_dir, result)
        lap("page")
        result["seconds"] = sum(timings.values())
    except (KeyboardInterrupt, SystemExit):
        bar.close()
        raise
    except Exception as error:
        result.update(status="failed", error=f"page: {type(error).__name__}: {error}",
                      traceback=traceback.format_exc())
        write_text(scene_dir / "index.html", f"<pre>{traceback.format_exc()}</pre>")
    write_json(results_path, result)
    if result.get("status") == "ok":
        _store_in_cache(references.cache_dir, result.get("inputs_hash"), scene_dir)
    bar.close()
    return result


def _cache_entry(cache_dir, inputs_hash: str | None) -> Path | None:
    if cache_dir is None or not inputs_hash:
        return None
    return Path(cache_dir) / "comparison" / "scenes" / inputs_hash


def _store_in_cache(cache_dir, inputs_hash: str | None, scene_dir: Path) -> None:
    """Keep a finished scene's folder in the cache (so a report into a new --out reuses it)."""
    import shutil
    import tempfile

    entry = _cache_entry(cache_dir, inputs_hash)
    if entry is None or entry.is_dir():
        return
    entry.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=entry.parent, prefix=f".{entry.name}."))
    try:
        for item in scene_dir.iterdir():
            if item.is_file():
                shutil.copy2(item, staging / item.name)
        os.replace(staging, entry)
    except OSError:
        shutil.rmtree(staging, ignore_errors=True)


def _restore_from_cache(cache_dir, inputs_hash: str, scene_dir: Path) -> dict | None:
    """Copy a cached finished scene into ``scene_dir`` (results.json last); its results or None."""
    import shutil

    entry = _cache_entry(cache_dir, inputs_hash)
    if entry is None:
        return None
    stored = read_json(entry / "results.json")
    if not stored or stored.get("status") != "ok" or stored.get("inputs_hash") != inputs_hash:
        return None
    scene_dir.mkdir(parents=True, exist_ok=True)
    for item in sorted(entry.iterdir()):
        if item.is_file() and item.name != "results.json":
            shutil.copy2(item, scene_dir / item.name)
    write_text(scene_dir / "results.json", (entry / "results.json").read_bytes())
    return stored
