"""The files of a scene's page: the chain images (PNG previews) and the charts (PNG + SVG) of a
:class:`comparison.analysis.scene.SceneAnalysis`.

Every image of the page uses one display mapping: linear radiance times 2^exposure (the
analysis's ``exposure``), then ``ReportConfig.tonemap`` and the sRGB curve.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from localillum.imageio import to_display_srgb, write_png_preview

from ..analysis.scene import HEATMAPS, SceneAnalysis
from ..course.context import write_srgb_png
from ..figures import charts
from ..figures.viewer_files import write_viewer_files
from ..results.files import to_jsonable
from ..results.scene import FigureFiles
from ..study.config import ReportConfig

__all__ = ["write_scene_figures"]


def _save(figure: Any, stem: Path) -> FigureFiles:
    png, svg = charts.save_figure(figure, stem)
    return FigureFiles(png=png.name, svg=svg.name)


def write_scene_figures(
    analysis: SceneAnalysis, config: ReportConfig, scene_dir: Path
) -> dict[str, FigureFiles]:
    """Write the chain images, ``img_best_ambient.png`` and the gap, sweep, heat-map and
    step-map charts into ``scene_dir``; returns chart name -> files."""
    exposure = analysis.exposure
    for record in analysis.images:
        radiance = analysis.arrays[record.name]
        if record.negative_fraction is not None:
            # a constructed image: negative pixels are not radiance, marked magenta (not black)
            srgb = to_display_srgb(np.maximum(radiance, 0.0), exposure, config.tonemap)
            srgb[np.any(radiance < 0, axis=-1)] = (1.0, 0.0, 1.0)
            write_srgb_png(scene_dir / record.png, srgb)
            continue
        write_png_preview(scene_dir / record.png, radiance, exposure=exposure, tonemap=config.tonemap)
    write_png_preview(
        scene_dir / "img_best_ambient.png", analysis.best_ambient, exposure=exposure, tonemap=config.tonemap
    )
    # the viewer's EXRs and values (issue 12): the chain images and the best-ambient image
    viewer_images = [(r.name, r.label, r.png, analysis.arrays[r.name]) for r in analysis.images]
    viewer_images.append(
        ("best_ambient", "I2 without ambient + best I_a", "img_best_ambient.png", analysis.best_ambient)
    )
    variances = {name: ref.variance_of_mean for name, ref in analysis.refs.items()}
    write_viewer_files(scene_dir, viewer_images, analysis.arrays["gi"], variances)
    title = analysis.scene.name
    exclude = analysis.exclude
    figures = {}
    figure = charts.gap_chart(
        to_jsonable(analysis.gap.to_dict()),
        to_jsonable(analysis.ambient.to_dict()),
        f"{title}: the gap split into its causes",
    )
    figures["gap"] = _save(figure, scene_dir / "gap")
    figure = charts.sweep_chart(to_jsonable(analysis.sweep.to_dict()), f"{title}: speed vs accuracy")
    figures["sweep"] = _save(figure, scene_dir / "sweep")
    maps = []
    for key, name, scale in HEATMAPS:
        if key in analysis.error_maps["empirical"]:
            shown = analysis.error_maps["empirical"][key]
            if exclude is not None:
                shown = np.where(exclude, 0.0, shown)  # left out of the measures: shown as 0
            maps.append((name, shown, scale))
    figure = charts.heatmap_figure(maps, f"{title}: error of the empirical image")
    figures["heatmaps"] = _save(figure, scene_dir / "heatmaps")
    keep = 1.0 if exclude is None else (~exclude)[..., None]
    figure = charts.step_maps_figure(
        [(s.label, s.error_signed * keep) for s in analysis.gap.steps],
        f"{title}: signed error of each cause, e_k = I_k - I_(k+1)",
    )
    figures["steps"] = _save(figure, scene_dir / "steps")
    return figures
