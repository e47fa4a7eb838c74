"""The per-scene analysis of the report: references, gap chain, sweep, artefacts, figures.

:func:`analyse_scene` is called by :func:`comparison.report.report_scene` for one resized scene
and returns the JSON-able part of that scene's ``results.json``; it writes the scene's images and
figures into ``scene_dir``. Stage progress is reported through the ``stage``/``lap`` callbacks.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from localillum.imageio import write_png_preview
from localillum.radiometry import REC709_LUMINANCE
from localillum.render import render

from .config import ReportConfig
from .gap import CHAIN_NAMES, ChainImage, decompose, fit_ambient
from .results import read_json, to_jsonable, write_json
from .scene_variants import physical_scene, with_ambient
from .study import study_of
from .sweep import SweepPoint, metric_result, rasterizer_grid, summarise, time_and_measure, with_secondary_metrics

__all__ = ["analyse_scene", "display_exposure", "CHAIN_METRICS"]

#: Metrics of the table "each chain image against the GI reference".
CHAIN_METRICS = ("relmse", "mse", "psnr", "ssim", "delta_e2000", "flip_hdr", "flip_ldr")

LUMINANCE = np.asarray(REC709_LUMINANCE)


def display_exposure(radiance: np.ndarray, percentile: float = 99.0, target: float = 0.9) -> float:
    """Exposure in stops, rounded to 1/4 stop, mapping the given luminance percentile of the
    non-black pixels of ``radiance`` ((H, W, 3) linear) to ``target``; 0 for a black image."""
    lum = np.asarray(radiance, dtype=np.float64) @ LUMINANCE
    lum = lum[lum > 0]
    if lum.size == 0:
        return 0.0
    level = float(np.percentile(lum, percentile))
    if not level > 0:
        return 0.0
    return round(4.0 * math.log2(target / level)) / 4.0


def _metrics_row(truth: np.ndarray, image: np.ndarray, exclude=None) -> tuple[dict, dict]:
    """({metric: value}, {metric: (H, W) error map}) of ``image`` against ``truth``."""
    row, maps = {}, {}
    for name in CHAIN_METRICS:
        try:
            result = metric_result(image_true=truth, image_test=image, name=name, exclude=exclude)
        except ValueError as error:
            row[name] = None
            row.setdefault("undefined", {})[name] = str(error)
            continue
        row[name], maps[name] = result.value, result.error_map
    return row, maps


def _reference_record(ref) -> dict:
    return {"integrator": ref.integrator, "spp": ref.spp, "seed": ref.seed, "variant": ref.variant,
            "mitsuba_version": ref.mitsuba_version, "seconds": ref.seconds,
            "cache_hit": ref.cache_hit, "scene_hash": ref.scene_hash,
            "mapping": _mapping_list(ref.mapping)}


def _mapping_list(mapping) -> list:
    """[item, status, note] of every entry of a ``reference.mapping.Mapping``."""
    if mapping is None:
        return []
    return [[entry.item, entry.status, entry.note] for entry in mapping.entries]


def emitter_mask(image, scene) -> np.ndarray | None:
    """(H, W) bool: pixels where the camera sees an area light (the rasterizer draws it as an
    emitting rectangle with a shape index >= the scene's shape count), dilated by one pixel for
    the reference's partly covered edge pixels; None when there is none.

    These pixels are left out of every error measure of the report: showing a light source is
    neither model's shading; both sides draw it (radiance L_e), but at its edges the reference's
    pixel-area average and the rasterizer's centre sample differ, and one such pixel at
    L_e ~ 18 outweighs the rest of the image in relMSE.
    """
    import scipy.ndimage

    mask = np.asarray(image.shape_id) >= len(scene.shapes)
    if not mask.any():
        return None
    return scipy.ndimage.binary_dilation(mask, iterations=1)


def _sweep_points(scene, config: ReportConfig, references, gi: np.ndarray, sweep_cache: Path | None,
                  exclude=None) -> list[SweepPoint]:
    if sweep_cache is not None:
        cached = read_json(sweep_cache)
        if cached and cached.get("points"):
            return [SweepPoint.from_dict(p) for p in cached["points"]]
    points, images = [], []
    for label, params in rasterizer_grid(config, scene):
        settings = config.fine.replace(**params)
        point, image = time_and_measure("rasterizer", label, params,
                                        lambda settings=settings: render(scene, settings).radiance, gi, config,
                                        exclude)
        points.append(point)
        images.append(image)
    for j, integrator in enumerate(("direct", "gi")):
        for i, spp in enumerate(config.ladder_spp):
            seed = config.seed + 1 + i + 100 * j
            params = {"integrator": integrator, "spp": int(spp), "seed": seed, "batches": 2}
            point, image = time_and_measure(
                "reference", f"{integrator} {spp} spp", params,
                lambda integrator=integrator, spp=spp, seed=seed:
                    references.uncached(scene, integrator, spp, seed).radiance,
                gi, config, exclude)
            points.append(point)
            images.append(image)
    points = with_secondary_metrics(points, images, gi, config.metrics, config.budget_for(scene), exclude)
    if sweep_cache is not None:
        write_json(sweep_cache, {"points": [p.to_dict() for p in points]})
    return points


def analyse_scene(scene, config: ReportConfig, references, scene_dir: Path, stage, lap,
                  sweep_key: str | None = None, original=None) -> dict:
    """Run every analysis of one scene (``scene``: resized; ``original``: as in its file, for row
    numbers at the native resolution); returns its results (JSON-able)."""
    original = original if original is not None else scene
    notes: list[str] = []
    # -- references (cached) ---------------------------------------------------------------
    stage("references")
    refs = {}
    for integrator, spp in (("unshadowed", config.unshadowed_spp), ("direct", config.direct_spp),
                            ("gi", config.gi_spp)):
        refs[integrator] = references.converged(scene, integrator, spp, config.seed)
    gi = np.asarray(refs["gi"].radiance, dtype=np.float64)
    lap("references")

    # -- empirical chain -------------------------------------------------------------------
    stage("empirical")
    empirical, seconds, triangles = {}, {}, {}
    chosen = config.chosen_for(scene)
    for name, settings in (("empirical", chosen), ("fine_phong", config.fine)):
        image = render(scene, settings)
        empirical[name], seconds[name] = image.radiance, sum(image.timings.values())
        triangles[name] = image.triangle_count
        if name == "fine_phong":
            exclude = emitter_mask(image, scene)
    if exclude is not None:
        notes.append(f"{int(exclude.sum())} pixels showing an area light (and their 1 px border) are left "
                     "out of every error measure: both sides draw the emitter, but its edge pixels (area average vs "
                     "centre sample) at L_e would dominate relMSE.")
    physical, physical_notes = physical_scene(scene)
    notes += physical_notes
    image = render(physical, config.fine)
    empirical["physical"], seconds["physical"] = image.radiance, sum(image.timings.values())
    base = render(with_ambient(physical, None), config.fine).radiance.astype(np.float64)
    basis = render(with_ambient(physical, 1.0), config.fine).radiance.astype(np.float64) - base
    lap("empirical")

    # -- gap ------------------------------------------------------------------------------
    stage("gap")
    arrays = {**empirical, "unshadowed": refs["unshadowed"].radiance, "direct": refs["direct"].radiance,
              "gi": refs["gi"].radiance}
    variances = {k: refs[k].variance_of_mean for k in ("unshadowed", "direct", "gi")}
    chain = [ChainImage(name, label, np.asarray(arrays[name], np.float64),
                        None if variances.get(name) is None else np.asarray(variances[name], np.float64))
             for name, label in CHAIN_NAMES]
    gap = decompose(chain, tolerance=config.gap_tolerance, exclude=exclude)
    if not gap.adds_up:
        notes.append(f"gap decomposition closure above tolerance {config.gap_tolerance}: "
                     f"relMSE {gap.closure_relmse:.3g}, mean {gap.closure_mean_signed:.3g}")
    ambient = fit_ambient(image_true=gi, base=base, basis=basis, scene_ambient=scene.ambient,
                          base_name="I2 (local model, physical BRDF) without ambient", exclude=exclude)
    ambient_shadowed = None
    if not np.any(scene.ambient > 0):
        # With no ambient light in the scene the direct reference is "shadows, no ambient": the
        # best ambient on top of it is what a shadowing rasterizer + ambient could reach.
        ambient_shadowed = fit_ambient(image_true=gi, basis=basis,
                                       base=np.asarray(refs["direct"].radiance, np.float64),
                                       scene_ambient=scene.ambient,
                                       base_name="I4 (direct reference, with shadows), no ambient",
                                       exclude=exclude)
    metrics, error_maps = {}, {}
    for name, _ in CHAIN_NAMES:
        metrics[name], error_maps[name] = _metrics_row(gi, np.asarray(arrays[name], np.float64), exclude)
    lap("gap")

    # -- sweep ----------------------------------------------------------------------------
    stage("sweep")
    sweep_cache = None
    if sweep_key and references.cache_dir is not None:
        sweep_cache = Path(references.cache_dir) / "comparison" / f"sweep-{sweep_key}.json"
    points = _sweep_points(scene, config, references, gi, sweep_cache, exclude)
    noise_map = np.asarray(refs["gi"].variance_of_mean, np.float64) / (gi * gi + 1e-2)
    noise_floor = float(np.mean(noise_map if exclude is None else noise_map[~exclude]))
    sweep = summarise(points, config.budget_for(scene), noise_floor)
    lap("sweep")

    # -- artefacts ------------------------------------------------------------------------
    stage("artefacts")
    from .artefact_measures import ArtefactContext, scene_artefacts

    artefacts = scene_artefacts(ArtefactContext(scene, config, refs, chosen, scene_dir, original, exclude))
    lap("artefacts")

    # -- figures --------------------------------------------------------------------------
    stage("figures")
    from . import charts

    exposure = display_exposure(gi)
    images = {}
    for name, label in CHAIN_NAMES:
        file = f"img_{name}.png"
        write_png_preview(scene_dir / file, np.asarray(arrays[name], np.float64), exposure=exposure,
                          tonemap=config.tonemap)
        record = {"label": label, "png": file}
        if name in refs:
            record.update(_reference_record(refs[name]))
        else:
            record["seconds"] = seconds[name]
        images[name] = record
    write_png_preview(scene_dir / "img_best_ambient.png", base + ambient.best_ambient * basis,
                      exposure=exposure, tonemap=config.tonemap)
    figures = {}
    title = scene.name
    figure = charts.gap_chart(to_jsonable(gap.to_dict()), to_jsonable(ambient.to_dict()),
                              f"{title}: the gap split into its causes")
    figures["gap"] = _save(charts, figure, scene_dir / "gap")
    figure = charts.sweep_chart(to_jsonable(sweep.to_dict()), f"{title}: speed vs accuracy")
    figures["sweep"] = _save(charts, figure, scene_dir / "sweep")
    maps = []
    for key, name, scale in (("relmse", "relMSE map (empirical vs GI)", "log"),
                             ("flip_hdr", "HDR-FLIP (empirical vs GI)", "unit"),
                             ("delta_e2000", "CIEDE2000 (empirical vs GI)", "linear")):
        if key in error_maps["empirical"]:
            shown = error_maps["empirical"][key]
            if exclude is not None:
                shown = np.where(exclude, 0.0, shown)  # left out of the measures: shown as 0
            maps.append((name, shown, scale))
        else:
            notes.append(f"{name} undefined: {metrics['empirical']['undefined'][key]}")
    figure = charts.heatmap_figure(maps, f"{title}: error of the empirical image")
    figures["heatmaps"] = _save(charts, figure, scene_dir / "heatmaps")
    keep = 1.0 if exclude is None else (~exclude)[..., None]
    figure = charts.step_maps_figure([(s.label, s.error_signed * keep) for s in gap.steps],
                                     f"{title}: signed error of each cause, e_k = I_k - I_(k+1)")
    figures["steps"] = _save(charts, figure, scene_dir / "steps")
    lap("figures")

    pick = None if sweep.pick is None else sweep.points[sweep.pick]
    return to_jsonable({
        "scene_name": scene.name,
        "size": [scene.camera.width, scene.camera.height],
        "scene_hash": scene.content_hash(),
        "triangles": triangles,
        "excluded_pixels": 0 if exclude is None else int(exclude.sum()),
        "exposure": exposure,
        "tonemap": config.tonemap,
        "images": images,
        "metrics": metrics,
        "gap": gap.to_dict(),
        "ambient": ambient.to_dict(),
        "ambient_shadowed": ambient_shadowed.to_dict() if ambient_shadowed else None,
        "sweep": sweep.to_dict(),
        "headline": {
            "total_relmse": gap.total_relmse,
            "fractions": {s.key: s.fraction for s in gap.steps},
            "ambient_recovered": ambient.recovered,
            "best_ambient": ambient.best_ambient,
            "budget": sweep.budget,
            "pick": None if pick is None else pick.label,
            "pick_renderer": None if pick is None else pick.renderer,
            "pick_seconds": None if pick is None else pick.seconds,
            "crossover_relmse": sweep.crossover.error,
            "rasterizer_floor_relmse": sweep.crossover.rasterizer_floor,
        },
        "artefacts": artefacts,
        "figures": figures,
        "notes": notes,
        "settings": {"chosen": chosen.to_dict(), "fine": config.fine.to_dict(),
                     "study": _study_dict(study_of(scene))},
    })


def _study_dict(study) -> dict:
    from dataclasses import asdict

    return asdict(study)


def _save(charts, figure, stem: Path) -> dict:
    png, svg = charts.save_figure(figure, stem)
    return {"png": png.name, "svg": svg.name}
