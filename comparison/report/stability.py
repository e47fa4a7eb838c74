"""The Stability page of the report: the sweeps of :mod:`comparison.stability`, run once per report.

Runs the empirical sweeps ``ReportConfig.stability_sweeps`` (default: every one of
:data:`comparison.stability.EMPIRICAL_SWEEPS`) and, for each case of
``ReportConfig.stability_references``, the reference noise ladder and the trustworthy-spp ladder
(:func:`comparison.stability.noise_ladder`, :func:`comparison.stability.trustworthy_spp`), with the
options ``ReportConfig.stability``. Each sweep gets a chart (PNG + reproducible SVG) and an entry
of ``results.json``: the sweep's ``to_dict()`` (checks with measured value, bound, rule and
pass/fail; headline; method; series) plus ``side`` ("empirical" or "reference"), ``figure`` and
``seconds``; a reference entry also has ``case``, ``integrator``, ``trust`` (the Trust's
``to_dict()``) and ``trustworthy_spp`` (None when the ladder ended first, at ``max_spp``).

Output under ``<out>/stability/``: ``index.html``, ``results.json`` (atomic, written last),
``<sweep>.png``, ``<sweep>.svg``.

Batch behaviour, as for the scenes (:mod:`comparison.report.run`): skipped when ``results.json``
says ``ok`` with the same inputs hash (stability options, source of the project's packages,
Mitsuba version and variant); kept in and restored from ``<cache>/comparison/scenes/<hash>/``; a
sweep that raises is recorded with its traceback (the other sweeps still run, the page shows it,
the status is "failed" so the next run retries); a failed check is a result, not a failure.
"""

from __future__ import annotations

import html
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from localillum.hashing import stable_hash

from ..figures import charts
from ..results.files import code_digest, read_json, write_json, write_text
from ..results.layout import SCENE_MEASURE_SWEEPS, STABILITY_DIR, anchor
from ..results.scene import FigureFiles
from ..results.stability import STABILITY_FORMAT, StabilityEntry, StabilityResult
from ..site import write_stability_page
from ..stability import (
    EMPIRICAL_SWEEPS,
    StabilityConfig,
    noise_ladder,
    noise_scenes,
    trustworthy_spp,
)
from ..study.config import ReportConfig
from .cache import restore_folder, store_folder, verify_checksums, write_checksums

__all__ = [
    "SCENE_MEASURE_SWEEPS",
    "STABILITY_DIR",
    "STABILITY_FORMAT",
    "anchor",
    "report_stability",
    "run_stability_study",
    "stability_inputs",
    "stability_study_names",
]


def stability_inputs(
    config: ReportConfig, env: dict[str, Any], reference_info: dict[str, Any]
) -> dict[str, Any]:
    """What the Stability page's results depend on (hashed for resume)."""
    return {
        "format": STABILITY_FORMAT,
        "stability": config.stability_digest(),
        "code": code_digest(),
        "mitsuba": env.get("mitsuba"),
        "variant": reference_info.get("variant"),
    }


def _hash(inputs: dict[str, Any]) -> str:
    return stable_hash(inputs)


def _empirical(name: str, cfg: StabilityConfig, directory: Path) -> StabilityEntry:
    start = time.perf_counter()
    sweep = EMPIRICAL_SWEEPS[name](cfg)
    seconds = time.perf_counter() - start
    png, svg = charts.save_figure(charts.stability_chart(sweep), directory / name)
    return StabilityEntry(
        name=name,
        side="empirical",
        body=sweep.to_dict(),
        figure=FigureFiles(png.name, svg.name),
        seconds=seconds,
    )


def _reference(case: str, cfg: StabilityConfig, directory: Path) -> StabilityEntry:
    cases = noise_scenes(cfg)
    if case not in cases:
        raise ValueError(
            f"ReportConfig.stability_references: unknown case {case!r}; expected one of {', '.join(cases)}"
        )
    scene, integrator = cases[case]
    start = time.perf_counter()
    ladder = noise_ladder(scene, integrator, cfg, name=case)
    trust = trustworthy_spp(scene, integrator, config=cfg, name=case)
    seconds = time.perf_counter() - start
    name = f"noise_{case}"
    png, svg = charts.save_figure(charts.noise_chart(ladder, trust), directory / name)
    body = {
        **ladder.to_dict(),
        "case": case,
        "integrator": integrator,
        "trust": trust.to_dict(),
        "trustworthy_spp": trust.spp,
        "max_spp": cfg.max_spp,
    }
    return StabilityEntry(
        name=name, side="reference", body=body, figure=FigureFiles(png.name, svg.name), seconds=seconds
    )


Job = Callable[[str, StabilityConfig, Path], StabilityEntry]


def _reference_job(case: str) -> Job:
    """The job of the reference noise sweep ``case`` (the job's name argument is not needed)."""

    def job(_: str, cfg: StabilityConfig, directory: Path) -> StabilityEntry:
        return _reference(case, cfg, directory)

    return job


