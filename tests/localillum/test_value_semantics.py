"""Value semantics of the pipeline's array-holding dataclasses: ``==`` never raises, arrays are read-only.

Before: ``Image == Image``, ``Fragments == Fragments`` (and the others below) raised "the truth value
of an array is ambiguous", and writing into their arrays succeeded, so a "frozen" stage result could
be changed under a later stage.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from localillum.lightview import LightView
from localillum.radiosity.formfactors import HemicubeCells
from localillum.radiosity.patches import Patches
from localillum.radiosity.precompute import Baked
from localillum.radiosity.solver import Solution
from localillum.radiosity.storage import LightMaps, VertexRadiance
from localillum.rasterizer import EdgeSetup, Fragments, _Planes
from localillum.render import Image, render
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings
from localillum.shading import ShadingContext
from localillum.shadows import Shadowing, ShadowMap

CLASSES = [
    Image,
    ShadingContext,
    Fragments,
    EdgeSetup,
    _Planes,
    LightView,
    ShadowMap,
    Shadowing,
    HemicubeCells,
    Patches,
    Baked,
    Solution,
    VertexRadiance,
    LightMaps,
]

RAW = {
    "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40, "width": 12, "height": 10},
    "materials": {"white": {"k_d": 0.5, "k_s": 0.2, "shininess": 10}},
    "shapes": [{"type": "sphere", "material": "white"}],
    "lights": [{"type": "point", "position": [1, 1, 1], "intensity": 2.0}],
}


def _is_array(field: dataclasses.Field[Any]) -> bool:
    return "ndarray" in str(field.type) or "Array" in str(field.type)


def _instance(cls: type) -> Any:
    """An instance whose array fields are small fresh writable arrays; other fields get plain values."""
    values: dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        if not field.init:
            continue
        if _is_array(field):
            values[field.name] = np.arange(6, dtype=np.float64).reshape(2, 3)
        elif field.name == "projection":
            values[field.name] = "perspective"
        elif field.default is not dataclasses.MISSING or field.default_factory is not dataclasses.MISSING:
            continue
        else:
            values[field.name] = None
    return cls(**values)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_equality_does_not_raise_and_arrays_are_read_only(cls: type) -> None:
    a, b = _instance(cls), _instance(cls)
    assert a == a
    assert isinstance(a == b, bool)  # identity or a defined equality; never an ambiguous array
    arrays = [f.name for f in dataclasses.fields(cls) if _is_array(f)]
    assert arrays
    for name in arrays:
        with pytest.raises(ValueError, match="read-only"):
            getattr(a, name)[0, 0] = 5.0
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(a, name, np.zeros(3))


def test_images_are_equal_when_their_pixels_and_settings_are() -> None:
    scene = parse_scene(RAW)
    settings = RenderSettings(shading="phong")
    first, again = render(scene, settings), render(scene, settings)
    assert first == again  # bit-for-bit repeatable; timings do not count
    assert first != render(scene, RenderSettings(shading="gouraud"))
    changed = dataclasses.replace(first, radiance=first.radiance + np.float32(1e-3))
    assert changed != first
    with pytest.raises(ValueError, match="read-only"):
        first.radiance[0, 0, 0] = 1.0
    with pytest.raises(TypeError):
        hash(first)
