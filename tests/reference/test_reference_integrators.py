"""Tests of reference.integrators (and of the BSDF plugins inside real renders).

Analytic scenes built with ``mi.load_dict``, compared with closed forms that
do not use the code under test, pixel by pixel, with tolerances from the
noise: either the exact per-pixel standard deviation of the pixel-footprint
average (delta lights: the only randomness is where in the pixel the camera
sample lands; computed from a sub-pixel grid of the closed form), or the
standard error measured by Mitsuba's ``moment`` integrator / the spread of
pixels that share one expected value. Thresholds are Sidak-corrected z values
for a family-wise false-alarm rate of 1 %.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy import interpolate
from support.closed_forms import blinn_eval, phong_eval, phong_specular_albedo, sidak_z
from support.pinhole import pixel_ray_directions, pixel_subsamples

from reference import register_plugins
from reference.variant import import_mitsuba

REPO_ROOT = Path(__file__).resolve().parents[2]
RES = 32


@pytest.fixture(scope="module")
def mi():
    mi = import_mitsuba()
    if not mi.variant().startswith(("llvm", "cuda")):
        # A Python integrator costs ~0.1 ms per sample in scalar_rgb: these
        # 32 x 32 x 64 spp renders would take minutes. The scalar path is
        # covered by test_unshadowed_runs_in_the_scalar_variant.
        pytest.skip(f"render tests need a JIT variant; {mi.variant()} is in use (see reference.variant)")
    register_plugins(mi)
    register_plugins(mi)  # idempotent
    return mi


def rgb(value):
    return {"type": "rgb", "value": value}


def sensor(mi, origin, target, up=(0.0, 1.0, 0.0), fov=40.0, width=RES, height=RES):
    return {
        "type": "perspective",
        "fov": fov,
        "to_world": mi.ScalarTransform4f().look_at(origin=list(origin), target=list(target), up=list(up)),
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            "pixel_format": "rgb",
            "rfilter": {"type": "box"},
        },
        "sampler": {"type": "independent"},
    }


def render(mi, scene_dict, spp, seed=0):
    scene = mi.load_dict(scene_dict)
    image = np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)
    bitmap = scene.sensors()[0].film().bitmap()
    names = [bitmap.struct_()[i].name for i in range(bitmap.channel_count())]
    return image, names


def moments(image, names, spp):
    """(mean, standard error of the mean) of the grey nested channel (Y) of a
    ``moment`` render."""
    m1 = image[..., names.index("nested.Y")]
    m2 = image[..., names.index("m2_nested.Y")]
    return m1, np.sqrt(np.clip(m2 - m1 * m1, 0.0, None) / spp)


def sphere_hits(origin, directions, radius=1.0):
    """Distance to the unit sphere at the origin along each ray (NaN: miss),
    and the closest-approach distance of the ray line to the centre."""
    o = np.asarray(origin, float)
    b = directions @ o
    closest = np.sqrt(np.clip(o @ o - b * b, 0.0, None))
    disc = b * b - (o @ o - radius * radius)
    t = np.where(disc >= 0, -b - np.sqrt(np.clip(disc, 0.0, None)), np.nan)
    return t, closest


def interior_pixels(origin, target, fov, radius=1.0, margin=1e-3):
    """Pixels whose whole footprint sees the sphere (all corners inside the
    convex silhouette), and pixels that entirely miss it."""
    corners = np.stack(np.meshgrid(np.arange(RES + 1.0), np.arange(RES + 1.0)), axis=-1)
    d = pixel_ray_directions(origin, target, (0, 1, 0), fov, RES, RES, corners)
    _, closest = sphere_hits(origin, d.reshape(-1, 3))
    inside = (closest < radius * (1 - margin)).reshape(RES + 1, RES + 1)
    outside = (closest > radius * (1 + margin)).reshape(RES + 1, RES + 1)

    def all4(m):
        return m[:-1, :-1] & m[1:, :-1] & m[:-1, 1:] & m[1:, 1:]

    return all4(inside), all4(outside)


# ----------------------------------------------------------- closed diffuse sphere


def closed_sphere(mi, integrator):
    return {
        "type": "scene",
        "integrator": integrator,
        "sensor": sensor(mi, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), fov=60.0),
        "sphere": {
            "type": "sphere",
            "flip_normals": True,
            "bsdf": {"type": "diffuse", "reflectance": rgb(0.5)},
        },
        "light": {"type": "point", "position": [0.0, 0.0, 0.0], "intensity": rgb(math.pi)},
    }


@pytest.mark.parametrize(
    "integrator", [{"type": "path", "max_depth": 2}, {"type": "direct"}, {"type": "unshadowed"}]
)
def test_closed_sphere_direct_light_is_one_half(mi, integrator):
    """E = I / R^2 = pi on the wall, L = rho E / pi = 0.5: no noise at all
    (the point light is sampled exactly, nothing else contributes)."""
    image, _ = render(mi, closed_sphere(mi, integrator), spp=4)
    # float32: a few ulps of 0.5.
    np.testing.assert_allclose(image, 0.5, atol=2e-6)


@pytest.mark.parametrize(("max_depth", "expected"), [(3, 0.75), (-1, 1.0)])
def test_closed_sphere_global_illumination(mi, max_depth, expected):
    """One bounce adds rho * 0.5; all bounces give 0.5 / (1 - rho) = 1."""
    spp = 64
    image, _ = render(mi, closed_sphere(mi, {"type": "path", "max_depth": max_depth}), spp=spp, seed=3)
    # Every pixel has the same expectation: the pixel spread gives the noise.
    pixels = image.reshape(-1, 3)
    mean = pixels.mean(axis=0)
    se = pixels.std(axis=0, ddof=1) / math.sqrt(len(pixels))
    print(f"closed sphere max_depth={max_depth}: {mean} +- {se} (expected {expected})")
    assert (se < 0.01).all()  # precise enough to tell 1 from e.g. 0.95
    # max_depth 3 has no noise (the bounce sees a wall of radiance exactly 0.5
    # and the diffuse sampling weight is rho): float32 rounding is the floor.
    assert (np.abs(mean - expected) <= sidak_z(3) * se + 1e-6).all()


# ------------------------------------------------------ convex sphere, environment

ENV_ORIGIN, ENV_TARGET, ENV_FOV = (0.0, 0.0, 5.0), (0.0, 0.0, 0.0), 30.0
RHO = np.array([0.2, 0.5, 0.8])
L_ENV = np.array([1.0, 2.0, 3.0])


def env_sphere(mi, integrator, bsdf=None, radiance=L_ENV):
    return {
        "type": "scene",
        "integrator": integrator,
        "sensor": sensor(mi, ENV_ORIGIN, ENV_TARGET, fov=ENV_FOV),
        "sphere": {"type": "sphere", "bsdf": bsdf or {"type": "diffuse", "reflectance": rgb(RHO.tolist())}},
        "env": {"type": "constant", "radiance": rgb(np.asarray(radiance).tolist())},
    }


def test_unshadowed_ambient_is_exactly_rho_times_environment(mi):
    image, _ = render(mi, env_sphere(mi, {"type": "unshadowed"}), spp=8)
    inside, outside = interior_pixels(ENV_ORIGIN, ENV_TARGET, ENV_FOV)
    assert inside.sum() > 200 and outside.sum() > 200
    # Diffuse BSDF sampling weight is rho: zero variance.
    np.testing.assert_allclose(image[inside], np.broadcast_to(RHO * L_ENV, image[inside].shape), rtol=1e-6)
    assert (image[outside] == 0).all()  # misses are black, as the local model draws them
    shown, _ = render(mi, env_sphere(mi, {"type": "unshadowed", "hide_emitters": False}), spp=8)
    np.testing.assert_allclose(shown[outside], np.broadcast_to(L_ENV, shown[outside].shape), rtol=1e-6)
    np.testing.assert_allclose(shown[inside], image[inside], rtol=1e-6)


def test_path_tracer_on_convex_sphere_gives_rho_times_environment(mi):
    spp = 64
    image, _ = render(mi, env_sphere(mi, {"type": "path", "max_depth": -1}), spp=spp, seed=5)
    inside, _ = interior_pixels(ENV_ORIGIN, ENV_TARGET, ENV_FOV)
    pixels = image[inside]
    mean = pixels.mean(axis=0)
    se = pixels.std(axis=0, ddof=1) / math.sqrt(len(pixels))
    print(f"convex sphere, path: {mean} +- {se} (expected {RHO * L_ENV})")
    assert (se < 0.005 * RHO * L_ENV).all()
    assert (np.abs(mean - RHO * L_ENV) <= sidak_z(3) * se).all()


def phong_albedo_table(n):
    """Cubic spline of theta -> modified-Phong specular albedo (1D quadrature)."""
    theta = np.linspace(0.0, math.pi / 2, 181)
    values = np.array([phong_specular_albedo(n, t) for t in theta])
    spline = interpolate.CubicSpline(theta, values)
    mid = 0.5 * (theta[1:] + theta[:-1])
    check = mid[::10]
    error = np.abs(spline(check) - [phong_specular_albedo(n, t) for t in check]).max()
    assert error < 1e-5, error  # the table is accurate enough for the tolerances below
    return spline


@pytest.mark.parametrize("integrator", [{"type": "unshadowed"}, {"type": "path", "max_depth": -1}])
def test_phong_sphere_in_white_furnace_matches_the_albedo(mi, integrator):
    """A convex modified-Phong sphere (k_d + k_s = 1) in a unit environment:
    each pixel is the footprint average of k_d + k_s A_s(theta_view), <= 1.
    The path tracer's MIS combines our pdf with environment sampling, so a
    pdf inconsistent with the sampling would bias it."""
    k_d, k_s, n, spp = 0.4, 0.6, 10.0, 256
    bsdf = {"type": "localillum_phong", "k_d": k_d, "k_s": k_s, "exponent": n}
    scene = env_sphere(mi, {"type": "moment", "nested": integrator}, bsdf=bsdf, radiance=[1.0, 1.0, 1.0])
    image, names = render(mi, scene, spp=spp, seed=7)
    mean, se = moments(image, names, spp)
    inside, _ = interior_pixels(ENV_ORIGIN, ENV_TARGET, ENV_FOV)
    # Expected: 8 x 8 sub-pixel grid of the closed form.
    film = pixel_subsamples(RES, RES, 8)
    d = pixel_ray_directions(ENV_ORIGIN, ENV_TARGET, (0, 1, 0), ENV_FOV, RES, RES, film)
    t, _ = sphere_hits(ENV_ORIGIN, d.reshape(-1, 3))
    p = np.asarray(ENV_ORIGIN) + t[:, None] * d.reshape(-1, 3)
    cos_view = np.clip(-np.sum(d.reshape(-1, 3) * p, axis=1), 0.0, 1.0)
    albedo = k_d + k_s * phong_albedo_table(n)(np.arccos(np.nan_to_num(cos_view, nan=1.0)))
    expected = albedo.reshape(RES, RES, -1).mean(axis=-1)
    z = (mean[inside] - expected[inside]) / se[inside]
    print(
        f"furnace sphere {integrator['type']}: max|z| {np.abs(z).max():.2f} over "
        f"{inside.sum()} px, mean residual {np.mean(mean[inside] - expected[inside]):.2e}, "
        f"median se {np.median(se[inside]):.1e}, max pixel {mean[inside].max():.4f}"
    )
    assert (se[inside] > 0).all()
    assert np.abs(z).max() <= sidak_z(int(inside.sum()))
    assert mean[inside].max() <= 1.0 + sidak_z(int(inside.sum())) * se[inside].max()


# ------------------------------------------------------------- plane, delta lights

PLANE_ORIGIN, PLANE_TARGET, PLANE_FOV = (0.5, -1.0, 4.0), (0.2, 0.1, 0.0), 40.0
LIGHT_P = np.array([0.7, -0.4, 1.2])
LIGHT_I = np.array([2.0, 4.0, 6.0])
SPOT_TARGET = np.array([0.0, 0.3, 0.0])
SPOT_CUTOFF, SPOT_BEAM = 35.0, 20.0
DIR_TRAVEL = np.array([-0.3, 0.2, -1.0]) / np.linalg.norm([-0.3, 0.2, -1.0])
DIR_E = np.array([1.5, 1.0, 0.5])


def light_dict(mi, kind):
    if kind == "point":
        return {"type": "point", "position": LIGHT_P.tolist(), "intensity": rgb(LIGHT_I.tolist())}
    if kind == "spot":
        return {
            "type": "spot",
            "intensity": rgb(LIGHT_I.tolist()),
            "cutoff_angle": SPOT_CUTOFF,
            "beam_width": SPOT_BEAM,
            "to_world": mi.ScalarTransform4f().look_at(
                origin=LIGHT_P.tolist(), target=SPOT_TARGET.tolist(), up=[0.0, 0.0, 1.0]
            ),
        }
    if kind == "directional":
        return {"type": "directional", "direction": DIR_TRAVEL.tolist(), "irradiance": rgb(DIR_E.tolist())}
    raise ValueError(kind)


BSDFS = {
    "diffuse": (
        {"type": "diffuse", "reflectance": rgb(RHO.tolist())},
        lambda wi, wo: phong_eval(wi, wo, RHO, [0.0] * 3, 1.0),
    ),
    "phong": (
        {"type": "localillum_phong", "k_d": [0.3, 0.2, 0.1], "k_s": 0.5, "exponent": 20.0},
        lambda wi, wo: phong_eval(wi, wo, [0.3, 0.2, 0.1], [0.5] * 3, 20.0),
    ),
    "blinn": (
        {"type": "localillum_blinn", "k_d": [0.3, 0.2, 0.1], "k_s": 0.5, "exponent": 50.0},
        lambda wi, wo: blinn_eval(wi, wo, [0.3, 0.2, 0.1], [0.5] * 3, 50.0),
    ),
}


def plane_scene(mi, integrator, bsdf, lights):
    scene = {
        "type": "scene",
        "integrator": integrator,
        "sensor": sensor(mi, PLANE_ORIGIN, PLANE_TARGET, fov=PLANE_FOV),
        "plane": {
            "type": "rectangle",
            "to_world": mi.ScalarTransform4f().scale([3.0, 3.0, 1.0]),
            "bsdf": BSDFS[bsdf][0],
        },
    }
    for kind in lights:
        scene[f"light_{kind}"] = light_dict(mi, kind)
    return scene


def plane_radiance(bsdf, kind, sub):
    """Closed-form radiance at ``sub`` x ``sub`` film positions per pixel:
    (RES, RES, sub^2, 3). The plane z = 0 has normal +z, so world = local."""
    film = pixel_subsamples(RES, RES, sub)
    d = pixel_ray_directions(PLANE_ORIGIN, PLANE_TARGET, (0, 1, 0), PLANE_FOV, RES, RES, film)
    d = d.reshape(-1, 3)
    t = -PLANE_ORIGIN[2] / d[:, 2]
    x = np.asarray(PLANE_ORIGIN) + t[:, None] * d
    assert (np.abs(x[:, :2]) < 3.0).all()  # the plane fills the image
    wi = -d  # towards the camera
    if kind == "directional":
        wo = np.broadcast_to(-DIR_TRAVEL, x.shape)
        weight = np.broadcast_to(DIR_E, x.shape)
    else:
        to_light = LIGHT_P - x
        dist = np.linalg.norm(to_light, axis=1)
        wo = to_light / dist[:, None]
        weight = LIGHT_I[None, :] / (dist**2)[:, None]
        if kind == "spot":
            axis = (SPOT_TARGET - LIGHT_P) / np.linalg.norm(SPOT_TARGET - LIGHT_P)
            angle = np.degrees(np.arccos(np.clip(-wo @ axis, -1.0, 1.0)))
            falloff = np.clip((SPOT_CUTOFF - angle) / (SPOT_CUTOFF - SPOT_BEAM), 0.0, 1.0)
            weight = weight * falloff[:, None]
    value = BSDFS[bsdf][1](wi, wo) * weight
    return value.reshape(RES, RES, sub * sub, 3)


PLANE_CASES = [
    ("diffuse", "point"),
    ("diffuse", "directional"),
    ("diffuse", "spot"),
    ("phong", "point"),
    ("phong", "spot"),
    ("blinn", "directional"),
]


@pytest.mark.parametrize(
    "integrator", [{"type": "unshadowed"}, {"type": "direct"}, {"type": "path", "max_depth": 2}]
)
@pytest.mark.parametrize(("bsdf", "kind"), PLANE_CASES)
def test_plane_under_a_delta_light_matches_the_closed_form(mi, integrator, bsdf, kind):
    """Diffuse: L = (rho / pi) I cos(theta) / d^2 (point), (rho / pi) E cos(theta)
    (directional), times Mitsuba's linear spot falloff; Phong / Blinn: f cos I / d^2.
    Per pixel, the expectation is the footprint average (box filter) and the
    noise the footprint standard deviation / sqrt(spp)."""
    spp = 64
    image, _ = render(mi, plane_scene(mi, integrator, bsdf, [kind]), spp=spp, seed=11)
    fine, coarse = plane_radiance(bsdf, kind, 8), plane_radiance(bsdf, kind, 4)
    expected = fine.mean(axis=2)
    sigma = fine.std(axis=2) / math.sqrt(spp)
    quadrature_error = np.abs(expected - coarse.mean(axis=2))
    float32_error = 1e-5 * np.abs(expected) + 1e-7
    allowed = sidak_z(image.size) * sigma + quadrature_error + float32_error
    excess = np.abs(image - expected) / allowed
    print(
        f"plane {bsdf}/{kind}/{integrator['type']}: max |err| "
        f"{np.abs(image - expected).max():.2e} (max pixel {expected.max():.3f}), "
        f"max |err|/allowed {excess.max():.2f}"
    )
    assert excess.max() <= 1.0


def test_unshadowed_equals_mitsuba_direct_on_an_unoccluded_plane(mi):
    """Same seed, same camera samples: with one delta light and no occluder
    Mitsuba's direct integrator and ours evaluate the same quantity."""
    for kind in ("point", "spot", "directional"):
        ours, _ = render(mi, plane_scene(mi, {"type": "unshadowed"}, "phong", [kind]), spp=4, seed=2)
        theirs, _ = render(mi, plane_scene(mi, {"type": "direct"}, "phong", [kind]), spp=4, seed=2)
        np.testing.assert_allclose(ours, theirs, rtol=1e-5, atol=1e-7)


