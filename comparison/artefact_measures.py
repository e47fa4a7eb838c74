"""Artefact measures and stability sweeps on the report pages, where a scene calls for them.

A scene names its measures in ``[study] measures`` (:data:`comparison.study.MEASURES`); each name
maps to a function in :data:`MEASURES` that renders what it needs at the report's size, applies
the pure measures of :mod:`comparison.artefacts` and returns a section for the page:
``{"name", "title", "method", "table": {"columns", "rows"}, "headline", "figure", "values"}``
("values" is the machine-readable part; "figure" the chart files, if any).

References: measures that need the truth use the scene's converged *unshadowed* Mitsuba reference
(exact shapes, what the local model computes; noise-free for point, spot and directional lights),
so that they measure the rasterizer's own artefacts and not the missing global light.
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from comparison import artefacts as art
from comparison.metrics import relmse
from localillum.database import build_world
from localillum.imageio import write_png_preview
from localillum.render import render
from localillum.scene import Scene
from localillum.settings import RenderSettings

from .analysis import display_exposure
from .config import ReportConfig
from .lecture_measures import depth_cue_effect, pipeline_stages
from .scene_variants import physical_scene, scene_variant
from .study import study_of

__all__ = ["MEASURES", "ArtefactContext", "scene_artefacts"]


@dataclass(frozen=True)
class ArtefactContext:
    """What a measure gets: the (resized) scene, report options, the converged references by
    integrator, the judged configuration, the scene's output folder and the original scene
    (for row numbers given at its native resolution)."""

    scene: Scene
    config: ReportConfig
    references: Mapping[str, Any]
    chosen: RenderSettings
    scene_dir: Path
    original: Scene
    exclude: np.ndarray | None = None

    def relmse(self, image_true: np.ndarray, image_test: np.ndarray) -> float:
        """relMSE without the pixels the report leaves out (seen light sources)."""
        return relmse(image_true, image_test, exclude=self.exclude).value

    def noise(self) -> float:
        """mean(Var / (L^2 + 0.01)) of the unshadowed reference: its own relMSE noise."""
        truth = self.unshadowed()
        ratio = np.asarray(self.references["unshadowed"].variance_of_mean, np.float64) / (
            truth * truth + 1e-2
        )
        return float(np.mean(ratio if self.exclude is None else ratio[~self.exclude]))

    def render(self, settings: RenderSettings, scene=None):
        return render(scene if scene is not None else self.scene, settings)

    def unshadowed(self) -> np.ndarray:
        return np.asarray(self.references["unshadowed"].radiance, dtype=np.float64)

    def levels(self) -> list[int]:
        return sorted(set(study_of(self.scene).tessellation_levels))

    def figure(
        self,
        name: str,
        x,
        series: dict,
        *,
        xlabel: str,
        ylabel: str,
        title: str,
        logx: bool = False,
        logy: bool = False,
    ) -> dict:
        from . import charts

        figure = charts.series_chart(
            x, series, xlabel=xlabel, ylabel=ylabel, title=title, logx=logx, logy=logy
        )
        png, svg = charts.save_figure(figure, self.scene_dir / f"artefact_{name}")
        return {"png": png.name, "svg": svg.name}


def _rows(columns: list[str], rows: list[list]) -> dict:
    return {"columns": columns, "rows": rows}


def _finite(values) -> bool:
    return bool(np.all(np.isfinite(np.asarray(values, dtype=np.float64))))


# ----------------------------------------------------------------------------------------------
# interpolation artefacts


def mach_bands(ctx: ArtefactContext) -> dict:
    scene = ctx.scene
    row = study_of(scene).scan_row
    if row < 0:
        row = scene.camera.height // 2
    else:
        row = min(scene.camera.height - 1, round(row * scene.camera.height / ctx.original.camera.height))
    truth = ctx.render(ctx.config.fine)
    truth_profile = art.luminance(truth.radiance)[row]
    rows, values, series = [], {}, {}
    peak = float(np.max(truth_profile)) or 1.0
    for shading in ("flat", "gouraud", "phong"):
        image = ctx.render(ctx.chosen.replace(shading=shading))
        # Interior only: 3 px (the surround's sigma) from any silhouette on the row, where the
        # response would measure the outline's step against the background, not the shading.
        import scipy.ndimage

        valid = scipy.ndimage.binary_erosion(image.coverage[row] & truth.coverage[row], iterations=3)
        if not valid.any():
            continue
        profile = art.luminance(image.radiance)[row]
        bands = art.mach_band_overshoot(profile, reference=truth_profile, valid=valid)
        values[shading] = {
            "overshoot": bands.overshoot,
            "undershoot": bands.undershoot,
            "magnitude": bands.magnitude,
            "relative": bands.magnitude / peak,
        }
        rows.append([shading, bands.overshoot, bands.undershoot, bands.magnitude / peak])
        series[f"{shading} (luminance)"] = profile
    series["Phong, fine (truth)"] = truth_profile
    figure = ctx.figure(
        "mach_bands",
        np.arange(truth_profile.size),
        series,
        xlabel="pixel column",
        ylabel="luminance",
        title=f"scan line {row} at tessellation {ctx.chosen.tessellation}",
    )
    head = ", ".join(f"{k} {v['relative']:.3g}" for k, v in values.items())
    return {
        "name": "mach_bands",
        "title": "Mach bands along a scan line",
        "method": (
            f"Row {row}: centre-surround (difference-of-Gaussians, sigma 1 and 3 px) response of "
            "the luminance profile minus the fine Phong profile (comparison.artefacts."
            f"mach_band_overshoot), at tessellation {ctx.chosen.tessellation}, over the covered "
            "pixels at least 3 px from a silhouette; relative = strongest band / peak luminance "
            "of the row."
        ),
        "table": _rows(["shading", "overshoot", "undershoot", "relative"], rows),
        "headline": f"Mach-band strength relative to the row's peak: {head}.",
        "figure": figure,
        "values": values,
    }


def highlight(ctx: ArtefactContext) -> dict:
    scene = ctx.scene
    truth = ctx.unshadowed()
    fine = ctx.render(ctx.config.fine)
    import scipy.ndimage

    glossy = [i for i, shape in enumerate(scene.shapes) if np.any(scene.materials[shape.material].k_s > 0)]
    levels = sorted(set(ctx.levels()) | {8, 32, 128})
    # rows: [shape, level, Gouraud error, Gouraud offset, Phong error, Phong offset]
    rows: list[list[Any]] = []
    values: dict[str, dict[str, dict[str, Any]]] = {}
    series: dict = {}
    for index in glossy:
        mask = scipy.ndimage.binary_erosion(fine.shape_id == index, iterations=1)
        if not mask.any() or not (art.luminance(truth)[mask] > 0).any():
            continue
        name = scene.shapes[index].name
        for shading in ("gouraud", "phong"):
            errors = []
            for level in levels:
                image = ctx.render(ctx.chosen.replace(shading=shading, tessellation=level))
                result = art.missed_highlight_error(image_true=truth, image_test=image.radiance, mask=mask)
                errors.append(result.relative_peak_error)
                values.setdefault(name, {}).setdefault(shading, {})[str(level)] = {
                    "relative_peak_error": result.relative_peak_error,
                    "offset_px": result.offset_px,
                }
                if shading == "gouraud":
                    rows.append([name, level, result.relative_peak_error, result.offset_px, None, None])
                else:
                    rows[-len(levels) + levels.index(level)][4:] = [
                        result.relative_peak_error,
                        result.offset_px,
                    ]
            series[f"{name} {shading}"] = errors
    if not rows:
        return {"name": "highlight", "title": "Missed highlights", "notes": ["no glossy shape in view"]}
    figure = ctx.figure(
        "highlight",
        levels,
        series,
        xlabel="tessellation level",
        ylabel="relative peak error vs reference",
        title="highlight peak",
        logx=True,
    )
    pick = [r for r in rows if r[1] in (8, 32, 128)]
    head = "; ".join(f"{r[0]} t{r[1]}: Gouraud {r[2]:+.1%}, Phong {r[4]:+.1%}" for r in pick[:9])
    return {
        "name": "highlight",
        "title": "Missed highlights (peak and position)",
        "method": (
            "Peak luminance and its sub-pixel position inside each glossy shape (eroded coverage), "
            "Gouraud and Phong shading against the unshadowed Mitsuba reference "
            "(comparison.artefacts.missed_highlight_error; negative = too dim or missed). "
            "For classic materials the reference is the physical lobe with the same peak at "
            "normal incidence (reference.translate)."
        ),
        "table": _rows(
            [
                "shape",
                "tessellation",
                "Gouraud peak error",
                "Gouraud offset px",
                "Phong peak error",
                "Phong offset px",
            ],
            rows,
        ),
        "headline": f"Highlight peak error: {head}.",
        "figure": figure,
        "values": values,
    }


def silhouette(ctx: ArtefactContext) -> dict:
    from reference.render import render_aovs

    truth = ctx.unshadowed()
    aovs = render_aovs(ctx.scene, ctx.config.fine)
    ids_reference = np.asarray(aovs.shape_id, dtype=np.int64)
    levels = ctx.levels()
    rows, sums, mismatches = [], [], []
    for level in levels:
        image = ctx.render(ctx.chosen.replace(tessellation=level))
        result = art.silhouette_band_error(
            image_true=truth,
            image_test=image.radiance,
            ids_test=image.shape_id,
            ids_true=ids_reference,
            width=2,
        )
        rows.append([level, result.mismatched, result.mean_abs, result.sum_abs, result.band_pixels])
        sums.append(result.sum_abs)
        mismatches.append(result.mismatched)
    usable = [(lv, m) for lv, m in zip(levels, mismatches, strict=True) if m > 0]
    fit = art.fit_convergence_order(*zip(*usable, strict=True)) if len(usable) >= 2 else None
    title = "silhouette: pixels whose shape differs"
    if fit is not None:
        title += f" (order {fit.order:.2f})"
    figure = ctx.figure(
        "silhouette",
        levels,
        {"id mismatches [px]": [max(m, 0.5) for m in mismatches], "sum |error| in band": sums},
        xlabel="tessellation level",
        ylabel="pixels / radiance x pixels",
        title=title,
        logx=True,
        logy=True,
    )
    return {
        "name": "silhouette",
        "title": "Silhouette faceting against tessellation",
        "method": (
            "Pixels whose shape id differs between the rasterizer (Image.shape) and Mitsuba's exact "
            "shapes, both sampled at pixel centres (reference.render.render_aovs): the area error of "
            "the inscribed polygon; its order fitted by comparison.artefacts.fit_convergence_order "
            "over the levels with a non-zero count. Also |rasterizer - unshadowed reference| in a "
            "2 px band around both outlines (silhouette_band_error), which floors at the "
            "reference's pixel averaging (anti-aliasing)."
        ),
        "table": _rows(
            [
                "tessellation",
                "id mismatches [px]",
                "mean |error| in band",
                "sum |error| in band",
                "band pixels",
            ],
            rows,
        ),
        "headline": (
            f"The silhouette's area error falls with order {fit.order:.2f} in the tessellation "
            f"level ({mismatches[0]} px at {levels[0]}, {mismatches[-1]} px at {levels[-1]})."
            if fit is not None
            else f"id mismatches: {mismatches}"
        ),
        "figure": figure,
        "values": {
            "levels": levels,
            "mismatched": mismatches,
            "sum_abs": sums,
            "fit": _dataclass_dict(fit) if fit is not None else None,
        },
    }


def _turn_shapes(table: dict) -> None:
    for shape in table["shapes"]:
        turn = {"rotate": {"axis": [0.0, 0.0, 1.0], "angle": 90.0}}
        shape["transform"] = [turn, *shape.get("transform", [])]


def diagonal_splits(ctx: ArtefactContext) -> dict[str, float]:
    """Mean |difference| (channel mean, over the pixels both cover) between the image and the image
    with every shape turned 90 degrees about its object z axis (a square: the same geometry with
    the other diagonal split), per shading mode (issue 12, item 7)."""
    turned = scene_variant(ctx.scene, "other diagonal", _turn_shapes)
    out = {}
    for shading in ("gouraud", "phong"):
        a = ctx.render(ctx.chosen.replace(shading=shading))
        b = ctx.render(ctx.chosen.replace(shading=shading), turned)
        both = a.coverage & b.coverage
        diff = np.abs(a.radiance.astype(np.float64) - b.radiance).mean(axis=-1)
        out[shading] = float(diff[both].mean()) if both.any() else 0.0
    return out


def orientation(ctx: ArtefactContext) -> dict:
    camera = ctx.scene.camera
    angles = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0]
    results = {}
    for shading in ("gouraud", "phong"):
        settings = ctx.chosen.replace(shading=shading)

        def render_at(angle, settings=settings):
            up = art.roll_up_vector(camera.origin, camera.target, camera.up, angle)
            image = render(ctx.scene.with_camera(up=up), settings)
            return image.radiance, image.coverage

        results[shading] = art.orientation_dependence(render_at, angles[1:])
    # the lecture's incremental shader: the quad kept whole, edge-then-span (localillum.scanline)
    scan_settings = ctx.chosen.replace(shading="gouraud", interpolation="scanline")

    def render_scan(angle: float) -> tuple[np.ndarray, np.ndarray]:
        up = art.roll_up_vector(camera.origin, camera.target, camera.up, angle)
        image = render(ctx.scene.with_camera(up=up), scan_settings)
        return image.radiance, image.coverage

    scan = art.orientation_dependence(render_scan, angles[1:])
    splits = diagonal_splits(ctx)
    rows = [
        [
            angle,
            float(results["gouraud"].mean_abs[i]),
            float(results["phong"].mean_abs[i]),
            float(scan.mean_abs[i]),
        ]
        for i, angle in enumerate(angles[1:])
    ]
    against = ""
    if ctx.references.get("unshadowed") is not None:
        truth = ctx.unshadowed()
        tri = ctx.relmse(truth, ctx.render(scan_settings.replace(interpolation="screen")).radiance)
        whole = ctx.relmse(truth, ctx.render(scan_settings).radiance)
        against = (
            f" Against the unshadowed reference: triangulated Gouraud relMSE {tri:.3g}, the quad "
            f"kept whole (scan-line) {whole:.3g}."
        )
    figure = ctx.figure(
        "orientation",
        angles[1:],
        {**{s: r.mean_abs for s, r in results.items()}, "gouraud scan-line quad": scan.mean_abs},
        xlabel="rotation about the view axis [deg]",
        ylabel="mean |rotated back - unrotated|",
        title="orientation dependence",
    )
    return {
        "name": "orientation",
        "title": "Orientation dependence (rotate, render, rotate back)",
        "method": (
            "The camera is rolled so that the image turns counter-clockwise by the angle, the render "
            "is rotated back (bilinear) and compared with the unrotated one inside both coverages, "
            "eroded 1 px (comparison.artefacts.orientation_dependence), at tessellation "
            f"{ctx.chosen.tessellation}. A triangle rasterizer is covariant under the rotation, so "
            "both columns measure resampling only; the lecture's scan-line interpolation of a quad "
            "is not (comparison.artefacts.split_quad_gap gives its closed-form gap)."
        ),
        "notes": [
            f"Both diagonal splits rendered (every shape turned 90 degrees about its own z axis: "
            f"the same square, the other diagonal): mean |difference| over the quad Gouraud "
            f"{splits['gouraud']:.3g}, Phong {splits['phong']:.3g}. This is the lecture's "
            "orientation "
            "artefact of the triangulated quad; the rotate-and-rotate-back table below measures "
            "resampling only (a triangle rasterizer is covariant under rotation)."
        ],
        "diagonal_splits": splits,
        "table": _rows(
            [
                "angle deg",
                "Gouraud mean |diff| (resampling)",
                "Phong mean |diff| (resampling)",
                "Gouraud scan-line quad mean |diff|",
            ],
            rows,
        ),
        "headline": (
            f"The two diagonal splits differ by {splits['gouraud']:.3g} (Gouraud) and "
            f"{splits['phong']:.3g} (Phong); rotating the whole image changes it by at most "
            f"{max(r[1] for r in rows):.3g} (Gouraud), {max(r[2] for r in rows):.3g} (Phong): "
            f"resampling. The quad kept whole and interpolated along scan-lines (the lecture's "
            f"shader) changes by up to {max(r[3] for r in rows):.3g} when the image turns: the "
            f"lecture's orientation dependence.{against}"
        ),
        "figure": figure,
        "values": {
            s: {"angles": angles[1:], "mean_abs": r.mean_abs, "max_abs": r.max_abs}
            for s, r in results.items()
        },
    }


def perspective(ctx: ArtefactContext) -> dict:
    rows: list[list[float]] = []
    series: dict[str, list[float]] = {"gouraud": [], "phong": []}
    levels = ctx.levels()
    for level in levels:
        row: list[float] = [level]
        for shading in ("gouraud", "phong"):
            settings = ctx.chosen.replace(shading=shading, tessellation=level)
            correct = ctx.render(settings)
            screen = ctx.render(settings.replace(interpolation="screen"))
            stats = art.perspective_error(
                screen.radiance, correct.radiance, correct.coverage & screen.coverage
            )
            row += [stats.mean_abs, stats.relative]
            series[shading].append(stats.relative)
        rows.append(row)
    figure = ctx.figure(
        "perspective",
        levels,
        series,
        xlabel="tessellation level",
        ylabel="mean |screen - perspective| / mean",
        title="perspective dependence",
        logx=True,
    )
    return {
        "name": "perspective",
        "title": "Perspective dependence (screen-linear vs perspective-correct)",
        "method": (
            "Mean |screen-linear - perspective-correct interpolation| over the covered pixels, "
            "relative to the mean radiance (comparison.artefacts.perspective_error), Gouraud and "
            "Phong shading."
        ),
        "table": _rows(
            [
                "tessellation",
                "Gouraud mean |diff|",
                "Gouraud relative",
                "Phong mean |diff|",
                "Phong relative",
            ],
            rows,
        ),
        "headline": (
            f"At tessellation {levels[0]}: Gouraud {rows[0][2]:.1%}, Phong {rows[0][4]:.1%} of the "
            f"mean radiance; at {levels[-1]}: {rows[-1][2]:.1%} and {rows[-1][4]:.1%}."
        ),
        "figure": figure,
        "values": {"levels": levels, "relative": series},
        "images": measure_images(
            ctx,
            "perspective",
            [
                ("perspective-correct", ctx.chosen.replace(shading="gouraud", tessellation=levels[0])),
                (
                    "screen-linear",
                    ctx.chosen.replace(shading="gouraud", tessellation=levels[0], interpolation="screen"),
                ),
            ],
        ),
    }


def measure_images(ctx: ArtefactContext, stem: str, items: list[tuple[str, RenderSettings]]) -> list[dict]:
    """Render each (label, settings), write ``<stem>_<k>.png`` into the scene folder with the GI
    reference's display exposure (the page's tone mapping) and return [{"label", "png"}]."""
    gi = ctx.references.get("gi")
    exposure = display_exposure(np.asarray(gi.radiance)) if gi is not None else 0.0
    out = []
    for k, (label, settings) in enumerate(items):
        png = f"{stem}_{k}.png"
        write_png_preview(
            Path(ctx.scene_dir) / png,
            ctx.render(settings).radiance,
            exposure=exposure,
            tonemap=getattr(ctx.config, "tonemap", "reinhard"),
        )
        out.append({"label": f"{label} ({settings.shading} t{settings.tessellation})", "png": png})
    return out


def refinement(ctx: ArtefactContext) -> dict:
    physical, _ = physical_scene(ctx.scene)
    truth = ctx.unshadowed()
    noise = ctx.noise()
    levels = ctx.levels()
    rows, series, knees = [], {}, {}
    for shading in ("flat", "gouraud", "phong"):
        errors, costs = [], []
        for level in levels:
            image = ctx.render(ctx.chosen.replace(shading=shading, tessellation=level), physical)
            errors.append(ctx.relmse(image_true=truth, image_test=image.radiance))
            costs.append(float(image.triangle_count))
        series[shading] = errors
        knee = art.refinement_knee(levels, errors, noise_floor=noise)
        knees[shading] = knee
        rows.append([shading, *errors, knee.level, knee.reason])
    figure = ctx.figure(
        "refinement",
        levels,
        series,
        xlabel="tessellation level",
        ylabel="relMSE vs unshadowed reference",
        title="refine the triangulation",
        logx=True,
        logy=True,
    )
    return {
        "name": "refinement",
        "title": "Refine the triangulation: where it stops paying",
        "method": (
            "relMSE of the rasterizer (physical materials, as the reference maps them) against the "
            "unshadowed Mitsuba reference, so only interpolation, tessellation and pixel sampling "
            "remain; the knee is the first level from which no finer level removes 10 % of the "
            "error per doubling, or whose error is at the reference's noise "
            f"({noise:.2g}) (comparison.artefacts.refinement_knee)."
        ),
        "table": _rows(["shading", *[f"t{lv}" for lv in levels], "knee level", "why"], rows),
        "headline": "Refinement stops paying at "
        + ", ".join(f"{s} t{int(k.level)} ({k.reason})" for s, k in knees.items())
        + ".",
        "figure": figure,
        "values": {
            "levels": levels,
            "relmse": series,
            "knee": {s: _dataclass_dict(k) for s, k in knees.items()},
        },
    }


# ----------------------------------------------------------------------------------------------
# stability sweeps


def _sweep_table(name: str, parameter: str, xs, images, *, bound: float) -> tuple[dict, list]:
    means = [float(np.mean(im)) for im in images]
    peaks = [float(np.max(im)) for im in images]
    finite = all(_finite(im) for im in images)
    bounded = all(art.is_finite_bounded(im, bound, lower=0.0) for im in images)
    jump, where = art.max_relative_jump(np.array(means))
    values = {
        parameter: list(xs),
        "mean": means,
        "peak": peaks,
        "finite": finite,
        "bounded": bounded,
        "bound": bound,
        "max_relative_jump_of_mean": jump,
        "worst_step": [xs[where], xs[min(where + 1, len(xs) - 1)]],
    }
    rows = [[x, m, p] for x, m, p in zip(xs, means, peaks, strict=True)]
    return values, rows


def _stability_section(ctx, name, title, parameter, xs, images, method, *, bound, logx) -> dict:
    values, rows = _sweep_table(name, parameter, xs, images, bound=bound)
    figure = ctx.figure(
        name,
        xs,
        {"mean radiance": values["mean"], "peak radiance": values["peak"]},
        xlabel=parameter,
        ylabel="radiance",
        title=title,
        logx=logx,
        logy=True,
    )
    a, b = values["worst_step"]
    headline = (
        f"All images finite: {'yes' if values['finite'] else 'NO'}; within [0, {bound:g}]: "
        f"{'yes' if values['bounded'] else 'NO'}; largest relative jump of the mean between "
        f"neighbouring values {values['max_relative_jump_of_mean']:.3g} ({parameter} {a:g} -> {b:g})."
    )
    return {
        "name": name,
        "title": title,
        "method": method,
        "table": _rows([parameter, "mean radiance", "peak radiance"], rows),
        "headline": headline,
        "figure": figure,
        "values": values,
    }


def stability_shininess(ctx: ArtefactContext) -> dict:
    xs = [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0]
    images = []
    for n in xs:

        def edit(raw, n=n):
            for table in raw.get("materials", {}).values():
                table["shininess"] = n

        variant = scene_variant(ctx.scene, f"shininess={n:g}", edit)
        images.append(ctx.render(ctx.chosen, variant).radiance)
    section = _stability_section(
        ctx,
        "stability_shininess",
        "Stability: shininess 1 to 10^4",
        "shininess n",
        xs,
        images,
        f"Every material's n set to each value, {ctx.chosen.shading} shading at tessellation "
        f"{ctx.chosen.tessellation}; mean and peak radiance per value.",
        bound=1e6,
        logx=True,
    )
    widths = highlight_widths(ctx, xs)
    frozen = frozen_from(xs, section["values"]["peak"])
    notes = [
        (
            "Highlight width (Phong shading, specular term alone, pixels at or above half its peak, as "
            "the diameter of a disc of that area): "
            + ", ".join(f"n {n:g}: {w:.3g} px" for n, w in zip(xs, widths, strict=False))
            + ". "
            + (
                f"From n = {next(n for n, w in zip(xs, widths, strict=False) if w <= ONE_PIXEL):g} the highlight "
                "covers at most one pixel: a pixel-centre sample hits or misses it, and the report "
                "does not upscale."
                if any(w <= ONE_PIXEL for w in widths)
                else "It stays wider than a pixel."
            )
        )
    ]
    if frozen is not None and ctx.chosen.shading == "gouraud":
        notes.append(
            f"The {ctx.chosen.shading} peak stops changing from n = {frozen:g}: Gouraud evaluates "
            "the "
            "lobe at the vertices only, and once it is narrower than a triangle no vertex sees more "
            "of it."
        )
    section["notes"] = notes
    section["values"]["highlight_width_px"] = widths
    section["values"]["peak_frozen_from"] = frozen
    return section


#: The width highlight_widths gives a single pixel (a disc of area 1).
ONE_PIXEL = 2.0 / math.sqrt(math.pi) + 1e-9


def highlight_widths(ctx: ArtefactContext, shininess: list[float]) -> list[float]:
    """Per shininess n, the width in pixels of the specular highlight (Phong shading, specular term
    alone: k_d = k_a = 0): the diameter of a disc with the area of the pixels at or above half the
    peak luminance; 0 where nothing is lit."""
    widths = []
    for n in shininess:

        def edit(raw: dict, n: float = n) -> None:
            for table in raw.get("materials", {}).values():
                table["shininess"] = n
                table["k_d"] = 0.0
                table["k_a"] = 0.0

        variant = scene_variant(ctx.scene, f"specular n={n:g}", edit)
        image = ctx.render(ctx.chosen.replace(shading="phong"), variant)
        lum = art.luminance(np.asarray(image.radiance, np.float64))
        # the brightest shape only: the sweep gives every material the same n
        lum = np.where(image.shape_id == image.shape_id.flat[int(np.argmax(lum))], lum, 0.0)
        peak = float(lum.max())
        area = float(np.count_nonzero(lum >= 0.5 * peak)) if peak > 0 else 0.0
        widths.append(2.0 * math.sqrt(area / math.pi))
    return widths


def frozen_from(xs: list[float], peaks: list[float], tolerance: float = 0.01) -> float | None:
    """The first x from which every later peak is within ``tolerance`` (relative) of it; None if
    the last two already differ."""
    for i in range(len(xs) - 1):
        ref = peaks[i]
        if ref > 0 and all(abs(p - ref) <= tolerance * ref for p in peaks[i + 1 :]):
            return float(xs[i])
    return None


def _move_lights(scene, position_of):
    def edit(raw):
        # strict=False: a scene file may list no `lights` table; then nothing is moved.
        for i, (light, table) in enumerate(zip(scene.lights, raw.get("lights", []), strict=False)):
            new = position_of(i, light)
            if new is not None:
                table["position"] = [float(v) for v in new]

    return edit


def first_surface_point(
    scene: Any, origin: np.ndarray, target: np.ndarray, settings: RenderSettings
) -> np.ndarray:
    """The first point of the scene's (tessellated) surfaces on the segment origin -> target
    (Moeller-Trumbore over every world triangle); ``target`` when the segment hits nothing.
    origin, target: (3,) world positions, scene units."""
    world = build_world(scene, settings)
    tri = world.p_world[world.faces]  # (F, 3, 3)
    direction = target - origin
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s_vec = origin - tri[:, 0]
    u = np.einsum("ij,ij->i", s_vec, p) * inv
    q = np.cross(s_vec, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9) & (t <= 1.0)
    return origin + float(t[hit].min()) * direction if hit.any() else target


def stability_distance(ctx: ArtefactContext) -> dict:
    scene = ctx.scene
    point = [i for i, light in enumerate(scene.lights) if light.kind in ("point", "spot")]
    if not point:
        return {
            "name": "stability_distance",
            "title": "Stability: light distance",
            "notes": ["no point or spot light in the scene"],
        }
    first = scene.lights[point[0]]
    # Distances are measured from the first surface the light sees towards the camera target (the
    # target itself may lie inside an object: lights_point's sphere; issue 12, item 7).
    target = first_surface_point(
        scene,
        np.asarray(first.position, np.float64),
        np.asarray(scene.camera.target, dtype=np.float64),
        ctx.config.fine,
    )
    axis = first.position - target
    base = float(np.linalg.norm(axis))
    axis = axis / base if base > 0 else np.array([0.0, 1.0, 0.0])
    xs = [1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0]
    images = []
    for d in xs:
        edit = _move_lights(scene, lambda i, light, d=d: target + d * axis if i == point[0] else None)
        images.append(ctx.render(ctx.chosen, scene_variant(scene, f"light at {d:g}", edit)).radiance)
    return _stability_section(
        ctx,
        "stability_distance",
        "Stability: light distance 10^-3 to 10^3",
        "distance",
        xs,
        images,
        f"The first point/spot light moved along the line from the camera target through it, at the "
        f"given distance from the first surface point on that line (scene units; it starts at {base:.3g}); "
        "mean and peak radiance. "
        "With physical 1/d^2 attenuation the peak grows without bound as d -> 0 (finite is what is "
        "asserted); the empirical c1 + c2 d + c3 d^2 and the clamp bound it.",
        bound=1e12,
        logx=True,
    )


def stability_grazing(ctx: ArtefactContext) -> dict:
    scene = ctx.scene
    up = np.asarray(scene.camera.up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    target = np.asarray(scene.camera.target, dtype=np.float64)
    index = next(
        (i for i, light in enumerate(scene.lights) if light.kind in ("directional", "point", "spot")), None
    )
    if index is None:
        return {
            "name": "stability_grazing",
            "title": "Stability: grazing light",
            "notes": ["no light to move"],
        }
    light = scene.lights[index]
    if light.kind == "directional":
        assert light.direction is not None
        reference = -light.direction
    else:
        assert light.position is not None
        reference = light.position - target
    horizontal = reference - up * (reference @ up)
    if np.linalg.norm(horizontal) < 1e-9:
        horizontal = np.cross(up, np.asarray(scene.camera.target) - np.asarray(scene.camera.origin))
    horizontal = horizontal / np.linalg.norm(horizontal)
    radius = float(np.linalg.norm(reference)) if light.kind != "directional" else 1.0
    xs = [0.0, 30.0, 60.0, 80.0, 85.0, 88.0, 89.0, 89.9, 90.0]
    images = []
    for angle in xs:
        theta = math.radians(angle)
        toward = math.cos(theta) * up + math.sin(theta) * horizontal

        def edit(raw, toward=toward):
            table = raw["lights"][index]
            if light.kind == "directional":
                table["direction"] = [float(v) for v in -toward]
            else:
                table["position"] = [float(v) for v in target + radius * toward]
                if light.kind == "spot":
                    table.pop("target", None)
                    table["direction"] = [float(v) for v in -toward]

        images.append(ctx.render(ctx.chosen, scene_variant(scene, f"light at {angle:g} deg", edit)).radiance)
    return _stability_section(
        ctx,
        "stability_grazing",
        "Stability: light elevation to grazing",
        "angle from up [deg]",
        xs,
        images,
        f"Light {index} ({light.kind}) moved on the arc from the camera's up direction (0 deg) to the "
        "horizon (90 deg) through its own azimuth; at 90 deg the light grazes every up-facing surface.",
        bound=1e6,
        logx=False,
    )


def area_light(ctx: ArtefactContext) -> dict:
    truth = ctx.unshadowed()
    xs = [1, 2, 3, 4, 6, 8, 12]
    errors, times = [], []
    physical, _ = physical_scene(ctx.scene)
    for n in xs:
        image = ctx.render(ctx.chosen.replace(area_light_samples=n), physical)
        errors.append(ctx.relmse(image_true=truth, image_test=image.radiance))
        times.append(sum(image.timings.values()))
    noise = ctx.noise()
    figure = ctx.figure(
        "area_light",
        [n * n for n in xs],
        {"relMSE vs unshadowed reference": errors},
        xlabel="point lights (N x N)",
        ylabel="relMSE",
        title="area light as N x N point lights",
        logx=True,
        logy=True,
    )
    return {
        "name": "area_light",
        "title": "Area light approximated by N x N point lights",
        "method": (
            "relMSE of the rasterizer (physical materials) against the unshadowed reference, which "
            f"integrates the area light exactly up to its noise ({noise:.2g})."
        ),
        "table": _rows(
            ["N", "point lights", "relMSE", "render ms"],
            [[n, n * n, e, t * 1e3] for n, e, t in zip(xs, errors, times, strict=True)],
        ),
        "headline": f"relMSE {errors[0]:.3g} with 1 point light, {errors[-1]:.3g} with {xs[-1] ** 2}.",
        "figure": figure,
        "values": {"n": xs, "relmse": errors, "noise": noise},
    }


def _attenuation_note(ctx: ArtefactContext) -> dict:
    notes = []
    for i, light in enumerate(ctx.scene.lights):
        if light.kind in ("point", "spot"):
            c1, c2, c3 = light.attenuation
            notes.append(
                f"light {i}: f_att = 1/({c1:g} + {c2:g} d + {c3:g} d^2)"
                f"{', clamped to 1' if light.clamp else ''}; Mitsuba's point light is 1/d^2 only "
                "(reference.translate), so the mapping residual of the gap is the attenuation "
                "model's difference."
            )
    return {
        "name": "attenuation",
        "title": "Attenuation model",
        "notes": notes,
        "headline": "See the gap's mapping-residual share and the light-distance sweep.",
    }


def _mapping_pointer(name: str, title: str, text: str):
    def measure(ctx: ArtefactContext) -> dict:
        return {"name": name, "title": title, "notes": [text]}

    return measure


MEASURES = {
    "mach_bands": mach_bands,
    "highlight": highlight,
    "silhouette": silhouette,
    "orientation": orientation,
    "perspective": perspective,
    "refinement": refinement,
    "stability_shininess": stability_shininess,
    "stability_distance": stability_distance,
    "stability_grazing": stability_grazing,
    "area_light": area_light,
    "attenuation": _attenuation_note,
    "ambient": _mapping_pointer(
        "ambient",
        "Ambient term",
        "The ambient term is measured in the gap section: the best I_a k_a and the "
        "error that remains with it.",
    ),
    "depth_cue": depth_cue_effect,
    "pipeline": pipeline_stages,
    "spot": _mapping_pointer(
        "spot",
        "Spot light falloff",
        "Warn cos^n spots map exactly to a Python emitter and linear falloffs to "
        "Mitsuba's spot (reference.translate): the mapping-residual step shows what "
        "is left.",
    ),
}


def _dataclass_dict(value: object) -> dict[str, Any]:
    from dataclasses import asdict, is_dataclass

    if is_dataclass(value):
        assert not isinstance(value, type), "a dataclass instance, not the class"
        return asdict(value)
    return dict(getattr(value, "__dict__", {}))


def scene_artefacts(ctx: ArtefactContext) -> dict | None:
    """The artefact section of one scene: {"measures": [...], "notes": [...]}, or None when the
    scene's study names no measure. A measure that fails is reported with its traceback; the
    others still run."""
    names = list(study_of(ctx.scene).measures)
    if not names:
        return None
    measures, notes = [], []
    for name in names:
        function = MEASURES.get(name)
        if function is None:
            notes.append(f"measure {name!r} is not implemented by the report")
            continue
        try:
            measures.append(function(ctx))
        except Exception as error:  # one measure must not lose the page
            measures.append(
                {
                    "name": name,
                    "title": name,
                    "failed": f"{type(error).__name__}: {error}",
                    "traceback": traceback.format_exc(),
                }
            )
    return {"measures": measures, "notes": notes}
