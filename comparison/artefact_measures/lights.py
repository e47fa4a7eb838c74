"""Light-model sections on the report page: area light as N x N point lights, attenuation notes."""

from __future__ import annotations

import numpy as np

from localillum.database import build_world

from ..study.variants import physical_scene
from .context import ArtefactContext, section_table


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
        "table": section_table(
            ["N", "point lights", "relMSE", "render ms"],
            [[n, n * n, e, t * 1e3] for n, e, t in zip(xs, errors, times, strict=True)],
        ),
        "headline": f"relMSE {errors[0]:.3g} with 1 point light, {errors[-1]:.3g} with {xs[-1] ** 2}.",
        "figure": figure,
        "values": {"n": xs, "relmse": errors, "noise": noise},
    }


def _nearest_vertex(ctx: ArtefactContext, tessellation: int, position) -> float:
    """Distance of the world vertex nearest to ``position`` at ``tessellation`` [scene units]."""
    world = build_world(ctx.scene, ctx.chosen.replace(tessellation=tessellation))
    return float(np.linalg.norm(world.p_world - np.asarray(position, np.float64), axis=1).min())


def attenuation_note(ctx: ArtefactContext) -> dict:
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
    rows = []
    point = next((light for light in ctx.scene.lights if light.kind == "point"), None)
    if point is not None and "unshadowed" in ctx.references:
        # Why Gouraud's coarse rows of the sweep reach relMSE in the hundreds: a vertex close under
        # the light takes f_att there, and the triangles around it spread that over their area.
        truth = ctx.unshadowed()
        c1, c2, c3 = point.attenuation
        for level in ctx.levels():
            image = ctx.render(ctx.chosen.replace(shading="gouraud", tessellation=level))
            distance = _nearest_vertex(ctx, level, point.position)
            f_att = 1.0 / (c1 + c2 * distance + c3 * distance**2)
            rows.append(
                [
                    level,
                    distance,
                    min(f_att, 1.0) if point.clamp else f_att,
                    ctx.relmse(truth, image.radiance),
                ]
            )
        worst = max(rows, key=lambda r: r[3])
        notes.append(
            f"Gouraud's worst level is tessellation {worst[0]}: relMSE {worst[3]:.3g} against the unshadowed "
            f"reference, because its nearest vertex is {worst[1]:.3g} m from the light, where f_att = "
            f"{worst[2]:.3g}; Gouraud interpolates that vertex's colour over its triangles. Per-pixel "
            "(Phong) shading evaluates f_att at every pixel and has no such row (the judged configuration "
            "is Phong for this reason)."
        )
    return {
        "name": "attenuation",
        "title": "Attenuation model",
        "notes": notes,
        "table": section_table(
            ["tessellation", "nearest vertex to the light [m]", "f_att there", "Gouraud relMSE"], rows
        )
        if rows
        else None,
        "headline": "See the gap's mapping-residual share and the light-distance sweep.",
    }


def mapping_pointer(name: str, title: str, text: str):
    def measure(ctx: ArtefactContext) -> dict:
        return {"name": name, "title": title, "notes": [text]}

    return measure
