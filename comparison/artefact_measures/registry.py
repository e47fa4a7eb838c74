"""The measure registry: ``[study] measures`` names -> section functions, and the one entry point
:func:`scene_artefacts` that runs a scene's measures."""

from __future__ import annotations

import traceback

from ..study.table import study_of
from .context import ArtefactContext
from .interpolation import highlight, mach_bands, silhouette
from .lecture import depth_cue_effect, pipeline_stages
from .lights import area_light, attenuation_note, mapping_pointer
from .mirror import mirror_effect
from .refinement import refinement
from .stability import stability_distance, stability_grazing, stability_shininess
from .viewing import orientation, perspective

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
    "attenuation": attenuation_note,
    "ambient": mapping_pointer(
        "ambient",
        "Ambient term",
        "The ambient term is measured in the gap section: the best I_a k_a and the "
        "error that remains with it.",
    ),
    "depth_cue": depth_cue_effect,
    "pipeline": pipeline_stages,
    "mirror": mirror_effect,
    "spot": mapping_pointer(
        "spot",
        "Spot light falloff",
        "Warn cos^n spots map exactly to a Python emitter and linear falloffs to "
        "Mitsuba's spot (reference.translate): the mapping-residual step shows what "
        "is left.",
    ),
}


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
