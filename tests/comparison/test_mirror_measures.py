"""The mirror measure on reflection_mirror against Mitsuba's GI reference (issue 12, item 8).

Measured at 128 x 96, Phong, tessellation 32, 1 sample per pixel, GI 128 spp (seed 0): no map
~0.26; cube map 16..256 ~0.022..0.026 (flat: parallax and the missing self-shadow dominate, not the
texel size); environment 1x/2x/4x farther ~0.026/0.014/0.011. The assertions keep a margin
and fail for a wrong lookup (a mirrored map puts the coloured objects on the wrong side: the
closed forms of tests/localillum/test_environment.py catch that exactly).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import reference
from comparison.artefact_measures import ArtefactContext
from comparison.artefact_measures.mirror import mirror_effect, mirror_errors, mirror_mask, scaled_environment
from comparison.study.config import quick_config
from localillum import scenes
from localillum.database import build_world
from localillum.environment import mirror_centre
from localillum.render import render
from localillum.scenefile import load_scene
from localillum.settings import RenderSettings


def _gi(scene):
    return reference.render(scene, "gi", spp=128, seed=0, cache=False)


def test_cube_map_beats_the_local_model_and_parallax_falls_with_distance() -> None:
    scene = load_scene(scenes.path("reflection_mirror"))
    result = mirror_errors(
        scene, RenderSettings(shading="phong", tessellation=32), _gi, resolutions=(16, 64, 256)
    )
    print(result.to_dict())
    ladder = dict(result.ladder)
    assert result.pixels > 300
    assert result.no_map > 5.0 * ladder[256]
    assert max(ladder.values()) < 0.06
    errors = [value for _, value, _ in result.parallax]
    assert errors[2] < 0.7 * errors[0] and errors[1] < errors[0]
    assert result.reference_noise < 0.1 * min(errors)
    # No mip-mapping: averaging the pixel footprint (16 samples per pixel) lowers the error.
    assert result.supersampled[0] == 16 and result.supersampled[1] < 0.9 * result.local_viewer


def test_scaled_environment_keeps_the_cube_map() -> None:
    """Scaling everything but the mirror about its centre (intensities k^2) leaves the view from
    the centre unchanged: the face renders agree up to the tessellation's scale rounding."""
    from localillum.environment import render_environment

    scene = load_scene(scenes.path("reflection_mirror"))
    settings = RenderSettings(tessellation=16, environment_resolution=16)
    centre = mirror_centre(scene, 0, build_world(scene, settings))
    near = render_environment(scene, settings, centre, (0,), render)
    far = render_environment(scaled_environment(scene, 4.0, settings), settings, centre, (0,), render)
    np.testing.assert_allclose(far.faces, near.faces, rtol=1e-4, atol=1e-6)


def test_mask_leaves_out_the_silhouette_band() -> None:
    ids = np.full((5, 5), -1)
    ids[1:4, 1:4] = 0
    mask = mirror_mask(ids, 0)
    assert mask.sum() == 1 and mask[2, 2]


def test_section_has_table_and_headline(tmp_path: Path) -> None:
    config = quick_config(32).replace(gi_spp=16)
    original = load_scene(scenes.path("reflection_mirror"))
    scene = original.with_camera(width=48, height=36)
    ctx = ArtefactContext(scene, config, {}, config.chosen_for(scene), tmp_path, original)
    section = mirror_effect(ctx)
    labels = [row[0] for row in section["table"]["rows"]]
    assert labels[0].startswith("no environment map") and "non-local viewer (128)" in labels
    assert all(np.isfinite(row[1]) for row in section["table"]["rows"])
    assert "relMSE" in section["headline"]
    image = render(scene, config.chosen_for(scene))
    assert (image.shape_id == 0).any()
