"""Issue 16, problem 3: bounded references. Validation keeps to what Mitsuba represents (float32,
the near clip), every reference render has a time budget with a clear error, and a huge area
light renders instead of hanging.
"""

from __future__ import annotations

import importlib
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from localillum.errors import RunFailure
from localillum.scene import SceneError
from localillum.scenefile import MAX_INTENSITY, MIN_NEAR_OVER_FAR, load_scene, parse_scene
from reference.render import SIGNAL_GRACE, ReferenceTimeout, default_time_budget, render_reference
from tests.support.processes import wait_for_line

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
    # 1 ns: always spent on the translation, so the render stops before its first Mitsuba call (a
    # budget of 1 ms raced the watchdog, which ends the process: the translation takes 0.5-4 ms).
    with pytest.raises(ReferenceTimeout, match="time budget") as info:
        render_reference(scene, "gi", 64, 0, cache_dir=None, progress=False, batches=16, time_budget=1e-9)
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
    # One Mitsuba call cannot be interrupted; a batch still running when the budget is spent ends
    # the process with exit 1 and the one-line message instead of running on.
    code = (
        "from localillum.scenefile import load_scene\nfrom reference.render import render_reference\n"
        f"s = load_scene({str(ROOT / 'scenes' / 'cornell_box.toml')!r}).with_camera(width=256, height=256)\n"
        "render_reference(s, 'gi', 2048, 0, cache_dir=None, progress=False, batches=2, time_budget=3)\n"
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


def test_the_default_time_budget_grows_with_pixels_times_spp(monkeypatch) -> None:
    assert default_time_budget(128 * 128, 1024, "llvm_ad_rgb") == pytest.approx(
        120.0 + 2e-5 * 128 * 128 * 1024
    )
    assert default_time_budget(64 * 64, 64, "llvm_ad_rgb") < default_time_budget(64 * 64, 4096, "llvm_ad_rgb")
    assert default_time_budget(64 * 64, 64, "scalar_rgb") > default_time_budget(64 * 64, 64, "llvm_ad_rgb")
    # render_reference asks it for the budget of this scene's pixels and spp (a spy: the real
    # function's answer is passed on).
    render_module = importlib.import_module("reference.render")

    asked = []

    def spy(pixels, spp, variant):
        asked.append((pixels, spp, variant))
        return default_time_budget(pixels, spp, variant)

    monkeypatch.setattr(render_module, "default_time_budget", spy)
    scene = _scene(size=16)
    reference = render_reference(scene, "direct", 8, 0, cache_dir=None, progress=False)
    assert asked == [(16 * 16, 8, reference.variant)]
    render_reference(scene, "direct", 8, 0, cache_dir=None, progress=False, time_budget=60.0)
    assert len(asked) == 1  # an explicit budget is not replaced


def _mitsuba_process(tmp_path: Path, *extra: str) -> subprocess.Popen:
    """``localillum reference`` on the Cornell box at 512^2 and 2048 spp: 16 batches of ~30 M
    pixel-samples each, many seconds per Mitsuba call on any machine here."""
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "localillum_cli",
            "reference",
            str(ROOT / "scenes" / "cornell_box.toml"),
            "--spp",
            "2048",
            "--width",
            "512",
            "--height",
            "512",
            "--cache",
            str(tmp_path / "cache"),
            "-o",
            str(tmp_path / "r.exr"),
            "--verbose",
            *extra,
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.slow  # ~15 s: Mitsuba starts and compiles its kernels
def test_the_watchdog_stops_the_run_at_the_budget_not_twice(tmp_path: Path) -> None:
    process = _mitsuba_process(tmp_path, "--time-budget", "8")
    head = wait_for_line(process, "", timeout=300)  # the first line: batch 1 starts
    ready = time.monotonic()
    _, err = process.communicate(timeout=300)
    after = time.monotonic() - ready
    assert process.returncode == 1, head + err
    assert "time budget of 8 s" in err and "Traceback" not in err
    # The budget counts from the start of the render, just before the first batch.
    print(f"\nwatchdog: the process ended {after:.1f} s after the first batch began (budget 8 s)")
    assert after < 8.0 + 2.0
    assert not (tmp_path / "r.exr").exists()


@pytest.mark.slow  # ~10 s each
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_a_running_mitsuba_render_within_seconds(tmp_path: Path, sig) -> None:
    process = _mitsuba_process(tmp_path)
    wait_for_line(process, str(ROOT / "scenes" / "cornell_box.toml"), timeout=300)
    time.sleep(0.5)  # well inside the first Mitsuba call (it takes many seconds)
    sent = time.monotonic()
    process.send_signal(sig)
    _, err = process.communicate(timeout=120)
    took = time.monotonic() - sent
    print(f"\n{sig.name}: the Mitsuba render ended {took:.1f} s after the signal")
    assert process.returncode == 130, err[-2000:]
    assert "Traceback" not in err and err.strip().splitlines()[-1].endswith(("interrupted", "Mitsuba render"))
    assert took < SIGNAL_GRACE + 3.0
    assert not (tmp_path / "r.exr").exists() and not list((tmp_path / "cache").rglob("*.exr"))
