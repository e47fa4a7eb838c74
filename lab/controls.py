"""The lab's controls: one table of every slider and switch, with the lecture's names and symbols,
and the validation of every value a browser (or a notebook) sends.

A control has a ``target`` saying what it edits:

- ``"lab"``: the lab itself (the scene, its image size, which material and light the sliders edit,
  the error map shown);
- ``"settings"``: a field of :class:`localillum.settings.RenderSettings` (the raster only);
- ``"material"``: the selected material of the scene (k_a, k_d, k_s, n, Phong vs Blinn);
- ``"light"``: the selected light (kind, I_p, position, direction, attenuation, spot);
- ``"reference"``: the Mitsuba side (rung, samples per pixel, samples per pass, seed).

Whether a change restarts the Mitsuba render is not listed here: it follows from the reference's
cache key (``lab.state.reference_identity``), so that the rule cannot drift from what the pixels
depend on.

Validation (:func:`check_value`) is strict: booleans are JSON booleans, integers are integers
(not floats, not booleans), numbers are finite, every value is inside its control's range, every
choice is one of the listed names, and a string that looks like a file path is refused whatever
the control. An invalid value raises :class:`LabInputError` naming the control and what was
expected; nothing of the message is applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from localillum.errors import InputError
from localillum.settings import INDIRECT_MODES, INTERPOLATIONS, NORMAL_MODES, SHADING_MODES, SHADOW_MODES

__all__ = [
    "ATTENUATION_LAWS",
    "CONTROLS",
    "ERROR_MAPS",
    "LIGHT_KINDS",
    "RUNGS",
    "Control",
    "LabInputError",
    "check_value",
    "control",
]

#: The reference ladder (``reference.RUNGS``, repeated so that this module needs no Mitsuba import).
RUNGS = ("unshadowed", "direct", "gi")
#: Kinds a point, spot or directional light may be switched between (ambient and area lights
#: keep their kind: only their intensity is a control).
LIGHT_KINDS = ("directional", "point", "spot")
#: f_att: "physical" 1/d^2, "polynomial" 1/(c1 + c2 d + c3 d^2), "clamped" min(that, 1).
ATTENUATION_LAWS = ("physical", "polynomial", "clamped")
#: The per-pixel error shown beside the two images.
ERROR_MAPS = ("relmse", "ciede2000")


class LabInputError(InputError):
    """A value sent to the lab is invalid: the message names the control and what was expected."""


@dataclass(frozen=True)
class Control:
    """One control. kind: "choice" (one of ``choices``; for "scene", "material" and "light" the
    choices depend on the scene and are checked by the state), "int", "float", "bool".
    minimum, maximum: the closed range of an "int"/"float". log: the slider moves in log(value)
    (the page's concern; the range is the same). symbol: the lecture's symbol in plain text
    (``k_s``), label: what it is, group: the page's panel."""

    name: str
    symbol: str
    label: str
    kind: str
    target: str
    group: str
    choices: tuple[Any, ...] = ()
    minimum: float = 0.0
    maximum: float = 0.0
    step: float = 0.0
    log: bool = False
    unit: str = ""

    def to_json(self) -> dict[str, Any]:
        record: dict[str, Any] = {
            "name": self.name,
            "symbol": self.symbol,
            "label": self.label,
            "kind": self.kind,
            "target": self.target,
            "group": self.group,
            "unit": self.unit,
        }
        if self.kind == "choice":
            record["choices"] = list(self.choices)
        if self.kind in ("int", "float"):
            record.update(minimum=self.minimum, maximum=self.maximum, step=self.step, log=self.log)
        return record


def _c(name: str, symbol: str, label: str, kind: str, target: str, group: str, **extra: Any) -> Control:
    return Control(name, symbol, label, kind, target, group, **extra)


def _coefficient(name: str, what: str) -> Control:
    """A reflection coefficient k_a, k_d or k_s of the edited material, in [0, 1]."""
    label = f"{what} reflection coefficient (largest channel; colour kept)"
    return _c(name, name, label, "float", "material", "material", minimum=0.0, maximum=1.0, step=0.01)


#: Every control, in the page's order.
CONTROLS: tuple[Control, ...] = (
    _c("scene", "scene", "scene (built-in or given on the command line)", "choice", "lab", "scene"),
    _c(
        "size",
        "size",
        "image of about size x size pixels (aspect kept)",
        "int",
        "lab",
        "scene",
        minimum=16,
        maximum=512,
        step=16,
    ),
    _c("material", "material", "material the k sliders edit", "choice", "lab", "material"),
    _coefficient("k_a", "ambient"),
    _coefficient("k_d", "diffuse"),
    _coefficient("k_s", "specular"),
    _c(
        "n",
        "n",
        "shininess: the exponent of cos^n(alpha)",
        "float",
        "material",
        "material",
        minimum=0.0,
        maximum=10000.0,
        step=0.0,
        log=True,
    ),
    _c(
        "specular",
        "Phong / Blinn",
        "specular term: Phong (R.V)^n or Blinn (N.H)^n",
        "choice",
        "material",
        "material",
        choices=("phong", "blinn"),
    ),
    _c("light", "light", "light the light sliders edit", "choice", "lab", "light"),
    _c("light_kind", "kind", "light kind", "choice", "light", "light", choices=LIGHT_KINDS),
    _c(
        "intensity",
        "I_p",
        "intensity I_p (I_a for the ambient light; radiance for an area light)",
        "float",
        "light",
        "light",
        minimum=0.0,
        maximum=1e4,
        step=0.0,
        log=True,
    ),
    *(
        _c(
            f"position_{axis}",
            f"p_{axis}",
            f"light position {axis} (point, spot)",
            "float",
            "light",
            "light",
            minimum=-1e4,
            maximum=1e4,
            step=0.0,
            unit="scene units",
        )
        for axis in "xyz"
    ),
    *(
        _c(
            f"direction_{axis}",
            f"d_{axis}",
            f"light direction {axis} (directional, spot axis; normalised)",
            "float",
            "light",
            "light",
            minimum=-1.0,
            maximum=1.0,
            step=0.01,
        )
        for axis in "xyz"
    ),
    _c(
        "attenuation",
        "f_att",
        "attenuation law: physical 1/d^2, 1/(c1 + c2 d + c3 d^2), or its min(., 1)",
        "choice",
        "light",
        "attenuation",
        choices=ATTENUATION_LAWS,
    ),
    _c(
        "c1",
        "c_1",
        "constant attenuation term",
        "float",
        "light",
        "attenuation",
        minimum=0.0,
        maximum=100.0,
        step=0.01,
    ),
    _c(
        "c2",
        "c_2",
        "linear attenuation term",
        "float",
        "light",
        "attenuation",
        minimum=0.0,
        maximum=100.0,
        step=0.01,
    ),
    _c(
        "c3",
        "c_3",
        "quadratic attenuation term",
        "float",
        "light",
        "attenuation",
        minimum=0.0,
        maximum=100.0,
        step=0.01,
    ),
    _c(
        "spot_exponent",
        "spot n",
        "spot exponent: cos^n of the angle to the axis",
        "float",
        "light",
        "attenuation",
        minimum=0.0,
        maximum=1000.0,
        step=0.0,
        log=True,
    ),
    _c(
        "spot_cutoff",
        "cutoff",
        "spot cutoff half-angle",
        "float",
        "light",
        "attenuation",
        minimum=0.5,
        maximum=90.0,
        step=0.5,
        unit="degrees",
    ),
    _c(
        "shading",
        "shading",
        "shading model: flat, Gouraud, Phong",
        "choice",
        "settings",
        "shading",
        choices=SHADING_MODES,
    ),
    _c(
        "tessellation",
        "tessellation",
        "segments around an analytic shape",
        "int",
        "settings",
        "shading",
        minimum=3,
        maximum=256,
        step=1,
    ),
    _c("normals", "normals", "vertex normals", "choice", "settings", "shading", choices=NORMAL_MODES),
    _c(
        "interpolation",
        "interpolation",
        "perspective-correct, screen-linear or scan-line",
        "choice",
        "settings",
        "shading",
        choices=INTERPOLATIONS,
    ),
    _c(
        "local_viewer",
        "local viewer",
        "v per point (off: the non-local viewer, v constant)",
        "bool",
        "settings",
        "shading",
    ),
    _c(
        "samples_per_pixel",
        "spp (raster)",
        "raster samples per pixel (n x n grid)",
        "choice",
        "settings",
        "shading",
        choices=(1, 4, 9, 16),
    ),
    _c(
        "shadows",
        "shadows",
        "raster shadows: none, vertex visibility, shadow map",
        "choice",
        "settings",
        "shadows",
        choices=SHADOW_MODES,
    ),
    _c(
        "shadow_map_resolution",
        "map resolution",
        "texels per side of a shadow map",
        "choice",
        "settings",
        "shadows",
        choices=(64, 128, 256, 512, 1024, 2048),
    ),
    _c(
        "shadow_pcf",
        "PCF",
        "percentage-closer filter size k (k x k taps)",
        "choice",
        "settings",
        "shadows",
        choices=(1, 3, 5, 7),
    ),
    _c(
        "indirect",
        "radiosity",
        "precomputed radiosity: none, at the vertices, in light maps",
        "choice",
        "settings",
        "radiosity",
        choices=INDIRECT_MODES,
    ),
    _c(
        "radiosity_patches",
        "patches",
        "radiosity patch count",
        "int",
        "settings",
        "radiosity",
        minimum=16,
        maximum=4096,
        step=16,
        log=True,
    ),
    _c(
        "rung",
        "reference",
        "Mitsuba: unshadowed direct light, direct light, global illumination",
        "choice",
        "reference",
        "reference",
        choices=RUNGS,
    ),
    _c(
        "spp",
        "spp",
        "Mitsuba samples per pixel when converged",
        "choice",
        "reference",
        "reference",
        choices=(64, 256, 1024, 4096, 16384),
    ),
    _c(
        "pass_spp",
        "spp per pass",
        "Mitsuba samples per pixel of one refinement pass",
        "choice",
        "reference",
        "reference",
        choices=(2, 4, 8, 16, 32, 64),
    ),
    _c(
        "seed",
        "seed",
        "the reference's seed (same seed, same pixels)",
        "int",
        "reference",
        "reference",
        minimum=0,
        maximum=4095,
        step=1,
    ),
    _c(
        "error_map",
        "error map",
        "per-pixel error: relMSE or CIEDE2000",
        "choice",
        "lab",
        "measures",
        choices=ERROR_MAPS,
    ),
)

_BY_NAME = {c.name: c for c in CONTROLS}


def control(name: str) -> Control:
    """The control called ``name``; :class:`LabInputError` listing the known ones otherwise."""
    try:
        return _BY_NAME[name]
    except (KeyError, TypeError):
        shown = repr(name)[:60]
        raise LabInputError(f"unknown control {shown} (known: {', '.join(_BY_NAME)})") from None


def _looks_like_path(text: str) -> bool:
    return any(mark in text for mark in ("/", "\\", "..", "\x00")) or text.startswith("~")


def check_value(name: str, value: Any, choices: tuple[Any, ...] | None = None) -> Any:
    """``value`` checked for the control ``name`` and returned in its Python type.

    choices: the allowed values of a scene-dependent choice ("scene", "material", "light"),
    given by the state. Raises :class:`LabInputError` (module docstring).
    """
    spec = control(name)
    if isinstance(value, str) and _looks_like_path(value):
        raise LabInputError(f"{name}: file paths are not accepted, got {value[:60]!r}")
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise LabInputError(f"{name}: expected true or false, got {value!r:.60}")
        return value
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise LabInputError(f"{name}: expected an integer, got {value!r:.60}")
        if not spec.minimum <= value <= spec.maximum:
            raise LabInputError(
                f"{name}: expected an integer in [{spec.minimum:g}, {spec.maximum:g}], got {value}"
            )
        return value
    if spec.kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise LabInputError(f"{name}: expected a finite number, got {value!r:.60}")
        if not spec.minimum <= value <= spec.maximum:
            raise LabInputError(
                f"{name}: expected a number in [{spec.minimum:g}, {spec.maximum:g}], got {value:g}"
            )
        return float(value)
    allowed = spec.choices if choices is None else choices
    # JSON has one number type: 4.0 for a choice of 4 is refused (a choice is sent as listed).
    if isinstance(value, bool) or not any(type(value) is type(c) and value == c for c in allowed):
        shown = ", ".join(str(c) for c in allowed)
        raise LabInputError(f"{name}: expected one of {shown}, got {value!r:.60}")
    return value
