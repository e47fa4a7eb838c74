"""Notebook API: ``reference.render``, ``comparison.compare`` and ``_repr_png_`` of images and references."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

import comparison
import reference
from comparison.report.scene import References
from localillum import RenderSettings, load_scene, render
from localillum.display import png_bytes
from localillum.imageio import to_display_srgb

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def scene():  # type: ignore[no-untyped-def]
    return load_scene(ROOT / "scenes" / "lambert_sphere.toml").with_camera(width=24, height=24)


def test_importing_the_packages_does_not_import_mitsuba() -> None:
    code = (
        "import sys, reference, comparison\n"
        "print(sorted(m for m in ('mitsuba', 'drjit', 'matplotlib') if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_reference_render_is_the_function_and_the_module_stays_reachable() -> None:
    import importlib

    assert callable(reference.render) and reference.render.__module__ == "reference.api"
    module = importlib.import_module("reference.render")
    assert hasattr(module, "render_reference")
    # comparison.report.run reaches the module, not the function of the same name.
    assert References(None, False).module is module


def test_reference_render_wraps_render_reference_and_the_cache(scene, tmp_path: Path) -> None:  # type: ignore
    from reference.render import render_reference

    ref = reference.render(scene, "direct", spp=16, seed=3, cache=tmp_path)
    assert isinstance(ref, reference.Reference) and not ref.cache_hit
    again = reference.render(scene, "direct", spp=16, seed=3, cache=tmp_path)
    assert again.cache_hit and again == ref
    uncached = render_reference(scene, "direct", 16, 3, cache_dir=None, progress=False)
    # Same seed, same pixels (the render time in the metadata differs).
    np.testing.assert_array_equal(uncached.radiance, ref.radiance)
    np.testing.assert_array_equal(uncached.variance_of_mean, ref.variance_of_mean)
    assert uncached.key == ref.key
    assert ref.variance_of_mean.shape == ref.radiance.shape == (24, 24, 3)
    from_file = reference.render(ROOT / "scenes" / "lambert_sphere.toml", "unshadowed", spp=4, cache=False)
    assert from_file.radiance.shape == (128, 128, 3)
    with pytest.raises(ValueError, match="rung must be one of"):
        reference.render(scene, "path", spp=4, cache=False)


def test_comparison_compare_takes_objects_and_uses_the_reference_variance(scene) -> None:  # type: ignore
    ref = reference.render(scene, "unshadowed", spp=64, seed=0, cache=False)
    image = render(scene, RenderSettings(shading="phong", tessellation=64))
    result = comparison.compare(ref, image)
    explicit = comparison.compare(ref.radiance, image.radiance, variance=ref.variance_of_mean, spp=ref.spp)
    assert result.to_json() == explicit.to_json()
    assert result.core.z is not None and result.min_variance_of_mean == pytest.approx(1e-4 / 64)
    print(
        f"Lambert sphere 24x24, Phong 64 vs unshadowed 64 spp: relMSE {result.metrics['relmse']:.3g}, "
        f"z accepts {result.core.z.accepted_fraction:.4%}"
    )


def test_repr_png_is_the_tone_mapped_radiance(scene) -> None:  # type: ignore
    image = render(scene, RenderSettings(shading="gouraud", tessellation=16))
    for shown in (image, reference.render(scene, "unshadowed", spp=4, cache=False)):
        decoded = np.asarray(PILImage.open(io.BytesIO(shown._repr_png_())))
        expected = np.floor(to_display_srgb(shown.radiance) * 255.0 + 0.5).astype(np.uint8)
        np.testing.assert_array_equal(decoded, expected)
    assert png_bytes(np.zeros((2, 3, 3))).startswith(b"\x89PNG")
