"""GL platform selection (``peers.opengl.platform_choice``) and the EGL context path."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from peers.opengl.platform_choice import NVIDIA_DEVICE_EXTENSION, Probes, choose_platform, probe

ROOT = Path(__file__).resolve().parents[2]
NVIDIA = f"EGL_EXT_device_drm {NVIDIA_DEVICE_EXTENSION} EGL_NV_device_cuda_x"
SOFTWARE = "EGL_MESA_device_software EGL_EXT_device_drm_render_node"


@pytest.mark.parametrize(
    ("probes", "expected"),
    [
        (Probes(None, False, ()), "osmesa"),  # nothing found
        (Probes(None, False, (SOFTWARE,)), "osmesa"),  # Mesa's software EGL device only
        (Probes(None, True, ()), "osmesa"),  # a driver but no EGL device
        (Probes(None, True, (SOFTWARE,)), "osmesa"),  # a driver, only a software device
        (Probes(None, False, (NVIDIA,)), "osmesa"),  # an NVIDIA device listed without the driver
        (Probes(None, True, (SOFTWARE, NVIDIA)), "egl"),  # the GPU
        (Probes(None, True, (NVIDIA,)), "egl"),
        (Probes("osmesa", True, (NVIDIA,)), "osmesa"),  # the user's choice wins
        (Probes("egl", False, ()), "egl"),
    ],
)
def test_choice_is_a_function_of_the_probes(probes, expected):
    assert choose_platform(probes) == expected


def test_real_probes_find_no_gpu_here():
    """This machine has no NVIDIA driver: the real probes say so and the choice is OSMesa."""
    if Path("/proc/driver/nvidia/version").exists():
        pytest.skip("an NVIDIA driver is loaded here")
    found = probe()
    assert found.nvidia_driver is False
    assert not any(NVIDIA_DEVICE_EXTENSION in device for device in found.egl_devices)
    assert choose_platform(Probes(None, found.nvidia_driver, found.egl_devices)) == "osmesa"


_SCRIPT = """
import json, numpy as np
from localillum import load_scene, scenes, render, RenderSettings
from peers import opengl
from peers.opengl.families import scaled
from peers.opengl.validation import agreement
info = opengl.gl_info()
scene = scaled(load_scene(scenes.path("lights_point")), 48)
settings = RenderSettings(tessellation=8, shadows="map", shadow_map_resolution=128)
gl = opengl.render_opengl(scene, settings)
a = agreement(gl, render(scene, settings))
print(json.dumps({"info": info, "passed": a.passed, "interior": a.interior}))
"""


def _run(platform: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYOPENGL_PLATFORM": platform}
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, timeout=300
    )
    if out.returncode != 0:
        pytest.fail(f"{platform}: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_default_platform_here_is_osmesa():
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env["PYTHONPATH"] = str(ROOT)
    code = "from peers import opengl; import json; print(json.dumps(opengl.gl_info()))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    if out.returncode != 0:
        pytest.skip(f"no GL here: {out.stderr[-500:]}")
    info = json.loads(out.stdout.strip().splitlines()[-1])
    expected = "egl" if Path("/proc/driver/nvidia/version").exists() else "osmesa"
    assert info["platform"] == expected and info["renderer"] and info["version"]


def test_egl_context_renders_and_agrees():
    """The EGL path (device platform, surfaceless context), forced with PYOPENGL_PLATFORM=egl: on
    this machine it runs on Mesa's software EGL device, and the renderer string says so."""
    result = _run("egl")
    info = result["info"]
    assert info["platform"] == "egl"
    if not Path("/proc/driver/nvidia/version").exists():
        assert "llvmpipe" in info["renderer"].lower()  # no GPU here: never reported as one
    assert result["passed"] and result["interior"] > 100
