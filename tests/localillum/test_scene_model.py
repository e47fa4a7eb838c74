"""Value semantics of the scene model: equality, read-only arrays, a content hash over every table."""

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from localillum.database import build_world
from localillum.hashing import stable_hash
from localillum.render import render
from localillum.scenefile import load_scene, parse_scene, scene_table
from localillum.settings import RenderSettings

ROOT = Path(__file__).resolve().parents[2]

RAW = {
    "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40, "width": 8, "height": 8},
    "materials": {"white": {"k_d": 0.5, "k_s": 0.2, "shininess": 10}},
    "shapes": [{"type": "sphere", "material": "white"}],
    "lights": [
        {"type": "point", "position": [1, 1, 1], "intensity": 2.0},
        {"type": "ambient", "intensity": 0.1},
    ],
    "depth_cue": {"front": 1.0, "back": 10.0},
    "background": 0.0,
    "study": {"tessellation": 16},
}


def _raw(**changes):
    raw = {
        key: (dict(value) if isinstance(value, dict) else list(value) if isinstance(value, list) else value)
        for key, value in RAW.items()
    }
    raw.update(changes)
    return raw


def test_equality_of_array_holding_objects():
    # Before: comparing two Cameras (or Scenes) raised "truth value of an array is ambiguous".
    a, b = parse_scene(_raw()), parse_scene(_raw())
    assert a.camera == b.camera and a == b
    assert a.materials["white"] == b.materials["white"] and a.lights == b.lights
    assert a.shapes == b.shapes and a.depth_cue == b.depth_cue
    other = parse_scene(_raw(background=0.5))
    assert a != other and a.camera == other.camera
    assert hash(a.camera) == hash(b.camera) and hash(a) == hash(b)
    assert a.with_camera(width=9) != a and a.with_camera(width=9).camera.width == 9


def test_arrays_are_read_only_and_copied():
    scene = parse_scene(_raw())
    # Before: scene.camera.origin[0] = 5 succeeded and moved the camera under its cache key.
    with pytest.raises(ValueError):
        scene.camera.origin[0] = 5
    for array in (
        scene.camera.target,
        scene.camera.up,
        scene.background,
        scene.lights[0].position,
        scene.materials["white"].k_d,
        scene.shapes[0].world_from_object,
        scene.shapes[0].center,
        scene.depth_cue.colour,
    ):
        assert not array.flags.writeable
    with pytest.raises(TypeError):
        scene.materials["new"] = scene.materials["white"]
    with pytest.raises(TypeError):
        scene.study_table["tessellation"] = 3
    origin = np.array([0.0, 0.0, 5.0])
    camera = dataclasses.replace(scene.camera, origin=origin)
    origin[2] = 1.0  # the caller's array is its own: the camera keeps a copy
    assert camera.origin[2] == 5.0


def test_pipeline_arrays_are_read_only():
    image = render(parse_scene(_raw()), RenderSettings(tessellation=8))
    assert image.radiance.shape == (8, 8, 3)
    world = build_world(parse_scene(_raw()), RenderSettings(tessellation=8))
    with pytest.raises(ValueError):
        world.p_world[0, 0] = 1.0
    with pytest.raises(ValueError):
        world.materials.k_d[0, 0] = 1.0


def test_camera_forward_is_the_unit_view_direction():
    scene = parse_scene(_raw(camera={"origin": [1, 2, 3], "target": [1, 2, -1], "fov": 40}))
    np.testing.assert_array_equal(scene.camera.forward, [0.0, 0.0, -1.0])
    scene = parse_scene(_raw(camera={"origin": [0, 0, 0], "target": [3, 4, 0], "fov": 40}))
    np.testing.assert_allclose(scene.camera.forward, [0.6, 0.8, 0.0], rtol=0, atol=1e-15)


# One change per scene table; each must change the content hash (the reference cache key).
# Before: the materials mutant (hash ignoring them) went unnoticed.
TABLE_CHANGES = {
    "camera": {"camera": {**RAW["camera"], "fov": 41}},
    "materials": {"materials": {"white": {"k_d": 0.5, "k_s": 0.2, "shininess": 11}}},
    "shapes": {"shapes": [{"type": "sphere", "material": "white", "radius": 1.5}]},
    "lights": {
        "lights": [
            {"type": "point", "position": [1, 1, 2], "intensity": 2.0},
            {"type": "ambient", "intensity": 0.1},
        ]
    },
    "depth_cue": {"depth_cue": {"front": 1.0, "back": 11.0}},
    "background": {"background": 0.25},
    "study": {"study": {"tessellation": 32}},
}


@pytest.mark.parametrize("table", sorted(TABLE_CHANGES))
def test_content_hash_covers_every_table(table):
    base = parse_scene(_raw())
    changed = parse_scene(_raw(**TABLE_CHANGES[table]))
    assert changed.content_hash() != base.content_hash()
    assert parse_scene(_raw()).content_hash() == base.content_hash()


def test_content_hash_is_computed_from_the_model():
    scene = parse_scene(_raw())
    moved = scene.with_camera(origin=np.array([0.0, 0.0, 6.0]))
    assert moved.content_hash() != scene.content_hash()
    # a label is not content
    assert dataclasses.replace(scene, source="elsewhere").content_hash() == scene.content_hash()
    assert len(scene.content_hash()) == 64


@pytest.mark.parametrize("path", sorted((ROOT / "scenes").glob("*.toml")), ids=lambda p: p.stem)
def test_scene_table_parses_back_to_the_same_scene(path):
    scene = load_scene(path)
    again = parse_scene(scene_table(scene), source=str(path))
    assert again == scene and again.content_hash() == scene.content_hash()


def test_stable_hash_is_canonical():
    plain = {"b": [1, 2.5], "a": {"x": None, "y": True}}
    assert stable_hash(plain) == hashlib.sha256(json.dumps(plain, sort_keys=True).encode()).hexdigest()
    assert stable_hash({"a": {"y": True, "x": None}, "b": (1, 2.5)}) == stable_hash(plain)
    assert stable_hash({"v": np.array([1.0, 0.1])}) == stable_hash({"v": [1.0, 0.1]})
    assert stable_hash({"v": [0.1]}) != stable_hash({"v": [float(np.nextafter(0.1, 1.0))]})
    with pytest.raises(TypeError):
        stable_hash({"v": object()})
