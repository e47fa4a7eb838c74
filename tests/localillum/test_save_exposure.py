"""Issue 23: ``save_image`` with an exposure no preview can take (1e6 stops overflowed 2**x after
the EXR was written, leaving it without its PNG) refuses before writing anything."""

from __future__ import annotations

from pathlib import Path

import pytest

from localillum import RenderSettings, load_scene, render
from localillum.errors import InputError
from localillum.output import MAX_EXPOSURE, save_image

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("exposure", [1e6, -1e6, MAX_EXPOSURE * 1.01, float("nan")])
def test_exposure_out_of_range_writes_nothing(tmp_path: Path, exposure: float) -> None:
    scene = load_scene(ROOT / "scenes" / "lambert_sphere.toml").with_camera(width=8, height=8)
    image = render(scene, RenderSettings(tessellation=6))
    with pytest.raises(InputError, match="exposure"):
        save_image(image, tmp_path / "o.exr", exposure=exposure)
    assert list(tmp_path.iterdir()) == []
    save_image(image, tmp_path / "o.exr", exposure=MAX_EXPOSURE)  # the bound itself is fine
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.exr", "o.png"]
