"""Interpolation artefacts on the report page: Mach bands, missed highlights, silhouettes."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.ndimage

from comparison import artefacts as art
from reference.render import render_aovs

from ..study.table import study_of
from .context import ArtefactContext, dataclass_dict, section_table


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
        "table": section_table(["shading", "overshoot", "undershoot", "relative"], rows),
        "headline": f"Mach-band strength relative to the row's peak: {head}.",
        "figure": figure,
        "values": values,
    }


def highlight(ctx: ArtefactContext) -> dict:
    scene = ctx.scene
    truth = ctx.unshadowed()
    fine = ctx.render(ctx.config.fine)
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
        "table": section_table(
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
    # a rate rests on at least three points, and holds over their range only
    fit = art.fit_convergence_order(*zip(*usable, strict=True)) if len(usable) >= 3 else None
    title = "silhouette: pixels whose shape differs"
    if fit is not None:
        title += f" (order {fit.order:.2f}, levels {usable[0][0]}-{usable[-1][0]})"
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
        "table": section_table(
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
            f"level, fitted over the {len(usable)} levels {usable[0][0]}-{usable[-1][0]} with a non-zero "
            f"count ({mismatches[0]} px at {levels[0]}, {mismatches[-1]} px at {levels[-1]})."
            if fit is not None
            else f"id mismatches {mismatches} at levels {levels}; no order fitted ({len(usable)} non-zero "
            "levels: a rate needs at least three)"
        ),
        "figure": figure,
        "values": {
            "levels": levels,
            "mismatched": mismatches,
            "sum_abs": sums,
            "fit": dataclass_dict(fit) if fit is not None else None,
        },
    }
