"""Topic presets: a lecture situation set up in one click, with its question (predict first) and its
answer (reveal after looking). Each preset is a scene plus control changes, applied through
``lab.state.apply_changes`` like any message (``tests/lab/test_presets.py`` applies every one)."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from .controls import LabInputError

__all__ = ["PRESETS", "Preset", "preset"]


@dataclass(frozen=True)
class Preset:
    """name: the message key; title: the lecture's claim; changes: control name -> value (the
    scene first); question: what to predict; answer: what the images and numbers show."""

    name: str
    title: str
    changes: MappingProxyType
    question: str
    answer: str

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "title": self.title, "question": self.question, "answer": self.answer}


def _p(name: str, title: str, changes: dict[str, Any], question: str, answer: str) -> Preset:
    return Preset(name, title, MappingProxyType(changes), question, answer)


PRESETS: tuple[Preset, ...] = (
    _p(
        "gouraud_misses_highlight",
        "Gouraud misses the highlight",
        {"scene": "shading_lowpoly", "shading": "gouraud", "tessellation": 8, "rung": "unshadowed"},
        "The sphere is lit at its vertices only (Gouraud, 8 segments). Will its highlight be as bright "
        "as in the reference, dimmer, or brighter? Where will it sit?",
        "Dimmer and smeared: the peak highlight error is strongly negative, because the highlight falls "
        "between vertices and linear interpolation of colours cannot create a maximum inside a "
        "triangle. Switch shading to Phong (normals interpolated, lit per pixel) and it comes back.",
    ),
    _p(
        "mach_bands",
        "Flat shading shows Mach bands",
        {"scene": "shading_lowpoly", "shading": "flat", "tessellation": 8, "rung": "unshadowed"},
        "Flat shading on the cylinder: one colour per facet. Will the eye see only steps, or also "
        "bright and dark bands along the facet edges?",
        "Bands: the centre-surround response (Mach-band strength) is largest for flat shading, smaller "
        "for Gouraud (slope breaks) and nearly zero for Phong. The bands are in the eye, not in the "
        "pixels: the measure models lateral inhibition.",
    ),
    _p(
        "shininess",
        "n narrows the highlight",
        {"scene": "phong_highlights", "shading": "phong", "tessellation": 32, "rung": "unshadowed"},
        "Drag n of the first sphere from 1 to 1000 (classic normalisation). Does the highlight get "
        "brighter, or only narrower?",
        "Only narrower: with k_s (R.V)^n the peak is k_s I_p f_att for every n, so the reflected "
        "energy falls as about 1/n. The reference's energy-conserving lobe keeps its energy and its "
        "peak grows as (n + 2)/2: watch the peak highlight error change sign.",
    ),
    _p(
        "ambient_fudge",
        "Ambient light is a fudge",
        {"scene": "ambient_only", "rung": "gi", "shading": "phong", "tessellation": 32},
        "I = I_a k_a everywhere. Where will the local model be most wrong against global illumination?",
        "In the corner and next to the red wall: ambient light ignores occlusion (the corner is too "
        "bright) and interreflection (no red bleeding onto the sphere). The error map shows both.",
    ),
    _p(
        "attenuation_clamp",
        "min(1/(c1 + c2 d + c3 d^2), 1)",
        {"scene": "attenuation_clamped", "rung": "unshadowed", "shading": "phong", "tessellation": 16},
        "The light hangs 0.25 m above the plane and the lecture's attenuation is clamped to 1. What "
        "happens right under the light, compared with 1/d^2?",
        "The clamp flattens the hot spot: for d < 1 the attenuation is 1 instead of up to 16, so the "
        "centre is far too dark against the physical 1/d^2. Set the attenuation law to physical to "
        "see the error vanish.",
    ),
    _p(
        "non_local_viewer",
        "The non-local viewer trick",
        {"scene": "lights_directional", "local_viewer": False, "shading": "phong", "rung": "unshadowed"},
        "With the viewer at infinity (v constant), will the highlight move, and will anyone notice?",
        "It shifts a little (the error map shows a crescent around the highlight) but the relMSE stays "
        "small: the lecture's 'usually not detectable'. Toggle local viewer to compare.",
    ),
    _p(
        "no_shadows",
        "The local model has no shadows",
        {"scene": "lights_point", "rung": "direct", "shadows": "none", "shading": "phong"},
        "Against Mitsuba's direct light (with visibility), where is the local model's error largest?",
        "In the shadow on the floor, which the local model lights as if the sphere were not there. "
        "Set shadows to map: the error drops to the map's aliasing and bias at the shadow's edge.",
    ),
    _p(
        "perspective_interpolation",
        "Screen-linear interpolation is perspective dependent",
        {
            "scene": "interpolation_steep_plane",
            "interpolation": "screen",
            "shading": "gouraud",
            "rung": "unshadowed",
        },
        "Colours interpolated linearly in screen space on a floor seen at a grazing angle: where do the "
        "light pools go?",
        "They slide toward the camera and stretch: screen-linear weights are not linear on the plane. "
        "Perspective-correct interpolation puts them back.",
    ),
)

_BY_NAME = {p.name: p for p in PRESETS}


def preset(name: Any) -> Preset:
    """The preset ``name``; ``lab.controls.LabInputError`` listing the known ones otherwise."""
    if not isinstance(name, str) or name not in _BY_NAME:
        raise LabInputError(f"preset: expected one of {', '.join(_BY_NAME)}, got {name!r:.60}")
    return _BY_NAME[name]
