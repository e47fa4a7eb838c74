"""Tests of reference.variant: the variant probe never aborts its caller.

Everything runs the real Mitsuba / Dr.Jit / libLLVM of this machine. Cases
that need a bad LLVM run in a child process, so that the test process itself
keeps its (working) Dr.Jit state.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from reference import variant

REPO_ROOT = Path(__file__).resolve().parents[2]
LLVM15 = [
    p
    for p in (
        "/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1",
        "/usr/lib/x86_64-linux-gnu/libLLVM-15.so",
        "/usr/lib/aarch64-linux-gnu/libLLVM-15.so.1",
    )
    if os.path.exists(p)
]


def run_child(code: str, **env_changes: str | None) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter with the repo importable."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    for key, value in env_changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )


CHILD_SELECT = """
    import json, warnings
    from reference import variant
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        chosen = variant.select_variant()
    mi = variant.import_mitsuba()
    scene = mi.load_dict({"type": "scene", "integrator": {"type": "path", "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 30.0,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0],
                                                              up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 4, "height": 4,
                            "rfilter": {"type": "box"}}},
        "sphere": {"type": "sphere", "bsdf": {"type": "diffuse"}},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}}})
    import numpy as np
    img = np.asarray(mi.render(scene, spp=4, seed=0))
    print(json.dumps({"chosen": chosen, "set": mi.variant(), "finite": bool(np.isfinite(img).all()),
                      "warnings": [[w.category.__name__, str(w.message)] for w in caught],
                      "reason": variant.probe_variant("llvm_ad_rgb").reason}))
"""


def test_select_variant_gives_a_variant_that_renders():
    chosen = variant.select_variant()
    assert chosen in variant.AUTO_ORDER
    mi = variant.import_mitsuba()
    assert mi.variant() == chosen
    scene = mi.load_dict(
        {
            "type": "scene",
            "integrator": {"type": "path"},
            "sensor": {
                "type": "perspective",
                "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
                "film": {"type": "hdrfilm", "width": 4, "height": 4},
            },
            "sphere": {"type": "sphere"},
            "env": {"type": "constant"},
        }
    )
    import numpy as np

    img = np.asarray(mi.render(scene, spp=4, seed=0))
    assert np.isfinite(img).all() and img.max() > 0.0


def test_find_libllvm_finds_a_new_enough_llvm_if_installed():
    path = variant.find_libllvm()
    if path is None:
        pytest.skip("no libLLVM >= 16 installed (Debian: apt-get install libllvm19)")
    assert os.path.isfile(path)
    assert variant._llvm_major(os.path.basename(path)) >= variant.MIN_LLVM_MAJOR


def test_llvm_probe_passes_with_the_found_libllvm():
    if variant.find_libllvm() is None:
        pytest.skip("no libLLVM >= 16 installed (Debian: apt-get install libllvm19)")
    if os.environ.get(variant.ENV_LIBLLVM) not in (None, variant.find_libllvm()):
        pytest.skip(f"{variant.ENV_LIBLLVM} is set by the user to another library")
    result = variant.probe_variant("llvm_ad_rgb")
    assert result.ok, result.reason
    assert result.llvm_version is not None and result.llvm_version[0] >= variant.MIN_LLVM_MAJOR


def test_probe_is_cached_per_process():
    assert variant.probe_variant("llvm_ad_rgb") is variant.probe_variant("llvm_ad_rgb")


def test_bogus_libllvm_path_falls_back_to_scalar_with_a_warning():
    proc = run_child(CHILD_SELECT, DRJIT_LIBLLVM_PATH="/nonexistent/libLLVM.so", LOCALILLUM_MI_VARIANT=None)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["chosen"] != "llvm_ad_rgb"
    assert report["set"] == report["chosen"] and report["finite"]
    assert "/nonexistent/libLLVM.so" in report["reason"]
    if report["chosen"] == "scalar_rgb":
        categories = [c for c, _ in report["warnings"]]
        assert "VariantFallbackWarning" in categories
        message = dict(report["warnings"])["VariantFallbackWarning"]
        assert "scalar_rgb" in message and "libllvm19" in message


@pytest.mark.skipif(not LLVM15, reason="Debian's LLVM 15 (the one that aborts) is not installed")
def test_aborting_llvm15_is_contained_in_the_probe():
    proc = run_child(CHILD_SELECT, DRJIT_LIBLLVM_PATH=LLVM15[0], LOCALILLUM_MI_VARIANT=None)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["chosen"] != "llvm_ad_rgb" and report["finite"]
    # The child of the child was killed by LLVM's abort; its reason says so.
    assert "SIGABRT" in report["reason"] and "LLVM ERROR" in report["reason"]


def test_forced_variant_that_fails_raises_instead_of_falling_back():
    proc = run_child(
        """
        from reference import variant
        try:
            variant.select_variant()
        except variant.VariantError as exc:
            print("VariantError:", exc)
    """,
        DRJIT_LIBLLVM_PATH="/nonexistent/libLLVM.so",
        LOCALILLUM_MI_VARIANT="llvm_ad_rgb",
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "VariantError:" in proc.stdout
    assert "LOCALILLUM_MI_VARIANT" in proc.stdout and "llvm_ad_rgb" in proc.stdout


def test_forced_variant_env_is_used(monkeypatch):
    monkeypatch.setenv(variant.ENV_VARIANT, "scalar_rgb")
    assert variant.select_variant() == "scalar_rgb"


def test_unknown_variant_is_a_clear_error(monkeypatch):
    monkeypatch.setenv(variant.ENV_VARIANT, "no_such_variant")
    with pytest.raises(variant.VariantError, match=r"LOCALILLUM_MI_VARIANT.*expected one of"):
        variant.select_variant()
    with pytest.raises(variant.VariantError, match="argument 'preferred'"):
        variant.select_variant("also_not_a_variant")


def test_cuda_probe_reports_why_without_a_gpu():
    if variant._cuda_driver_present():
        pytest.skip("a CUDA driver is present: the no-GPU path cannot be exercised here")
    result = variant.probe_variant("cuda_ad_rgb")
    assert not result.ok and "CUDA" in result.reason


_EXR_AFTER_THREADS = r"""
import sys
import numpy as np
import OpenEXR
from reference.variant import import_mitsuba, set_thread_count
mi = import_mitsuba()
path = sys.argv[1]
pixels = np.ascontiguousarray(np.ones((4, 8, 3), np.float32))
OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, {"RGB": pixels}).write(path)
print("threads", set_thread_count(1), flush=True)
mi.load_dict({"type": "envmap", "filename": path})
print("read", flush=True)
"""


def test_one_thread_is_raised_to_two_so_mitsuba_can_still_read_an_exr(tmp_path):
    """drjit.set_thread_count(1) makes Mitsuba 3.9.1's next EXR read wait for ever (an envmap's
    file, an XML scene's textures): set_thread_count never goes below MIN_DRJIT_THREADS."""
    from reference.variant import MIN_DRJIT_THREADS

    root = Path(__file__).resolve().parents[2]
    done = subprocess.run(
        [sys.executable, "-c", _EXR_AFTER_THREADS, str(tmp_path / "map.exr")],
        cwd=root,
        env={**os.environ, "PYTHONPATH": str(root)},
        capture_output=True,
        text=True,
        timeout=60,  # the hang it guards against never ends; the run takes ~2 s
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"threads {MIN_DRJIT_THREADS}" in done.stdout and "read" in done.stdout