def test_unshadowed_sums_all_lights_without_noise(mi):
    kinds = ("point", "spot", "directional")
    total, _ = render(mi, plane_scene(mi, {"type": "unshadowed"}, "phong", kinds), spp=4, seed=9)
    parts = sum(
        render(mi, plane_scene(mi, {"type": "unshadowed"}, "phong", [k]), spp=4, seed=9)[0] for k in kinds
    )
    np.testing.assert_allclose(total, parts, rtol=1e-5, atol=1e-7)


def test_unshadowed_ignores_occluders_but_path_does_not(mi):
    """A blocker between the light and the plane: the local model (unshadowed)
    still lights the plane, the direct reference casts a shadow."""

    def scene(integrator):
        d = plane_scene(mi, integrator, "diffuse", ["point"])
        d["blocker"] = {
            "type": "sphere",
            "center": (0.7 * LIGHT_P).tolist(),
            "radius": 0.2,
            "bsdf": {"type": "diffuse", "reflectance": rgb(0.0)},
        }
        return d

    ours, _ = render(mi, scene({"type": "unshadowed"}), spp=4, seed=1)
    free, _ = render(mi, plane_scene(mi, {"type": "unshadowed"}, "diffuse", ["point"]), spp=4, seed=1)
    shadowed, _ = render(mi, scene({"type": "path", "max_depth": 2}), spp=4, seed=1)
    assert (shadowed.sum(axis=-1) < 1e-6 * ours.sum(axis=-1).max()).sum() > 10  # a shadow exists
    # Outside the blocker's own pixels the unshadowed image is the free one.
    blocker_free = np.abs(ours - free).max(axis=-1) < 1e-6 * free.max()
    assert blocker_free.mean() > 0.9


