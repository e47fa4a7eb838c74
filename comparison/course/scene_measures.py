"""The claim measures of a scene (issue 21, scope 1): :data:`MEASURES` maps a claim key to its
function ``ClaimContext -> Measured``; :func:`scene_claims` runs every claim of the registry that
lists the scene and returns their JSON (value, noise, detail, A/B pair, verdict). A measure that
fails is recorded with its error; the others still run."""

from __future__ import annotations

import traceback
from collections.abc import Callable
from functools import partial
from typing import Any

from . import light_measures as light
from . import shading_measures as shading
from .claims import NOT_MEASURED, Measured
from .context import ClaimContext
from .registry import CLAIMS_BY_KEY, claims_of_scene

__all__ = ["MEASURES", "scene_claims"]

MEASURES: dict[str, Callable[[ClaimContext], Measured]] = {
    "local_first_order": light.local_first_order,
    "global_expensive": light.global_expensive,
    "shadow_rays": light.shadow_rays,
    "radiosity_recovers": light.radiosity_recovers,
    "mirror_cube_map": shading.mirror_cube_map,
    "ambient_stands_in": light.ambient_stands_in,
    "lambert_cosine": partial(light.light_mapping, key="lambert_cosine"),
    "lambert_view_independent": partial(shading.view_dependence, key="lambert_view_independent"),
    "inverse_square": partial(light.light_mapping, key="inverse_square"),
    "empirical_attenuation_bounded": light.empirical_attenuation_bounded,
    "distant_darker": light.distant_darker,
    "flat_mach_bands": shading.flat_mach_bands,
    "specular_view_dependent": partial(shading.view_dependence, key="specular_view_dependent"),
    "shininess_narrows": shading.shininess_narrows,
    "blinn_four_n": shading.blinn_four_n,
    "gouraud_misses_highlight": shading.gouraud_misses_highlight,
    "silhouette_polygonal": shading.silhouette_polygonal,
    "orientation_split": shading.orientation_split,
    "orientation_scanline": shading.orientation_scanline,
    "perspective_dependent": shading.perspective_dependent,
    "bad_vertex_normals": shading.bad_vertex_normals,
    "refine_triangulation": shading.refine_triangulation,
    "lights_mapping": partial(light.light_mapping, key="lights_mapping"),
    "area_penumbra": light.area_penumbra,
    "nonlocal_viewer_undetectable": shading.nonlocal_viewer_undetectable,
}


def measure_claim(ctx: ClaimContext, key: str) -> dict[str, Any]:
    """One claim on ``ctx``'s scene, as JSON (the error and traceback when its measure failed)."""
    claim = CLAIMS_BY_KEY[key]
    try:
        measured = MEASURES[key](ctx)
    except Exception as error:  # one claim must not lose the page
        return {
            "claim": key,
            "value": None,
            "noise": None,
            "verdict": NOT_MEASURED,
            "failed": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc(),
            "images": [],
        }
    return measured.to_json(claim.rule)


def scene_claims(ctx: ClaimContext, name: str) -> list[dict[str, Any]]:
    """Every registered claim of scene ``name`` (its job name) measured on ``ctx``."""
    return [measure_claim(ctx, claim.key) for claim in claims_of_scene(name) if claim.key in MEASURES]
