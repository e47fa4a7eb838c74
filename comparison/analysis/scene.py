"""The per-scene analysis of the report: references, empirical gap chain, gap, sweep.

:func:`analyse_scene` is called by :func:`comparison.report.scene.report_scene` for one resized scene
and returns a :class:`SceneAnalysis`: the numbers and the arrays the figures need. It writes no
output file (the only file it touches is the timed sweep's cache entry, ``sweep_cache``, so a
re-run does not re-time); :mod:`comparison.report.scene_figures` writes the images and charts and
:meth:`SceneAnalysis.findings` turns it into the typed :class:`~comparison.results.scene.SceneFindings`.
Stage progress is reported through the ``stage``/``lap`` callbacks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.ndimage

from localillum.radiometry import REC709_LUMINANCE
from localillum.radiosity.precompute import load_or_precompute
from localillum.render import render
from localillum.settings import RenderSettings

from ..gap.chain import SHADOW_SPLIT_CHAIN_NAMES as CHAIN_NAMES
from ..gap.chain import (
    AmbientFit,
    ChainImage,
    GapDecomposition,
    decompose,
    fit_ambient,
    raster_shadowed_image,
)
from ..gap.radiosity import RadiosityComparison, compare_radiosity
from ..measures.convergence import ReferenceNoise, noise_level, reference_noise, smallest_error
from ..results.files import to_jsonable
from ..results.scene import ChainImageRecord, ChainMetrics, FigureFiles, Headline, SceneFindings
from ..study.config import ReportConfig
from ..study.table import study_of
from ..study.variants import physical_scene, with_ambient
from ..sweep.cost import engine_for
from ..sweep.measure import sweep_points, timing_machines_note
from ..sweep.noise_target import converged_gi
from ..sweep.points import SweepResult, metric_result, summarise

__all__ = [
    "CHAIN_METRICS",
    "SceneAnalysis",
    "analyse_scene",
    "display_exposure",
    "emitter_mask",
    "sweep_inputs",
]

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


def _metrics_row(
    image_name: str, truth: np.ndarray, image: np.ndarray, exclude: np.ndarray | None = None
) -> tuple[ChainMetrics, dict[str, np.ndarray]]:
    """(metrics, {metric: (H, W) float64 error map}) of ``image`` against ``truth``."""
    values: dict[str, float | None] = {}
    undefined: dict[str, str] = {}
    maps: dict[str, np.ndarray] = {}
    for name in CHAIN_METRICS:
        try:
            result = metric_result(image_true=truth, image_test=image, name=name, exclude=exclude)
        except ValueError as error:
            values[name] = None
            undefined[name] = str(error)
            continue
        values[name], maps[name] = float(result.value), result.error_map
    return ChainMetrics(image_name, values, undefined), maps


def _image_record(name: str, label: str, ref: Any | None, seconds: float | None) -> ChainImageRecord:
    """The record of one chain image (``ref``: its ``reference.render`` result, None for a
    rasterizer image, which has ``seconds`` instead)."""
    png = f"img_{name}.png"
    if ref is None:
        return ChainImageRecord(name, label, png, seconds)
    mapping = (
        ()
        if ref.mapping is None
        else tuple((entry.item, entry.status, entry.note) for entry in ref.mapping.entries)
    )
    return ChainImageRecord(
        name,
        label,
        png,
        ref.seconds,
        integrator=ref.integrator,
        spp=ref.spp,
        seed=ref.seed,
        variant=ref.variant,
        mitsuba_version=ref.mitsuba_version,
        cache_hit=ref.cache_hit,
        scene_hash=ref.scene_hash,
        mapping=mapping,
    )


def emitter_mask(image: Any, scene: Any) -> np.ndarray | None:
    """(H, W) bool: pixels where the camera sees an area light (the rasterizer draws it as an
    emitting rectangle with a shape index >= the scene's shape count), dilated by one pixel for
    the reference's partly covered edge pixels; None when there is none.

    These pixels are left out of every error measure of the report: showing a light source is
    neither model's shading; both sides draw it (radiance L_e), but at its edges the reference's
    pixel-area average and the rasterizer's centre sample differ, and one such pixel at
    L_e ~ 18 outweighs the rest of the image in relMSE.
    """
    mask = np.asarray(image.shape_id) >= len(scene.shapes)
    if not mask.any():
        return None
    return scipy.ndimage.binary_dilation(mask, iterations=1)


def sweep_inputs(scene: Any, config: ReportConfig, references: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """What each sweep point is measured against, as :func:`analyse_scene` computes it: the GI
    reference at the spp of its noise target (:func:`converged_gi`, from the same three raster
    images, so a distributed run scores its sweep chunks against the same reference; (H, W, 3)
    float64, from the reference cache) and the emitter mask of the fine image ((H, W) bool, or
    None; :func:`emitter_mask`)."""
    fine = render(scene, config.fine)
    exclude = emitter_mask(fine, scene)
    physical, _ = physical_scene(scene)
    images = [
        render(scene, config.chosen_for(scene)).radiance,
        fine.radiance,
        render(physical, config.fine).radiance,
    ]
    gi, _, _ = converged_gi(scene, config, references, images, exclude)
    return np.asarray(gi.radiance, dtype=np.float64), exclude


@dataclass(frozen=True, eq=False)
class SceneAnalysis:
    """Everything the analysis of one scene computed (equality by identity: it holds arrays).

    arrays: chain image name -> (H, W, 3) float64 linear radiance (rasterizer images in the
        scene's radiance unit, references as rendered); best_ambient: (H, W, 3) float64, I2
        without ambient plus the best ambient term; exclude: (H, W) bool pixels left out of every
        measure, or None; error_maps: chain image -> metric -> (H, W) float64 error map against GI;
        refs: integrator -> ``reference.render`` result (the artefact measures read them);
        chosen: the judged empirical settings (I0); radiosity: the radiosity image against GI beside
        the chain (:mod:`comparison.gap.radiosity`), for scenes whose study asks for it, else None.
    """

    scene: Any
    original: Any
    chosen: RenderSettings
    refs: Mapping[str, Any]
    arrays: Mapping[str, np.ndarray]
    best_ambient: np.ndarray
    exclude: np.ndarray | None
    exposure: float
    images: tuple[ChainImageRecord, ...]
    triangles: Mapping[str, int]
    metrics: tuple[ChainMetrics, ...]
    error_maps: Mapping[str, Mapping[str, np.ndarray]]
    gap: GapDecomposition
    ambient: AmbientFit
    ambient_shadowed: AmbientFit | None
    sweep: SweepResult
    notes: tuple[str, ...]
    settings: Mapping[str, Any]
    radiosity: RadiosityComparison | None = None
    noise: ReferenceNoise | None = None

    def headline(self) -> Headline:
        """The index row's numbers of this scene."""
        sweep = self.sweep
        pick = None if sweep.pick is None else sweep.points[sweep.pick]
        return Headline(
            total_relmse=self.gap.total_relmse,
            fractions={s.key: s.fraction for s in self.gap.steps},
            ambient_recovered=self.ambient.recovered,
            best_ambient=self.ambient.best_ambient,
            budget=sweep.budget,
            pick=None if pick is None else pick.label,
            pick_renderer=None if pick is None else pick.renderer,
            pick_seconds=None if pick is None else pick.seconds,
            # only a crossing of the speed curves is a crossover (issue 12, item 5)
            crossover_relmse=sweep.crossover.error if sweep.crossover.kind in ("speed", "always") else None,
            rasterizer_floor_relmse=sweep.crossover.rasterizer_floor,
        )

    def findings(
        self, config: ReportConfig, artefacts: Mapping[str, Any] | None, figures: Mapping[str, FigureFiles]
    ) -> SceneFindings:
        """The typed results of this scene, with the artefact measures' JSON and the chart files."""
        scene = self.scene
        shadowed = None if self.ambient_shadowed is None else to_jsonable(self.ambient_shadowed.to_dict())
        gap = self.gap.to_dict()
        if self.radiosity is not None:
            gap["radiosity"] = self.radiosity.to_dict()
        return SceneFindings(
            scene_name=scene.name,
            size=(scene.camera.width, scene.camera.height),
            scene_hash=scene.content_hash(),
            triangles=dict(self.triangles),
            excluded_pixels=0 if self.exclude is None else int(self.exclude.sum()),
            exposure=self.exposure,
            tonemap=config.tonemap,
            images=self.images,
            metrics=self.metrics,
            gap=to_jsonable(gap),
            ambient=to_jsonable(self.ambient.to_dict()),
            ambient_shadowed=shadowed,
            sweep=to_jsonable(self.sweep.to_dict()),
            headline=self.headline(),
            artefacts=None if artefacts is None else to_jsonable(artefacts),
            figures=dict(figures),
            notes=self.notes,
            settings=to_jsonable(self.settings),
            reference_noise=None if self.noise is None else to_jsonable(self.noise.to_dict()),
        )


def _radiosity_comparison(
    scene: Any,
    config: ReportConfig,
    references: Any,
    gap: GapDecomposition,
    arrays: Mapping[str, np.ndarray],
    exclude: np.ndarray | None,
) -> RadiosityComparison | None:
    """The judged configuration with radiosity (``config.radiosity_for``) against GI beside the
    chain, for scenes whose study asks for it; its precomputation comes from the reference cache."""
    if not study_of(scene).radiosity:
        return None
    settings = config.radiosity_for(scene)
    baked = load_or_precompute(scene, settings, getattr(references, "cache_dir", None))
    image = render(scene, settings, radiosity=baked)
    fields = (
        "indirect",
        "radiosity_patches",
        "hemicube_resolution",
        "radiosity_solver",
        "radiosity_tolerance",
    )
    label = (
        f"I0 + radiosity ({settings.indirect}, {baked.patches.count} patches, hemicube "
        f"{settings.hemicube_resolution})"
    )
    return compare_radiosity(
        gap,
        arrays["empirical"],
        arrays["gi"],
        image.radiance,
        label=label,
        settings={k: getattr(settings, k) for k in fields},
        precompute_seconds=float(baked.stats["seconds"]["total"]),
        frame_seconds=sum(image.timings.values()),
        exclude=exclude,
    )


#: The error maps of the heat-map figure: (metric, title, colour scale).
HEATMAPS = (
    ("relmse", "relMSE map (empirical vs GI)", "log"),
    ("flip_hdr", "HDR-FLIP (empirical vs GI)", "unit"),
    ("delta_e2000", "CIEDE2000 (empirical vs GI)", "linear"),
)


def analyse_scene(
    scene: Any,
    config: ReportConfig,
    references: Any,
    stage: Callable[[str], None],
    lap: Callable[[str], None],
    sweep_cache: Path | None = None,
    original: Any = None,
) -> SceneAnalysis:
    """Run the analyses of one scene (``scene``: resized; ``original``: as in its file, for row
    numbers at the native resolution); see the module docstring."""
    original = original if original is not None else scene
    notes: list[str] = []
    # -- references (cached) ---------------------------------------------------------------
    stage("references")
    refs = {}
    for integrator, spp in (
        ("unshadowed", config.unshadowed_spp),
        ("direct", config.direct_spp),
        ("gi", config.gi_spp),
    ):
        refs[integrator] = references.converged(scene, integrator, spp, config.seed)
    gi = np.asarray(refs["gi"].radiance, dtype=np.float64)
    lap("references")

    # -- empirical chain -------------------------------------------------------------------
    stage("empirical")
    empirical, seconds, triangles = {}, {}, {}
    chosen = config.chosen_for(scene)
    exclude = None
    for name, settings in (("empirical", chosen), ("fine_phong", config.fine)):
        image = render(scene, settings)
        empirical[name], seconds[name] = image.radiance, sum(image.timings.values())
        triangles[name] = image.triangle_count
        if name == "fine_phong":
            exclude = emitter_mask(image, scene)
    if exclude is not None:
        notes.append(
            f"{int(exclude.sum())} pixels showing an area light (and their 1 px border) are left "
            "out of every error measure: both sides draw the emitter, but its edge pixels (area average vs "
            "centre sample) at L_e would dominate relMSE."
        )
    physical, physical_notes = physical_scene(scene)
    notes += physical_notes
    image = render(physical, config.fine)
    empirical["physical"], seconds["physical"] = image.radiance, sum(image.timings.values())
    # I2s: I2 with the raster's shadow maps; it splits the chain's shadow step (comparison.gap.chain).
    resolution, pcf = config.gap_shadows
    image = render(
        physical,
        config.fine.replace(shadows="map", shadow_map_resolution=int(resolution), shadow_pcf=int(pcf)),
    )
    physical_shadowed, seconds["raster_shadowed"] = image.radiance, sum(image.timings.values())
    base = render(with_ambient(physical, None), config.fine).radiance.astype(np.float64)
    basis = render(with_ambient(physical, 1.0), config.fine).radiance.astype(np.float64) - base
    lap("empirical")

    # -- the GI reference's noise target (issue 12, item 6; its time counts as "references") ---
    rasters = ("empirical", "fine_phong", "physical")
    refs["gi"], history, candidates = converged_gi(
        scene, config, references, [empirical[name] for name in rasters], exclude
    )
    gi = np.asarray(refs["gi"].radiance, dtype=np.float64)
    spp = history[-1][0]
    lap("references")

    # -- gap ------------------------------------------------------------------------------
    stage("gap")
    arrays = {
        **empirical,
        "unshadowed": refs["unshadowed"].radiance,
        "direct": refs["direct"].radiance,
        "gi": refs["gi"].radiance,
    }
    arrays = {k: np.asarray(v, np.float64) for k, v in arrays.items()}
    arrays["raster_shadowed"] = raster_shadowed_image(
        arrays["unshadowed"], arrays["physical"], physical_shadowed
    )
    variances = {k: refs[k].variance_of_mean for k in ("unshadowed", "direct", "gi")}
    variances["raster_shadowed"] = refs["unshadowed"].variance_of_mean  # I2, I2s are deterministic
    chain = [
        ChainImage(
            name,
            label,
            arrays[name],
            None if variances.get(name) is None else np.asarray(variances[name], np.float64),
        )
        for name, label in CHAIN_NAMES
    ]
    gap = decompose(chain, tolerance=config.gap_tolerance, exclude=exclude)
    if not gap.adds_up:
        notes.append(
            f"gap decomposition closure above tolerance {config.gap_tolerance}: "
            f"relMSE {gap.closure_relmse:.3g}, mean {gap.closure_mean_signed:.3g}"
        )
    ambient = fit_ambient(
        image_true=gi,
        base=base,
        basis=basis,
        scene_ambient=scene.ambient,
        base_name="I2 (local model, physical BRDF) without ambient",
        exclude=exclude,
    )
    ambient_shadowed = None
    if not np.any(scene.ambient > 0):
        # With no ambient light in the scene the direct reference is "shadows, no ambient": the
        # best ambient on top of it is what a shadowing rasterizer + ambient could reach.
        ambient_shadowed = fit_ambient(
            image_true=gi,
            base=arrays["direct"],
            basis=basis,
            scene_ambient=scene.ambient,
            base_name="I4 (direct reference, with shadows), no ambient",
            exclude=exclude,
        )
    radiosity = _radiosity_comparison(scene, config, references, gap, arrays, exclude)
    metrics, error_maps = [], {}
    for name, _ in CHAIN_NAMES:
        row, error_maps[name] = _metrics_row(name, gi, arrays[name], exclude)
        metrics.append(row)
    lap("gap")

    # -- sweep ----------------------------------------------------------------------------
    stage("sweep")
    points = sweep_points(scene, config, references, gi, sweep_cache, exclude)
    machines = timing_machines_note(points)
    if machines is not None:
        notes.append(machines)
    noise_floor = noise_level(gi, refs["gi"].variance_of_mean, exclude)
    engines = {
        "raster": engine_for(config.cost_engine).to_dict(),
        "mitsuba": references.info() if hasattr(references, "info") else None,
        "amortise_frames": config.amortise_frames,
    }
    study = study_of(scene)
    topic = None if study.budget_measure is None else (study.budget_measure, float(study.budget_limit or 0))
    sweep = summarise(points, config.budget_for(scene), noise_floor, engines, topic)
    lap("sweep")
    raster = [p.relmse for p in points if p.renderer == "rasterizer"]
    noise = reference_noise(
        spp,
        history[-1][1],
        smallest_error([*candidates[: len(rasters)], *raster]),  # the errors the page reports
        config.noise_target_fraction,
        history,
    )
    if not noise.converged:
        notes.append(
            "Reference not converged: " + noise.statement() + " Errors near the noise level and the "
            "shares marked noise are not resolved."
        )

    empirical_metrics = metrics[0]
    for key, title, _ in HEATMAPS:
        if key not in error_maps["empirical"]:
            notes.append(f"{title} undefined: {empirical_metrics.undefined[key]}")
    images = tuple(
        _image_record(name, label, refs.get(name), seconds.get(name)) for name, label in CHAIN_NAMES
    )
    return SceneAnalysis(
        scene=scene,
        original=original,
        chosen=chosen,
        refs=refs,
        arrays=arrays,
        best_ambient=base + ambient.best_ambient * basis,
        exclude=exclude,
        exposure=display_exposure(gi),
        images=images,
        triangles=triangles,
        metrics=tuple(metrics),
        error_maps=error_maps,
        gap=gap,
        ambient=ambient,
        ambient_shadowed=ambient_shadowed,
        sweep=sweep,
        notes=tuple(notes),
        noise=noise,
        radiosity=radiosity,
        settings={
            "chosen": chosen.to_dict(),
            "fine": config.fine.to_dict(),
            "study": asdict(study_of(scene)),
        },
    )
