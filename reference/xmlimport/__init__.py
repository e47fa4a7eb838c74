"""Import of Mitsuba 3 XML scenes into the project's scene model (needs Mitsuba).

:func:`import_xml` reads the XML as text (``xmltree``: every element with its file and line,
every file it reads, reads outside the scene's folder refused unless ``allow_outside``, numbers
no scene can hold refused), checks where it will write (``writer.plan_outputs``), loads the XML
with Mitsuba's own loader (``loader``) and translates the loaded scene item by item (``sensor``,
``shapes``, ``materials``, ``emitters``), recording for each whether the local scene is an exact
counterpart, an approximation (how, and its measured size) or not represented. Every element of
the XML is accounted for (``inventory``). An item the local model cannot hold (an area emitter on
a sphere, a dielectric, a projector) would be dropped: a light or a visible shape dropped makes
the import fail naming them all, unless ``allow_drop`` (then each is recorded as dropped with its
measured effect). Each approximation and drop has a stand-in whose effect on the image is
measured by Mitsuba (``standins``). The TOML, its PLY mesh files and the import record are
written atomically beside each other (``writer``), never over a file the import did not write.

The record (``<stem>.import.json``) keeps the source XML, its parameters, every file read (with
its SHA-256), the mapping and the measured sizes, so the physical side can render the original
XML (``reference.xmlimport.original``) and the report can show what the import costs.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localillum.scene import Material, Scene
from reference.mapping import Mapping, MappingEntry, MappingRecorder
from reference.xmlimport.emitters import ambient_note, environment_table, light_entries
from reference.xmlimport.inventory import account_elements, scene_elements
from reference.xmlimport.loader import Unsupported, XMLImportError, class_name, load_xml
from reference.xmlimport.materials import material_entry
from reference.xmlimport.meshfiles import MeshBuffers
from reference.xmlimport.sensor import camera_table
from reference.xmlimport.shapes import area_light_entry, shape_entry
from reference.xmlimport.standins import StandIn, measure_standins
from reference.xmlimport.writer import plan_outputs, read_record, record_path, write_scene
from reference.xmlimport.xmltree import XMLDocument, read_xml

__all__ = [
    "IMPORT_VERSION",
    "ImportedScene",
    "XMLImportError",
    "file_digests",
    "import_xml",
    "read_record",
    "record_path",
]

#: Changes whenever the import (and so every imported scene) changes.
IMPORT_VERSION = "localillum-xmlimport-2"


@dataclass(frozen=True)
class ImportedScene:
    """An imported scene: the loaded ``scene``, the ``mapping`` of every item, the ``toml`` it was
    written to, the ``source`` XML, the film's reconstruction filter (``rfilter``), the measured
    sizes (item -> relMSE record), the ``files`` read and the ``standins`` that were measured
    (Mitsuba objects of this process: not stored)."""

    scene: Scene
    mapping: Mapping
    toml: Path
    source: Path
    rfilter: str
    measured: dict[str, dict[str, Any]]
    files: tuple[str, ...]
    standins: tuple[StandIn, ...] = ()


def _material_name(bsdf: Any, index: int) -> str:
    """The BSDF's XML id (shared BSDFs share a material), or one per shape for unnamed ones."""
    base = bsdf.id() or f"bsdf_shape{index}"
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in base)


def _bsdf_standin(entry: dict[str, Any], name: str) -> dict[str, Any]:
    """The Mitsuba BSDF the imported scene's reference renders for material ``entry``."""
    from reference.translate import _material_bsdf  # the translation's own dictionary

    material = Material(
        name,
        np.asarray(entry["k_a"], np.float64),
        np.asarray(entry["k_d"], np.float64),
        np.asarray(entry.get("k_s", [0.0, 0.0, 0.0]), np.float64),
        float(entry.get("shininess", 1.0)),
        str(entry.get("specular", "phong")),
        str(entry.get("normalization", "classic")),
        bool(entry.get("two_sided", False)),
    )
    return _material_bsdf(material, MappingRecorder())


def file_digests(document: XMLDocument) -> dict[str, str]:
    """Every file the scene reads -> SHA-256 of its bytes (what an import depends on)."""
    return {str(f.path): hashlib.sha256(f.path.read_bytes()).hexdigest() for f in document.files}


class _Import:
    """The state of one import while the items are translated."""

    def __init__(self, mi: Any, loaded: Any, document: XMLDocument, allow_drop: bool):
        self.mi, self.loaded, self.document, self.allow_drop = mi, loaded, document, allow_drop
        self.elements = scene_elements(document)
        self.record = MappingRecorder()
        self.standins: list[StandIn] = []
        self.drops: list[str] = []
        self.reasons: dict[str, None] = {}
        #: TOML key (``shapes[3]``, ``lights[0]``, ``materials.red``) -> the XML element behind it.
        self.where: dict[str, str] = {}

    @staticmethod
    def item(base: str, where: str) -> str:
        return f"{base} at {where}" if where else base

    def drop(self, item: str, where: str, why: Unsupported, kind: str, standin: StandIn | None) -> None:
        """Record a dropped item; a light or a visible shape is refused unless allow_drop."""
        note = f"dropped: {why}"
        if kind in ("light", "shape"):
            self.drops.append(f"{where or item}: {why.what}")
            self.reasons.setdefault(why.why, None)
            note += f" (the image loses this {kind}; imported with --allow-drop)"
        self.record.add(item, "not represented", note)
        if standin is not None:
            self.standins.append(standin)


