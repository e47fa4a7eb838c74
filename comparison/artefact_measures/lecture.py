"""Measures of lecture topics that had only prose on the pages (issue 12, item 8): the pipeline
stages (culling, clipping, the z-buffer's depth precision and z-fighting) and depth cueing as its
own effect. Each takes the artefact context (:class:`comparison.artefact_measures.ArtefactContext`,
duck-typed here: ``scene``, ``chosen``, ``render(settings, scene)``, ``figure(...)``) and returns the
measure's JSON (name, title, method, table, headline, figure)."""

from __future__ import annotations

import dataclasses
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from localillum.camera import camera_position
from localillum.clipping import clip_triangles
from localillum.culling import cull_mask, facing
from localillum.database import build_world
from localillum.illumination import depth_cue
from localillum.projection import to_clip
from localillum.render import render
from localillum.scenefile import parse_scene, scene_table

__all__ = ["depth_cue_effect", "depth_step", "pipeline_stages", "z_fighting_fraction", "z_fighting_scene"]


def _median_seconds(function: Callable[[], Any], repeats: int = 3) -> float:
    function()  # warm-up
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def depth_step(depth: float, near: float, far: float) -> float:
    """The smallest view-depth difference [scene units] the float32 z-buffer resolves at view
    depth ``depth``: one float32 ulp of the depth-buffer value z = f/(f - n) (1 - n/d) in [0, 1]
    (near -> 0, far -> 1; docs/CONVENTIONS.md) over dz/dd = f n / ((f - n) d^2)."""
    z = far / (far - near) * (1.0 - near / depth)
    ulp = float(np.spacing(np.float32(max(z, float(np.finfo(np.float32).tiny)))))
    return ulp * depth * depth * (far - near) / (far * near)


def _plane(name: str, material: str, centre: np.ndarray, eye: np.ndarray, size: float) -> dict[str, Any]:
    return {
        "name": name,
        "type": "rectangle",
        "material": material,
        "transform": [
            {"scale": [size, size, 1.0]},
            {"rotate": {"axis": [1.0, 0.0, 0.0], "angle": 60.0}},
            {"look_at": {"origin": [float(v) for v in centre], "target": [float(v) for v in eye]}},
        ],
    }


def z_fighting_scene(scene: Any, depth: float, gap: float) -> Any:
    """Two parallel squares ``gap`` apart along the view axis at view depth ``depth`` in front of
    ``scene``'s camera, tilted 60 degrees so that their depth varies across the image, no lights
    (flat k_d: the near one "front" red, the far one "back" blue). The farther square comes first
    in the scene, so it wins the ties (equal float32 depth goes to the lower triangle index)."""
    table = scene_table(scene)
    camera = scene.camera
    eye = np.asarray(camera_position(camera), np.float64)
    forward = np.asarray(camera.forward, np.float64)
    table.update(
        name="z_fighting",
        description="two parallel squares",
        lights=[{"type": "ambient", "intensity": 1.0}],
        shapes=[
            _plane("back", "back", eye + (depth + gap) * forward, eye, 0.3 * depth),
            _plane("front", "front", eye + depth * forward, eye, 0.3 * depth),
        ],
        materials={
            "front": {"k_a": [0.8, 0.15, 0.1], "k_d": 0.0},
            "back": {"k_a": [0.1, 0.25, 0.8], "k_d": 0.0},
        },
    )
    table.pop("study", None)
    table.pop("depth_cue", None)
    return parse_scene(table, "z_fighting")


def z_fighting_fraction(scene: Any, settings: Any, depth: float, gap: float) -> float:
    """Fraction of the covered pixels where the farther of two parallel squares
    (:func:`z_fighting_scene`) wins the z-test (0: no z-fighting): what a z-buffer cannot
    separate shows up as wrong pixels."""
    image = render(z_fighting_scene(scene, depth, gap), dataclasses.replace(settings, shading="flat"))
    seen = image.shape_id[image.shape_id >= 0]
    return float(np.mean(seen == 0)) if seen.size else 0.0


