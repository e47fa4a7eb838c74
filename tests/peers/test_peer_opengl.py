"""The OpenGL peer (``peers.opengl``) against closed forms, and ``localillum.render`` against GL.

Two kinds of checks:

* Self-checks of the peer that do not use our rasterizer: GL's output on planes compared with the
  GL lighting equation (GL 2.1 section 2.14.1, written out again below in NumPy, independent of
  ``localillum.illumination``) at exact ray-plane intersection points (pixel centres unprojected
  onto the known plane), with exact barycentrics for Gouraud interpolation.
* Cross-validation: the same scenes (built here as dicts) rendered by ``localillum.render`` and by
  GL (fixed function where it can express the model, GLSL otherwise). Interior pixels (both
  renderers see the same triangle in the whole 3 x 3 neighbourhood) must agree tightly; pixels on
  triangle edges (fill-rule and sub-pixel differences) are counted and printed (``pytest -s``).

Runs on Mesa's llvmpipe through OSMesa (Debian ``libosmesa6`` + PyOpenGL); skipped only when they
cannot be loaded.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.peer_scenes import scene_from_parts as _scene
from support.pinhole import camera_directions, pixel_centres

from localillum.camera import view_from_world
from localillum.database import build_world
from localillum.settings import RenderSettings
from peers import opengl

REASON = opengl.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"OpenGL peer unavailable: {REASON}")


# --------------------------------------------------------------------------------------------
# Scene building and an independent closed form of the GL lighting equation
# --------------------------------------------------------------------------------------------


def _quad(size=2.0, material="m", z=0.0, angle=0.0):
    """A square of side 2*size in the plane z (rotated about x by ``angle`` degrees)."""
    ops = [{"scale": [size, size, 1.0]}, {"translate": [0.0, 0.0, z]}]
    if angle:
        ops.insert(1, {"rotate": {"axis": [1.0, 0.0, 0.0], "angle": angle}})
    return {"type": "rectangle", "material": material, "transform": ops}


def _gl_equation(p, n, v, k_a, k_d, k_s, shininess, ambient, lights):
    """GL 2.1 eq. 2.1 (emission 0, light ambient 0, single colour) at points p (N, 3), world.

    lights: list of dicts with "kind" in {directional, point}, "intensity", "direction" (travel
    direction) or "position", "attenuation", optional "spot" = (axis, exponent, cutoff_deg).
    """
    colour = np.tile(np.asarray(k_a) * ambient, (p.shape[0], 1))
    for light in lights:
        if light["kind"] == "directional":
            direction = np.asarray(light["direction"], dtype=np.float64)
            l = np.broadcast_to(-direction / np.linalg.norm(direction), p.shape)
            att = np.ones(p.shape[0])
        else:
            to_light = np.asarray(light["position"]) - p
            d = np.linalg.norm(to_light, axis=1)
            l = to_light / d[:, None]
            c1, c2, c3 = light.get("attenuation", (0.0, 0.0, 1.0))
            att = 1.0 / (c1 + c2 * d + c3 * d * d)
            if "spot" in light:
                axis, exponent, cutoff = light["spot"]
                cos_theta = (-l) @ (np.asarray(axis) / np.linalg.norm(axis))
                att = att * np.where(
                    cos_theta >= math.cos(math.radians(cutoff)), np.maximum(cos_theta, 0.0) ** exponent, 0.0
                )
        n_dot_l = np.einsum("ij,ij->i", n, l)
        h = l + v
        h = h / np.linalg.norm(h, axis=1)[:, None]
        n_dot_h = np.maximum(np.einsum("ij,ij->i", n, h), 0.0)
        lit = n_dot_l > 0
        term = np.maximum(n_dot_l, 0.0)[:, None] * k_d + np.where(lit, n_dot_h**shininess, 0.0)[:, None] * k_s
        colour += att[:, None] * term * np.asarray(light["intensity"])
    return colour


def _pixel_rays(camera):
    """(H, W, 3) unit world directions through the pixel centres (row 0 at the top)."""
    return camera_directions(camera, pixel_centres(camera.width, camera.height))


def _hit_plane(camera, point, normal):
    """World points (H, W, 3) where the pixel rays meet the plane through ``point``."""
    rays = _pixel_rays(camera)
    t = (np.asarray(point) - camera.origin) @ normal / (rays @ normal)
    return camera.origin + t[..., None] * rays


def _barycentric(q, a, b, c):
    """Barycentrics (..., 3) of points q (..., 3) in the triangle a, b, c (all in one plane)."""
    normal = np.cross(b - a, c - a)

    def area(u, v_, w):
        return np.cross(v_ - u, w - u) @ normal

    total = area(a, b, c)
    return np.stack([area(q, b, c), area(a, q, c), area(a, b, q)], axis=-1) / total


# --------------------------------------------------------------------------------------------
# Self-checks of the peer (no localillum.render involved)
# --------------------------------------------------------------------------------------------

MATERIAL = {
    "k_a": np.array([0.3] * 3),
    "k_d": np.array([0.6, 0.5, 0.4]),
    "k_s": np.array([0.4] * 3),
    "shininess": 20.0,
}
LIGHTS = [
    {"type": "ambient", "intensity": 0.2},
    {"type": "directional", "direction": [-0.3, -0.4, -1.0], "intensity": [0.9, 0.8, 0.7]},
    {"type": "point", "position": [0.7, 0.5, 1.2], "intensity": 2.5, "attenuation": [0.5, 0.3, 0.8]},
    {
        "type": "spot",
        "position": [-0.8, 0.0, 2.0],
        "target": [-0.6, -0.2, 0.0],
        "intensity": 3.0,
        "cutoff": 35.0,
        "exponent": 4.0,
    },
]


def _closed_form_lights(scene):
    lights = []
    for light in scene.lights:
        if light.kind == "directional":
            lights.append({"kind": "directional", "direction": light.direction, "intensity": light.intensity})
        elif light.kind in ("point", "spot"):
            entry = {
                "kind": "point",
                "position": light.position,
                "intensity": light.intensity,
                "attenuation": light.attenuation,
            }
            if light.kind == "spot":
                entry["spot"] = (light.direction, light.exponent, light.cutoff)
            lights.append(entry)
    return lights


def _plane_case(local_viewer):
    # tessellation 4: the rectangle is 2 triangles; the camera looks at it obliquely.
    scene = _scene([_quad(1.5)], LIGHTS, origin=(0.3, -1.5, 3.5), width=48, height=40)
    return scene, RenderSettings(tessellation=4, local_viewer=local_viewer)


def _view_vectors(scene, q, local_viewer):
    camera = scene.camera
    if local_viewer:
        v = camera.origin - q
        return v / np.linalg.norm(v, axis=-1, keepdims=True)
    forward = (camera.target - camera.origin) / np.linalg.norm(camera.target - camera.origin)
    return np.broadcast_to(-forward, q.shape)


@pytest.mark.parametrize("local_viewer", [True, False])
def test_fixed_gouraud_matches_gl_equation_with_exact_barycentrics(local_viewer):
    scene, settings = _plane_case(local_viewer)
    image = opengl.render_opengl(scene, settings.replace(shading="gouraud"), pipeline="fixed")
    assert image.pipeline == "fixed"
    world = build_world(scene, settings)
    v_vertex = _view_vectors(scene, world.p_world, local_viewer)
    vertex_colour = _gl_equation(
        world.p_world,
        world.n_world,
        v_vertex,
        **MATERIAL,
        ambient=scene.ambient,
        lights=_closed_form_lights(scene),
    )
    q = _hit_plane(scene.camera, [0.0, 0.0, 0.0], np.array([0.0, 0.0, 1.0]))
    covered = image.face >= 0
    assert covered.sum() > 500
    expected = np.zeros_like(q)
    for face_id in np.unique(image.face[covered]):
        where = image.face == face_id
        a, b, c = (world.p_world[k] for k in world.faces[face_id])
        bary = _barycentric(q[where], a, b, c)
        expected[where] = bary @ vertex_colour[world.faces[face_id]]
    error = np.abs(image.radiance[covered] - expected[covered]).max()
    print(f"\nfixed Gouraud vs closed form (local_viewer={local_viewer}): max |diff| {error:.2e}")
    assert error < 1e-5
    # The point/spot lights make the plane's colour vary; the check is not vacuous.
    assert np.ptp(image.radiance[covered]) > 0.3


@pytest.mark.parametrize("local_viewer", [True, False])
def test_glsl_phong_matches_gl_equation_per_pixel(local_viewer):
    scene, settings = _plane_case(local_viewer)
    image = opengl.render_opengl(scene, settings.replace(shading="phong"))
    assert image.pipeline == "glsl"
    q = _hit_plane(scene.camera, [0.0, 0.0, 0.0], np.array([0.0, 0.0, 1.0]))
    covered = image.face >= 0
    n = np.tile([0.0, 0.0, 1.0], (int(covered.sum()), 1))
    expected = _gl_equation(
        q[covered],
        n,
        _view_vectors(scene, q[covered], local_viewer),
        **MATERIAL,
        ambient=scene.ambient,
        lights=_closed_form_lights(scene),
    )
    # The Warn spot's cutoff is a discontinuity: skip the pixels next to it.
    light = scene.lights[3]
    to_light = light.position - q[covered]
    cos_theta = -(to_light / np.linalg.norm(to_light, axis=1)[:, None]) @ light.direction
    away = np.abs(cos_theta - math.cos(math.radians(light.cutoff))) > 2e-3
    error = np.abs(image.radiance[covered] - expected)[away].max()
    print(
        f"\nGLSL Phong vs closed form (local_viewer={local_viewer}): max |diff| {error:.2e}, "
        f"{int((~away).sum())} cutoff-ring pixels skipped"
    )
    assert error < 1e-5
    depth_expected = -(
        q[covered] @ view_from_world(scene.camera)[2, :3] + view_from_world(scene.camera)[2, 3]
    )
    assert np.abs(image.depth[covered] - depth_expected).max() < 1e-5 * depth_expected.max()
    assert np.all(np.isinf(image.depth[~covered]))


@pytest.mark.parametrize(("flat_at", "corner"), [("first", 0), ("last", 2)])
def test_fixed_flat_lights_the_provoking_vertex(flat_at, corner):
    scene, settings = _plane_case(True)
    settings = settings.replace(shading="flat", flat_at=flat_at)
    image = opengl.render_opengl(scene, settings, pipeline="fixed")
    world = build_world(scene, settings)
    vertex = world.faces[:, corner]
    p = world.p_world[vertex]
    expected = _gl_equation(
        p,
        world.n_world[vertex],
        _view_vectors(scene, p, True),
        **MATERIAL,
        ambient=scene.ambient,
        lights=_closed_form_lights(scene),
    )
    covered = image.face >= 0
    error = np.abs(image.radiance[covered] - expected[image.face[covered]]).max()
    assert error < 1e-5
    # GLSL's flat path (per-corner lit point) agrees with fixed function's provoking vertex.
    glsl = opengl.render_opengl(scene, settings, pipeline="glsl")
    assert np.array_equal(glsl.face, image.face)
    assert np.abs(glsl.radiance - image.radiance).max() < 1e-5


def test_linear_fog_is_depth_cue_with_view_depth():
    # A tilted plane lit by a directional light only: constant colour, so the fog factor is
    # read off directly: C = f C0 + (1 - f) C_fog with f = clamp((back - d) / (back - front)).
    lights = [
        {"type": "ambient", "intensity": 0.1},
        {"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": 1.0},
    ]
    cue = {"front": 3.5, "back": 7.0, "colour": [0.2, 0.4, 0.9]}
    scene = _scene(
        [_quad(3.0, angle=-70.0)],
        lights,
        origin=(0.0, 0.5, 5.0),
        depth_cue=cue,
        materials={"m": {"k_d": 0.7, "k_a": 0.5}},
    )
    settings = RenderSettings(shading="flat", flat_at="last", tessellation=4)
    image = opengl.render_opengl(scene, settings, pipeline="fixed")
    covered = image.face >= 0
    n = np.array([0.0, math.sin(math.radians(70.0)), math.cos(math.radians(70.0))])
    colour = 0.5 * 0.1 + 0.7 * 1.0 * n[2]
    f = np.clip((cue["back"] - image.depth) / (cue["back"] - cue["front"]), 0.0, 1.0)
    expected = f[..., None] * colour + (1.0 - f[..., None]) * np.array(cue["colour"])
    error = np.abs(image.radiance - expected)[covered].max()
    assert error < 1e-5
    assert f[covered].min() < 0.05 and f[covered].max() > 0.95  # both ends of the ramp are seen
    glsl = opengl.render_opengl(scene, settings, pipeline="glsl")
    assert np.abs(glsl.radiance - image.radiance)[covered].max() < 1e-5


def test_hdr_output_is_not_clamped_and_background_is_kept():
    lights = [{"type": "point", "position": [0.0, 0.0, 0.6], "intensity": 4.0}]
    background = [0.05, 1.5, 0.25]
    scene = _scene([_quad(0.8)], lights, background=background)
    image = opengl.render_opengl(scene, RenderSettings(shading="gouraud", tessellation=16))
    covered = image.face >= 0
    assert image.radiance[covered].max() > 5.0  # k_d I_p / d^2 + specular near the light
    np.testing.assert_allclose(
        image.radiance[~covered], np.broadcast_to(background, (int((~covered).sum()), 3)), atol=1e-7
    )
    assert image.radiance.dtype == np.float32 and image.radiance.shape == (48, 64, 3)
    assert image.depth.dtype == np.float32 and image.face.dtype == np.int32
    assert np.all(np.isfinite(image.radiance))


def test_hdr_ambient_and_fog_colour_are_not_clamped_by_fixed_function():
    lights = [{"type": "ambient", "intensity": 3.0}]
    cue = {"front": 3.5, "back": 7.0, "colour": [2.0, 3.0, 0.5]}
    scene = _scene(
        [_quad(3.0, angle=-70.0)],
        lights,
        origin=(0.0, 0.5, 5.0),
        depth_cue=cue,
        materials={"m": {"k_d": 0.7, "k_a": 0.5}},
    )
    settings = RenderSettings(shading="gouraud", tessellation=4)
    fixed = opengl.render_opengl(scene, settings, pipeline="fixed")
    covered = fixed.face >= 0
    f = np.clip((cue["back"] - fixed.depth) / (cue["back"] - cue["front"]), 0.0, 1.0)[covered]
    expected = f[:, None] * 1.5 + (1.0 - f[:, None]) * np.array(cue["colour"])
    assert np.abs(fixed.radiance[covered] - expected).max() < 1e-5
    assert fixed.radiance[covered].max() > 2.9


@pytest.mark.parametrize("shading", ["flat", "gouraud"])
def test_glsl_vertex_lighting_agrees_with_fixed_function(shading):
    # GL against GL: our GLSL program (specialised per light kind) and Mesa's fixed function.
    lights = [
        *LIGHTS,
        {
            "type": "area",
            "radiance": 2.0,
            "transform": [
                {"scale": 0.3},
                {"rotate": {"axis": [1, 0, 0], "angle": 180}},
                {"translate": [0, 0, 1.5]},
            ],
        },
    ]
    scene = _scene(
        [_quad(1.5), {"type": "sphere", "material": "m", "center": [0.4, 0.3, 0.5], "radius": 0.4}],
        lights,
        origin=(0.3, -1.5, 3.5),
        depth_cue={"front": 3.0, "back": 5.0, "colour": [0.2, 0.2, 0.3]},
    )
    settings = RenderSettings(
        shading=shading, flat_at="first", tessellation=16, area_light_samples=2, local_viewer=False
    )
    fixed = opengl.render_opengl(scene, settings, pipeline="fixed")
    glsl = opengl.render_opengl(scene, settings, pipeline="glsl")
    assert (fixed.pipeline, glsl.pipeline) == ("fixed", "glsl")
    assert np.array_equal(fixed.face, glsl.face)
    assert np.abs(fixed.radiance - glsl.radiance).max() < 1e-5


def test_glsl_light_count_is_bounded_by_the_uniform_budget():
    area = {"type": "area", "radiance": 1.0, "transform": [{"translate": [0, 0, 2]}]}
    scene = _scene([_quad()], [area])
    with pytest.raises(opengl.GLUnsupported, match="uniform budget"):
        opengl.render_opengl(scene, RenderSettings(area_light_samples=30))


def test_culling_and_two_sided_lighting():
    lights = [{"type": "directional", "direction": [0.0, 0.0, 1.0], "intensity": 1.0}]
    # The quad faces +z: seen from z = -5 it shows its back; the light shines on the back.
    materials = {"one": {"k_d": 0.5, "k_a": 0.0}, "two": {"k_d": 0.5, "k_a": 0.0, "two_sided": True}}
    for material, culling, expect_covered, expect_lit in [
        ("one", True, False, False),
        ("one", False, True, False),
        ("two", True, True, True),
    ]:
        scene = _scene([_quad(1.0, material=material)], lights, materials, origin=(0.0, 0.0, -5.0))
        image = opengl.render_opengl(
            scene, RenderSettings(shading="gouraud", tessellation=4, culling=culling)
        )
        covered = image.face >= 0
        assert covered.any() == expect_covered, (material, culling)
        if expect_covered:
            expected = 0.5 if expect_lit else 0.0
            np.testing.assert_allclose(image.radiance[covered], expected, atol=1e-6)


def test_fixed_pipeline_refuses_what_it_cannot_express():
    lights = [
        {"type": "point", "position": [0, 0, 2], "intensity": 1.0, "clamp": True},
        {"type": "spot", "position": [0, 0, 2], "target": [0, 0, 0], "intensity": 1.0, "falloff": "linear"},
    ]
    materials = {"m": {"k_d": 0.5, "k_s": 0.3, "shininess": 500.0, "specular": "phong"}}
    scene = _scene(
        [_quad()], lights, materials, depth_cue={"front": 1.0, "back": 9.0, "s_front": 0.8, "s_back": 0.1}
    )
    settings = RenderSettings(shading="gouraud", tessellation=4)
    reasons = opengl.fixed_function_limits(scene, settings)
    text = " | ".join(reasons)
    for needle in ("clamp", "linear", "shininess 500", "N.H", "s_front"):
        assert needle in text, needle
    with pytest.raises(opengl.GLUnsupported, match="clamp"):
        opengl.render_opengl(scene, settings, pipeline="fixed")
    assert opengl.render_opengl(scene, settings).pipeline == "glsl"
    nine = _scene(
        [_quad()], [{"type": "point", "position": [0, 0, 1 + k], "intensity": 1.0} for k in range(9)]
    )
    assert any("GL_MAX_LIGHTS" in r for r in opengl.fixed_function_limits(nine, settings))
    with pytest.raises(ValueError, match="pipeline"):
        opengl.render_opengl(scene, settings, pipeline="vulkan")


def test_mesa_shininess_zero_quirk_is_real_and_avoided():
    """Mesa's fixed function computes (n.h)^0 as (n.l)^(n.l)-like values with positional lights
    (docs/FACTS.md); GL's own rule is pow(x, 0) = 1. "auto" routes shininess 0 to GLSL."""
    # Attenuation 1/0.5 = 2: Mesa takes its exact path when the attenuation is trivially 1.
    lights = [
        {"type": "point", "position": [0.3, 0.2, 1.5], "intensity": 1.0, "attenuation": [0.5, 0.0, 0.0]}
    ]
    materials = {"m": {"k_d": 0.0, "k_a": 0.0, "k_s": 0.5, "shininess": 0.0, "specular": "blinn"}}
    scene = _scene([_quad(1.0)], lights, materials)
    settings = RenderSettings(shading="gouraud", tessellation=8)
    fixed = opengl.render_opengl(scene, settings, pipeline="fixed")
    auto = opengl.render_opengl(scene, settings)
    covered = auto.face >= 0
    assert auto.pipeline == "glsl"
    # GL rule: f_att k_s I_p * 1 wherever n.l > 0 (the whole quad faces the light).
    np.testing.assert_allclose(auto.radiance[covered], 1.0, atol=1e-6)
    quirk = np.abs(fixed.radiance[covered] - 1.0).max()
    print(f"\nMesa shininess-0 quirk: fixed-function deviates by up to {quirk:.3f} from k_s I_p")
    assert quirk > 1e-3


def test_zero_size_and_empty_scene():
    scene = _scene([], [{"type": "ambient", "intensity": 1.0}], background=[0.1, 0.2, 0.3])
    image = opengl.render_opengl(scene, RenderSettings())
    assert np.all(image.face == -1) and np.all(np.isinf(image.depth))
    np.testing.assert_allclose(image.radiance, np.broadcast_to([0.1, 0.2, 0.3], (48, 64, 3)), atol=1e-7)
