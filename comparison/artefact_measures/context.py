"""What every artefact measure gets (:class:`ArtefactContext`) and the helpers the sections share."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from comparison.measures.metrics import relmse
from localillum.imageio import write_png_preview
from localillum.render import render
from localillum.scene import Scene
from localillum.settings import RenderSettings

from ..analysis.scene import display_exposure
from ..figures import charts
from ..measures.convergence import noise_level
from ..study.config import ReportConfig
from ..study.table import study_of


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
        return noise_level(self.unshadowed(), self.references["unshadowed"].variance_of_mean, self.exclude)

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
        figure = charts.series_chart(
            x, series, xlabel=xlabel, ylabel=ylabel, title=title, logx=logx, logy=logy
        )
        png, svg = charts.save_figure(figure, self.scene_dir / f"artefact_{name}")
        return {"png": png.name, "svg": svg.name}


def section_table(columns: list[str], rows: list[list]) -> dict:
    return {"columns": columns, "rows": rows}


def all_finite(values) -> bool:
    return bool(np.all(np.isfinite(np.asarray(values, dtype=np.float64))))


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


def dataclass_dict(value: object) -> dict[str, Any]:
    if is_dataclass(value):
        assert not isinstance(value, type), "a dataclass instance, not the class"
        return asdict(value)
    return dict(getattr(value, "__dict__", {}))
