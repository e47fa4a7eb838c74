"""Light-model sections on the report page: area light as N x N point lights, attenuation notes."""

from __future__ import annotations

from ..scene_variants import physical_scene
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
    return {
        "name": "attenuation",
        "title": "Attenuation model",
        "notes": notes,
        "headline": "See the gap's mapping-residual share and the light-distance sweep.",
    }


def mapping_pointer(name: str, title: str, text: str):
    def measure(ctx: ArtefactContext) -> dict:
        return {"name": name, "title": title, "notes": [text]}

    return measure
