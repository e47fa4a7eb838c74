"""The timed sweep of one scene: its configurations, how each is timed and measured, and its cache.

:func:`sweep_items` lists a scene's configurations (the raster grids of :mod:`comparison.sweep.points`,
then the reference ladders); :func:`measure_sweep_item` times one of them (raster: NumPy and the
run's cost engine, :mod:`comparison.sweep.cost`; reference: warm Mitsuba frames, :mod:`reference.frames`)
and measures its relMSE against the converged GI reference; :func:`finish_sweep` adds the
secondary metrics and the ~1080p cost column of the points the page discusses and keeps the sweep
in its cache entry. The in-process report (:func:`comparison.analysis.scene.analyse_scene`) and the
distributed one (:mod:`comparison.distributed.tasks`) both go through these functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from localillum.radiosity.precompute import load_or_precompute
from localillum.render import render

from ..measures.metrics import relmse
from ..results.files import read_json, write_json
from ..study.config import ReportConfig
from ..study.table import study_of
from ..study.variants import resized_scene
from .cost import engine_for, gl_frame_cost, numpy_frame_cost, point_cost
from .points import (
    SweepPoint,
    discussed_points,
    radiosity_grid,
    rasterizer_grid,
    shadowed_grid,
    time_and_measure,
    with_secondary_metrics,
)
from .topic_budget import topic_errors

__all__ = [
    "SweepItem",
    "finish_sweep",
    "ladder_fit",
    "measure_sweep_item",
    "sweep_cache_points",
    "sweep_items",
    "sweep_points",
    "timing_machines_note",
    "with_hd_costs",
]


@dataclass(frozen=True)
class SweepItem:
    """One configuration of a scene's timed sweep: ``renderer`` "rasterizer" (``params``: fields of
    ``RenderSettings`` over ``config.fine``) or "reference" (``params``: integrator, spp, seed,
    batches of an uncached render)."""

    renderer: str
    label: str
    params: dict[str, Any]


def sweep_items(scene: Any, config: ReportConfig) -> list[SweepItem]:
    """Every configuration of the scene's sweep, in the order of its points (the rasterizer grid,
    its shadowed and radiosity configurations, then the direct and GI reference ladders; ladder rung
    i uses seed + 1 + i, + 100 for GI)."""
    grid = rasterizer_grid(config, scene) + shadowed_grid(config, scene) + radiosity_grid(config, scene)
    items = [SweepItem("rasterizer", label, params) for label, params in grid]
    for j, integrator in enumerate(("direct", "gi")):
        for i, spp in enumerate(config.ladder_spp):
            seed = config.seed + 1 + i + 100 * j
            params = {"integrator": integrator, "spp": int(spp), "seed": seed, "batches": 2}
            items.append(SweepItem("reference", f"{integrator} {spp} spp", params))
    return items


def measure_sweep_item(
    scene: Any,
    config: ReportConfig,
    references: Any,
    item: SweepItem,
    gi: np.ndarray,
    exclude: np.ndarray | None,
) -> tuple[SweepPoint, np.ndarray]:
    """Time one sweep configuration and measure its relMSE against ``gi`` ((H, W, 3) float64, the
    converged GI reference; ``exclude``: (H, W) bool pixels left out). Returns the point (no
    secondary metrics yet) and its last (H, W, 3) image.

    A raster configuration is timed on NumPy and on the run's cost engine, and costed by
    :func:`comparison.sweep.cost.point_cost` (its image is the NumPy raster's). A radiosity
    configuration (``indirect`` not "none") is precomputed first, outside the timing, through
    ``load_or_precompute`` in the reference cache (``references.cache_dir``); its point's
    ``precompute_seconds`` is the precomputation's own time (as measured when it was computed, also
    on a cache hit). A reference rung is timed as warm frames of the scene loaded once
    (``references.prepared``, :mod:`reference.frames`)."""
    if item.renderer == "reference":
        p = item.params
        prepared = references.prepared(scene, p["integrator"])
        point, image = time_and_measure(
            item.renderer,
            item.label,
            dict(p),
            lambda: prepared.render(p["spp"], p["seed"]),
            gi,
            config,
            exclude,
        )
        costs = {
            "engine": "mitsuba",
            "variant": prepared.variant,
            "load_seconds": prepared.load_seconds,
            "static": point.seconds,
            "dynamic": point.seconds,
        }
        return replace(point, costs=costs), image
    settings = config.chosen_for(scene).replace(**item.params)
    baked, precompute = None, {}
    if settings.indirect != "none":
        baked = load_or_precompute(scene, settings, getattr(references, "cache_dir", None))
        precompute["radiosity"] = float(baked.stats["seconds"]["total"])
    image, numpy_cost, _ = numpy_frame_cost(lambda: render(scene, settings, radiosity=baked), config)
    engine = engine_for(config.cost_engine)
    gl = None
    if engine.name == "gl":
        # The vertex-visibility ray cast is NumPy's work for both engines (GL draws its result).
        extra = numpy_cost.light_passes if settings.shadows == "vertex" else 0.0
        gl = gl_frame_cost(scene, settings, image, config, radiosity=baked, extra_light_passes=extra)
    seconds, timing, costs = point_cost(
        numpy_cost, gl, precompute, engine, config.amortise_frames, config.warmup
    )
    value = relmse(gi, image.radiance, exclude=exclude).value
    point = SweepPoint(
        "rasterizer",
        item.label,
        dict(item.params),
        seconds,
        value,
        {},
        timing,
        precompute.get("radiosity"),
        costs,
    )
    return point, np.asarray(image.radiance)


def sweep_cache_points(sweep_cache: Path | None, engine: str | None = None) -> list[SweepPoint] | None:
    """The points of a finished sweep cache entry, or None (also when ``engine``, the run's cost
    engine description, differs from the one the entry was timed with)."""
    cached = read_json(sweep_cache) if sweep_cache is not None else None
    if not cached or not cached.get("points"):
        return None
    if engine is not None and cached.get("engine") != engine:
        return None
    return [SweepPoint.from_dict(p) for p in cached["points"]]


def finish_sweep(
    scene: Any,
    config: ReportConfig,
    measured: Sequence[tuple[SweepPoint, np.ndarray]],
    gi: np.ndarray,
    sweep_cache: Path | None,
    exclude: np.ndarray | None,
    cache_dir: Path | None = None,
) -> list[SweepPoint]:
    """Add the topic errors (every point, where the scene's study sets a topic budget:
    :mod:`comparison.sweep.topic_budget`), the secondary metrics and the ~1080p costs
    (:func:`with_hd_costs`) of the points the page discusses to the measured points (in
    :func:`sweep_items` order) and keep them in ``sweep_cache`` (so a re-run does not re-time).
    cache_dir: the reference cache (radiosity solutions of the 1080p renders)."""
    budget = config.budget_for(scene)
    images = [m[1] for m in measured]
    points = [m[0] for m in measured]
    topic = topic_errors(scene, config, images, gi)
    if topic is not None:
        points = [replace(p, topic_error=t) for p, t in zip(points, topic, strict=True)]
    limit = study_of(scene).budget_limit
    points = with_secondary_metrics(points, images, gi, config.metrics, budget, exclude, limit)
    points = with_hd_costs(scene, config, points, cache_dir)
    if sweep_cache is not None:
        engine = engine_for(config.cost_engine).describe()
        write_json(sweep_cache, {"points": [p.to_dict() for p in points], "engine": engine})
    return points


def ladder_fit(points: Sequence[SweepPoint], integrator: Any) -> tuple[float, float]:
    """(fixed [s], per_spp [s]) of ``integrator``'s reference rungs: the least-squares line
    seconds = fixed + per_spp * spp over the rungs (both clipped at >= 0; one rung: no fixed cost).
    Mitsuba's frame is a kernel launch plus work linear in pixels x samples: at the report's
    ~128^2 pixels the launch is most of a low-spp frame, so scaling the whole frame by the pixel
    count would overstate a larger image's cost."""
    rungs = [
        (float(p.params["spp"]), p.seconds)
        for p in points
        if p.renderer == "reference" and p.params.get("integrator") == integrator
    ]
    if not rungs:
        return 0.0, 0.0
    spp = np.array([r[0] for r in rungs])
    seconds = np.array([r[1] for r in rungs])
    if np.ptp(spp) == 0:
        return 0.0, float(seconds.mean() / spp[0])
    per_spp, fixed = np.polyfit(spp, seconds, 1)
    per_spp = max(float(per_spp), 0.0)
    fixed = max(float(fixed), 0.0)
    return fixed, per_spp