def pipeline_stages(ctx: Any) -> dict[str, Any]:
    """World -> view, culling (triangles culled, time saved), clipping (clipped / created), the
    z-buffer's depth step at the visible depths and a measured z-fighting sweep."""
    scene, settings = ctx.scene, ctx.chosen
    camera = scene.camera
    world = build_world(scene, settings)
    eye = camera_position(camera)
    clip = to_clip(world.p_world, camera)
    front = facing(world.p_world, world.faces, eye)
    kept = cull_mask(front, world.materials.two_sided[world.face_material], True)
    clipped = clip_triangles(clip.p_clip, world.faces, np.flatnonzero(kept))
    sources, counts = np.unique(clipped.source_face, return_counts=True)
    untouched = int(np.sum(np.all(np.abs(clipped.weights - np.eye(3)) == 0, axis=(1, 2))))
    on = _median_seconds(lambda: render(scene, settings.replace(culling=True)))
    off = _median_seconds(lambda: render(scene, settings.replace(culling=False)))
    image = render(scene, settings)
    depths = image.depth[np.isfinite(image.depth)]
    rows = [
        ["world triangles", int(world.faces.shape[0])],
        ["back-facing (culled when one-sided)", int(world.faces.shape[0] - kept.sum())],
        ["culling: frame time saved [ms]", round((off - on) * 1e3, 3)],
        ["after clipping: triangles", int(clipped.p_clip.shape[0])],
        ["faces dropped by clipping (outside)", int(kept.sum() - sources.size)],
        ["faces cut by a clip plane", int(sources.size - untouched)],
        ["triangles created by cutting", int(counts.sum() - sources.size)],
    ]
    near, far = float(camera.near), float(camera.far)
    headline = (
        f"{rows[1][1]} of {rows[0][1]} triangles face away; culling saves {rows[2][1]} ms per frame; "
        f"clipping cuts {rows[5][1]} faces into {rows[6][1]} extra triangles."
    )
    if depths.size:
        d_near, d_far = float(depths.min()), float(depths.max())
        for label, d in (("nearest", d_near), ("farthest", d_far)):
            rows.append(
                [
                    f"z-buffer depth step at the {label} visible depth {d:.3g} [scene units]",
                    depth_step(d, near, far),
                ]
            )
        step = depth_step(d_far, near, far)
        factors = [0.25, 0.5, 1.0, 2.0, 4.0, 16.0]
        fighting = [z_fighting_fraction(scene, settings, d_far, f * step) for f in factors]
        for f, frac in zip(factors, fighting, strict=False):
            rows.append([f"z-fighting: squares {f:g} depth steps apart at {d_far:.3g}: wrong pixels", frac])
        headline += (
            f" The float32 z-buffer resolves {depth_step(d_near, near, far):.2g} at depth {d_near:.3g} "
            f"and {step:.2g} at {d_far:.3g} (near {near:g}, far {far:g}); two squares 0.25 steps "
            f"apart z-fight on {100 * fighting[0]:.0f}% of their pixels, 16 steps apart on "
            f"{100 * fighting[-1]:.0f}%."
        )
    notes = [
        "The stages timed one by one (localillum.Image.timings), with a camera low over the floor whose "
        "near plane cuts triangles, and a picture of each stage (wireframe, back faces, clipped polygons, "
        "the depth buffer): the report's pipeline page (pipeline.html). From this scene's own camera "
        + (
            "clipping cuts nothing: every triangle is inside the view volume or wholly outside it."
            if rows[5][1] == 0
            else f"clipping cuts {rows[5][1]} faces."
        )
    ]
    return {
        "name": "pipeline",
        "title": "The pipeline stages: culling, clipping, z-buffer",
        "notes": notes,
        "method": (
            "Counts from the stages themselves (localillum.database, culling, clipping) at the judged "
            "settings; culling's saving: median of 3 timed frames with culling on and off (after a "
            "warm-up); depth step: one float32 ulp of the depth-buffer value z in [0, 1] (near 0, far 1) "
            "mapped back to view depth; z-fighting: "
            "two parallel squares at the farthest visible depth, the given number of depth steps "
            "apart, rendered by the rasterizer: the fraction of their pixels where the farther wins."
        ),
        "table": {"columns": ["quantity", "value"], "rows": rows},
        "headline": headline,
    }


def depth_cue_effect(ctx: Any) -> dict[str, Any]:
    """Depth cueing as its own effect: s0 against view depth, and the cued vs uncued image."""
    scene = ctx.scene
    cue = scene.depth_cue
    if cue is None:
        return {"name": "depth_cue", "title": "Depth cueing", "notes": ["the scene has no depth cueing"]}
    table = scene_table(scene)
    table.pop("depth_cue", None)
    uncued_scene = parse_scene(table, f"{scene.name} without depth cueing")
    cued = render(scene, ctx.chosen)
    uncued = render(uncued_scene, ctx.chosen)
    covered = np.isfinite(cued.depth)
    depth = np.linspace(0.5 * cue.front, cue.back + 0.5 * (cue.back - cue.front), 9)
    s0 = depth_cue(np.ones((depth.size, 3)), depth, dataclasses.replace(cue, colour=np.zeros(3)))[:, 0]
    difference = np.abs(cued.radiance.astype(np.float64) - uncued.radiance)[covered]
    figure = ctx.figure(
        "depth_cue_s0",
        [float(d) for d in depth],
        {"s0": [float(v) for v in s0]},
        xlabel="view depth [scene units]",
        ylabel="s0",
        title="depth cueing weight s0",
    )
    rows = [[f"{d:.3g}", float(v)] for d, v in zip(depth, s0, strict=False)]
    mean_cued = float(cued.radiance[covered].mean()) if covered.any() else 0.0
    mean_uncued = float(uncued.radiance[covered].mean()) if covered.any() else 0.0
    return {
        "name": "depth_cue",
        "title": "Depth cueing: s0 against depth, cued vs uncued",
        "method": (
            "I' = s0 I + (1 - s0) I_b with s0 linear in view depth between front and back "
            "(localillum.illumination.depth_cue); the judged image rendered with and without the "
            "scene's [depth_cue]. Mitsuba has no depth cueing: against the reference the effect is "
            "the gap's mapping-residual step."
        ),
        "figure": figure,
        "table": {"columns": ["view depth", "s0"], "rows": rows},
        "headline": (
            f"Depth cueing changes the covered pixels by {float(difference.mean()):.3g} on average "
            f"(max {float(difference.max()) if difference.size else 0.0:.3g}); mean radiance "
            f"{mean_uncued:.3g} uncued, {mean_cued:.3g} cued."
        ),
    }