def test_unshadowed_area_light_agrees_with_mitsuba_direct(mi):
    """Area light (behind the camera, so nothing occludes it): our emitter
    sampling without shadow rays and Mitsuba's direct integrator (emitter +
    BSDF sampling with MIS and shadow rays) estimate the same radiance. Per
    pixel z-test with both standard errors from ``moment``."""
    spp = 64

    def scene(integrator):
        d = plane_scene(mi, {"type": "moment", "nested": integrator}, "diffuse", [])
        d["plane"]["bsdf"] = {"type": "diffuse", "reflectance": rgb(0.5)}
        d["area"] = {
            "type": "rectangle",
            "flip_normals": True,
            "to_world": mi.ScalarTransform4f().translate([0.3, 0.0, 5.0])
            @ mi.ScalarTransform4f().scale([0.5, 0.5, 1.0]),
            "emitter": {"type": "area", "radiance": rgb(20.0)},
        }
        return d

    ours, names = render(mi, scene({"type": "unshadowed"}), spp=spp, seed=21)
    theirs, _ = render(mi, scene({"type": "direct"}), spp=spp, seed=22)
    (m_a, se_a), (m_b, se_b) = moments(ours, names, spp), moments(theirs, names, spp)
    se = np.sqrt(se_a**2 + se_b**2)
    z = (m_a - m_b) / se
    print(f"area light: mean {m_a.mean():.4f} vs direct {m_b.mean():.4f}, max|z| {np.abs(z).max():.2f}")
    assert m_a.min() > 0 and (se > 0).all()
    assert np.abs(z).max() <= sidak_z(z.size)