def with_hd_costs(
    scene: Any, config: ReportConfig, points: Sequence[SweepPoint], cache_dir: Path | None
) -> list[SweepPoint]:
    """The points, those the page discusses (:func:`comparison.sweep.points.discussed_points`) with
    ``costs["hd"]``: the same configuration at about ``config.hd_size``^2 pixels (1920 x 1080 at
    1440), aspect kept. A raster point is rendered there by the cost engine (GL: measured, no
    gate at that size, its gate at the report's size applies; NumPy: not rendered, too slow to time
    there, recorded as None); a reference point is estimated from its ladder (:func:`ladder_fit`:
    a fixed cost per frame plus a cost per sample, the samples scaled by the pixel ratio), marked
    ``"estimate"``."""
    if not config.hd_size:
        return list(points)
    hd_scene = resized_scene(scene, config.hd_size)
    pixels = scene.camera.width * scene.camera.height
    hd_pixels = hd_scene.camera.width * hd_scene.camera.height
    size = [hd_scene.camera.width, hd_scene.camera.height]
    engine = engine_for(config.cost_engine)
    result = list(points)
    for i in discussed_points(points, config.budget_for(scene), study_of(scene).budget_limit):
        p = points[i]
        hd: dict[str, Any] = {"size": size, "pixels": hd_pixels}
        if p.renderer == "reference":
            fixed, per_spp = ladder_fit(points, p.params.get("integrator"))
            seconds = fixed + per_spp * float(p.params.get("spp", 0)) * hd_pixels / pixels
            hd.update(
                seconds=seconds, kind="estimate", engine="mitsuba", fit={"fixed": fixed, "per_spp": per_spp}
            )
        elif engine.name == "gl" and (p.costs or {}).get("engine") == "gl":
            settings = config.chosen_for(scene).replace(**p.params)
            baked = None
            if settings.indirect != "none":
                baked = load_or_precompute(hd_scene, settings, cache_dir)
            gl = gl_frame_cost(hd_scene, settings, None, config, radiosity=baked, gate=False)
            if "refused" in gl:
                hd.update(seconds=None, kind="refused", engine="gl", reason=gl["refused"])
            else:
                c = gl["cost"]
                shift = (c["light_passes"] + sum((p.costs or {}).get("precompute", {}).values())) / max(
                    config.amortise_frames, 1
                )
                hd.update(
                    seconds=c["frame_static"] + shift,
                    dynamic=c["frame"],
                    kind="measured",
                    engine="gl",
                    cost=c,
                )
        else:
            hd.update(seconds=None, kind="not measured", engine=(p.costs or {}).get("engine"))
        result[i] = replace(p, costs={**(p.costs or {}), "hd": hd})
    return result


