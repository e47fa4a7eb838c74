"""View dependence on the report page: orientation (screen roll, diagonal splits) and perspective."""

from __future__ import annotations

import numpy as np

from comparison import artefacts as art
from localillum.render import render

from ..study.variants import scene_variant
from .context import ArtefactContext, measure_images, section_table


def _turn_shapes(table: dict) -> None:
    for shape in table["shapes"]:
        turn = {"rotate": {"axis": [0.0, 0.0, 1.0], "angle": 90.0}}
        shape["transform"] = [turn, *shape.get("transform", [])]


def diagonal_splits(ctx: ArtefactContext) -> dict[str, float]:
    """Mean |difference| (channel mean, over the pixels both cover) between the image and the image
    with every shape turned 90 degrees about its object z axis (a square: the same geometry with
    the other diagonal split), per shading mode (issue 12, item 7)."""
    turned = scene_variant(ctx.scene, "other diagonal", _turn_shapes)
    out = {}
    for shading in ("gouraud", "phong"):
        a = ctx.render(ctx.chosen.replace(shading=shading))
        b = ctx.render(ctx.chosen.replace(shading=shading), turned)
        both = a.coverage & b.coverage
        diff = np.abs(a.radiance.astype(np.float64) - b.radiance).mean(axis=-1)
        out[shading] = float(diff[both].mean()) if both.any() else 0.0
    return out


def orientation(ctx: ArtefactContext) -> dict:
    camera = ctx.scene.camera
    angles = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0]
    results = {}
    for shading in ("gouraud", "phong"):
        settings = ctx.chosen.replace(shading=shading)

        def render_at(angle, settings=settings):
            up = art.roll_up_vector(camera.origin, camera.target, camera.up, angle)
            image = render(ctx.scene.with_camera(up=up), settings)
            return image.radiance, image.coverage

        results[shading] = art.orientation_dependence(render_at, angles[1:])
    # the lecture's incremental shader: the quad kept whole, edge-then-span (localillum.scanline)
    scan_settings = ctx.chosen.replace(shading="gouraud", interpolation="scanline")

    def render_scan(angle: float) -> tuple[np.ndarray, np.ndarray]:
        up = art.roll_up_vector(camera.origin, camera.target, camera.up, angle)
        image = render(ctx.scene.with_camera(up=up), scan_settings)
        return image.radiance, image.coverage

    scan = art.orientation_dependence(render_scan, angles[1:])
    splits = diagonal_splits(ctx)
    rows = [
        [
            angle,
            float(results["gouraud"].mean_abs[i]),
            float(results["phong"].mean_abs[i]),
            float(scan.mean_abs[i]),
        ]
        for i, angle in enumerate(angles[1:])
    ]
    against = ""
    if ctx.references.get("unshadowed") is not None:
        truth = ctx.unshadowed()
        tri = ctx.relmse(truth, ctx.render(scan_settings.replace(interpolation="screen")).radiance)
        whole = ctx.relmse(truth, ctx.render(scan_settings).radiance)
        against = (
            f" Against the unshadowed reference: triangulated Gouraud relMSE {tri:.3g}, the quad "
            f"kept whole (scan-line) {whole:.3g}."
        )
    figure = ctx.figure(
        "orientation",
        angles[1:],
        {**{s: r.mean_abs for s, r in results.items()}, "gouraud scan-line quad": scan.mean_abs},
        xlabel="rotation about the view axis [deg]",
        ylabel="mean |rotated back - unrotated|",
        title="orientation dependence",
    )
    return {
        "name": "orientation",
        "title": "Orientation dependence (rotate, render, rotate back)",
        "method": (
            "The camera is rolled so that the image turns counter-clockwise by the angle, the render "
            "is rotated back (bilinear) and compared with the unrotated one inside both coverages, "
            "eroded 1 px (comparison.artefacts.orientation_dependence), at tessellation "
            f"{ctx.chosen.tessellation}. A triangle rasterizer is covariant under the rotation, so "
            "both columns measure resampling only; the lecture's scan-line interpolation of a quad "
            "is not (comparison.artefacts.split_quad_gap gives its closed-form gap)."
        ),
        "notes": [
            f"Both diagonal splits rendered (every shape turned 90 degrees about its own z axis: "
            f"the same square, the other diagonal): mean |difference| over the quad Gouraud "
            f"{splits['gouraud']:.3g}, Phong {splits['phong']:.3g}. This is the lecture's "
            "orientation "
            "artefact of the triangulated quad; the rotate-and-rotate-back table below measures "
            "resampling only (a triangle rasterizer is covariant under rotation)."
        ],
        "diagonal_splits": splits,
        "table": section_table(
            [
                "angle deg",
                "Gouraud mean |diff| (resampling)",
                "Phong mean |diff| (resampling)",
                "Gouraud scan-line quad mean |diff|",
            ],
            rows,
        ),
        "headline": (
            f"The two diagonal splits differ by {splits['gouraud']:.3g} (Gouraud) and "
            f"{splits['phong']:.3g} (Phong); rotating the whole image changes it by at most "
            f"{max(r[1] for r in rows):.3g} (Gouraud), {max(r[2] for r in rows):.3g} (Phong): "
            f"resampling. The quad kept whole and interpolated along scan-lines (the lecture's "
            f"shader) changes by up to {max(r[3] for r in rows):.3g} when the image turns: the "
            f"lecture's orientation dependence.{against}"
        ),
        "figure": figure,
        "values": {
            s: {"angles": angles[1:], "mean_abs": r.mean_abs, "max_abs": r.max_abs}
            for s, r in results.items()
        },
    }


