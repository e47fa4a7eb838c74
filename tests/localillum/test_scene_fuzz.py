"""Issue 16: fuzz test of the scene loader. The only allowed outcomes of any input are a rendered,
finite image or a :class:`~localillum.scene.SceneError` (the clear error type, an ``InputError``)
naming the file; never another exception, never a NaN/Inf pixel.

Two families, 10,000+ cases in all (derandomised, so CI sees the same cases every run):
structured (valid scenes with keys mutated, dropped, retyped and pushed to extreme values, through
``parse_scene``) and byte-level (a valid scene file with bytes flipped, inserted, cut, or random
bytes, through ``load_scene``).
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from localillum.errors import InputError
from localillum.render import render
from localillum.scene import SceneError
from localillum.scenefile import load_scene, parse_scene
from localillum.settings import RenderSettings

ROOT = Path(__file__).resolve().parents[2]
BASES = [
    tomllib.loads((ROOT / "scenes" / f"{name}.toml").read_text())
    for name in ("lambert_sphere", "lights_area", "lights_spot", "depth_cueing", "cornell_box")
]
BYTES = [(ROOT / "scenes" / f"{name}.toml").read_bytes() for name in ("lambert_sphere", "lights_area")]
TINY = RenderSettings().replace(tessellation=3, threads=1, area_light_samples=1)


def _fuzz(cases: int) -> settings:
    return settings(
        max_examples=cases,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
    )


EXTREMES = [
    0,
    -1,
    1e-300,
    -1e-300,
    1e300,
    3.5e38,
    3.3e38,
    1e30,
    1e-45,
    float("nan"),
    float("inf"),
    2**63,
    -(2**63),
    10**400,
    "",
    "x",
    True,
    [],
    {},
    [1.0, 2.0],
    [0.0, 0.0, 0.0],
    [1e300, 0.0, 0.0],
    [[0.0] * 4] * 4,
    {"scale": 1e-200},
    [{"scale": 1e200}, {"scale": 1e200}],
]

values = st.one_of(
    st.sampled_from(EXTREMES),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.text(max_size=4),
    st.lists(st.floats(-1e40, 1e40), min_size=0, max_size=4),
)


def _paths(table: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a parsed TOML tree (tables and arrays of tables)."""
    found = []
    if isinstance(table, dict):
        for key, value in table.items():
            found.append((*prefix, key))
            found += _paths(value, (*prefix, key))
    elif isinstance(table, list):
        for index, value in enumerate(table):
            if isinstance(value, (dict, list)):
                found += _paths(value, (*prefix, index))
    return found


def _set(tree: Any, path: tuple, value: Any, delete: bool) -> None:
    for key in path[:-1]:
        tree = tree[key]
    if delete and isinstance(tree, dict):
        del tree[path[-1]]
    else:
        tree[path[-1]] = value


def _check_image(scene: Any) -> None:
    image = render(scene.with_camera(width=3, height=2), TINY)
    assert image.radiance.shape == (2, 3, 3)
    assert np.all(np.isfinite(image.radiance)), "a valid scene rendered non-finite pixels"


@_fuzz(4000)
@given(
    base=st.sampled_from(range(len(BASES))),
    edits=st.lists(st.tuples(st.integers(0, 10_000), values, st.booleans()), min_size=1, max_size=3),
)
def test_structured_fuzz_renders_or_raises_scene_error(base: int, edits: list) -> None:
    tree = copy.deepcopy(BASES[base])
    for index, value, delete in edits:
        paths = _paths(tree)
        if not paths:
            break
        _set(tree, paths[index % len(paths)], value, delete)
    try:
        scene = parse_scene(tree, source="fuzz.toml", base_dir=ROOT / "scenes")
    except SceneError as error:
        # Either outcome is allowed, so pytest.raises does not fit: check the error where it is caught.
        assert str(error).startswith("fuzz.toml: ")  # noqa: PT017
        return
    _check_image(scene)


@_fuzz(6000)
@given(
    base=st.sampled_from(range(len(BYTES))),
    cuts=st.lists(
        st.tuples(st.integers(0, 5000), st.binary(min_size=0, max_size=6), st.integers(0, 8)),
        min_size=1,
        max_size=4,
    ),
    raw=st.one_of(st.none(), st.binary(max_size=64)),
)
def test_byte_level_fuzz_renders_or_raises_scene_error(
    tmp_path_factory, base: int, cuts: list, raw: bytes | None
) -> None:
    data = bytearray(BYTES[base]) if raw is None else bytearray(raw)
    for at, insert, remove in cuts:
        at = at % (len(data) + 1)
        data[at : at + remove] = insert
    path = tmp_path_factory.getbasetemp() / "fuzz.toml"
    path.write_bytes(bytes(data))
    try:
        scene = load_scene(path)
    except SceneError as error:
        assert isinstance(error, InputError) and str(error).startswith(str(path))  # noqa: PT017
        return
    _check_image(scene)


def test_the_fuzz_asks_for_10000_cases() -> None:
    # The floor: at least 10,000 cases per CI run (hypothesis may stop a family early only
    # when it has exhausted its input space, which these strategies do not).
    counts = [
        t._hypothesis_internal_use_settings.max_examples
        for t in (
            test_structured_fuzz_renders_or_raises_scene_error,
            test_byte_level_fuzz_renders_or_raises_scene_error,
        )
    ]
    assert sum(counts) >= 10_000
