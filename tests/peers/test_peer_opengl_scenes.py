"""``localillum.render`` against the OpenGL peer on scenes built here as dicts (spheres, Blinn and
Phong models, fog, spots, two-sided cylinders, large floors seen from low cameras): fixed function
where it can express the model, GLSL otherwise. Interior pixels (both renderers see the same
triangle in the whole 3 x 3 neighbourhood) must agree tightly; pixels on triangle edges are
counted and printed (``pytest -s``). Self-checks of the peer against the GL lighting equation:
``test_peer_opengl.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage
from support.peer_scenes import scene_from_parts as _scene

from localillum import render
from localillum.camera import view_from_world
from localillum.database import build_world
from localillum.settings import RenderSettings
from peers import opengl

REASON = opengl.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"OpenGL peer unavailable: {REASON}")


# --------------------------------------------------------------------------------------------
# Cross-validation against localillum.render
# --------------------------------------------------------------------------------------------

SPHERES = [
    {"type": "sphere", "material": "m", "center": [-0.9, 0.0, 0.0], "radius": 0.8},
    {"type": "sphere", "material": "m", "center": [0.9, 0.2, -0.5], "radius": 0.8},
    {
        "type": "rectangle",
        "material": "floor",
        "transform": [
            {"rotate": {"axis": [1, 0, 0], "angle": -90}},
            {"scale": 3.0},
            {"translate": [0, -0.8, 0]},
        ],
    },
]
BLINN = {
    "m": {
        "k_d": [0.6, 0.5, 0.4],
        "k_a": [0.3, 0.3, 0.3],
        "k_s": [0.4, 0.4, 0.4],
        "shininess": 30.0,
        "specular": "blinn",
    },
    "floor": {"k_d": [0.4, 0.5, 0.6], "k_a": 0.2, "k_s": 0.2, "shininess": 8.0, "specular": "blinn"},
}
MODELS = {
    "m": {
        "k_d": [0.5, 0.4, 0.3],
        "k_a": 0.3,
        "k_s": [0.3, 0.3, 0.3],
        "shininess": 40.0,
        "specular": "phong",
        "normalization": "physical",
    },
    "m2": {
        "k_d": [0.3, 0.4, 0.5],
        "k_a": 0.3,
        "k_s": [0.4, 0.4, 0.4],
        "shininess": 60.0,
        "specular": "blinn",
        "normalization": "physical",
    },
    "floor": {"k_d": 0.4, "k_a": 0.2, "k_s": 0.3, "shininess": 300.0, "specular": "phong"},
}
MODEL_SHAPES = [SPHERES[0], dict(SPHERES[1], material="m2"), SPHERES[2]]
AMBIENT = {"type": "ambient", "intensity": [0.15, 0.15, 0.2]}
SUN = {"type": "directional", "direction": [-0.4, -1.0, -0.6], "intensity": [0.8, 0.75, 0.7]}
LAMP = {
    "type": "point",
    "position": [0.5, 1.5, 1.5],
    "intensity": [2.0, 1.6, 1.2],
    "attenuation": [0.3, 0.2, 0.4],
}
SPOT = {
    "type": "spot",
    "position": [-1.0, 2.0, 1.0],
    "target": [-0.5, -0.8, 0.0],
    "intensity": 4.0,
    "cutoff": 30.0,
    "exponent": 8.0,
}
CAMERA = {"origin": (0.0, 1.2, 4.5), "target": (0.0, -0.2, 0.0)}


def _coloured_points(count):
    colours = [[1.0, 0.3, 0.3], [0.3, 1.0, 0.3], [0.3, 0.3, 1.0], [1.0, 1.0, 0.4]]
    return [
        {
            "type": "point",
            "position": [2.0 * math.cos(k), 1.0 + 0.2 * k, 2.0 * math.sin(k)],
            "intensity": colours[k % 4],
            "attenuation": [1.0, 0.0, 0.3],
        }
        for k in range(count)
    ]


# name -> (scene kwargs, settings, pipeline, max interior |diff|)
CASES = {
    "sun_flat_last": (
        dict(lights=[AMBIENT, SUN], materials=BLINN),
        RenderSettings(shading="flat", flat_at="last", tessellation=16),
        "fixed",
    ),
    "lamp_flat_first_nonlocal": (
        dict(lights=[AMBIENT, LAMP], materials=BLINN),
        RenderSettings(shading="flat", flat_at="first", tessellation=16, local_viewer=False),
        "fixed",
    ),
    "flat_centroid_glsl": (
        dict(lights=[AMBIENT, SUN, LAMP], materials=BLINN),
        RenderSettings(shading="flat", tessellation=16),
        "glsl",
    ),
    "sun_lamp_gouraud": (
        dict(lights=[AMBIENT, SUN, LAMP], materials=BLINN),
        RenderSettings(shading="gouraud", tessellation=24),
        "fixed",
    ),
    "spot_gouraud_nonlocal": (
        dict(lights=[AMBIENT, SPOT], materials=BLINN),
        RenderSettings(shading="gouraud", tessellation=24, local_viewer=False),
        "fixed",
    ),
    "eight_coloured_gouraud": (
        dict(lights=[AMBIENT, *_coloured_points(7), SUN], materials=BLINN),
        RenderSettings(shading="gouraud", tessellation=16),
        "fixed",
    ),
    "twelve_lights_gouraud_glsl": (
        dict(lights=[AMBIENT, *_coloured_points(12)], materials=BLINN),
        RenderSettings(shading="gouraud", tessellation=16),
        "glsl",
    ),
    "fog_gouraud": (
        dict(
            lights=[AMBIENT, SUN, LAMP],
            materials=BLINN,
            depth_cue={"front": 3.5, "back": 7.0, "colour": [0.3, 0.35, 0.5]},
        ),
        RenderSettings(shading="gouraud", tessellation=16),
        "fixed",
    ),
    "phong_sun_lamp_spot": (
        dict(lights=[AMBIENT, SUN, LAMP, SPOT], materials=BLINN),
        RenderSettings(shading="phong", tessellation=24),
        "glsl",
    ),
    "phong_models_clamp_linear_cue": (
        dict(
            lights=[
                AMBIENT,
                dict(LAMP, clamp=True, attenuation=[0.2, 0.1, 0.1]),
                dict(SPOT, falloff="linear", exponent=0.0, beam_width=15.0),
            ],
            materials=MODELS,
            shapes=MODEL_SHAPES,
            depth_cue={"front": 3.0, "back": 8.0, "s_front": 0.9, "s_back": 0.2, "colour": [0.5, 0.5, 0.6]},
        ),
        RenderSettings(shading="phong", tessellation=24, local_viewer=False),
        "glsl",
    ),
    "area_light_fixed": (
        dict(
            lights=[
                AMBIENT,
                {
                    "type": "area",
                    "radiance": 3.0,
                    "transform": [
                        {"scale": 0.4},
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0, 2.0, 0.5]},
                    ],
                },
            ],
            materials=BLINN,
        ),
        RenderSettings(shading="gouraud", tessellation=16, area_light_samples=2),
        "fixed",
    ),
    "area_light_phong": (
        dict(
            lights=[
                AMBIENT,
                {
                    "type": "area",
                    "radiance": 3.0,
                    "transform": [
                        {"scale": 0.4},
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0, 2.0, 0.5]},
                    ],
                },
            ],
            materials=MODELS,
            shapes=MODEL_SHAPES,
        ),
        RenderSettings(shading="phong", tessellation=16, area_light_samples=3),
        "glsl",
    ),
    "gouraud_screen_linear": (
        dict(lights=[AMBIENT, LAMP], materials=BLINN),
        RenderSettings(shading="gouraud", tessellation=8, interpolation="screen"),
        "glsl",
    ),
}

BIG_FLOOR = [
    SPHERES[0],
    {
        "type": "rectangle",
        "material": "floor",
        "transform": [
            {"rotate": {"axis": [1, 0, 0], "angle": -90}},
            {"scale": 12.0},
            {"translate": [0, -0.8, 0]},
        ],
    },
]
LOW_CAMERA = {"origin": (0.3, -0.3, 3.0), "target": (-0.5, -0.5, 0.0)}
CASES.update(
    {
        # The floor's triangles cross the near plane and the image borders: homogeneous clipping.
        "near_plane_gouraud": (
            dict(lights=[AMBIENT, SUN, LAMP], materials=BLINN, shapes=BIG_FLOOR, camera=LOW_CAMERA),
            RenderSettings(shading="gouraud", tessellation=8),
            "fixed",
        ),
        "near_plane_phong_screen": (
            dict(lights=[AMBIENT, SUN, LAMP], materials=BLINN, shapes=BIG_FLOOR, camera=LOW_CAMERA),
            RenderSettings(shading="phong", tessellation=8, interpolation="screen"),
            "glsl",
        ),
        # Mesa's shininess-0 quirk: "auto" takes GLSL, which follows GL's pow(x, 0) = 1 (as ours).
        "shininess_zero_auto_glsl": (
            dict(
                lights=[AMBIENT, LAMP, SUN],
                materials={"m": dict(BLINN["m"], shininess=0.0, k_s=0.1), "floor": BLINN["floor"]},
            ),
            RenderSettings(shading="gouraud", tessellation=16),
            "glsl",
        ),
        "fog_flat_last": (
            dict(
                lights=[AMBIENT, SUN, LAMP],
                materials=BLINN,
                depth_cue={"front": 3.0, "back": 6.5, "colour": [0.6, 0.5, 0.4]},
            ),
            RenderSettings(shading="flat", flat_at="last", tessellation=16),
            "fixed",
        ),
    }
)

TWO_SIDED = {"m": dict(BLINN["m"], two_sided=True), "floor": BLINN["floor"]}
CYLINDER = [
    {"type": "cylinder", "material": "m", "p0": [0, -0.8, 0], "p1": [0, 0.6, 0], "radius": 0.9},
    SPHERES[2],
]
CASES.update(
    {
        "two_sided_gouraud": (
            dict(lights=[AMBIENT, SUN, LAMP], materials=TWO_SIDED, shapes=CYLINDER),
            RenderSettings(shading="gouraud", tessellation=24),
            "fixed",
        ),
        "two_sided_phong": (
            dict(lights=[AMBIENT, SUN, LAMP], materials=TWO_SIDED, shapes=CYLINDER),
            RenderSettings(shading="phong", tessellation=24),
            "glsl",
        ),
        "one_sided_no_culling": (
            dict(lights=[AMBIENT, SUN, LAMP], materials=BLINN, shapes=CYLINDER),
            RenderSettings(shading="gouraud", tessellation=24, culling=False),
            "fixed",
        ),
    }
)


def interior(triangle_a, triangle_b):
    """(H, W) bool: covered pixels whose 3 x 3 neighbourhood has one triangle id in both images."""
    masks = []
    for triangle in (triangle_a, triangle_b):
        lo = ndimage.minimum_filter(triangle, size=3, mode="nearest")
        hi = ndimage.maximum_filter(triangle, size=3, mode="nearest")
        masks.append((lo == triangle) & (hi == triangle) & (triangle >= 0))
    return masks[0] & masks[1] & (triangle_a == triangle_b)


def _near_clipped_faces(scene, settings):
    """(F,) bool: faces with a vertex in front of the near plane (split by homogeneous clipping)."""
    world = build_world(scene, settings)
    view = view_from_world(scene.camera)
    depth = -(world.p_world @ view[2, :3] + view[2, 3])
    return (depth[world.faces] < scene.camera.near).any(axis=1)


def compare(scene, settings, pipeline):
    """Render with both; statistics of |ours - GL| (max over channels) on interior/edge pixels.

    With screen-linear interpolation, triangles crossing the near plane follow two conventions:
    ours interpolates screen-linearly over the clipped polygon whose new vertices carry the
    (perspective-correct) attributes of the 3D clip point, as a scan-line renderer does; GL's
    'noperspective' is screen-linear over the whole projected triangle. Those pixels are counted
    separately ("near-clipped") and left out of the interior maximum.
    """
    ours = render(scene, settings)
    gl = opengl.render_opengl(scene, settings, pipeline=pipeline)
    inside = interior(ours.face, gl.face)
    difference = np.abs(ours.radiance.astype(np.float64) - gl.radiance).max(axis=-1)
    covered = (ours.face >= 0) | (gl.face >= 0)
    near_clipped = np.zeros_like(covered)
    if settings.interpolation == "screen":
        crossing = _near_clipped_faces(scene, settings)
        near_clipped = (ours.face >= 0) & crossing[np.maximum(ours.face, 0)]
    checked = inside & ~near_clipped
    edge = covered & ~inside
    return {
        "pipeline": gl.pipeline,
        "covered": int(covered.sum()),
        "interior": int(checked.sum()),
        "max_interior": float(difference[checked].max()) if checked.any() else 0.0,
        "edge": int(edge.sum()),
        "edge_differing": int((edge & ~near_clipped & (difference > 1e-4)).sum()),
        "near_clipped": int(near_clipped.sum()),
        "near_clipped_differing": int((near_clipped & (difference > 1e-4)).sum()),
        "differing_elsewhere": int((~near_clipped & covered & (difference > 1e-4)).sum()),
        "id_mismatch": int((ours.face != gl.face).sum()),
        "depth_interior": float(
            np.abs(ours.depth[checked] - gl.depth[checked]).max() / gl.depth[checked].max()
        )
        if checked.any()
        else 0.0,
        "peak": float(gl.radiance.max()),
    }


@pytest.mark.parametrize("name", list(CASES))
def test_render_agrees_with_opengl(name):
    kwargs, settings, pipeline = CASES[name]
    kwargs = dict(kwargs)
    shapes = kwargs.pop("shapes", SPHERES)
    camera = kwargs.pop("camera", CAMERA)
    scene = _scene(shapes, width=96, height=72, **camera, **kwargs)
    result = compare(scene, settings, "auto")
    extra = (
        f", near-clipped screen-linear px {result['near_clipped']} (differing "
        f"{result['near_clipped_differing']})"
        if result["near_clipped"]
        else ""
    )
    print(
        f"\n{name:30s} {result['pipeline']:5s} max interior |diff| {result['max_interior']:.1e} "
        f"({result['interior']} px); edge px {result['edge']}, differing > 1e-4: "
        f"{result['edge_differing']}; triangle-id mismatches {result['id_mismatch']}; "
        f"depth rel {result['depth_interior']:.0e}; peak {result['peak']:.2f}{extra}"
    )
    assert result["pipeline"] == pipeline
    assert result["interior"] > 1000
    assert result["max_interior"] <= 1e-4
    assert np.isfinite(result["peak"])
    assert result["depth_interior"] < 1e-5
    # Edge pixels: both renderers use a top-left rule on 1/256-pixel snapped positions, so the
    # only disagreements are pixel centres within rounding of a shared edge (ours snaps float64
    # positions, llvmpipe float32 ones): a handful per image, not whole edges.
    assert result["id_mismatch"] <= max(3, result["covered"] // 1000)
    assert result["differing_elsewhere"] <= max(3, result["covered"] // 1000)
