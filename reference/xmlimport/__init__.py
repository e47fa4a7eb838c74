"""Import of Mitsuba 3 XML scenes into the project's scene model (needs Mitsuba).

:func:`import_xml` loads the XML with Mitsuba's own loader (``reference.xmlimport.loader``),
translates the loaded scene item by item (``sensor``, ``shapes``, ``materials``, ``emitters``),
recording for each whether the local scene is an exact counterpart, an approximation (how, and
the measured size) or not represented (dropped), and writes the TOML with its PLY mesh files and
the import record beside it (``writer``: atomic, nothing half-written on error).

The record (``<stem>.import.json``) keeps the source XML path and parameters, so the physical
side can render the original XML (``reference.xmlimport.original``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localillum.scene import Scene
from reference.mapping import Mapping, MappingRecorder
from reference.xmlimport.emitters import light_entries
from reference.xmlimport.loader import XMLImportError, class_name, load_xml
from reference.xmlimport.materials import material_entry
from reference.xmlimport.meshfiles import MeshBuffers
from reference.xmlimport.sensor import camera_table
from reference.xmlimport.shapes import area_light_entry, shape_entry
from reference.xmlimport.writer import mesh_folder, read_record, record_path, write_scene

__all__ = ["IMPORT_VERSION", "ImportedScene", "XMLImportError", "import_xml", "read_record", "record_path"]

#: Changes whenever the import (and so every imported scene) changes.
IMPORT_VERSION = "localillum-xmlimport-1"


@dataclass(frozen=True)
class ImportedScene:
    """An imported scene: the loaded ``scene``, the ``mapping`` of every item, the ``toml`` it was
    written to, the ``source`` XML and the film's reconstruction filter (``rfilter``)."""

    scene: Scene
    mapping: Mapping
    toml: Path
    source: Path
    rfilter: str


def _material_name(bsdf: Any, index: int) -> str:
    """The BSDF's XML id (shared BSDFs share a material), or one per shape for unnamed ones."""
    base = bsdf.id() or f"bsdf_shape{index}"
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in base)


def import_xml(
    xml_path: str | Path,
    toml_path: str | Path,
    params: dict[str, Any] | None = None,
    variant: str | None = None,
) -> ImportedScene:
    """Import ``xml_path`` into ``toml_path`` (and ``<stem>_meshes/``, ``<stem>.import.json``).

    params: values for the XML's ``$name`` parameters (as ``mi.load_file`` takes them). Raises
    :class:`XMLImportError` naming the file and element; nothing is written then.
    """
    xml_path = Path(xml_path).resolve()
    toml_path = Path(toml_path).resolve()
    source = str(xml_path)
    mi, loaded = load_xml(xml_path, params, variant)
    record = MappingRecorder()
    camera, rfilter = camera_table(mi, loaded, source, record)
    materials: dict[str, dict[str, Any]] = {}
    shapes: list[dict[str, Any]] = []
    lights: list[dict[str, Any]] = []
    meshes: dict[str, MeshBuffers] = {}
    folder = mesh_folder(toml_path).name
    for index, shape in enumerate(loaded.shapes()):
        element = f"<shape> #{index} ({class_name(shape)} {shape.id()!r})"
        if shape.emitter() is not None:
            light = area_light_entry(mi, shape, index, record)
            if light is not None:
                lights.append(light)
                continue  # the local area light draws the emitting shape itself
        bsdf = shape.bsdf()
        name = _material_name(bsdf, index)
        if name not in materials:
            materials[name] = material_entry(mi, bsdf, name, source, element, record)
        entry, mesh = shape_entry(mi, shape, index, name, f"{folder}/shape_{index:04d}.ply", source, record)
        if mesh is not None:
            meshes[entry["file"]] = mesh
        shapes.append(entry)
    background = np.zeros(3)
    for index, emitter in enumerate(loaded.emitters()):
        if class_name(emitter) == "AreaLight":
            continue  # handled with its shape
        entries, seen = light_entries(mi, emitter, index, source, record)
        lights.extend(entries)
        if seen is not None:
            background = background + seen
    table = {
        "name": xml_path.stem,
        "description": f"Imported from {xml_path} by localillum import "
        f"({IMPORT_VERSION}); film filter {rfilter}.",
        "background": [float(c) for c in background],
        "camera": camera,
        "materials": materials,
        "shapes": shapes,
        "lights": lights,
    }
    mapping = record.mapping()
    sidecar = {
        "version": IMPORT_VERSION,
        "source": source,
        "params": dict(params or {}),
        "rfilter": rfilter,
        "mapping": mapping.to_json(),
    }
    header = f"Imported from {xml_path} ({IMPORT_VERSION}).\nMapping (item: status: note):\n" + "\n".join(
        entry.line() for entry in mapping.entries
    )
    scene = write_scene(toml_path, table, meshes, sidecar, header)
    return ImportedScene(scene, mapping, toml_path, xml_path, rfilter)
