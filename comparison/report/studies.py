"""The report-level course studies of ``./run report`` (issue 21, scope 3): the lighting
optimisations (:mod:`comparison.course.optimisations`, timed with intervals) and the polygon pipeline
stage by stage (:mod:`comparison.course.pipeline_study`), both on ``heavy`` at the report's size,
and the claims they settle.

:func:`run_course_studies` writes ``optimisations.html`` (+ ``optimisations/``,
``optimisations.json``), ``pipeline.html`` (+ ``pipeline/``) and ``course.json`` (claim key ->
its measurements, as the scenes' ``results.json`` store theirs) into the report folder. The
finished files are kept in ``<cache>/comparison/course-<hash>/``, keyed by the code, the report
options and the machine (the timings are this machine's), so a second report copies them.
"""

from __future__ import annotations

import platform
import shutil
import time
from pathlib import Path
from typing import Any

from localillum import scenes as builtin_scenes
from localillum.hashing import stable_hash
from localillum.imageio import write_png_preview
from localillum.scenefile import load_scene

from ..course.optimisations import measure_optimisations
from ..course.pipeline_study import clipping_camera, study_pipeline
from ..course.study_claims import PIPELINE_PICTURES, optimisation_study_claims, pipeline_study_claims
from ..results.files import code_digest, read_json, write_json
from ..site.course_pages import write_pipeline_page
from ..site.optimisations_page import write_optimisations_page
from ..study.config import ReportConfig
from ..study.variants import resized_scene

__all__ = ["COURSE_JSON", "run_course_studies"]

#: The file of the report-level claims (report folder).
COURSE_JSON = "course.json"


def _settings(config: ReportConfig) -> dict[str, Any]:
    """The studies' options. Optimisations: ``heavy`` at its own 320 x 180 and tessellation 16
    (6752 triangles, about 3400 vertices against 57600 pixels: the lecture's polygonal scenes,
    where lighting per vertex is cheaper than per pixel; at the report's 128^2 size and 119552
    triangles there are more vertices than pixels and Gouraud costs more than Phong), the cap of
    each optimisation's timed pairs [s] (12 s: on a loaded machine fewer pairs fit in the cap and
    the interval stays wide, so the cap is generous; on a quiet one most optimisations decide
    within 12-24 pairs, a few seconds), the camera-path frames of optimisation 8. Pipeline: the
    report's size, tessellation 64 (119552 triangles), timed frames. ``--quick`` halves the
    optimisations' image and cuts the caps; a report below 64 px (the test suite's) is a look at
    the pages only: tiny images, caps of a fraction of a second."""
    if config.size < 64:
        return {
            "optimisation_size": (96, 54),
            "optimisation_tessellation": 8,
            "frames": 4,
            "tessellation": 8,
            "max_seconds": 0.2,
            "pipeline_frames": 2,
        }
    if config.quick:
        return {
            "optimisation_size": (160, 90),
            "optimisation_tessellation": 16,
            "frames": 12,
            "tessellation": 32,
            "max_seconds": 3.0,
            "pipeline_frames": 5,
        }
    return {
        "optimisation_size": (320, 180),
        "optimisation_tessellation": 16,
        "frames": 12,
        "tessellation": 64,
        "max_seconds": 12.0,
        "pipeline_frames": 9,
    }


def _inputs_hash(config: ReportConfig) -> str:
    return stable_hash(
        {
            "code": code_digest(),
            "config": config.digest(),
            "host": platform.node(),
            "settings": _settings(config),
        }
    )


def _restore(cached: Path, out: Path) -> dict[str, Any] | None:
    done = read_json(cached / "done.json")
    if not done:
        return None
    for path in sorted(cached.rglob("*")):
        if path.is_file() and path.name != "done.json":
            target = out / path.relative_to(cached)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)
    return done


def _store(cache_dir: Path, name: str, out: Path, files: list[Path], done: dict[str, Any]) -> None:
    entry = cache_dir / "comparison" / name
    scratch = entry.with_name(entry.name + ".tmp")
    shutil.rmtree(scratch, ignore_errors=True)
    for path in files:
        target = scratch / path.relative_to(out)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    write_json(scratch / "done.json", done)
    shutil.rmtree(entry, ignore_errors=True)
    scratch.rename(entry)


def run_course_studies(config: ReportConfig, out: Path, cache_dir: Path | None) -> dict[str, Any]:
    """Measure (or restore from the cache) the optimisations and the pipeline study and write
    their pages and ``course.json`` into ``out``; returns {"claims": ..., "seconds": ...,
    "reused": bool}."""
    out = Path(out)
    key = _inputs_hash(config)
    name = f"course-{key[:24]}"
    if cache_dir is not None:
        done = _restore(Path(cache_dir) / "comparison" / name, out)
        if done is not None:
            return {**done, "reused": True}
    options = _settings(config)
    started = time.perf_counter()
    original = load_scene(builtin_scenes.path("heavy"))
    heavy = resized_scene(original, config.size)
    settings = config.fine.replace(tessellation=options["tessellation"])
    timed = {}
    start = time.perf_counter()
    width, height = options["optimisation_size"]
    study = measure_optimisations(
        original.with_camera(width=width, height=height),
        config.fine.replace(tessellation=options["optimisation_tessellation"]),
        frames=options["frames"],
        max_seconds=options["max_seconds"],
    )
    write_optimisations_page([study], out, claims_link="topics/index.html")
    timed["optimisations"] = time.perf_counter() - start
    start = time.perf_counter()
    pipeline = study_pipeline(clipping_camera(heavy), settings, frames=options["pipeline_frames"])
    folder = out / "pipeline"
    folder.mkdir(parents=True, exist_ok=True)
    for stem, _ in PIPELINE_PICTURES:
        write_png_preview(
            folder / f"{stem}.png", pipeline.images[stem], tonemap="reinhard" if stem == "frame" else "clip"
        )
    write_json(out / "pipeline.json", pipeline.to_json())
    timed["pipeline"] = time.perf_counter() - start
    claims = {**optimisation_study_claims(study), **pipeline_study_claims(pipeline)}
    write_pipeline_page(out, pipeline, claims, PIPELINE_PICTURES)
    done = {"claims": claims, "seconds": time.perf_counter() - started, "stages": timed, "options": options}
    write_json(out / COURSE_JSON, done)
    if cache_dir is not None:
        files = [
            out / "optimisations.html",
            out / "optimisations.json",
            out / "pipeline.html",
            out / "pipeline.json",
        ]
        files += (
            sorted((out / "optimisations").glob("*.png")) + sorted(folder.glob("*.png")) + [out / COURSE_JSON]
        )
        _store(Path(cache_dir), name, out, files, done)
    return {**done, "reused": False}
