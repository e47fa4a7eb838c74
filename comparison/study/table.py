"""The report's study of one scene: the scene file's optional ``[study]`` table, validated.

The renderer ignores ``[study]``; :mod:`localillum.scenefile` keeps it as the read-only
``Scene.study_table`` and :func:`study_of` turns it into a :class:`Study`. A bad table raises the
scene reader's :class:`~localillum.scene.SceneError`, naming the scene file and the key path
(``study.tessellation``).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from localillum.scene import Scene, thaw_table
from localillum.settings import NORMAL_MODES, SHADING_MODES
from localillum.tables import TableReader

__all__ = ["BUDGET_MEASURES", "MEASURES", "Study", "parse_study", "study_of"]

#: Topic measures a study's budget can also judge (``comparison.sweep.topic_budget.TOPIC_MEASURES``
#: maps each name to its function; a test checks that both name the same set).
BUDGET_MEASURES = ("highlight_peak", "mach_bands")

#: The artefact measures a scene's page can show (``comparison.artefact_measures.MEASURES`` maps
#: each name to its function; a test checks that both name the same set).
MEASURES = (
    "mach_bands",
    "highlight",
    "silhouette",
    "orientation",
    "perspective",
    "refinement",
    "stability_shininess",
    "stability_distance",
    "stability_grazing",
    "attenuation",
    "depth_cue",
    "ambient",
    "spot",
    "area_light",
    "pipeline",
    "mirror",
)


@dataclass(frozen=True)
class Study:
    """How the report studies a scene (no effect on rendering).

    shading / tessellation / normals: the empirical configuration the report judges (the
    "chosen" model of the gap decomposition). tessellation_levels: the refinement sweep, sorted,
    without repeats. error_budget: relMSE against the converged GI reference that the cheapest
    configuration must meet. scan_row: image row for profile measures (Mach bands), -1 = the
    middle row. measures: names of artefact measures (:data:`MEASURES`) the scene's page shows.
    radiosity: the sweep also draws the judged configuration with precomputed radiosity
    (``comparison.sweep.points.radiosity_grid``) and the gap chain compares it against GI; for diffuse
    enclosures, where the indirect light is most of the image.
    budget_measure, budget_limit: a topic measure (:data:`BUDGET_MEASURES`, e.g. the highlight's
    relative peak error) that a configuration must also keep within ``budget_limit`` to meet the
    budget (``comparison.sweep.topic_budget``); None: relMSE alone.
    """

    shading: str = "gouraud"
    tessellation: int = 16
    normals: str = "analytic"
    tessellation_levels: tuple[int, ...] = (4, 8, 16, 32, 64, 128)
    error_budget: float = 0.02
    scan_row: int = -1
    measures: tuple[str, ...] = ()
    radiosity: bool = False
    budget_measure: str | None = None
    budget_limit: float | None = None


def study_of(scene: Scene) -> Study:
    """The validated study of ``scene`` (its defaults where the scene has no ``[study]`` table)."""
    return parse_study(scene.source, thaw_table(scene.study_table))


def parse_study(source: str, table: object) -> Study:
    """Validate a ``[study]`` table (a dict as parsed from TOML); errors name ``source``."""
    r = TableReader(source, "study", table)
    shading = r.string("shading", "gouraud", SHADING_MODES)
    tessellation = r.integer("tessellation", 16, minimum=3, maximum=4096)
    normals = r.string("normals", "analytic", NORMAL_MODES)
    levels_raw = r.get("tessellation_levels", [4, 8, 16, 32, 64, 128])
    if (
        not isinstance(levels_raw, list)
        or not levels_raw
        or not all(isinstance(v, int) and not isinstance(v, bool) and 3 <= v <= 4096 for v in levels_raw)
    ):
        raise r.error("tessellation_levels", "expected a non-empty list of integers in 3..4096")
    budget = r.number("error_budget", 0.02, minimum=0.0, exclusive_minimum=True)
    scan_row = r.integer("scan_row", -1, minimum=-1)
    measures_raw = r.get("measures", [])
    if not isinstance(measures_raw, list) or not all(isinstance(m, str) for m in measures_raw):
        raise r.error("measures", "expected a list of measure names")
    for index, name in enumerate(measures_raw):
        if name not in MEASURES:
            close = difflib.get_close_matches(name, MEASURES, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise r.error(
                f"measures[{index}]", f"unknown measure {name!r}; expected one of {', '.join(MEASURES)}{hint}"
            )
    radiosity = r.boolean("radiosity", False)
    budget_measure, budget_limit = None, None
    if r.get("budget_measure") is not None:
        budget_measure = r.string("budget_measure", choices=BUDGET_MEASURES)
        budget_limit = r.number("budget_limit", required=True, minimum=0.0, exclusive_minimum=True)
    elif r.get("budget_limit") is not None:
        raise r.error(
            "budget_limit", "given without budget_measure (one of " + ", ".join(BUDGET_MEASURES) + ")"
        )
    r.finish()
    return Study(
        shading,
        tessellation,
        normals,
        tuple(sorted(set(levels_raw))),
        budget,
        scan_row,
        tuple(measures_raw),
        radiosity,
        budget_measure,
        budget_limit,
    )