def timing_machines_note(points: Sequence[SweepPoint]) -> str | None:
    """A note for the page when the sweep's times come from more than one machine (a distributed
    run, :mod:`comparison.distributed.cluster`): its chart then compares times of different machines."""
    hosts = sorted({p.timing.host for p in points if p.timing is not None and p.timing.host})
    if len(hosts) < 2:
        return None
    return (
        f"The sweep's times were measured on {len(hosts)} machines ({', '.join(hosts)}; each point's "
        "machine is in results.json): the speed chart mixes them, compare times of one machine only."
    )


def sweep_points(
    scene: Any,
    config: ReportConfig,
    references: Any,
    gi: np.ndarray,
    sweep_cache: Path | None,
    exclude: np.ndarray | None = None,
) -> list[SweepPoint]:
    """The scene's measured sweep (from its cache entry when that was timed on the same engine)."""
    cached = sweep_cache_points(sweep_cache, engine_for(config.cost_engine).describe())
    if cached is not None:
        return cached
    measured = [
        measure_sweep_item(scene, config, references, item, gi, exclude)
        for item in sweep_items(scene, config)
    ]
    cache_dir = getattr(references, "cache_dir", None)
    return finish_sweep(scene, config, measured, gi, sweep_cache, exclude, cache_dir)