@pytest.mark.parametrize("height", [0.0, 1e-4])
def test_light_on_or_near_the_surface_gives_finite_pixels(mi, height):
    d = plane_scene(mi, {"type": "unshadowed"}, "phong", [])
    d["light"] = {"type": "point", "position": [0.2, 0.1, height], "intensity": rgb(1.0)}
    image, _ = render(mi, d, spp=4)
    assert np.isfinite(image).all() and (image >= 0).all()


def test_bad_parameter_is_a_clear_error(mi):
    with pytest.raises(Exception, match='"hide_emitters" has the wrong type'):
        mi.load_dict({"type": "unshadowed", "hide_emitters": "yes"})


def test_unshadowed_runs_in_the_scalar_variant():
    """Sphere with k_d = 0.25 (our Phong plugin, k_s = 0) in a constant
    environment 2 plus a point light in front: L = 0.25 * 2 + (0.25 / pi) I
    cos / d^2, rendered with scalar_rgb in a child process."""
    res, fov, spp = 4, 10.0, 4
    code = textwrap.dedent(f"""
        import json
        import numpy as np
        from reference.variant import import_mitsuba
        from reference import register_plugins
        mi = import_mitsuba("scalar_rgb")
        register_plugins(mi)
        T = mi.ScalarTransform4f
        film = {{"type": "hdrfilm", "width": {res}, "height": {res}, "pixel_format": "rgb",
                "rfilter": {{"type": "box"}}}}
        scene = mi.load_dict({{"type": "scene", "integrator": {{"type": "unshadowed"}},
            "sensor": {{"type": "perspective", "fov": {fov}, "film": film,
                       "to_world": T().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0])}},
            "sphere": {{"type": "sphere", "bsdf": {{"type": "localillum_phong", "k_d": 0.25,
                                                   "k_s": 0.0}}}},
            "env": {{"type": "constant", "radiance": {{"type": "rgb", "value": 2.0}}}},
            "light": {{"type": "point", "position": [0, 0, 3],
                       "intensity": {{"type": "rgb", "value": 1.0}}}}}})
        img = np.asarray(mi.render(scene, spp={spp}, seed=0))
        # Wide view: the corner pixels miss the sphere (scalar misses have no
        # shape; the integrator must not touch their BSDF).
        corners = []
        for hide in (True, False):
            wide = mi.load_dict({{"type": "scene",
                "integrator": {{"type": "unshadowed", "hide_emitters": hide}},
                "sensor": {{"type": "perspective", "fov": 60.0, "film": film,
                           "to_world": T().look_at(origin=[0, 0, 5], target=[0, 0, 0],
                                                   up=[0, 1, 0])}},
                "sphere": {{"type": "sphere", "bsdf": {{"type": "diffuse"}}}},
                "env": {{"type": "constant", "radiance": {{"type": "rgb", "value": 2.0}}}}}})
            corners.append(np.asarray(mi.render(wide, spp=2, seed=0))[0, 0].tolist())
        print("\\nRESULT", json.dumps({{"variant": mi.variant(), "image": img.tolist(),
                                        "corners": corners}}))
    """)
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    # Mitsuba may print a warning without a newline: take the marked line.
    out = json.loads(proc.stdout.rsplit("RESULT ", 1)[-1])
    assert out["variant"] == "scalar_rgb"
    np.testing.assert_array_equal(out["corners"], [[0.0] * 3, [2.0] * 3])
    image = np.array(out["image"])
    film = pixel_subsamples(res, res, 8)
    origin = (0.0, 0.0, 5.0)
    d = pixel_ray_directions(origin, (0, 0, 0), (0, 1, 0), fov, res, res, film).reshape(-1, 3)
    t, _ = sphere_hits(origin, d)
    assert np.isfinite(t).all()  # fov 10 deg: every sub-sample sees the sphere
    x = np.asarray(origin) + t[:, None] * d
    to_light = np.array([0.0, 0.0, 3.0]) - x
    dist = np.linalg.norm(to_light, axis=1)
    cos = np.sum(x * to_light, axis=1) / dist  # |x| = 1: x is the normal
    radiance = (0.25 * 2.0 + 0.25 / math.pi * cos / dist**2).reshape(res, res, -1)
    expected, sigma = radiance.mean(axis=-1), radiance.std(axis=-1) / math.sqrt(spp)
    allowed = sidak_z(image.size) * sigma + 1e-5
    assert (np.abs(image - expected[..., None]) <= allowed[..., None]).all()
