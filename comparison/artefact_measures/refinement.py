""" "Refine the triangulation" on the report page: relMSE against tessellation and its knee."""

from __future__ import annotations

from comparison import artefacts as art

from ..study.variants import physical_scene
from .context import ArtefactContext, dataclass_dict, section_table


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
        "table": section_table(["shading", *[f"t{lv}" for lv in levels], "knee level", "why"], rows),
        "headline": "Refinement stops paying at "
        + ", ".join(f"{s} t{int(k.level)} ({k.reason})" for s, k in knees.items())
        + ".",
        "figure": figure,
        "values": {
            "levels": levels,
            "relmse": series,
            "knee": {s: dataclass_dict(k) for s, k in knees.items()},
        },
    }
