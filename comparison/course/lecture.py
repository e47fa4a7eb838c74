"""The 35 items of the lecture (chapter 5, "Light-Material Interaction: Illumination models"), in
its order: what a course built on this project must cover. Each item names the slide it comes
from; which claims settle it is the registry's business (``Claim.items``), so the coverage table
(:mod:`comparison.course.coverage`, ``docs/lecture-coverage.md``) is derived, never written by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ITEMS", "LectureItem"]


@dataclass(frozen=True)
class LectureItem:
    """number: 1..35; slide: the lecture's slide title; text: the item, in the lecture's words."""

    number: int
    slide: str
    text: str


ITEMS: tuple[LectureItem, ...] = (
    LectureItem(1, "Illumination Models", "Local illumination models (first order) vs global (second order)"),
    LectureItem(2, "Illumination Models", "Empiric models feasible, physical models possible but expensive"),
    LectureItem(3, "Illumination Models", "Global: ray tracing (photons)"),
    LectureItem(4, "Illumination Models", "Global: radiosity (key is the light)"),
    LectureItem(5, "Reflexion Properties", "Perfect specular reflection"),
    LectureItem(6, "Reflexion Properties", "Imperfect specular reflection"),
    LectureItem(7, "Reflexion Properties", "Diffuse reflection"),
    LectureItem(8, "BRDF", "The BRDF"),
    LectureItem(9, "Ambient Light", "Ambient light I = I_a k_a: constant, stands for multiple reflections"),
    LectureItem(10, "Lambertian Illumination Model", "I = I_p k_d cos(theta) = I_p k_d (N.L)"),
    LectureItem(11, "Lambertian Illumination Model", "Diffuse reflection independent of the camera position"),
    LectureItem(12, "Intensity attenuation", "f_att = 1/d_L^2"),
    LectureItem(13, "Intensity attenuation", "Alternative f_att = min(1/(c1 + c2 d_L + c3 d_L^2), 1)"),
    LectureItem(14, "Depth-cueing", "Distant objects appear darker; I' = s0 I_f + (1 - s0) I_b"),
    LectureItem(15, "Shaders, shading models", "Flat shading: one colour per polygon, very fast (opt. 5)"),
    LectureItem(16, "Shaders, shading models", "Flat shading's drawback: Mach bands"),
    LectureItem(17, "Phong Illumination Model", "Specular reflection depends on the camera position"),
    LectureItem(18, "Phong Illumination Model", "The shininess n"),
    LectureItem(
        19, "Gouraud Shader", "Colours at the vertices, interpolated; drawback quality, advantage speed"
    ),
    LectureItem(20, "Phong Shader", "Normals interpolated: highlights rendered correctly"),
    LectureItem(21, "Phong Shader", "Computationally expensive"),
    LectureItem(22, "Interpolation Problems", "Polygon silhouette"),
    LectureItem(23, "Interpolation Problems", "Orientation dependent (scan-line direction)"),
    LectureItem(24, "Interpolation Problems", "Perspective dependent"),
    LectureItem(25, "Interpolation Problems", "Not representative vertex normals"),
    LectureItem(26, "Interpolation Problems", "Hint: refine the triangulation"),
    LectureItem(
        27, "Rendering Polygonal Scene", "The stages: database, transforms, projection, rasterize, shade"
    ),
    LectureItem(28, "Rendering Polygonal Scene", "Backface culling"),
    LectureItem(29, "Rendering Polygonal Scene", "Clipping against the visible volume"),
    LectureItem(30, "Rendering Polygonal Scene", "Depth and visibility: the z-buffer"),
    LectureItem(
        31, "Definition of Light Sources", "Four abstract lights: ambient, directional, point, flood (cos^n)"
    ),
    LectureItem(32, "Definition of Light Sources", "Multiple point sources ... area"),
    LectureItem(
        33, "Lighting Optimization 1-2", "Is lighting needed; light types, grey lights, number of lights"
    ),
    LectureItem(34, "Lighting Optimization 3", "Non-local viewer: faster, error usually not detectable"),
    LectureItem(
        35,
        "Lighting Optimization 4-8",
        "Prenormalised normals, one-sided lighting, zero specular, static lighting",
    ),
)
