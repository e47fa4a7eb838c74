"""The lecture's topics, in the lecture's order, and which report pages belong to each (issue 12,
scope 2). Each topic quotes the lecture's claim, says what the report measures for it and judges,
from a scene's results, whether the claim holds there.

The judgement is deliberately simple and stated with the number it rests on: for each topic the
*cause* of the gap chain the claim is about (:data:`comparison.gap.CHAIN_NAMES` causes:
interpolation, brdf, mapping, shadows, indirect) and whether the claim predicts that cause to be
small ("the model suffices") or to be the main error ("the artefact is there").
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["TOPICS", "Topic", "topic_of", "verdict"]


@dataclass(frozen=True)
class Topic:
    """One lecture topic. claim: quoted from the lecture (fragments joined by " ... "; a formula the
    lecture typesets is transliterated in [brackets]); measured: what the pages measure;
    scenes: the built-in scenes of the topic (a scene name starting with one of ``prefixes``
    belongs to it too); cause / expect: the gap cause the claim is about and whether the claim
    expects it to be "small" (it adds less relMSE than the budget), "main" (the largest share) or
    "present" (at least 10 % of the error); "recovers": the best ambient term recovers at least half
    of the no-ambient error; "measure": the claim is judged by the page's artefact measure, not by
    the gap (the verdict then says so)."""

    key: str
    title: str
    claim: str
    measured: str
    scenes: tuple[str, ...]
    prefixes: tuple[str, ...]
    cause: str
    expect: str


TOPICS: tuple[Topic, ...] = (
    Topic(
        "models",
        "Illumination models: local vs global",
        "Local Illumination Models (first order) ... Empiric Models (feasible) ... "
        "Physical Models (possible, "
        "but expensive) ... Globale Illumination Models (second order)",
        "The gap of the local model to full global illumination, split into its causes.",
        ("cornell_box",),
        (),
        "indirect",
        "main",
    ),
    Topic(
        "reflection",
        "Reflection properties and the BRDF",
        "Perfect Specular ... Imperfect Specular ... Diffuse",
        "The classic specular lobe against Mitsuba's physical BRDF (the BRDF cause); the perfect "
        "specular kind: a mirror sphere, the rasterizer's cube environment map against Mitsuba's "
        "ideal conductor (the mirror measure).",
        ("physical_highlights", "reflection_mirror"),
        (),
        "brdf",
        "measure",
    ),
    Topic(
        "ambient",
        "Ambient light",
        "Trivial Illumination Model: [I = I_a k_a] ... Multiple reflections on surfaces in the scene",
        "How much of the missing interreflection a constant ambient term recovers.",
        ("ambient_only",),
        (),
        "indirect",
        "recovers",
    ),
    Topic(
        "lambert",
        "Lambertian illumination model",
        "Directional lightsource(s) added ... Diffuse reflection: independent from the camera position",
        "The Lambert model against the physical diffuse BRDF: only interpolation and light transport differ.",
        ("lambert_sphere", "lights_directional"),
        (),
        "brdf",
        "small",
    ),
    Topic(
        "attenuation",
        "Intensity attenuation",
        "Intensity contribution ... [f_att = 1/d_L^2] ... Alternative representation ... "
        "[f_att = min(1/(c1 + c2 d_L + c3 d_L^2), 1)]",
        "Physical and empirical attenuation against Mitsuba's 1/d^2 "
        "(the mapping cause holds the difference).",
        (),
        ("attenuation",),
        "mapping",
        "small",
    ),
    Topic(
        "depth_cue",
        "Depth cueing",
        "Distant objects appear darker ... Linear interpolation ... [I' = s0 I_f + (1 - s0) I_b]",
        "Depth cueing has no physical counterpart: its effect is the mapping cause.",
        ("depth_cueing",),
        (),
        "mapping",
        "present",
    ),
    Topic(
        "shading",
        "Shading models: flat, Gouraud, Phong",
        "Flat-Shading ... drawbacks: Mach-bands, causing nonrealistic appearance ... "
        "Better ones: Gouraud-, Phong-Shading",
        "The judged shading mode's interpolation error and its refinement curve.",
        ("shading_lowpoly",),
        (),
        "interpolation",
        "main",
    ),
    Topic(
        "phong",
        "Phong illumination model",
        "Adding specular reflection (depends on camera position) ... [k_s (R . V)^n]",
        "Highlights of the Phong model under Gouraud and Phong shading.",
        ("phong_highlights",),
        (),
        "interpolation",
        "main",
    ),
    Topic(
        "interpolation",
        "Interpolation problems",
        "Polygon-Silhouette ... Interpolations artefacts from the given scanline - direction ... "
        "Orientation dependent ... Perspective dependent ... Not representative vertex no. ... "
        "Hint: refine the triangulation (more complex model)",
        "Silhouettes, orientation, perspective and bad normals; the interpolation cause and refinement.",
        (),
        ("interpolation_",),
        "interpolation",
        "main",
    ),
    Topic(
        "pipeline",
        "Rendering a polygonal scene",
        "Extract polygons from the database ... Transform to WC and VRC ... Backface culling and "
        "visibility ... Clip against the visible volume ... Projection of clipped polygons ... Rasterize ... "
        "Depth and visibility, (z-buffer) ... Shading (constant, Gouraud, Phong...)",
        "A heavy scene through every stage (stage timings on its page).",
        ("heavy",),
        (),
        "interpolation",
        "measure",
    ),
    Topic(
        "lights",
        "Definition of light sources",
        "4 abstract lightsources - ambient, directional, point, flood ... flood: powers of cosine (Phong)",
        "Point, spot (Warn), area and coloured lights against their Mitsuba counterparts.",
        (),
        ("lights_",),
        "mapping",
        "small",
    ),
)


def topic_of(scene: str) -> Topic | None:
    """The topic a scene belongs to (None: none of the lecture's)."""
    for topic in TOPICS:
        if scene in topic.scenes or any(scene.startswith(p) for p in topic.prefixes):
            return topic
    return None


def verdict(topic: Topic, headline: Mapping[str, Any]) -> tuple[bool | None, str]:
    """Whether the topic's claim holds on a scene, from its headline (``results.json``), and why."""
    if topic.expect == "measure":
        return None, "judged by the measures on the page, not by the gap"
    if topic.expect == "recovers":
        recovered = headline.get("ambient_recovered")
        if recovered is None:
            return None, "not measured"
        return recovered >= 0.5, (
            f"the best constant ambient term recovers {100 * recovered:.1f}% of the error without ambient"
        )
    fractions = {k: v for k, v in (headline.get("fractions") or {}).items() if v is not None}
    total = headline.get("total_relmse")
    share = fractions.get(topic.cause)
    if share is None or total is None:
        return None, "not measured"
    budget = headline.get("budget") or 0.0
    if topic.expect == "small":
        part = share * total
        ok = part <= budget
        return ok, (
            f"the {topic.cause} cause adds relMSE {part:.3g} "
            f"({100 * share:.1f}% of {total:.3g}), {'within' if ok else 'above'} the budget {budget:g}"
        )
    if topic.expect == "present":
        return share >= 0.1, f"the {topic.cause} cause is {100 * share:.1f}% of the error"
    largest = max(fractions, key=lambda k: fractions[k])
    ok = largest == topic.cause
    return ok, (
        f"the {topic.cause} cause is {100 * share:.1f}% of the error"
        + ("" if ok else f"; the largest is {largest} ({100 * fractions[largest]:.1f}%)")
    )
