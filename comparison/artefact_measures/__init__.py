"""Artefact measures and stability sweeps on the report pages, where a scene calls for them.

A scene names its measures in ``[study] measures`` (:data:`comparison.study.table.MEASURES`); each name
maps to a function in :data:`MEASURES` that renders what it needs at the report's size, applies
the pure measures of :mod:`comparison.artefacts` and returns a section for the page:
``{"name", "title", "method", "table": {"columns", "rows"}, "headline", "figure", "values"}``
("values" is the machine-readable part; "figure" the chart files, if any).

References: measures that need the truth use the scene's converged *unshadowed* Mitsuba reference
(exact shapes, what the local model computes; noise-free for point, spot and directional lights),
so that they measure the rasterizer's own artefacts and not the missing global light.
"""

from __future__ import annotations

from .context import ArtefactContext
from .registry import MEASURES, scene_artefacts
from .stability import first_surface_point, frozen_from, highlight_widths
from .viewing import diagonal_splits, orientation, perspective

__all__ = [
    "MEASURES",
    "ArtefactContext",
    "diagonal_splits",
    "first_surface_point",
    "frozen_from",
    "highlight_widths",
    "orientation",
    "perspective",
    "scene_artefacts",
]
