"""Stability sweeps on the report page: shininess, light distance and grazing light."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from comparison import artefacts as art
from localillum.database import build_world
from localillum.settings import RenderSettings

from ..study.variants import scene_variant
from .context import ArtefactContext, all_finite, section_table


def _sweep_table(name: str, parameter: str, xs, images, *, bound: float) -> tuple[dict, list]:
    means = [float(np.mean(im)) for im in images]
    peaks = [float(np.max(im)) for im in images]
    finite = all(all_finite(im) for im in images)
    bounded = all(art.is_finite_bounded(im, bound, lower=0.0) for im in images)
    jump, where = art.max_relative_jump(np.array(means))
    values = {
        parameter: list(xs),
        "mean": means,
        "peak": peaks,
        "finite": finite,
        "bounded": bounded,
        "bound": bound,
        "max_relative_jump_of_mean": jump,
        "worst_step": [xs[where], xs[min(where + 1, len(xs) - 1)]],
    }
    rows = [[x, m, p] for x, m, p in zip(xs, means, peaks, strict=True)]
    return values, rows


def _stability_section(ctx, name, title, parameter, xs, images, method, *, bound, logx) -> dict:
    values, rows = _sweep_table(name, parameter, xs, images, bound=bound)
    figure = ctx.figure(
        name,
        xs,
        {"mean radiance": values["mean"], "peak radiance": values["peak"]},
        xlabel=parameter,
        ylabel="radiance",
        title=title,
        logx=logx,
        logy=True,
    )
    a, b = values["worst_step"]
    headline = (
        f"All images finite: {'yes' if values['finite'] else 'NO'}; within [0, {bound:g}]: "
        f"{'yes' if values['bounded'] else 'NO'}; largest relative jump of the mean between "
        f"neighbouring values {values['max_relative_jump_of_mean']:.3g} ({parameter} {a:g} -> {b:g})."
    )
    return {
        "name": name,
        "title": title,
        "method": method,
        "table": section_table([parameter, "mean radiance", "peak radiance"], rows),
        "headline": headline,
        "figure": figure,
        "values": values,
    }


def stability_shininess(ctx: ArtefactContext) -> dict:
    xs = [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 10000.0]
    images = []
    for n in xs:

        def edit(raw, n=n):
            for table in raw.get("materials", {}).values():
                table["shininess"] = n

        variant = scene_variant(ctx.scene, f"shininess={n:g}", edit)
        images.append(ctx.render(ctx.chosen, variant).radiance)
    section = _stability_section(
        ctx,
        "stability_shininess",
        "Stability: shininess 1 to 10^4",
        "shininess n",
        xs,
        images,
        f"Every material's n set to each value, {ctx.chosen.shading} shading at tessellation "
        f"{ctx.chosen.tessellation}; mean and peak radiance per value.",
        bound=1e6,
        logx=True,
    )
    widths = highlight_widths(ctx, xs)
    frozen = frozen_from(xs, section["values"]["peak"])
    notes = [
        (
            "Highlight width (Phong shading, specular term alone, pixels at or above half its peak, as "
            "the diameter of a disc of that area): "
            + ", ".join(f"n {n:g}: {w:.3g} px" for n, w in zip(xs, widths, strict=False))
            + ". "
            + (
                f"From n = {next(n for n, w in zip(xs, widths, strict=False) if w <= ONE_PIXEL):g} the highlight "
                "covers at most one pixel: a pixel-centre sample hits or misses it, and the report "
                "does not upscale."
                if any(w <= ONE_PIXEL for w in widths)
                else "It stays wider than a pixel."
            )
        )
    ]
    if frozen is not None and ctx.chosen.shading == "gouraud":
        notes.append(
            f"The {ctx.chosen.shading} peak stops changing from n = {frozen:g}: Gouraud evaluates "
            "the "
            "lobe at the vertices only, and once it is narrower than a triangle no vertex sees more "
            "of it."
        )
    section["notes"] = notes
    section["values"]["highlight_width_px"] = widths
    section["values"]["peak_frozen_from"] = frozen
    return section


#: The width highlight_widths gives a single pixel (a disc of area 1).
ONE_PIXEL = 2.0 / math.sqrt(math.pi) + 1e-9


def highlight_widths(ctx: ArtefactContext, shininess: list[float]) -> list[float]:
    """Per shininess n, the width in pixels of the specular highlight (Phong shading, specular term
    alone: k_d = k_a = 0): the diameter of a disc with the area of the pixels at or above half the
    peak luminance; 0 where nothing is lit."""
    widths = []
    for n in shininess:

        def edit(raw: dict, n: float = n) -> None:
            for table in raw.get("materials", {}).values():
                table["shininess"] = n
                table["k_d"] = 0.0
                table["k_a"] = 0.0

        variant = scene_variant(ctx.scene, f"specular n={n:g}", edit)
        image = ctx.render(ctx.chosen.replace(shading="phong"), variant)
        lum = art.luminance(np.asarray(image.radiance, np.float64))
        # the brightest shape only: the sweep gives every material the same n
        lum = np.where(image.shape_id == image.shape_id.flat[int(np.argmax(lum))], lum, 0.0)
        peak = float(lum.max())
        area = float(np.count_nonzero(lum >= 0.5 * peak)) if peak > 0 else 0.0
        widths.append(2.0 * math.sqrt(area / math.pi))
    return widths


def frozen_from(xs: list[float], peaks: list[float], tolerance: float = 0.01) -> float | None:
    """The first x from which every later peak is within ``tolerance`` (relative) of it; None if
    the last two already differ."""
    for i in range(len(xs) - 1):
        ref = peaks[i]
        if ref > 0 and all(abs(p - ref) <= tolerance * ref for p in peaks[i + 1 :]):
            return float(xs[i])
    return None


def _move_lights(scene, position_of):
    def edit(raw):
        # strict=False: a scene file may list no `lights` table; then nothing is moved.
        for i, (light, table) in enumerate(zip(scene.lights, raw.get("lights", []), strict=False)):
            new = position_of(i, light)
            if new is not None:
                table["position"] = [float(v) for v in new]

    return edit


def first_surface_point(
    scene: Any, origin: np.ndarray, target: np.ndarray, settings: RenderSettings
) -> np.ndarray:
    """The first point of the scene's (tessellated) surfaces on the segment origin -> target
    (Moeller-Trumbore over every world triangle); ``target`` when the segment hits nothing.
    origin, target: (3,) world positions, scene units."""
    world = build_world(scene, settings)
    tri = world.p_world[world.faces]  # (F, 3, 3)
    direction = target - origin
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s_vec = origin - tri[:, 0]
    u = np.einsum("ij,ij->i", s_vec, p) * inv
    q = np.cross(s_vec, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9) & (t <= 1.0)
    return origin + float(t[hit].min()) * direction if hit.any() else target


def stability_distance(ctx: ArtefactContext) -> dict:
    scene = ctx.scene
    point = [i for i, light in enumerate(scene.lights) if light.kind in ("point", "spot")]
    if not point:
        return {
            "name": "stability_distance",
            "title": "Stability: light distance",
            "notes": ["no point or spot light in the scene"],
        }
    first = scene.lights[point[0]]
    # Distances are measured from the first surface the light sees towards the camera target (the
    # target itself may lie inside an object: lights_point's sphere; issue 12, item 7).
    target = first_surface_point(
        scene,
        np.asarray(first.position, np.float64),
        np.asarray(scene.camera.target, dtype=np.float64),
        ctx.config.fine,
    )
    axis = first.position - target
    base = float(np.linalg.norm(axis))
    axis = axis / base if base > 0 else np.array([0.0, 1.0, 0.0])
    xs = [1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0]
    images = []
    for d in xs:
        edit = _move_lights(scene, lambda i, light, d=d: target + d * axis if i == point[0] else None)
        images.append(ctx.render(ctx.chosen, scene_variant(scene, f"light at {d:g}", edit)).radiance)
    return _stability_section(
        ctx,
        "stability_distance",
        "Stability: light distance 10^-3 to 10^3",
        "distance",
        xs,
        images,
        f"The first point/spot light moved along the line from the camera target through it, at the "
        f"given distance from the first surface point on that line (scene units; it starts at {base:.3g}); "
        "mean and peak radiance. "
        "With physical 1/d^2 attenuation the peak grows without bound as d -> 0 (finite is what is "
        "asserted); the empirical c1 + c2 d + c3 d^2 and the clamp bound it.",
        bound=1e12,
        logx=True,
    )


def stability_grazing(ctx: ArtefactContext) -> dict:
    scene = ctx.scene
    up = np.asarray(scene.camera.up, dtype=np.float64)
    up = up / np.linalg.norm(up)
    target = np.asarray(scene.camera.target, dtype=np.float64)
    index = next(
        (i for i, light in enumerate(scene.lights) if light.kind in ("directional", "point", "spot")), None
    )
    if index is None:
        return {
            "name": "stability_grazing",
            "title": "Stability: grazing light",
            "notes": ["no light to move"],
        }
    light = scene.lights[index]
    if light.kind == "directional":
        assert light.direction is not None
        reference = -light.direction
    else:
        assert light.position is not None
        reference = light.position - target
    horizontal = reference - up * (reference @ up)
    if np.linalg.norm(horizontal) < 1e-9:
        horizontal = np.cross(up, np.asarray(scene.camera.target) - np.asarray(scene.camera.origin))
    horizontal = horizontal / np.linalg.norm(horizontal)
    radius = float(np.linalg.norm(reference)) if light.kind != "directional" else 1.0
    xs = [0.0, 30.0, 60.0, 80.0, 85.0, 88.0, 89.0, 89.9, 90.0]
    images = []
    for angle in xs:
        theta = math.radians(angle)
        toward = math.cos(theta) * up + math.sin(theta) * horizontal

        def edit(raw, toward=toward):
            table = raw["lights"][index]
            if light.kind == "directional":
                table["direction"] = [float(v) for v in -toward]
            else:
                table["position"] = [float(v) for v in target + radius * toward]
                if light.kind == "spot":
                    table.pop("target", None)
                    table["direction"] = [float(v) for v in -toward]

        images.append(ctx.render(ctx.chosen, scene_variant(scene, f"light at {angle:g} deg", edit)).radiance)
    return _stability_section(
        ctx,
        "stability_grazing",
        "Stability: light elevation to grazing",
        "angle from up [deg]",
        xs,
        images,
        f"Light {index} ({light.kind}) moved on the arc from the camera's up direction (0 deg) to the "
        "horizon (90 deg) through its own azimuth; at 90 deg the light grazes every up-facing surface.",
        bound=1e6,
        logx=False,
    )
