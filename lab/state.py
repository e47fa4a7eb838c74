"""What one client of the lab is looking at: :class:`LabState`, and how a change applies to it.

A state is the scene's name, its image size, the material and light the sliders edit, the raster
settings, the edits made to materials and lights, and the reference's options. The scene that
both sides render is the built-in (or command-line) scene with those edits, written back through
the scene format (``comparison.study.variants.scene_variant``), so that an edited scene is
validated exactly as a file would be and its ``content_hash`` is what both caches key on.

:func:`apply_changes` validates a whole message before anything of it is kept: a state is
replaced, never half changed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from comparison.study.variants import resized_scene, scene_variant
from localillum import scenes as builtin_scenes
from localillum.scene import Scene
from localillum.scenefile import load_scene
from localillum.settings import RenderSettings
from reference.translate import translation_settings

from .controls import CONTROLS, LabInputError, check_value, control

__all__ = [
    "DEFAULT_REFERENCE",
    "DEFAULT_SETTINGS",
    "LabState",
    "SceneLibrary",
    "apply_changes",
    "control_values",
    "initial_state",
    "lab_scene",
    "reference_identity",
    "render_settings",
]

#: The raster settings a fresh state starts from (the lecture's local model at interactive cost).
DEFAULT_SETTINGS: Mapping[str, Any] = MappingProxyType(
    {
        "shading": "gouraud",
        "tessellation": 16,
        "normals": "analytic",
        "interpolation": "perspective",
        "local_viewer": True,
        "samples_per_pixel": 1,
        "shadows": "none",
        "shadow_map_resolution": 512,
        "shadow_pcf": 3,
        "indirect": "none",
        "radiosity_patches": 256,
    }
)
#: The reference options of a fresh state.
DEFAULT_REFERENCE: Mapping[str, Any] = MappingProxyType({"rung": "gi", "spp": 4096, "pass_spp": 4, "seed": 0})
#: Most batches one reference may have (``reference.render.SEED_STRIDE``).
MAX_PASSES = 1024

_MATERIAL_KEYS = ("k_a", "k_d", "k_s", "n", "specular")
_LIGHT_KEYS = tuple(c.name for c in CONTROLS if c.target == "light")


class SceneLibrary:
    """The scenes a lab offers, by name: the built-ins and any files given on the command line
    (loaded once, validated at start; a file's scene is offered under its ``name``)."""

    def __init__(self, files: list[Path] | tuple[Path, ...] = (), *, builtins: bool = True) -> None:
        self._scenes: dict[str, Scene] = {}
        #: names of the scenes given as files, in order
        self.added: list[str] = []
        if builtins:
            for name in builtin_scenes.names():
                self._scenes[name] = load_scene(builtin_scenes.path(name))
        for path in files:
            scene = load_scene(Path(path))
            self._scenes[scene.name] = scene
            self.added.append(scene.name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._scenes)

    def scene(self, name: str) -> Scene:
        return self._scenes[name]


@dataclass(frozen=True)
class LabState:
    """One client's view. settings: RenderSettings fields; materials: material name -> edited
    control values; lights: light index -> edited control values; reference: rung, spp, pass_spp,
    seed. Every mapping is read-only; a change makes a new state (:func:`apply_changes`)."""

    scene: str
    size: int = 256
    material: str = ""
    light: int = 0
    settings: Mapping[str, Any] = field(default_factory=lambda: DEFAULT_SETTINGS)
    materials: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    lights: Mapping[int, Mapping[str, Any]] = field(default_factory=dict)
    reference: Mapping[str, Any] = field(default_factory=lambda: DEFAULT_REFERENCE)
    error_map: str = "relmse"

    def edits_key(self) -> tuple:
        """A hashable record of what shapes the scene (name, size, edits)."""
        return (
            self.scene,
            self.size,
            tuple(sorted((m, tuple(sorted(v.items()))) for m, v in self.materials.items())),
            tuple(sorted((i, tuple(sorted(v.items()))) for i, v in self.lights.items())),
        )


def _first_glossy(scene: Scene) -> str:
    for shape in scene.shapes:
        if np.any(scene.materials[shape.material].k_s > 0):
            return shape.material
    return next(iter(scene.materials))


def _first_light(scene: Scene) -> int:
    for index, light in enumerate(scene.lights):
        if light.kind != "ambient":
            return index
    return 0


def initial_state(library: SceneLibrary, name: str, size: int = 256) -> LabState:
    """A fresh state of scene ``name``: the first glossy material and the first non-ambient light
    selected, :data:`DEFAULT_SETTINGS` and :data:`DEFAULT_REFERENCE`."""
    if name not in library.names:
        raise LabInputError(f"scene: expected one of {', '.join(library.names)}, got {name!r:.60}")
    scene = library.scene(name)
    return LabState(scene=name, size=size, material=_first_glossy(scene), light=_first_light(scene))


def light_choices(scene: Scene) -> tuple[int, ...]:
    return tuple(range(len(scene.lights)))


def _scale_to(vector: list[float], value: float) -> list[float]:
    """``vector`` scaled so that its largest channel is ``value`` (grey where it is all zero)."""
    top = max(vector)
    return [value] * 3 if top <= 0 else [v * value / top for v in vector]


def _edit_material(table: dict, edits: Mapping[str, Any]) -> None:
    for key in ("k_a", "k_d", "k_s"):
        if key in edits:
            current = table[key] if isinstance(table[key], list) else [float(table[key])] * 3
            table[key] = _scale_to([float(v) for v in current], edits[key])
    if "n" in edits:
        table["shininess"] = edits["n"]
    if "specular" in edits:
        table["specular"] = edits["specular"]


def _edit_position(entry: dict, edits: Mapping[str, Any]) -> None:
    if "position" in entry:
        entry["position"] = [
            float(edits.get(f"position_{axis}", value))
            for axis, value in zip("xyz", entry["position"], strict=True)
        ]


def _edit_light(entry: dict, edits: Mapping[str, Any], scene: Scene) -> None:
    kind = entry["type"]
    if kind in ("ambient", "area"):
        if "intensity" in edits:
            key = "radiance" if kind == "area" else "intensity"
            entry[key] = _scale_to([float(v) for v in entry[key]], edits["intensity"])
        return
    target = np.asarray(scene.camera.target, dtype=np.float64)
    distance = float(np.linalg.norm(scene.camera.origin - scene.camera.target)) or 1.0
    _edit_position(entry, edits)  # before a change of kind, which aims from the edited position
    new_kind = edits.get("light_kind", kind)
    if new_kind != kind:
        if "position" in entry and new_kind == "directional":
            axis = target - np.asarray(entry["position"], dtype=np.float64)
            entry["direction"] = [float(v) for v in axis / (np.linalg.norm(axis) or 1.0)]
        if "position" not in entry:
            origin = target - np.asarray(entry["direction"], dtype=np.float64) * distance
            entry["position"] = [float(v) for v in origin]
        if new_kind == "spot" and "direction" not in entry:
            axis = target - np.asarray(entry["position"], dtype=np.float64)
            entry["direction"] = [float(v) for v in axis / (np.linalg.norm(axis) or 1.0)]
        for key in ("position", "clamp", "attenuation", "attenuation_power"):
            if new_kind == "directional":
                entry.pop(key, None)
        if new_kind != "spot":
            for key in ("cutoff", "falloff", "beam_width", "exponent"):
                entry.pop(key, None)
        if new_kind == "point":
            entry.pop("direction", None)
        entry["type"] = kind = new_kind
    if "intensity" in edits:
        entry["intensity"] = _scale_to([float(v) for v in entry["intensity"]], edits["intensity"])
    if kind in ("point", "spot"):
        _edit_position(entry, edits)
        law = edits.get("attenuation")
        if law is not None or any(c in edits for c in ("c1", "c2", "c3")):
            current = entry.pop("attenuation_power", None)
            base = [0.0, 0.0, 1.0] if current is not None else list(entry.get("attenuation", [0, 0, 1]))
            coefficients = [float(edits.get(c, base[i])) for i, c in enumerate(("c1", "c2", "c3"))]
            law = law or ("clamped" if entry.get("clamp") else "polynomial")
            entry["attenuation"] = [0.0, 0.0, 1.0] if law == "physical" else coefficients
            entry["clamp"] = law == "clamped"
    if kind in ("directional", "spot"):
        direction: list[float] = [float(v) for v in entry["direction"]]
        for i, letter in enumerate("xyz"):
            if f"direction_{letter}" in edits:
                direction[i] = edits[f"direction_{letter}"]
        if math.hypot(*direction) < 1e-6:
            raise LabInputError("direction: expected a non-zero vector, got (0, 0, 0)")
        entry["direction"] = direction
    if kind == "spot":
        if "spot_exponent" in edits:
            entry["falloff"] = "warn"
            entry["exponent"] = edits["spot_exponent"]
        if "spot_cutoff" in edits:
            old = float(entry.get("cutoff", 20.0))
            ratio = float(entry.get("beam_width", 0.75 * old)) / old
            entry["cutoff"] = edits["spot_cutoff"]
            entry["beam_width"] = ratio * edits["spot_cutoff"]


def lab_scene(library: SceneLibrary, state: LabState) -> Scene:
    """The scene both sides render: the state's scene at its size with its edits (validated as a
    scene file; a refused edit raises ``localillum.scene.SceneError`` naming the key)."""
    base = resized_scene(library.scene(state.scene), state.size)
    if not state.materials and not state.lights:
        return base

    def edit(table: dict) -> None:
        for name, edits in state.materials.items():
            _edit_material(table["materials"][name], edits)
        for index, edits in state.lights.items():
            _edit_light(table["lights"][index], edits, base)

    return scene_variant(base, "lab", edit)


def render_settings(state: LabState) -> RenderSettings:
    """The raster's RenderSettings of the state (``aovs`` off: the lab shows radiance only)."""
    return RenderSettings(aovs=False, **dict(state.settings))


def reference_identity(scene: Scene, state: LabState) -> tuple:
    """What the Mitsuba render depends on, except its length: the scene's content, the rung, the
    seed, the samples per pass and the translation settings (``reference.cache.reference_key``
    without spp and batches). Equal identities share one progressive render."""
    settings = render_settings(state)
    ref = state.reference
    return (
        scene.content_hash(),
        ref["rung"],
        ref["seed"],
        ref["pass_spp"],
        tuple(sorted(translation_settings(scene, settings).items())),
    )


def _attenuation_law(light: Any) -> str:
    if light.clamp:
        return "clamped"
    return "physical" if tuple(light.attenuation) == (0.0, 0.0, 1.0) else "polynomial"


def control_values(scene: Scene, state: LabState) -> dict[str, Any]:
    """The current value of every control (what the page's sliders show), read from the edited
    scene itself where the control edits the scene."""
    values: dict[str, Any] = {
        "scene": state.scene,
        "size": state.size,
        "material": state.material,
        "light": state.light,
        "error_map": state.error_map,
        **dict(state.settings),
        **dict(state.reference),
    }
    material = scene.materials[state.material]
    values.update(
        k_a=float(np.max(material.k_a)),
        k_d=float(np.max(material.k_d)),
        k_s=float(np.max(material.k_s)),
        n=float(material.shininess),
        specular=material.specular,
    )
    if scene.lights:
        light = scene.lights[state.light]
        values["light_kind"] = light.kind
        values["intensity"] = float(np.max(light.intensity))
        if light.position is not None:
            values.update({f"position_{a}": float(v) for a, v in zip("xyz", light.position, strict=True)})
        if light.direction is not None:
            values.update({f"direction_{a}": float(v) for a, v in zip("xyz", light.direction, strict=True)})
        if light.kind in ("point", "spot"):
            values["attenuation"] = state.lights.get(state.light, {}).get("attenuation") or _attenuation_law(
                light
            )
            values.update({c: float(v) for c, v in zip(("c1", "c2", "c3"), light.attenuation, strict=True)})
        if light.kind == "spot":
            values.update(spot_exponent=float(light.exponent), spot_cutoff=float(light.cutoff))
    return values


def applicable(scene: Scene, state: LabState) -> list[str]:
    """Names of the controls that act on the state's scene, material and light (the page disables
    the others)."""
    names = [c.name for c in CONTROLS if c.target not in ("light",)]
    if scene.lights:
        kind = scene.lights[state.light].kind
        names.append("intensity")
        if kind in ("directional", "point", "spot"):
            names.append("light_kind")
        if kind in ("point", "spot"):
            names += [f"position_{a}" for a in "xyz"] + ["attenuation", "c1", "c2", "c3"]
        if kind in ("directional", "spot"):
            names += [f"direction_{a}" for a in "xyz"]
        if kind == "spot":
            names += ["spot_exponent", "spot_cutoff"]
    return names


def apply_changes(library: SceneLibrary, state: LabState, changes: Any) -> LabState:
    """The state after ``changes`` (control name -> value, as a browser sends them), all validated
    first; raises :class:`~lab.controls.LabInputError` (or ``SceneError`` for an edit the scene
    format refuses) and then nothing is applied."""
    if not isinstance(changes, Mapping) or not changes:
        raise LabInputError(f"values: expected an object of control name -> value, got {changes!r:.60}")
    if len(changes) > len(CONTROLS):
        raise LabInputError(f"values: at most {len(CONTROLS)} controls per message, got {len(changes)}")
    for name in changes:
        control(name)  # unknown names first, before any value is looked at
    new = state
    if "scene" in changes:
        new = initial_state(library, check_value("scene", changes["scene"], library.names), state.size)
    if "size" in changes:
        new = replace(new, size=check_value("size", changes["size"]))
    base = library.scene(new.scene)
    if "material" in changes:
        new = replace(new, material=check_value("material", changes["material"], tuple(base.materials)))
    if "light" in changes:
        new = replace(new, light=check_value("light", changes["light"], light_choices(base)))
    settings, reference = dict(new.settings), dict(new.reference)
    materials = {k: dict(v) for k, v in new.materials.items()}
    lights = {k: dict(v) for k, v in new.lights.items()}
    for name, value in changes.items():
        spec = control(name)
        if spec.target == "lab" and name == "error_map":
            new = replace(new, error_map=check_value(name, value))
        elif spec.target == "settings":
            settings[name] = check_value(name, value)
        elif spec.target == "reference":
            reference[name] = check_value(name, value)
        elif spec.target == "material":
            materials.setdefault(new.material, {})[name] = check_value(name, value)
        elif spec.target == "light":
            if not base.lights:
                raise LabInputError(f"{name}: the scene {new.scene!r} has no light")
            kind = base.lights[new.light].kind
            if kind in ("ambient", "area") and name != "intensity":
                raise LabInputError(f"{name}: light {new.light} is an {kind} light; only intensity applies")
            lights.setdefault(new.light, {})[name] = check_value(name, value)
    passes = reference["spp"] // reference["pass_spp"]
    if not 2 <= passes <= MAX_PASSES:
        raise LabInputError(
            f"pass_spp: spp / pass_spp must give 2..{MAX_PASSES} passes, got {reference['spp']} / "
            f"{reference['pass_spp']}"
        )
    new = replace(
        new,
        settings=MappingProxyType(settings),
        reference=MappingProxyType(reference),
        materials=MappingProxyType({k: MappingProxyType(v) for k, v in materials.items()}),
        lights=MappingProxyType({k: MappingProxyType(v) for k, v in lights.items()}),
    )
    try:
        render_settings(new)
    except ValueError as error:
        raise LabInputError(str(error)) from None
    lab_scene(library, new)  # the scene format's own checks (SceneError names the key)
    return new