def perspective(ctx: ArtefactContext) -> dict:
    rows: list[list[float]] = []
    series: dict[str, list[float]] = {"gouraud": [], "phong": []}
    levels = ctx.levels()
    for level in levels:
        row: list[float] = [level]
        for shading in ("gouraud", "phong"):
            settings = ctx.chosen.replace(shading=shading, tessellation=level)
            correct = ctx.render(settings)
            screen = ctx.render(settings.replace(interpolation="screen"))
            stats = art.perspective_error(
                screen.radiance, correct.radiance, correct.coverage & screen.coverage
            )
            row += [stats.mean_abs, stats.relative]
            series[shading].append(stats.relative)
        rows.append(row)
    figure = ctx.figure(
        "perspective",
        levels,
        series,
        xlabel="tessellation level",
        ylabel="mean |screen - perspective| / mean",
        title="perspective dependence",
        logx=True,
    )
    return {
        "name": "perspective",
        "title": "Perspective dependence (screen-linear vs perspective-correct)",
        "method": (
            "Mean |screen-linear - perspective-correct interpolation| over the covered pixels, "
            "relative to the mean radiance (comparison.artefacts.perspective_error), Gouraud and "
            "Phong shading."
        ),
        "table": section_table(
            [
                "tessellation",
                "Gouraud mean |diff|",
                "Gouraud relative",
                "Phong mean |diff|",
                "Phong relative",
            ],
            rows,
        ),
        "headline": (
            f"At tessellation {levels[0]}: Gouraud {rows[0][2]:.1%}, Phong {rows[0][4]:.1%} of the "
            f"mean radiance; at {levels[-1]}: {rows[-1][2]:.1%} and {rows[-1][4]:.1%}."
        ),
        "figure": figure,
        "values": {"levels": levels, "relative": series},
        "images": measure_images(
            ctx,
            "perspective",
            [
                ("perspective-correct", ctx.chosen.replace(shading="gouraud", tessellation=levels[0])),
                (
                    "screen-linear",
                    ctx.chosen.replace(shading="gouraud", tessellation=levels[0], interpolation="screen"),
                ),
            ],
        ),
    }
