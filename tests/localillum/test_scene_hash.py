"""The scene content hash (the reference cache key) changes when any scene table changes.

Issue 9, item 10: a mutant whose hash ignored the materials went unnoticed, because the cache-key
test varied only a light and the camera. Here every table and key family of the scene model is
varied, one at a time, through the public ``parse_scene``: each change is a different scene (a
different image or a different study), so it must give a different hash, and the same dictionary
must give the same hash.
"""

from __future__ import annotations

import copy
from typing import Any

import pytest

from localillum import parse_scene


def base_scene() -> dict[str, Any]:
    """A scene that uses every table: camera, materials, shapes, lights, depth cue, background,
    study (every value away from its default, so that a change is never a no-op)."""
    return {
        "name": "hash_probe",
        "background": [0.1, 0.2, 0.3],
        "camera": {
            "origin": [0.0, 0.0, 5.0],
            "target": [0.0, 0.0, 0.0],
            "up": [0.0, 1.0, 0.0],
            "fov": 40.0,
            "fov_axis": "x",
            "width": 32,
            "height": 24,
            "near": 0.1,
            "far": 100.0,
        },
        "materials": {
            "shiny": {
                "k_a": [0.1, 0.1, 0.1],
                "k_d": [0.5, 0.4, 0.3],
                "k_s": [0.2, 0.2, 0.2],
                "shininess": 20.0,
                "specular": "phong",
                "normalization": "classic",
                "two_sided": False,
            },
            "matte": {"k_d": 0.7},
        },
        "shapes": [
            {"type": "sphere", "material": "shiny", "center": [0.0, 0.0, 0.0], "radius": 1.0, "name": "ball"},
            {
                "type": "rectangle",
                "material": "matte",
                "transform": [{"scale": 3.0}, {"translate": [0.0, -1.0, 0.0]}],
            },
        ],
        "lights": [
            {"type": "point", "position": [2.0, 2.0, 3.0], "intensity": 5.0, "attenuation": [0.0, 0.0, 1.0]},
            {
                "type": "spot",
                "position": [0.0, 3.0, 0.0],
                "target": [0.0, 0.0, 0.0],
                "intensity": 2.0,
                "cutoff": 30.0,
                "exponent": 2.0,
            },
            {"type": "directional", "direction": [0.0, -1.0, 0.0], "intensity": 0.5},
            {"type": "ambient", "intensity": 0.05},
        ],
        "depth_cue": {"front": 1.0, "back": 10.0, "s_front": 1.0, "s_back": 0.2, "colour": [0.5, 0.5, 0.5]},
        "study": {
            "shading": "phong",
            "tessellation": 24,
            "normals": "analytic",
            "tessellation_levels": [4, 8, 16],
            "error_budget": 0.05,
            "scan_row": 3,
            "measures": ["refinement"],
        },
    }


# (path into the dictionary, new value): one entry per key family of every table.
CHANGES: list[tuple[tuple[Any, ...], Any]] = [
    (("background",), [0.1, 0.2, 0.4]),
    (("camera", "origin"), [0.0, 0.5, 5.0]),
    (("camera", "target"), [0.0, 0.1, 0.0]),
    (("camera", "up"), [0.1, 1.0, 0.0]),
    (("camera", "fov"), 41.0),
    (("camera", "fov_axis"), "y"),
    (("camera", "width"), 33),
    (("camera", "height"), 25),
    (("camera", "near"), 0.2),
    (("camera", "far"), 90.0),
    (("materials", "shiny", "k_a"), [0.1, 0.1, 0.2]),
    (("materials", "shiny", "k_d"), [0.5, 0.4, 0.31]),
    (("materials", "shiny", "k_s"), [0.2, 0.25, 0.2]),
    (("materials", "shiny", "shininess"), 21.0),
    (("materials", "shiny", "specular"), "blinn"),
    (("materials", "shiny", "normalization"), "physical"),
    (("materials", "shiny", "two_sided"), True),
    (("materials", "matte", "k_d"), 0.6),
    (("shapes", 0, "center"), [0.0, 0.1, 0.0]),
    (("shapes", 0, "radius"), 1.1),
    (("shapes", 0, "material"), "matte"),
    (("shapes", 1, "transform"), [{"scale": 3.0}, {"translate": [0.0, -1.1, 0.0]}]),
    (("shapes", 1, "flip_normals"), True),
    (("lights", 0, "position"), [2.0, 2.0, 3.5]),
    (("lights", 0, "intensity"), 5.5),
    (("lights", 0, "attenuation"), [0.0, 0.1, 1.0]),
    (("lights", 0, "clamp"), True),
    (("lights", 1, "cutoff"), 31.0),
    (("lights", 1, "exponent"), 3.0),
    (("lights", 1, "target"), [0.0, 0.0, 0.1]),
    (("lights", 2, "direction"), [0.0, -1.0, 0.1]),
    (("lights", 3, "intensity"), 0.06),
    (("depth_cue", "front"), 1.5),
    (("depth_cue", "back"), 11.0),
    (("depth_cue", "s_front"), 0.9),
    (("depth_cue", "s_back"), 0.3),
    (("depth_cue", "colour"), [0.5, 0.5, 0.6]),
    (("study", "shading"), "flat"),
    (("study", "tessellation"), 25),
    (("study", "normals"), "face"),
    (("study", "tessellation_levels"), [4, 8, 32]),
    (("study", "error_budget"), 0.06),
    (("study", "scan_row"), 4),
    (("study", "measures"), ["refinement", "highlight"]),
]

# Whole tables added or removed.
REMOVALS: list[tuple[Any, ...]] = [
    ("depth_cue",),
    ("study",),
    ("lights", 3),
    ("shapes", 1),
    ("materials", "matte"),
]


def _set(raw: dict, path: tuple[Any, ...], value: Any) -> None:
    target: Any = raw
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value


def _id(path: tuple[Any, ...]) -> str:
    return ".".join(str(p) for p in path)


def test_same_content_same_hash() -> None:
    assert parse_scene(base_scene()).content_hash() == parse_scene(base_scene()).content_hash()


@pytest.mark.parametrize(("path", "value"), CHANGES, ids=[_id(p) for p, _ in CHANGES])
def test_hash_changes_with_every_key(path: tuple[Any, ...], value: Any) -> None:
    raw = base_scene()
    _set(raw, path, value)
    assert parse_scene(raw).content_hash() != parse_scene(base_scene()).content_hash()


@pytest.mark.parametrize("path", REMOVALS, ids=[_id(p) for p in REMOVALS])
def test_hash_changes_when_a_table_is_removed(path: tuple[Any, ...]) -> None:
    raw = base_scene()
    target: Any = raw
    for key in path[:-1]:
        target = target[key]
    del target[path[-1]]
    if path == ("materials", "matte"):
        raw["shapes"][1]["material"] = "shiny"  # keep the scene valid
    changed = parse_scene(copy.deepcopy(raw)).content_hash()
    assert changed != parse_scene(base_scene()).content_hash()


def test_hash_does_not_depend_on_key_order() -> None:
    raw = base_scene()
    reordered = {key: raw[key] for key in reversed(list(raw))}
    reordered["camera"] = {key: raw["camera"][key] for key in reversed(list(raw["camera"]))}
    assert parse_scene(reordered).content_hash() == parse_scene(base_scene()).content_hash()
