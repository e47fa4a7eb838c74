"""Issue 16, problem 3: bounded references. Validation keeps to what Mitsuba represents (float32,
the near clip), every reference render has a time budget with a clear error, and a huge area
light renders instead of hanging.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from localillum.errors import RunFailure
from localillum.scene import SceneError
from localillum.scenefile import MAX_INTENSITY, MIN_NEAR_OVER_FAR, load_scene, parse_scene
from reference.render import ReferenceTimeout, render_reference

ROOT = Path(__file__).resolve().parents[2]


def _scene(camera: dict | None = None, light: dict | None = None, size: int = 8):
    raw = {
        "camera": {
            "origin": [0, 0, 4],
            "target": [0, 0, 0],
            "fov": 40,
            "width": size,
            "height": size,
            **(camera or {}),
        },
        "materials": {"m": {"k_d": 0.7}},
        "shapes": [{"type": "sphere", "material": "m"}],
        "lights": [light or {"type": "point", "position": [1, 2, 4], "intensity": 10}],
    }
    return parse_scene(raw, source="bounds.toml")


def test_problem3_near_clip_below_the_float32_bound_is_refused() -> None:
    # Before: near = 1e-44 passed validation and Mitsuba refused it with a traceback.
    with pytest.raises(SceneError, match=r"camera\.near"):
        _scene({"near": 1e-44})


def test_problem3_near_clip_at_the_bound_renders_in_mitsuba() -> None:
    far = 1000.0
    scene = _scene({"near": MIN_NEAR_OVER_FAR * far, "far": far})
    reference = render_reference(scene, "direct", 4, 0, cache_dir=None, progress=False)
    assert np.isfinite(reference.radiance).all() and reference.radiance.max() > 0


def test_problem3_radiance_beyond_float32_is_refused() -> None:
    # Before: radiance 1e39 passed and ended in a FloatingPointError traceback.
    with pytest.raises(SceneError, match=r"lights\[0\]\.intensity"):
        _scene(light={"type": "point", "position": [1, 2, 4], "intensity": 1e39})


@pytest.mark.parametrize(
    "light",
    [
        {"type": "point", "position": [1, 2, 4], "intensity": MAX_INTENSITY},
        {
            "type": "area",
            "radiance": MAX_INTENSITY,
            "transform": [{"rotate": {"axis": [1, 0, 0], "angle": 180}}, {"translate": [0, 0, 3]}],
        },
    ],
    ids=["point", "area"],
)
def test_problem3_largest_allowed_intensity_renders_finite(light: dict) -> None:
    reference = render_reference(_scene(light=light), "direct", 4, 0, cache_dir=None, progress=False)
    assert np.isfinite(reference.radiance).all() and reference.radiance.max() > 1e14
    # the variance holds the radiance squared: it must stay within float32 too
    assert np.isfinite(reference.variance_of_mean).all()


def test_problem3_time_budget_gives_a_clear_runtime_failure() -> None:
    scene = _scene(size=32)
    with pytest.raises(ReferenceTimeout, match="time budget") as info:
        render_reference(scene, "gi", 64, 0, cache_dir=None, progress=False, batches=16, time_budget=1e-3)
    assert isinstance(info.value, RunFailure) and "bounds.toml" in str(info.value)


def test_problem3_time_budget_on_the_command_line_exits_1(tmp_path: Path) -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "localillum_cli",
            "reference",
            str(ROOT / "scenes" / "lambert_sphere.toml"),
            "--integrator",
            "gi",
            "--spp",
            "64",
            "--width",
            "32",
            "--height",
            "32",
            "--time-budget",
            "0.001",
            "--cache",
            str(tmp_path / "cache"),
            "-o",
            str(tmp_path / "r.exr"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert result.returncode == 1, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "time budget" in lines[0] and "--time-budget" in lines[0]
    assert not (tmp_path / "r.exr").exists()


def test_problem3_watchdog_ends_a_batch_that_overruns_the_budget(tmp_path: Path) -> None:
    # One Mitsuba call cannot be interrupted; a batch still running at twice the budget ends the
    # process with exit 1 and the one-line message instead of hanging.
    code = (
        "from localillum.scenefile import load_scene\nfrom reference.render import render_reference\n"
        f"s = load_scene({str(ROOT / 'scenes' / 'cornell_box.toml')!r}).with_camera(width=128, height=128)\n"
        "render_reference(s, 'gi', 2048, 0, cache_dir=None, progress=False, batches=2, time_budget=0.05)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=600
    )
    assert result.returncode == 1, result.stderr[-2000:]
    assert "time budget" in result.stderr and "Traceback" not in result.stderr


def test_problem3_huge_area_light_renders_direct_and_gi(tmp_path: Path) -> None:
    # The hang: an area light of half-size 1e6 in lights_area. With Mitsuba 3.9.1 (LLVM)
    # it renders (see the report of issue 16); the budget guards against the hang coming back.
    text = (ROOT / "scenes" / "lights_area.toml").read_text()
    text = text.replace("scale = [0.5, 0.5, 1.0]", "scale = [1e6, 1e6, 1.0]")
    path = tmp_path / "huge_area.toml"
    path.write_text(text)
    scene = load_scene(path).with_camera(width=32, height=24)
    for integrator in ("direct", "gi"):
        reference = render_reference(scene, integrator, 8, 0, cache_dir=None, progress=False, time_budget=120)
        assert np.isfinite(reference.radiance).all() and reference.radiance.max() > 0
