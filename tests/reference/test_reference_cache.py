"""Tests of reference.cache: hits, corrupt files, keys (real Mitsuba renders, real EXR files)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings
from reference.cache import (
    CACHE_ENV,
    CacheWarning,
    cache_path,
    default_cache_dir,
    read_reference_exr,
    reference_key,
    write_reference_exr,
)
from reference.render import render_reference

RAW = {
    "camera": {"origin": [0, 0.5, 4], "target": [0, 0, 0], "fov": 40, "width": 24, "height": 16},
    "materials": {"d": {"k_d": [0.7, 0.4, 0.2]}, "p": {"k_d": 0.3, "k_s": 0.4, "shininess": 10}},
    "shapes": [
        {"type": "sphere", "material": "d"},
        {"type": "disk", "material": "p", "transform": [{"translate": [0, 0, -1]}]},
    ],
    "lights": [
        {"type": "point", "position": [1, 2, 3], "intensity": 3.0},
        {"type": "ambient", "intensity": 0.1},
    ],
}


@pytest.fixture(scope="module")
def scene():
    return parse_scene(RAW)


def test_cache_hit_returns_identical_arrays(scene, tmp_path):
    first = render_reference(scene, "gi", spp=16, seed=3, cache_dir=tmp_path, progress=False)
    path = cache_path(tmp_path, first.key)
    assert not first.cache_hit and path.is_file()
    second = render_reference(scene, "gi", spp=16, seed=3, cache_dir=tmp_path, progress=False)
    assert second.cache_hit
    assert second.radiance.tobytes() == first.radiance.tobytes()
    assert second.variance_of_mean.tobytes() == first.variance_of_mean.tobytes()
    assert second.coverage.tobytes() == first.coverage.tobytes()
    assert second.mapping == first.mapping and second.seconds == first.seconds
    assert second == first  # cache_hit is not part of equality
    # A different request is a different entry.
    other = render_reference(scene, "gi", spp=16, seed=4, cache_dir=tmp_path, progress=False)
    assert not other.cache_hit and other.key != first.key


def test_truncated_cache_file_is_detected_and_rendered_again(scene, tmp_path):
    first = render_reference(scene, "direct", spp=8, seed=0, cache_dir=tmp_path, progress=False)
    path = cache_path(tmp_path, first.key)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.warns(CacheWarning, match="unusable"):
        again = render_reference(scene, "direct", spp=8, seed=0, cache_dir=tmp_path, progress=False)
    assert not again.cache_hit
    assert again.radiance.tobytes() == first.radiance.tobytes()  # same seed: same pixels
    assert path.read_bytes() != data[: len(data) // 2]
    assert render_reference(scene, "direct", spp=8, seed=0, cache_dir=tmp_path, progress=False).cache_hit


def test_garbage_and_foreign_cache_files_are_rendered_again(scene, tmp_path):
    a = render_reference(scene, "unshadowed", spp=4, seed=0, cache_dir=tmp_path, progress=False)
    b_key_path = cache_path(
        tmp_path, render_reference(scene, "unshadowed", spp=4, seed=1, cache_dir=tmp_path, progress=False).key
    )
    # A valid EXR of another reference under this key: the header key does not match.
    b_key_path.write_bytes(cache_path(tmp_path, a.key).read_bytes())
    with pytest.warns(CacheWarning, match="header key"):
        b = render_reference(scene, "unshadowed", spp=4, seed=1, cache_dir=tmp_path, progress=False)
    assert not b.cache_hit and b.seed == 1
    cache_path(tmp_path, a.key).write_bytes(b"not an exr at all")
    with pytest.warns(CacheWarning):
        assert not render_reference(
            scene, "unshadowed", spp=4, seed=0, cache_dir=tmp_path, progress=False
        ).cache_hit


def test_reference_exr_round_trip(scene, tmp_path):
    ref = render_reference(scene, "direct", spp=4, seed=5, progress=False)
    path = write_reference_exr(tmp_path / "r.exr", ref)
    back = read_reference_exr(path, cache_hit=False)
    assert back == ref
    assert back.radiance.tobytes() == ref.radiance.tobytes()


def test_key_covers_what_changes_the_pixels(scene):
    base = dict(
        integrator="gi",
        spp=64,
        seed=0,
        variant="llvm_ad_rgb",
        mitsuba_version="3.9.1",
        settings=None,
        batches=16,
    )
    key = reference_key(scene, **base)
    assert key == reference_key(parse_scene(RAW), **base)  # a reparsed equal scene
    for change in (
        {"integrator": "direct"},
        {"spp": 128},
        {"seed": 1},
        {"variant": "scalar_rgb"},
        {"mitsuba_version": "3.9.2"},
        {"batches": 8},
    ):
        assert reference_key(scene, **{**base, **change}) != key, change
    moved = parse_scene(
        {**RAW, "lights": [{**RAW["lights"][0], "position": [1, 2, 3.001]}, RAW["lights"][1]]}
    )
    assert reference_key(moved, **base) != key
    assert reference_key(scene.with_camera(width=32), **base) != key
    # Analytic shapes do not depend on render settings.
    assert reference_key(scene, **{**base, "settings": RenderSettings(tessellation=8, normals="face")}) == key


def test_key_changes_when_a_mesh_file_changes(tmp_path):
    mesh = tmp_path / "tri.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    raw = {
        "camera": {"origin": [0, 0, 3], "target": [0, 0, 0], "fov": 40, "width": 8, "height": 8},
        "materials": {"d": {}},
        "shapes": [{"type": "mesh", "material": "d", "file": str(mesh)}],
    }
    base = dict(
        integrator="gi",
        spp=8,
        seed=0,
        variant="llvm_ad_rgb",
        mitsuba_version="3.9.1",
        settings=None,
        batches=8,
    )
    before = reference_key(parse_scene(raw), **base)
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1.001 0\nf 1 2 3\n")
    after = reference_key(parse_scene(raw), **base)
    assert before != after
    # Mesh normals follow the render settings, so they are part of the key for meshes.
    assert reference_key(parse_scene(raw), **{**base, "settings": RenderSettings(normals="face")}) != after


def test_default_cache_dir(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "here"))
    assert default_cache_dir() == tmp_path / "here"
    monkeypatch.delenv(CACHE_ENV)
    assert default_cache_dir() == Path(os.path.expanduser("~")) / ".cache" / "localillum"
