"""``localillum.shadow_frames`` gives the matrices ``shadows.build_shadowing`` renders, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from localillum import load_scene, scenes
from localillum.database import build_world
from localillum.lights import expand_lights
from localillum.settings import RenderSettings
from localillum.shadow_frames import shadowing_frames
from localillum.shadows import build_shadowing

# Scenes whose lights cover every kind of map: directional (orthographic), spot (perspective),
# point (cube), area samples (hemicubes with a skipped face).
SCENES = ("lights_directional", "lights_spot", "lights_point", "lights_area", "cornell_box", "depth_cueing")


@pytest.mark.parametrize("name", SCENES)
def test_frames_equal_the_rendered_maps(name):
    scene = load_scene(scenes.path(name))
    settings = RenderSettings(
        shading="phong",
        tessellation=8,
        shadows="map",
        shadow_map_resolution=32,
        shadow_pcf=3,
        area_light_samples=2,
    )
    world = build_world(scene, settings)
    lights = expand_lights(scene, settings)
    # A receiver set that leaves some cube faces unreached: the faces of the first shape only.
    visible = np.flatnonzero(world.face_shape == 0)
    shadowing = build_shadowing(world, lights, settings, visible)
    frames = shadowing_frames(world, lights, settings, visible)
    assert shadowing is not None and len(frames) == len(shadowing.maps)
    compared = 0
    for rendered, frame in zip(shadowing.maps, frames, strict=True):
        assert rendered.kind == frame.kind
        np.testing.assert_array_equal(rendered.cube_from_world, frame.cube_from_world)
        assert len(rendered.views) == len(frame.views)
        for view, mine in zip(rendered.views, frame.views, strict=True):
            assert (view is None) == (mine is None)
            if view is None:
                continue
            compared += 1
            assert view.projection == mine.projection
            for key in ("view_from_world", "clip_from_view", "raster_from_world"):
                np.testing.assert_array_equal(getattr(view, key), getattr(mine, key), err_msg=key)
            assert (view.width, view.height, view.near, view.far) == (
                mine.width,
                mine.height,
                mine.near,
                mine.far,
            )
    assert compared >= 1