def _environment(
    state: _Import, index: int, count: int, emitter: Any, item: str
) -> tuple[dict[str, Any] | None, str]:
    """The ``[environment]`` table of loaded envmap ``index`` of ``count`` non-area emitters (its
    items recorded, its ambient stand-in added), or (None, why not)."""
    element = state.elements.emitters[index] if len(state.elements.emitters) == count else None
    read = state.document.file_named_by(element) if element is not None else None
    table, mean, why = environment_table(
        state.mi, emitter, item, state.record, read.path if read is not None else None
    )
    if table is not None:
        ambient_item = f"{item}: the raster's ambient"
        state.record.add(ambient_item, "approximated", ambient_note(mean))
        constant = {"type": "constant", "radiance": {"type": "rgb", "value": [float(c) for c in mean]}}
        state.standins.append(StandIn(ambient_item, "emitter", index, constant, raster_only=True))
    return table, why


def _translate(
    state: _Import, folder: str
) -> tuple[
    dict[str, Any],
    list[dict[str, Any]],
    list[dict[str, Any]],
    dict[str, MeshBuffers],
    np.ndarray,
    dict[str, Any] | None,
]:
    mi, loaded = state.mi, state.loaded
    materials: dict[str, dict[str, Any]] = {}
    refused_materials: dict[str, Unsupported] = {}
    shapes: list[dict[str, Any]] = []
    lights: list[dict[str, Any]] = []
    meshes: dict[str, MeshBuffers] = {}
    count = len(loaded.shapes())
    users: dict[str, list[int]] = {}
    for index, shape in enumerate(loaded.shapes()):
        where = state.elements.shape(index, count)
        item = state.item(f"shapes[{index}] ({class_name(shape)} {shape.id()!r})", where)
        if class_name(shape.bsdf()) == "NullBSDF" and shape.emitter() is None:
            state.drop(
                item, where, Unsupported("a null BSDF: invisible, it reflects nothing"), "invisible", None
            )
            continue
        if shape.emitter() is not None:
            light_item = state.item(f"shapes[{index}].emitter (AreaLight on {class_name(shape)})", where)
            try:
                light, standin = area_light_entry(mi, shape, index, light_item, state.record)
                state.where[f"lights[{len(lights)}]"] = where or light_item
                lights.append(light)
                if standin is not None:
                    state.standins.append(standin)
                continue  # the local area light draws the emitting shape itself
            except Unsupported as why:
                state.drop(light_item, where, why, "light", StandIn(light_item, "area", index))
        bsdf = shape.bsdf()
        name = _material_name(bsdf, index)
        if name not in materials and name not in refused_materials:
            try:
                materials[name] = material_entry(mi, bsdf, name, state.record)
                state.where[f"materials.{name}"] = f"the BSDF {bsdf.id()!r} of {where or item}"
            except Unsupported as why:
                refused_materials[name] = why
        if name in refused_materials:
            state.drop(item, where, refused_materials[name], "shape", StandIn(item, "shape", index))
            continue
        try:
            entry, mesh, standin = shape_entry(
                mi, shape, index, name, f"{folder}/shape_{index:04d}.ply", item, state.record
            )
        except Unsupported as why:
            state.drop(item, where, why, "shape", StandIn(item, "shape", index))
            continue
        if mesh is not None:
            meshes[Path(entry["file"]).name] = mesh
        if standin is not None:
            state.standins.append(standin)
        users.setdefault(name, []).append(index)
        state.where[f"shapes[{len(shapes)}]"] = where or item
        shapes.append(entry)
    for name, indices in users.items():
        item = f"materials.{name}"
        if any(e.item == item and e.status == "approximated" for e in state.record.entries):
            replacement = _bsdf_standin(materials[name], name)
            state.standins.append(StandIn(item, "bsdf", replacement=replacement, shapes=tuple(indices)))
    background = np.zeros(3)
    environment = None
    others = [e for e in loaded.emitters() if class_name(e) != "AreaLight"]
    for index, emitter in enumerate(others):
        where = state.elements.emitter(index, len(others))
        item = state.item(f"emitters[{index}] ({class_name(emitter)})", where)
        why_not = ""
        if class_name(emitter) == "EnvironmentMapEmitter":
            if environment is None:
                table, why_not = _environment(state, index, len(others), emitter, item)
                if table is not None:
                    environment = table
                    state.where["environment"] = where or item
                    continue
            else:
                why_not = "the scene has one environment map, and another one came first"
        try:
            entries, seen = light_entries(mi, emitter, item, state.record, why_not)
        except Unsupported as why:
            state.drop(item, where, why, "light", StandIn(item, "emitter", index))
            continue
        for k in range(len(entries)):
            state.where[f"lights[{len(lights) + k}]"] = where or item
        lights.extend(entries)
        if seen is not None:
            background = background + seen
        if class_name(emitter) == "EnvironmentMapEmitter" and seen is not None:
            constant = {"type": "constant", "radiance": {"type": "rgb", "value": [float(c) for c in seen]}}
            state.standins.append(StandIn(item, "emitter", index, constant))
    if environment is not None and np.any(background > 0):
        state.record.add(
            "background",
            "approximated",
            f"the camera sees the environment map where it sees no surface; the rest of the XML's "
            f"background ({[float(c) for c in background]}, constant environments) is not drawn "
            "behind it (a visible environment map is the whole background of the local scene), "
            "though it still lights the scene as ambient light",
        )
        background = np.zeros(3)
    return materials, shapes, lights, meshes, background, environment


