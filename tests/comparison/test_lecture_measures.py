"""Issue 12, item 8: the pipeline stages and depth cueing as measured effects."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from comparison.artefact_measures import (
    ArtefactContext,
    diagonal_splits,
    frozen_from,
    highlight_widths,
    orientation,
    perspective,
)
from comparison.artefact_measures.lecture import (
    depth_cue_effect,
    depth_step,
    pipeline_stages,
    z_fighting_fraction,
)
from comparison.study.config import quick_config
from comparison.study.variants import resized_scene
from localillum import scenes
from localillum.scenefile import load_scene


def _z(d: float, near: float, far: float) -> np.float32:
    return np.float32(far / (far - near) * (1.0 - near / d))


@pytest.mark.parametrize(("d", "near", "far"), [(5.0, 0.01, 100.0), (50.0, 0.1, 1000.0), (1.0, 0.5, 10.0)])
def test_depth_step_is_one_float32_step_of_ndc_depth(d: float, near: float, far: float) -> None:
    """Brute force: the float32 NDC depth changes within about one predicted step, not within a tenth."""
    step = depth_step(d, near, far)
    base = _z(d, near, far)
    assert _z(d + 0.1 * step, near, far) == base or _z(d - 0.1 * step, near, far) == base
    assert _z(d + 1.5 * step, near, far) != base


def _ctx(name: str, tmp_path: Path, size: int = 32) -> ArtefactContext:
    config = quick_config(size)
    original = load_scene(scenes.path(name))
    scene = resized_scene(original, size)
    return ArtefactContext(scene, config, {}, config.chosen_for(scene), tmp_path, original)


def test_z_fighting_appears_below_the_depth_step_and_not_far_above(tmp_path: Path) -> None:
    ctx = _ctx("lambert_sphere", tmp_path)
    camera = ctx.scene.camera
    depth = 0.9 * camera.far if camera.far < 1e3 else 50.0
    step = depth_step(depth, camera.near, camera.far)
    assert z_fighting_fraction(ctx.scene, ctx.chosen, depth, 16 * step) == 0.0
    assert z_fighting_fraction(ctx.scene, ctx.chosen, depth, 0.25 * step) > 0.2


def test_pipeline_stage_counts(tmp_path: Path) -> None:
    result = pipeline_stages(_ctx("lambert_sphere", tmp_path))
    rows = {r[0]: r[1] for r in result["table"]["rows"]}
    total = rows["world triangles"]
    # a closed sphere seen from outside: about half its faces face away
    assert 0.3 * total < rows["back-facing (culled when one-sided)"] < 0.7 * total
    assert rows["after clipping: triangles"] >= 0 and "z-fight on" in result["headline"]


def test_depth_cue_effect(tmp_path: Path) -> None:
    ctx = _ctx("depth_cueing", tmp_path)
    result = depth_cue_effect(ctx)
    cue = ctx.scene.depth_cue
    s0 = {float(d): v for d, v in result["table"]["rows"]}
    values = list(s0.values())
    assert values[0] == pytest.approx(cue.s_front) and values[-1] == pytest.approx(cue.s_back)
    assert "changes the covered pixels by" in result["headline"] and result["figure"]
    assert (tmp_path / result["figure"]["png"]).is_file()


def test_rotated_quad_renders_both_diagonal_splits(tmp_path: Path) -> None:
    """interpolation_rotated_quad charted 1e-5 resampling differences as orientation dependence;
    the lecture's effect (the diagonal split of the quad) must be rendered and measured: Gouraud
    changes by about |k|/6 = 0.110 (the scene's closed form), Phong by rounding only."""
    splits = diagonal_splits(_ctx("interpolation_rotated_quad", tmp_path, size=64))
    assert 0.06 < splits["gouraud"] < 0.16
    assert splits["phong"] < 0.1 * splits["gouraud"]


def test_shininess_sweep_states_the_highlight_width_and_the_gouraud_freeze(tmp_path: Path) -> None:
    """phong_highlights promised an upscaling the report never did; the Gouraud peak froze for
    n >= 1000 without a word. The sweep now measures the highlight's width in pixels and says from
    which n it is below a pixel and from which n the Gouraud peak stops changing."""
    ctx = _ctx("phong_highlights", tmp_path, size=96)
    xs = [1.0, 10.0, 100.0, 1000.0, 10000.0]
    widths = highlight_widths(ctx, xs)
    assert all(a >= b for a, b in itertools.pairwise(widths))  # narrower with n
    assert widths[0] > 3.0 and widths[-1] < 1.5
    assert frozen_from([1.0, 10.0, 100.0, 1000.0], [1.0, 0.8, 0.5, 0.5]) == 100.0
    assert frozen_from([1.0, 10.0], [1.0, 0.5]) is None
    assert (
        "the report scales the resolution up" not in load_scene(scenes.path("phong_highlights")).description
    )


def test_perspective_measure_shows_both_images(tmp_path: Path) -> None:
    """The screen-linear and perspective-correct images themselves, not only their difference."""
    result = perspective(_ctx("interpolation_steep_plane", tmp_path))
    images = result["images"]
    assert [i["label"].split(" (")[0] for i in images] == ["perspective-correct", "screen-linear"]
    a, b = (np.asarray(Image.open(tmp_path / i["png"]), np.float64) for i in images)
    assert a.shape == b.shape and np.abs(a - b).max() > 10  # the steep plane's gradient differs visibly


def test_orientation_measure_shows_the_scanline_quad_dependence(tmp_path: Path) -> None:
    """The lecture's orientation artefact, measured: the quad kept whole (scan-line mode) changes
    when the image turns by 45 degrees (about |k|/12 = 0.055 from bilinear to a diagonal split),
    not at 90 degrees; the triangle rasterizer changes by resampling only."""
    result = orientation(_ctx("interpolation_rotated_quad", tmp_path, size=64))
    rows = {r[0]: r for r in result["table"]["rows"]}
    assert 0.04 < rows[45.0][3] < 0.09 and rows[90.0][3] < 1e-6
    assert rows[45.0][1] < 1e-3  # triangles: resampling
