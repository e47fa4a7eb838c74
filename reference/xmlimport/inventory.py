"""Every element of an imported XML accounted for: translated (the mapping item that holds it),
resolved (structure: ``<include>``, ``<default>``, ``<path>``) or listed as not represented with
its effect (the XML's integrator, a second sensor, the sampler, an unused BSDF, a medium, ...).

Mitsuba's loaded scene lists shapes and (non-area) emitters in document order, includes
expanded (checked on Mitsuba 3.9.1 with the documentation scenes), so the n-th ``<shape>`` child
of the scene is ``scene.shapes()[n]`` and the n-th ``<emitter>`` child the n-th emitter that is
not an area emitter; :func:`scene_elements` pairs them, or says it cannot (counts differ).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from reference.mapping import MappingRecorder
from reference.xmlimport.xmltree import XMLDocument, XMLElement

__all__ = ["SceneElements", "account_elements", "scene_elements"]

#: Plugins whose elements are property-like structure, not scene content.
_STRUCTURE = {
    "include": "included: its elements are accounted for where they stand",
    "default": "parameter default",
    "path": "search folder for the files the scene reads",
}


@dataclass(frozen=True)
class SceneElements:
    """The scene's top-level elements by kind, in document order (includes expanded)."""

    document: XMLDocument
    shapes: tuple[XMLElement, ...]
    emitters: tuple[XMLElement, ...]
    sensors: tuple[XMLElement, ...]

    def where(self, element: XMLElement | None) -> str:
        return "" if element is None else element.where(self.document.path)

    def shape(self, index: int, count: int) -> str:
        """Where shape ``index`` of ``count`` loaded shapes is written ("" when unknown)."""
        return self.where(self.shapes[index]) if len(self.shapes) == count else ""

    def emitter(self, index: int, count: int) -> str:
        return self.where(self.emitters[index]) if len(self.emitters) == count else ""


def scene_elements(document: XMLDocument) -> SceneElements:
    children = document.root.children
    return SceneElements(
        document,
        tuple(c for c in children if c.tag == "shape"),
        tuple(c for c in children if c.tag == "emitter"),
        tuple(c for c in children if c.tag == "sensor"),
    )


def _properties(element: XMLElement) -> str:
    items = [
        f"{c.attrs.get('name')}={c.attrs.get('value', '')}"
        for c in element.children
        if "name" in c.attrs and "value" in c.attrs
    ]
    return ", ".join(items) if items else "no parameters"


def _references(document: XMLDocument) -> set[str]:
    """Ids referenced anywhere (``<ref id=...>``)."""
    return {e.attrs["id"] for e in document.root.walk() if e.tag == "ref" and "id" in e.attrs}


def _sensor_children(
    element: XMLElement, root: Path, record: MappingRecorder, first: bool
) -> list[list[str]]:
    rows = []
    for child in element.children:
        if child.tag == "sampler" and first:
            count = child.property("sample_count")
            spp = count.attrs.get("value") if count is not None else "default"
            record.add(
                f"sampler at {child.where(root)}",
                "not represented",
                f"{child.attrs.get('type', '?')} sampler, sample_count {spp}: the references choose "
                "their own samples per pixel and seeds (noise level only; the expected image is the same)",
            )
            rows.append([child.where(root), "not represented", "sampler (noise only)"])
        elif child.tag == "film" and first:
            others = [
                f"{c.attrs.get('name')}={c.attrs.get('value')}"
                for c in child.children
                if c.attrs.get("name") not in ("width", "height") and "value" in c.attrs
            ]
            if others:
                record.add(
                    f"film settings at {child.where(root)}",
                    "not represented",
                    f"{', '.join(others)}: output format of the film (channels, precision); no effect "
                    "on the radiance compared",
                )
            rows.append([child.where(root), "exact", "camera (size) and film.rfilter"])
    return rows


def account_elements(
    elements: SceneElements, record: MappingRecorder, materials: set[str]
) -> list[list[str]]:
    """Rows ``[where, status, what]`` for every top-level element (and a sensor's film and
    sampler); adds a mapping entry for each one no other item holds. ``materials``: the BSDF ids
    the imported materials were made from."""
    document = elements.document
    root = document.path
    referenced = _references(document)
    rows: list[list[str]] = []
    for element in document.root.children:
        where = element.where(root)
        tag = element.tag
        if tag in _STRUCTURE:
            value = element.attrs.get("filename") or element.attrs.get("value", "")
            name = element.attrs.get("name")
            text = f"{_STRUCTURE[tag]}: {name + ' = ' if name else ''}{value}"
            if tag == "default":
                used = document.params.get(name or "", value)
                text += "" if used == value else f" (given: {used})"
            rows.append([where, "exact", text])
        elif tag == "shape":
            rows.append([where, "exact", "a shape: see its shapes[] / lights entry"])
        elif tag == "emitter":
            rows.append([where, "exact", "an emitter: see its emitters[] entry"])
        elif tag == "sensor":
            first = element is elements.sensors[0]
            if first:
                rows.append([where, "exact", "the camera"])
            else:
                record.add(
                    f"sensor at {where}",
                    "not represented",
                    "a second sensor: the local scene has one camera (the first sensor's); this view "
                    "is not imported (no effect on the imported view)",
                )
                rows.append([where, "not represented", "a second sensor"])
            rows += _sensor_children(element, root, record, first)
        elif tag == "integrator":
            record.add(
                f"integrator at {where}",
                "not represented",
                f"the XML's own integrator ({element.attrs.get('type', '?')}, {_properties(element)}) "
                "is not used: the rasterizer has none, and the references render the report's rungs "
                "(unshadowed, direct = path max_depth 2, gi = path max_depth -1); the XML's own image "
                f"is its {element.attrs.get('type', '?')!r} integrator's",
            )
            rows.append([where, "not represented", "integrator"])
        elif tag in ("bsdf", "texture"):
            ident = element.attrs.get("id", "")
            if ident in materials or ident in referenced:
                rows.append([where, "exact", f"{tag} {ident!r}: part of the materials that use it"])
            else:
                record.add(
                    f"{tag} at {where}",
                    "not represented",
                    f"defined but used by no shape (id {ident!r}): no effect",
                )
                rows.append([where, "not represented", f"unused {tag}"])
        else:
            record.add(
                f"{tag} at {where}",
                "not represented",
                f"<{tag}> ({element.attrs.get('type', '')}) has no local counterpart and is not imported"
                + (
                    ": participating media change the image wherever light crosses them"
                    if tag in ("medium", "phase", "volume")
                    else ""
                ),
            )
            rows.append([where, "not represented", f"<{tag}>"])
    return rows
