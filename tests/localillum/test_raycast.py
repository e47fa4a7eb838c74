"""The vertex-visibility ray cast (``localillum.raycast``) against the per-point segment test in
``tests/support/oracle.py``: random occluders above a floor, point and directional lights, own
faces skipped, emitters never casting, empty inputs."""

import numpy as np
import pytest
from support.oracle import segment_visibility_oracle

from localillum import RenderSettings, parse_scene
from localillum.database import build_world
from localillum.lights import expand_lights
from localillum.raycast import ray_visibility


def occluder_scene(seed, light):
    rng = np.random.default_rng(seed)
    shapes = [
        {
            "type": "rectangle",
            "material": "m",
            "transform": [{"scale": [3.0, 3.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
        }
    ]
    for _ in range(4):
        kind = rng.choice(["sphere", "box", "disk"])
        centre = [float(rng.uniform(-1.5, 1.5)), float(rng.uniform(0.4, 1.5)), float(rng.uniform(-1.5, 1.5))]
        if kind == "sphere":
            shapes.append(
                {"type": "sphere", "material": "m", "center": centre, "radius": float(rng.uniform(0.2, 0.5))}
            )
        else:
            shapes.append(
                {
                    "type": str(kind),
                    "material": "m",
                    "transform": [
                        {"scale": float(rng.uniform(0.2, 0.5))},
                        {
                            "rotate": {
                                "axis": rng.normal(size=3).tolist(),
                                "angle": float(rng.uniform(0, 180)),
                            }
                        },
                        {"translate": centre},
                    ],
                }
            )
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 5.0, 4.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 45,
                "width": 32,
                "height": 24,
            },
            "materials": {"m": {"k_d": 0.5}},
            "shapes": shapes,
            "lights": [light],
        }
    )


LIGHTS = [
    {"type": "point", "position": [0.3, 3.0, 0.2], "intensity": 1.0},
    {"type": "point", "position": [-2.0, 1.2, 1.0], "intensity": 1.0},
    {"type": "directional", "direction": [0.3, -1.0, -0.2], "intensity": 1.0},
]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("light_index", range(len(LIGHTS)))
def test_visibility_matches_the_segment_oracle(seed, light_index):
    scene = occluder_scene(seed, LIGHTS[light_index])
    settings = RenderSettings(tessellation=8)
    world = build_world(scene, settings)
    (light,) = expand_lights(scene, settings)
    # Points just above the floor and the occluders' own vertices pushed off their surface, so that
    # no segment starts on a triangle (where the two tests' tolerances differ).
    rng = np.random.default_rng(seed)
    floor = np.column_stack([rng.uniform(-3, 3, 400), np.full(400, 1e-3), rng.uniform(-3, 3, 400)])
    lifted = world.p_world + 1e-3 * world.n_world
    points = np.vstack([floor, lifted])
    if light.kind == "directional":
        far = -np.asarray(light.direction) / np.linalg.norm(light.direction) * 50.0  # past the scene
        expected = segment_visibility_oracle(world, points, points + far)
    else:
        expected = segment_visibility_oracle(world, points, np.asarray(light.position))
    got = ray_visibility(world, light, points, block=997)  # several blocks
    assert (~expected).sum() >= 5 and expected.sum() >= 5  # shadowed and lit points both present
    np.testing.assert_array_equal(got, expected)


def test_own_faces_are_skipped_and_blocks_do_not_matter():
    scene = occluder_scene(3, LIGHTS[0])
    settings = RenderSettings(tessellation=8)
    world = build_world(scene, settings)
    (light,) = expand_lights(scene, settings)
    ids = np.arange(world.p_world.shape[0])
    whole = ray_visibility(world, light, world.p_world, skip_vertex=ids)
    blocked = ray_visibility(world, light, world.p_world, skip_vertex=ids, block=101)
    np.testing.assert_array_equal(whole, blocked)
    # A sphere's vertex facing the light is lit unless another shape is in the way: its own
    # faces (which the segment starts on) never shadow it.
    facing = np.einsum("ij,ij->i", world.n_world, np.asarray(light.position) - world.p_world) > 0
    lifted = world.p_world + 1e-3 * world.n_world
    free = segment_visibility_oracle(world, lifted[facing], np.asarray(light.position))
    np.testing.assert_array_equal(whole[facing][free], True)


def test_emitters_do_not_cast_and_empty_inputs():
    scene = parse_scene(
        {
            "camera": {
                "origin": [0.0, 5.0, 4.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 45,
                "width": 16,
                "height": 16,
            },
            "materials": {"m": {"k_d": 0.5}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"scale": [3.0, 3.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                }
            ],
            "lights": [
                {
                    "type": "area",
                    "radiance": 1.0,
                    "transform": [
                        {"scale": 0.5},
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0, 2, 0]},
                    ],
                }
            ],
        }
    )
    settings = RenderSettings(area_light_samples=2)
    world = build_world(scene, settings)
    lights = expand_lights(scene, settings)
    points = np.array([[0.0, 1e-3, 0.0], [1.0, 1e-3, -1.0]])
    for light in lights:  # the emitting rectangle sits on every segment's end: never a caster
        np.testing.assert_array_equal(ray_visibility(world, light, points), True)
    assert ray_visibility(world, lights[0], np.zeros((0, 3))).shape == (0,)