def import_xml(
    xml_path: str | Path,
    toml_path: str | Path,
    params: dict[str, Any] | None = None,
    variant: str | None = None,
    *,
    allow_drop: bool = False,
    allow_outside: bool = False,
    measure: bool = True,
) -> ImportedScene:
    """Import ``xml_path`` into ``toml_path`` (with its mesh folder and ``<stem>.import.json``).

    params: values for the XML's ``$name`` parameters (as ``mi.load_file`` takes them).
    allow_drop: import even when a light or a visible shape has no local counterpart (each is
    recorded as dropped, with its measured effect). allow_outside: let the scene read files
    outside its folder. measure: render the stand-ins to measure each approximation (module
    docstring); off only for tests of the translation itself. Raises :class:`XMLImportError`
    naming the file and element (or ``localillum.errors.OutputError`` for ``toml_path``);
    nothing is written then.
    """
    xml_path = Path(xml_path).absolute()
    source = str(xml_path)
    document = read_xml(xml_path, params, allow_outside=allow_outside)
    plan = plan_outputs(toml_path, [f.path for f in document.files])
    mi, loaded = load_xml(xml_path, params, variant)
    state = _Import(mi, loaded, document, allow_drop)
    camera, rfilter = camera_table(mi, loaded, source, state.record)
    if state.elements.sensors:
        state.where["camera"] = state.elements.where(state.elements.sensors[0])
    if not rfilter.startswith("BoxFilter"):
        state.standins.append(StandIn("film.rfilter", "filter"))
    materials, shapes, lights, meshes, background, environment = _translate(state, plan.meshes.name)
    if state.drops and not allow_drop:
        raise XMLImportError(
            source,
            f"{len(state.drops)} light(s) or visible shape(s)",
            "would be dropped (no local counterpart): "
            + "; ".join(state.drops)
            + "; "
            + "; ".join(r for r in state.reasons if r)
            + "; give --allow-drop to import without them (each recorded with its measured effect)",
        )
    rows = account_elements(state.elements, state.record, set(materials))
    measured = measure_standins(mi, loaded, state.standins) if measure else {}
    entries = tuple(
        MappingEntry(
            e.item, e.status, f"{e.note}; {measured[e.item].text()}" if e.item in measured else e.note
        )
        for e in state.record.entries
    )
    mapping = Mapping(entries)
    table = {
        "name": xml_path.stem,
        "description": f"Imported from {xml_path} by localillum import ({IMPORT_VERSION}); film filter {rfilter}.",
        "background": [float(c) for c in background],
        "camera": camera,
        "materials": materials,
        "shapes": shapes,
        "lights": lights,
        **({"environment": environment} if environment is not None else {}),
    }
    digests = file_digests(document)
    sidecar = {
        "version": IMPORT_VERSION,
        "source": source,
        "params": {str(k): v for k, v in (params or {}).items()},
        "options": {"allow_drop": allow_drop, "allow_outside": allow_outside},
        "rfilter": rfilter,
        "files": [[str(f.path), f.role, f.element, digests[str(f.path)]] for f in document.files],
        "elements": rows,
        "measured": {item: m.to_json() for item, m in measured.items()},
        "mapping": mapping.to_json(),
    }
    header = (
        f"Imported from {xml_path} ({IMPORT_VERSION}).\nFiles read: "
        + ", ".join(str(f.path) for f in document.files)
        + "\nMapping (item: status: note):\n"
        + "\n".join(entry.line() for entry in mapping.entries)
    )
    where = state.where

    def element_of(key: str) -> str:
        head = key.split(".")[0]
        return f"{where.get(head, head)} (TOML key {key})"

    scene = write_scene(plan, table, meshes, sidecar, header, source, element_of)
    return ImportedScene(
        scene,
        mapping,
        plan.toml,
        xml_path,
        rfilter,
        {item: m.to_json() for item, m in measured.items()},
        tuple(dict.fromkeys(str(f.path) for f in document.files)),
        tuple(state.standins),
    )
