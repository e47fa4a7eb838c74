"""Loading a Mitsuba 3 XML scene with Mitsuba's own loader, and reading what it exposes.

``mi.load_file(path, optimize=False)`` resolves includes, ``<default>``/``$param``, ``<path>``,
references, transforms and serialized/OBJ/PLY meshes exactly as Mitsuba renders them;
``optimize=False`` keeps Mitsuba from merging the meshes that share a BSDF, so shapes stay one per
``<shape>`` element. Every failure becomes an :class:`XMLImportError` naming the file and the
element (Mitsuba's message names the line and the plugin).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from localillum.scene import SceneError
from reference.variant import import_mitsuba

__all__ = ["Unsupported", "XMLImportError", "class_name", "load_xml", "matrix_of", "param", "vector_of"]


class XMLImportError(SceneError):
    """An XML scene cannot be imported: ``source`` (the file), ``element`` and what is wrong.

    A :class:`~localillum.scene.SceneError` (its ``key`` is the element), so every caller that
    reports bad scene files reports bad XML scenes the same way."""

    def __init__(self, source: str, element: str, message: str):
        self.element = element
        super().__init__(source, element, message)


class Unsupported(Exception):
    """An item (emitter, BSDF, shape) the local model has no counterpart for: the import drops
    it (``allow_drop``, recorded with its measured effect) or refuses, naming the element.
    ``what``: the item in a few words; ``why``: the reason (said once when several are refused)."""

    def __init__(self, what: str, why: str = ""):
        self.what, self.why = what, why
        super().__init__(f"{what}: {why}" if why else what)


def load_xml(path: str | Path, params: dict[str, Any] | None = None, variant: str | None = None) -> Any:
    """``(mi, scene)``: the loaded ``mi.Scene`` of ``path`` (``params`` fill ``$name``)."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise XMLImportError(source, "<file>", "XML scene file not found")
    mi = import_mitsuba(variant)
    try:
        scene = mi.load_file(str(path.resolve()), optimize=False, **(params or {}))
    except (RuntimeError, ValueError) as error:  # Mitsuba's, with the line and plugin named
        message = re.sub(r"^\[[\w.]+:\d+\]\s*", "", " ".join(str(error).split()))
        raise XMLImportError(source, _element_of(message), f"Mitsuba cannot load it: {message}") from None
    return mi, scene


def _element_of(message: str) -> str:
    """The place Mitsuba's message points to (``line 12, col 5``; the tag where it names one), or
    ``<scene>``."""
    place = re.search(r"line (\d+), col (\d+)", message)
    tag = re.search(r"(\w+) plugin of type \"(\w+)\"", message)
    where = f"line {place.group(1)}, col {place.group(2)}" if place else "<scene>"
    return f'{where} <{tag.group(1)} type="{tag.group(2)}">' if tag else where


def class_name(obj: Any) -> str:
    """The C++ class of a Mitsuba object (``Sphere``, ``SmoothDiffuse``, ``SpotLight``, ...)."""
    return str(obj).split("[", 1)[0].strip()


def matrix_of(transform: Any) -> np.ndarray:
    """(4, 4) float64 matrix of a Mitsuba ``Transform4f``."""
    array = np.array(transform.matrix, dtype=np.float64)
    return array.reshape(4, 4) if array.size == 16 else array[..., 0].reshape(4, 4)


def vector_of(value: Any, size: int = 3) -> np.ndarray:
    """(size,) float64 of a Mitsuba colour/float parameter; a single value is broadcast."""
    array = np.array(value, dtype=np.float64).reshape(-1)
    if array.size == 1:
        return np.full(size, float(array[0]))
    if array.size != size:
        raise ValueError(f"expected {size} values, got {array.size}")
    return array


def param(mi: Any, obj: Any, key: str) -> Any:
    """``mi.traverse(obj)[key]`` or None where the object has no such parameter."""
    params = mi.traverse(obj)
    return params.get(key)  # SceneParameters is a collections.abc.Mapping
