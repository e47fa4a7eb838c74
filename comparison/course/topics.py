"""The lecture's topics, in the lecture's order, and which report pages belong to each (issue 12,
scope 2). Each topic quotes the lecture, asks the question its topic page opens with and says what
the report measures for it. The verdicts are the claims' (issue 21): :mod:`comparison.course.registry`
holds one claim per testable statement, each with its own measure and rule, and the topic pages
(:mod:`comparison.site.course_pages`) show them.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TOPICS", "Topic", "topic_of"]


@dataclass(frozen=True)
class Topic:
    """One lecture topic. claim: quoted from the lecture (fragments joined by " ... "; a formula the
    lecture typesets is transliterated in [brackets]); measured: what the pages measure;
    scenes: the built-in scenes of the topic (a scene name starting with one of ``prefixes``
    belongs to it too); question: what the topic page asks before it shows any number."""

    key: str
    title: str
    claim: str
    measured: str
    scenes: tuple[str, ...]
    prefixes: tuple[str, ...]
    question: str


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
        "A room lit by one lamp: how much of its light does a local (first-order) model leave out, and what does the full simulation cost?",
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
        "A mirror ball among coloured boxes: what does a local model draw on it, and how close does an environment map come?",
    ),
    Topic(
        "ambient",
        "Ambient light",
        "Trivial Illumination Model: [I = I_a k_a] ... Multiple reflections on surfaces in the scene",
        "How much of the missing interreflection a constant ambient term recovers.",
        ("ambient_only",),
        (),
        "Can one constant ambient term stand in for all the light bounced around a room?",
    ),
    Topic(
        "lambert",
        "Lambertian illumination model",
        "Directional lightsource(s) added ... Diffuse reflection: independent from the camera position",
        "The Lambert model against the physical diffuse BRDF: only interpolation and light transport differ.",
        ("lambert_sphere", "lights_directional"),
        (),
        "Walk around a matte sphere: does a point on it get brighter or darker as you move, and is the cosine law what physics computes?",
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
        "Bring a lamp close to a floor: what happens to the spot below it under 1/d^2, and under the lecture's alternative law?",
    ),
    Topic(
        "depth_cue",
        "Depth cueing",
        "Distant objects appear darker ... Linear interpolation ... [I' = s0 I_f + (1 - s0) I_b]",
        "Depth cueing has no physical counterpart: its effect is the mapping cause.",
        ("depth_cueing",),
        (),
        "With depth cueing on, do the distant spheres of a row look darker?",
    ),
    Topic(
        "shading",
        "Shading models: flat, Gouraud, Phong",
        "Flat-Shading ... drawbacks: Mach-bands, causing nonrealistic appearance ... "
        "Better ones: Gouraud-, Phong-Shading",
        "The judged shading mode's interpolation error and its refinement curve.",
        ("shading_lowpoly",),
        (),
        "Flat shading of a coarse cylinder: where do you see bands, do Gouraud and Phong remove them, and is flat shading faster?",
    ),
    Topic(
        "phong",
        "Phong illumination model",
        "Adding specular reflection (depends on camera position) ... [k_s (R . V)^n]",
        "Highlights of the Phong model under Gouraud and Phong shading.",
        ("phong_highlights",),
        (),
        "Move the camera around a shiny sphere: does the highlight stay put? How does n shape it, and does Gouraud shading draw it right?",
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
        "Turn a Gouraud-shaded quad on screen, tilt a plane away from you, use bad normals: when does interpolation go wrong, and does refining fix it?",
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
        "Which stage of the polygon pipeline costs most, and what do culling, clipping and the z-buffer each do?",
    ),
    Topic(
        "lights",
        "Definition of light sources",
        "4 abstract lightsources - ambient, directional, point, flood ... flood: powers of cosine (Phong)",
        "Point, spot (Warn), area and coloured lights against their Mitsuba counterparts.",
        (),
        ("lights_",),
        "Do the abstract lights have physical counterparts, and does an area light made of many points give a real penumbra?",
    ),
    Topic(
        "optimisations",
        "Lighting optimisations",
        "Is lighting needed? ... Gray-scale light source is faster than a colored light source ... "
        "Non-local viewer trick (camera at infinity) ... Flat shading is faster than the Gouraud one",
        "The lecture's optimisations 1-8, each timed against the same frame without it (speed-up with its "
        "interval) and its image compared (the optimisations page).",
        (),
        (),
        "Which of the eight lighting optimisations make a frame measurably faster, and which change the image?",
    ),
)


def topic_of(scene: str) -> Topic | None:
    """The topic a scene belongs to (None: none of the lecture's)."""
    for topic in TOPICS:
        if scene in topic.scenes or any(scene.startswith(p) for p in topic.prefixes):
            return topic
    return None
