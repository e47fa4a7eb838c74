"""The claims the report-level course studies settle (issue 21, scope 3): which row of the
optimisations study settles which claim of the registry, the pipeline study's claims, and each
study's numbers as those claims' measurements (``course.json``). The studies are run, cached and
written by :mod:`comparison.report.studies`.
"""

from __future__ import annotations

from typing import Any

from .claims import AbImage, Measured
from .optimisations import OptimisationStudy
from .pipeline_study import PipelineStudy
from .registry import CLAIMS_BY_KEY

__all__ = [
    "OPTIMISATION_CLAIMS",
    "PIPELINE_CLAIMS",
    "PIPELINE_PICTURES",
    "optimisation_study_claims",
    "pipeline_study_claims",
]

#: comparison.course.optimisations row key -> the registry's claim.
OPTIMISATION_CLAIMS = {
    "baked_floor": "opt1_baked_floor",
    "light_constants": "opt2_light_constants",
    "grey_light": "opt2_grey_light",
    "one_light": "opt2_light_count",
    "non_local_viewer": "opt3_non_local",
    "prenormalised_normals": "opt4_prenormalised",
    "flat": "flat_faster",
    "gouraud_not_phong": "phong_expensive",
    "one_sided": "opt6_one_sided",
    "zero_specular": "opt7_zero_specular",
    "static_lighting": "opt8_static",
}


#: The claims the pipeline study settles (:func:`pipeline_study_claims`).
PIPELINE_CLAIMS = ("pipeline_stages", "backface_half", "clipping_cuts", "zbuffer_resolution")


def optimisation_study_claims(study: OptimisationStudy) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    tag = f"{study.width}x{study.height}"
    for row in study.rows:
        key = OPTIMISATION_CLAIMS.get(row.key)
        if key is None:
            continue
        images = (
            AbImage(CLAIMS_BY_KEY[key].ab[0], f"optimisations/{tag}_{row.key}_without.png"),
            AbImage(CLAIMS_BY_KEY[key].ab[1], f"optimisations/{tag}_{row.key}_with.png"),
        )
        measured = Measured(
            key,
            row.speedup,
            row.speed.noise,
            f"{row.speed.statement()}; image {row.verdict.split(';')[0] if row.same_image_claimed else 'changes'}: "
            f"max |difference| {row.max_abs:.2g}, mean dE00 {row.delta_e2000:.3g}.",
            images,
            {"speed": row.speed.to_json(), "row": row.key},
        )
        out[key] = [
            {**measured.to_json(CLAIMS_BY_KEY[key].rule), "page": f"optimisations.html#opt-{row.key}"}
        ]
    return out


def pipeline_study_claims(study: PipelineStudy) -> dict[str, list[dict[str, Any]]]:
    counts = study.counts
    largest = max(study.stages, key=lambda s: s[2])
    share = largest[2] / study.frame if study.frame > 0 else 0.0
    picture = {name: AbImage(label, f"pipeline/{name}.png") for name, label in PIPELINE_PICTURES}
    fighting = dict(study.z_fighting)
    items = [
        Measured(
            "pipeline_stages",
            share,
            largest[3] / study.frame if study.frame > 0 else 0.0,
            f"The largest stage is {largest[1]}: {1e3 * largest[2]:.3g} ms of a {1e3 * study.frame:.3g} ms frame "
            f"(median of {study.frames}; {counts['triangles']} triangles at tessellation {study.tessellation}).",
            tuple(picture[n] for n in ("wireframe", "back_faces", "clipped", "depth_buffer")),
        ),
        Measured(
            "backface_half",
            counts["back_facing"] / counts["triangles"],
            0.0,
            f"{counts['back_facing']} of {counts['triangles']} triangles face away from the camera and are culled.",
            (picture["back_faces"],),
        ),
        Measured(
            "clipping_cuts",
            float(counts["faces_cut"]),
            0.0,
            f"The clip planes cut {counts['faces_cut']} faces into {counts['triangles_from_cuts']} triangles and "
            f"drop {counts['dropped_outside']} faces wholly outside; {counts['after_clipping']} triangles reach "
            "the projection.",
            (picture["clipped"],),
        ),
        Measured(
            "zbuffer_resolution",
            fighting[4.0],
            0.0,
            f"At the farthest visible depth {study.depth_range[1]:.3g} one float32 depth step is "
            f"{study.z_step:.2g} scene units: squares 4 steps apart z-fight on {100 * fighting[4.0]:.1f}% "
            f"of their pixels, 0.25 steps apart on {100 * fighting[0.25]:.1f}%.",
            (picture["z_fighting_4"], picture["z_fighting_0.25"]),
        ),
    ]
    assert tuple(m.claim for m in items) == PIPELINE_CLAIMS
    return {m.claim: [{**m.to_json(CLAIMS_BY_KEY[m.claim].rule), "page": "pipeline.html"}] for m in items}


#: The pipeline page's pictures: (file stem, label).
PIPELINE_PICTURES = (
    ("frame", "the frame"),
    ("wireframe", "wireframe: every projected triangle"),
    ("back_faces", "back faces (culled), tinted red"),
    ("clipped", "clipped polygons (yellow)"),
    ("depth_buffer", "depth buffer z in [0, 1], stretched"),
    ("view_depth", "view depth d, linear"),
    ("z_fighting_4", "two squares 4 depth steps apart"),
    ("z_fighting_0.25", "0.25 depth steps apart: z-fighting"),
)