def _jobs(config: ReportConfig) -> list[tuple[str, str, Job]]:
    unknown = [n for n in config.stability_sweeps if n not in EMPIRICAL_SWEEPS]
    if unknown:
        raise ValueError(
            f"ReportConfig.stability_sweeps: unknown sweep {unknown[0]!r}; expected one of "
            f"{', '.join(EMPIRICAL_SWEEPS)}"
        )
    jobs: list[tuple[str, str, Job]] = [("empirical", name, _empirical) for name in config.stability_sweeps]
    jobs += [("reference", f"noise_{case}", _reference_job(case)) for case in config.stability_references]
    return jobs


def stability_study_names(config: ReportConfig) -> list[str]:
    """The studies of the Stability page in page order (each empirical sweep by name, then
    ``noise_<case>`` per reference case); ValueError naming an unknown sweep."""
    return [name for _, name, _ in _jobs(config)]


def _run_job(side: str, name: str, run: Job, config: ReportConfig, directory: Path) -> StabilityEntry:
    try:
        return run(name, config.stability, directory)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as error:  # one failing sweep must not hide the others
        return StabilityEntry(
            name=name, side=side, error=f"{type(error).__name__}: {error}", traceback=traceback.format_exc()
        )


def run_stability_study(config: ReportConfig, name: str, directory: Path) -> StabilityEntry:
    """One study of :func:`stability_study_names`, its chart written into ``directory``; a study
    that raises is an entry with the error (as on the page). KeyError for an unknown name."""
    side, run = {n: (side, run) for side, n, run in _jobs(config)}[name]
    directory.mkdir(parents=True, exist_ok=True)
    return _run_job(side, name, run, config, directory)


def _reused(data: dict[str, Any] | None, inputs_hash: str, from_cache: bool) -> StabilityResult | None:
    if not data or data.get("status") != "ok" or data.get("inputs_hash") != inputs_hash:
        return None
    return replace(StabilityResult.from_json(data), skipped=True, restored_from_cache=from_cache)


def report_stability(
    config: ReportConfig,
    out: Path,
    cache_dir: Path | None,
    env: dict[str, Any],
    reference_info: dict[str, Any],
    progress: Callable[..., Any] | None = None,
    studies: Mapping[str, StabilityEntry] | None = None,
) -> StabilityResult:
    """Compute (or reuse) the Stability page under ``out``/stability and write it.

    Never raises except KeyboardInterrupt/SystemExit. Returns its results (also written to
    ``results.json``). progress: optional tqdm-like factory ``progress(iterable, **kwargs)``.
    studies: entries computed elsewhere (:func:`run_stability_study`, by name), their charts
    already in ``out``/stability; the page runs the others itself.
    """
    directory = Path(out) / STABILITY_DIR
    results_path = directory / "results.json"
    result = StabilityResult(
        status="failed",
        config=asdict(config.stability),
        cases=tuple(config.stability_references),
        versions=env,
        reference=reference_info,
    )
    sweeps: list[StabilityEntry] = []
    start = time.perf_counter()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        inputs = stability_inputs(config, env, reference_info)
        inputs_hash = _hash(inputs)
        result = replace(result, inputs=inputs, inputs_hash=inputs_hash)
        reused = _reused(read_json(results_path), inputs_hash, from_cache=False)
        if reused is not None and verify_checksums(directory):
            return reused
        reused = _reused(restore_folder(cache_dir, inputs_hash, directory), inputs_hash, from_cache=True)
        if reused is not None:
            return reused
        jobs = _jobs(config)
        iterator = progress(jobs, desc="stability", unit="sweep") if progress else jobs
        for side, name, run in iterator:
            if hasattr(iterator, "set_postfix_str"):
                iterator.set_postfix_str(name)
            given = (studies or {}).get(name)
            sweeps.append(given if given is not None else _run_job(side, name, run, config, directory))
        errors = [s.name for s in sweeps if s.error is not None]
        result = replace(
            result,
            sweeps=tuple(sweeps),
            status="failed" if errors else "ok",
            error=f"sweeps that raised: {', '.join(errors)}" if errors else None,
        )
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as error:
        result = replace(
            result,
            sweeps=tuple(sweeps),
            status="failed",
            error=f"{type(error).__name__}: {error}",
            traceback=traceback.format_exc(),
        )
    result = replace(result, seconds=time.perf_counter() - start)
    try:
        write_stability_page(directory, result)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as error:
        result = replace(
            result,
            status="failed",
            error=f"page: {type(error).__name__}: {error}",
            traceback=traceback.format_exc(),
        )
        write_text(directory / "index.html", f"<pre>{html.escape(traceback.format_exc())}</pre>")
    write_checksums(directory)
    write_json(results_path, result.to_json())
    if result.status == "ok":
        store_folder(cache_dir, result.inputs_hash, directory)
    return result
