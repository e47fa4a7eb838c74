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

Batch behaviour, as for the scenes (:mod:`comparison.report`): skipped when ``results.json``
says ``ok`` with the same inputs hash (stability options, source of the project's packages,
Mitsuba version and variant); kept in and restored from ``<cache>/comparison/scenes/<hash>/``; a
sweep that raises is recorded with its traceback (the other sweeps still run, the page shows it,
the status is "failed" so the next run retries); a failed check is a result, not a failure.
"""

from __future__ import annotations

import html
import time
import traceback
from dataclasses import asdict
from pathlib import Path

from localillum.hashing import stable_hash

from .config import ReportConfig
from .results import code_digest, read_json, write_json, write_text

__all__ = ["report_stability", "stability_inputs", "STABILITY_DIR", "SCENE_MEASURE_SWEEPS", "anchor",
           "STABILITY_FORMAT"]

STABILITY_FORMAT = 1
#: Folder of the Stability page under the report's ``--out``.
STABILITY_DIR = "stability"

#: A scene's ``[study] measures`` entry -> the Stability page's sweeps it corresponds to.
SCENE_MEASURE_SWEEPS = {
    "stability_shininess": ("shininess",),
    "stability_distance": ("distance",),
    "stability_grazing": ("grazing_light", "grazing_view"),
}


def anchor(sweep_name: str) -> str:
    """The id of a sweep's section on the Stability page."""
    return f"sweep-{sweep_name}"


def stability_inputs(config: ReportConfig, env: dict, reference_info: dict) -> dict:
    """What the Stability page's results depend on (hashed for resume)."""
    return {"format": STABILITY_FORMAT, "stability": config.stability_digest(), "code": code_digest(),
            "mitsuba": env.get("mitsuba"), "variant": reference_info.get("variant")}


def _hash(inputs: dict) -> str:
    return stable_hash(inputs)


def _empirical(name: str, cfg, directory: Path) -> dict:
    from . import charts
    from .stability import EMPIRICAL_SWEEPS

    start = time.perf_counter()
    sweep = EMPIRICAL_SWEEPS[name](cfg)
    seconds = time.perf_counter() - start
    png, svg = charts.save_figure(charts.stability_chart(sweep), directory / name)
    entry = sweep.to_dict()
    entry.update(name=name, side="empirical", figure={"png": png.name, "svg": svg.name}, seconds=seconds)
    return entry


def _reference(case: str, cfg, directory: Path) -> dict:
    from . import charts
    from .stability import noise_ladder, noise_scenes, trustworthy_spp

    cases = noise_scenes(cfg)
    if case not in cases:
        raise ValueError(f"ReportConfig.stability_references: unknown case {case!r}; expected one of "
                         f"{', '.join(cases)}")
    scene, integrator = cases[case]
    start = time.perf_counter()
    ladder = noise_ladder(scene, integrator, cfg, name=case)
    trust = trustworthy_spp(scene, integrator, config=cfg, name=case)
    seconds = time.perf_counter() - start
    name = f"noise_{case}"
    png, svg = charts.save_figure(charts.noise_chart(ladder, trust), directory / name)
    entry = ladder.to_dict()
    entry.update(name=name, side="reference", case=case, integrator=integrator, trust=trust.to_dict(),
                 trustworthy_spp=trust.spp, max_spp=cfg.max_spp,
                 figure={"png": png.name, "svg": svg.name}, seconds=seconds)
    return entry


def _jobs(config: ReportConfig) -> list[tuple[str, str, object]]:
    from .stability import EMPIRICAL_SWEEPS

    unknown = [n for n in config.stability_sweeps if n not in EMPIRICAL_SWEEPS]
    if unknown:
        raise ValueError(f"ReportConfig.stability_sweeps: unknown sweep {unknown[0]!r}; expected one of "
                         f"{', '.join(EMPIRICAL_SWEEPS)}")
    jobs = [("empirical", name, _empirical) for name in config.stability_sweeps]
    jobs += [("reference", f"noise_{case}", lambda _, cfg, d, case=case: _reference(case, cfg, d))
             for case in config.stability_references]
    return jobs


def report_stability(config: ReportConfig, out: Path, cache_dir, env: dict, reference_info: dict,
                     progress=None) -> dict:
    """Compute (or reuse) the Stability page under ``out``/stability and write it.

    Never raises except KeyboardInterrupt/SystemExit. Returns the results dict (also written to
    ``results.json``). progress: optional tqdm-like factory ``progress(iterable, **kwargs)``.
    """
    from .report import _restore_from_cache, _store_in_cache
    from .site import write_stability_page

    directory = Path(out) / STABILITY_DIR
    results_path = directory / "results.json"
    result = {"name": STABILITY_DIR, "status": "failed", "format": STABILITY_FORMAT,
              "config": asdict(config.stability), "cases": list(config.stability_references),
              "versions": env, "reference": reference_info, "sweeps": []}
    start = time.perf_counter()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        inputs = stability_inputs(config, env, reference_info)
        inputs_hash = _hash(inputs)
        result.update(inputs=inputs, inputs_hash=inputs_hash)
        previous = read_json(results_path)
        if (previous and previous.get("status") == "ok" and previous.get("inputs_hash") == inputs_hash
                and (directory / "index.html").is_file()):
            previous["skipped"] = True
            return previous
        stored = _restore_from_cache(cache_dir, inputs_hash, directory)
        if stored is not None:
            stored.update(skipped=True, restored_from_cache=True)
            return stored
        jobs = _jobs(config)
        iterator = progress(jobs, desc="stability", unit="sweep") if progress else jobs
        for side, name, run in iterator:
            if hasattr(iterator, "set_postfix_str"):
                iterator.set_postfix_str(name)
            try:
                result["sweeps"].append(run(name, config.stability, directory))
            except (KeyboardInterrupt, SystemExit):
                raise
            except Exception as error:  # one failing sweep must not hide the others
                result["sweeps"].append({"name": name, "side": side, "error": f"{type(error).__name__}: {error}",
                                         "traceback": traceback.format_exc()})
        errors = [s["name"] for s in result["sweeps"] if "error" in s]
        result["status"] = "failed" if errors else "ok"
        if errors:
            result["error"] = f"sweeps that raised: {', '.join(errors)}"
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as error:
        result.update(status="failed", error=f"{type(error).__name__}: {error}", traceback=traceback.format_exc())
    result["seconds"] = time.perf_counter() - start
    try:
        write_stability_page(directory, result)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as error:
        result.update(status="failed", error=f"page: {type(error).__name__}: {error}",
                      traceback=traceback.format_exc())
        write_text(directory / "index.html", f"<pre>{html.escape(traceback.format_exc())}</pre>")
    write_json(results_path, result)
    if result["status"] == "ok":
        _store_in_cache(cache_dir, result.get("inputs_hash"), directory)
    return result
