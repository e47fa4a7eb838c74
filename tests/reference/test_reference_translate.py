"""Tests of reference.translate against Mitsuba itself (no mocks).

Closed forms used here are independent of the code under test: the pinhole ray of docs/FACTS.md
("Camera": look_at frame (left, up', forward), pixel (i, j) centred at +0.5, row 0 at the top),
the ray-plane intersection, and L = (rho / pi) E for a Lambert surface with E = I cos(theta) / d^2
(point, spot), E = E_0 cos(theta) (directional) and L = rho L_env (constant environment).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from support.pinhole import film_directions, pixel_subsamples, tan_half_fov

from comparison.measures.metrics import mitsuba_variance_floor, z_test
from localillum.camera import project_points
from localillum.database import build_world
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings
from reference.mapping import Mapping, MappingEntry
from reference.render import render_reference
from reference.translate import FALLBACK_TESSELLATION, INTEGRATORS, mitsuba_scene, scene_dict


def pinhole_directions(camera: dict, width: int, height: int, sub: int) -> np.ndarray:
    """(H, W, sub*sub, 3) unit world ray directions at a sub x sub grid of points per pixel.

    Mitsuba's pinhole (docs/FACTS.md), written once in tests/support/pinhole.py: forward
    f = normalize(target - origin), left = normalize(up x f), up' = f x left; film point (x, y) in
    pixels maps to the local direction (-(2x/W - 1) tan_x, -(2y/H - 1) tan_y, 1) in (left, up', f).
    """
    tan_x, tan_y = tan_half_fov(camera["fov"], camera.get("fov_axis", "x"), width, height)
    return film_directions(
        camera["origin"],
        camera["target"],
        camera.get("up", [0.0, 1.0, 0.0]),
        tan_x,
        tan_y,
        width,
        height,
        pixel_subsamples(width, height, sub),
    )


def plane_closed_form(camera: dict, width: int, height: int, point, normal, radiance_at, sub=16):
    """Pixel-area average of radiance_at(p (..., 3)) over a plane seen through each pixel.

    Returns (L (H, W) mean over the sub-samples, 0 where the ray misses the plane's front,
    hit fraction (H, W)).
    """
    d = pinhole_directions(camera, width, height, sub)
    o = np.array(camera["origin"], float)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    denom = d @ n
    t = ((np.asarray(point, float) - o) @ n) / np.where(denom != 0, denom, 1.0)
    p = o + t[..., None] * d
    hit = (t > 0) & (denom < 0)
    L = np.where(hit, radiance_at(p), 0.0)
    return L.mean(axis=-1), hit.mean(axis=-1)


CAMERA = {"origin": [0.0, 0.6, 4.0], "target": [0.0, 0.0, 0.0], "fov": 40.0, "width": 32, "height": 32}
PLANE_NORMAL = np.array([0.0, math.sin(math.radians(25.0)), math.cos(math.radians(25.0))])


def plane_scene(lights, k_d=0.6, camera=CAMERA, **extra) -> dict:
    return {
        "camera": dict(camera),
        "materials": {"lambert": {"k_d": k_d, "normalization": "physical"}},
        "shapes": [
            {
                "type": "rectangle",
                "material": "lambert",
                "transform": [{"scale": 4.0}, {"rotate": {"axis": [1, 0, 0], "angle": -25.0}}],
            }
        ],
        "lights": lights,
        **extra,
    }


def assert_matches_closed_form(reference, expected, label, rel_floor=1e-3):
    """Mitsuba-style z-test of the reference against a closed form, plus a relative bound."""
    expected3 = np.repeat(expected[..., None], 3, axis=-1)
    result = z_test(
        image_true=reference.radiance,
        image_test=expected3,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(reference.spp),
    )
    scale = float(expected.max())
    worst = float(np.abs(reference.radiance - expected3).max())
    print(f"{label}: {result.summary()}; max |ref - closed form| = {worst:.3g} (peak {scale:.3g})")
    assert result.passed, f"{label}: {result.summary()}"
    # A wrong factor (pi, 1/c3, E vs I) would pass no z-test anyway; this bounds the worst pixel.
    assert worst <= 0.05 * scale + rel_floor, label


# --------------------------------------------------------------------------- camera alignment


AXES = [("x", 48, 32), ("y", 48, 32), ("smaller", 32, 48), ("larger", 32, 48)]


def _camera(fov_axis, width, height):
    return {
        "origin": [0.4, 0.3, 5.0],
        "target": [0.1, -0.2, 0.0],
        "up": [0.15, 1.0, 0.0],
        "fov": 35.0,
        "fov_axis": fov_axis,
        "width": width,
        "height": height,
    }


@pytest.mark.parametrize(("fov_axis", "width", "height"), AXES)
def test_mitsuba_centre_rays_hit_what_the_rasterizer_projects_to_pixel_centres(fov_axis, width, height):
    from reference.render import render_aovs

    raw = {
        "camera": _camera(fov_axis, width, height),
        "materials": {"white": {"k_d": 1.0}},
        "shapes": [{"type": "rectangle", "material": "white", "transform": [{"scale": 10.0}]}],
    }
    scene = parse_scene(raw)
    aovs = render_aovs(scene)
    assert (aovs.shape_id == 0).all()
    xy, depth = project_points(scene.camera, aovs.position.reshape(-1, 3).astype(np.float64))
    jj, ii = np.mgrid[0:height, 0:width] + 0.5
    error = np.abs(xy - np.stack([ii.ravel(), jj.ravel()], -1)).max()
    print(f"{fov_axis}: max |project_points(Mitsuba centre hit) - pixel centre| = {error:.2g} px")
    assert error < 1e-3  # float32 hit points: ~4e-5 px
    np.testing.assert_allclose(depth.reshape(height, width), aovs.depth, rtol=1e-5)


@pytest.mark.parametrize(("fov_axis", "width", "height"), AXES)
def test_tiny_spheres_cover_the_pixels_the_pinhole_predicts(fov_axis, width, height):
    camera = _camera(fov_axis, width, height)
    centres = np.array([[0.0, 0.0, 0.0], [0.8, 0.6, -0.3], [-0.7, -0.5, 0.4]])
    radius = 0.08
    raw = {
        "camera": camera,
        "materials": {"white": {"k_d": 1.0}},
        "shapes": [
            {"type": "sphere", "material": "white", "center": c.tolist(), "radius": radius} for c in centres
        ],
    }
    scene = parse_scene(raw)
    spp = 1024
    reference = render_reference(scene, "unshadowed", spp=spp, seed=3, progress=False)
    # Exact pixel coverage from the closed-form pinhole (32 x 32 sub-samples per pixel).
    d = pinhole_directions(camera, width, height, 32)
    o = np.array(camera["origin"], float)
    covered = np.zeros(d.shape[:-1], dtype=bool)
    for c in centres:
        oc = o - c
        b = d @ oc
        covered |= b * b - (oc @ oc - radius**2) > 0
    expected = covered.mean(-1)
    sigma = np.sqrt(expected * (1 - expected) / spp) + 1.0 / 32
    assert (np.abs(reference.coverage - expected) <= 4 * sigma + 1e-6).all()
    xy, _ = project_points(scene.camera, centres)
    jj, ii = np.mgrid[0:height, 0:width] + 0.5
    for x, y in xy:
        # A 5 x 5 window holds the whole disc (radius <= 1.3 px) and no other sphere.
        window = (np.abs(ii - x) < 3) & (np.abs(jj - y) < 3)
        got = [
            (reference.coverage * window * a).sum() / (reference.coverage * window).sum() for a in (ii, jj)
        ]
        want = [(expected * window * a).sum() / (expected * window).sum() for a in (ii, jj)]
        peak = np.unravel_index(np.argmax(reference.coverage * window), window.shape)
        print(
            f"{fov_axis}: projected centre ({x:.3f}, {y:.3f}) in pixel ({int(x)}, {int(y)}); "
            f"coverage centroid Mitsuba ({got[0]:.3f}, {got[1]:.3f}), closed form "
            f"({want[0]:.3f}, {want[1]:.3f}); most covered pixel ({peak[1]}, {peak[0]})"
        )
        # The coverage-weighted mean of pixel centres is not the disc centre (a disc ~1 px wide
        # is cut into unequal pieces), hence the comparison with the closed form's same statistic.
        assert abs(got[0] - want[0]) < 0.02 and abs(got[1] - want[1]) < 0.02
        assert (peak[1], peak[0]) == (int(x), int(y))


# ------------------------------------------------------------------- lights on a Lambert plane


def test_point_light_matches_lambert_closed_form():
    position, I_p, k_d = np.array([0.6, 1.1, 1.4]), 2.0, 0.6
    scene = parse_scene(plane_scene([{"type": "point", "position": position.tolist(), "intensity": I_p}]))

    def L(p):
        to_light = position - p
        d2 = (to_light**2).sum(-1)
        cos = np.clip((to_light @ PLANE_NORMAL) / np.sqrt(d2), 0, None)
        return (k_d / math.pi) * (math.pi * I_p) * cos / d2

    expected, _ = plane_closed_form(CAMERA, 32, 32, [0, 0, 0], PLANE_NORMAL, L)
    reference = render_reference(scene, "direct", spp=64, seed=1, progress=False)
    assert_matches_closed_form(reference, expected, "point light (direct)")
    assert reference.mapping["lights[0]"].status == "exact"


def test_point_light_quadratic_only_attenuation_maps_exactly():
    position, I_p, k_d, c3 = np.array([0.0, 1.0, 1.0]), 2.0, 0.6, 4.0
    scene = parse_scene(
        plane_scene(
            [
                {
                    "type": "point",
                    "position": position.tolist(),
                    "intensity": I_p,
                    "attenuation": [0.0, 0.0, c3],
                }
            ]
        )
    )

    def L(p):
        to_light = position - p
        d2 = (to_light**2).sum(-1)
        cos = np.clip((to_light @ PLANE_NORMAL) / np.sqrt(d2), 0, None)
        return k_d * I_p * cos / (c3 * d2)

    expected, _ = plane_closed_form(CAMERA, 32, 32, [0, 0, 0], PLANE_NORMAL, L)
    reference = render_reference(scene, "unshadowed", spp=32, seed=1, progress=False)
    assert_matches_closed_form(reference, expected, "point light 1/(c3 d^2)")
    assert reference.mapping["lights[0]"].status == "exact"


def test_directional_light_matches_lambert_closed_form():
    direction, I_p, k_d = np.array([0.3, -0.5, -1.0]), 0.7, 0.6
    scene = parse_scene(
        plane_scene([{"type": "directional", "direction": direction.tolist(), "intensity": I_p}])
    )
    l = -direction / np.linalg.norm(direction)
    cos = max(float(l @ PLANE_NORMAL), 0.0)
    expected, _ = plane_closed_form(
        CAMERA, 32, 32, [0, 0, 0], PLANE_NORMAL, lambda p: np.full(p.shape[:-1], k_d * I_p * cos)
    )
    reference = render_reference(scene, "direct", spp=64, seed=2, progress=False)
    assert_matches_closed_form(reference, expected, "directional light (direct)")


def _spot_expected(position, axis, I_p, k_d, falloff):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)

    def L(p):
        to_light = position - p
        d2 = (to_light**2).sum(-1)
        dist = np.sqrt(d2)
        cos = np.clip((to_light @ PLANE_NORMAL) / dist, 0, None)
        cos_axis = -(to_light @ axis) / dist
        return k_d * I_p * cos / d2 * falloff(cos_axis)

    return plane_closed_form(CAMERA, 32, 32, [0, 0, 0], PLANE_NORMAL, L, sub=32)[0]


def test_linear_spot_matches_mitsuba_falloff_closed_form():
    position, target, I_p, k_d = np.array([0.2, 1.2, 1.6]), np.array([0.0, 0.0, 0.0]), 3.0, 0.6
    cutoff, beam = 28.0, 12.0
    scene = parse_scene(
        plane_scene(
            [
                {
                    "type": "spot",
                    "position": position.tolist(),
                    "target": target.tolist(),
                    "intensity": I_p,
                    "falloff": "linear",
                    "cutoff": cutoff,
                    "beam_width": beam,
                }
            ]
        )
    )

    def falloff(cos_axis):
        theta = np.degrees(np.arccos(np.clip(cos_axis, -1, 1)))
        return np.clip((cutoff - theta) / (cutoff - beam), 0.0, 1.0)

    expected = _spot_expected(position, target - position, I_p, k_d, falloff)
    reference = render_reference(scene, "direct", spp=256, seed=4, progress=False)
    assert_matches_closed_form(reference, expected, "linear spot (direct)")
    assert (expected == 0).mean() > 0.2 and (expected > 0).mean() > 0.2  # the cone edge is in view
    assert reference.mapping["lights[0]"].status == "exact"


def test_warn_spot_python_emitter_matches_cos_n_closed_form():
    position, target, I_p, k_d = np.array([-0.2, 1.0, 1.8]), np.array([0.1, -0.1, 0.0]), 3.0, 0.6
    cutoff, exponent = 30.0, 8.0
    scene = parse_scene(
        plane_scene(
            [
                {
                    "type": "spot",
                    "position": position.tolist(),
                    "target": target.tolist(),
                    "intensity": I_p,
                    "falloff": "warn",
                    "cutoff": cutoff,
                    "exponent": exponent,
                }
            ]
        )
    )
    cos_cut = math.cos(math.radians(cutoff))
    expected = _spot_expected(
        position,
        target - position,
        I_p,
        k_d,
        lambda c: np.where(c >= cos_cut, np.clip(c, 0, None) ** exponent, 0.0),
    )
    for integrator in ("unshadowed", "direct"):
        reference = render_reference(scene, integrator, spp=256, seed=5, progress=False)
        assert_matches_closed_form(reference, expected, f"Warn spot ({integrator})")
    assert reference.mapping["lights[0]"].status == "exact"


def test_small_area_light_acts_as_a_cosine_point_source():
    # A square of side a = 0.1 at distance ~2.3: I(theta_e) = L_e a^2 cos(theta_e) to O((a/d)^2).
    L_e, side, k_d, centre = 40.0, 0.1, 0.6, np.array([0.3, 1.2, 2.0])
    facing = -centre / np.linalg.norm(centre)
    scene = parse_scene(
        plane_scene(
            [
                {
                    "type": "area",
                    "radiance": L_e,
                    "transform": [
                        {"scale": side / 2},
                        {"look_at": {"origin": centre.tolist(), "target": [0.0, 0.0, 0.0]}},
                    ],
                }
            ]
        )
    )

    def L(p):
        to_light = centre - p
        d2 = (to_light**2).sum(-1)
        dist = np.sqrt(d2)
        cos = np.clip((to_light @ PLANE_NORMAL) / dist, 0, None)
        cos_e = np.clip(-(to_light @ facing) / dist, 0, None)
        return (k_d / math.pi) * L_e * side**2 * cos_e * cos / d2

    expected, _ = plane_closed_form(CAMERA, 32, 32, [0, 0, 0], PLANE_NORMAL, L)
    reference = render_reference(scene, "unshadowed", spp=256, seed=6, progress=False)
    relative = np.abs(reference.radiance[..., 0] - expected) / expected.max()
    print(f"area light: max |ref - point approximation| / peak = {relative.max():.3g}")
    assert relative.max() < 0.01
    assert reference.mapping["lights[0]"].status == "exact"


def test_ambient_constant_environment_gives_rho_L_env_exactly():
    k_d, I_a = 0.45, 0.6
    scene = parse_scene(plane_scene([{"type": "ambient", "intensity": I_a}], k_d=k_d))
    reference = render_reference(scene, "unshadowed", spp=16, seed=0, progress=False)
    _, hit = plane_closed_form(CAMERA, 32, 32, [0, 0, 0], PLANE_NORMAL, lambda p: p[..., 0])
    inside = hit == 1.0
    # Cosine sampling of a diffuse BSDF has weight rho for every sample: zero variance.
    np.testing.assert_allclose(reference.radiance[inside], k_d * I_a, rtol=1e-6)
    assert reference.variance_of_mean[inside].max() < 1e-12
    assert reference.mapping["ambient"].status == "exact"


def test_background_is_composited_only_where_camera_rays_miss():
    background = [0.2, 0.4, 0.7]
    raw = plane_scene([{"type": "ambient", "intensity": 1.0}], k_d=0.5, background=background)
    raw["shapes"][0]["transform"] = [{"scale": 0.8}]
    scene = parse_scene(raw)
    for integrator in ("unshadowed", "gi"):
        reference = render_reference(scene, integrator, spp=16, seed=0, progress=False)
        miss = reference.coverage == 0.0
        full = reference.coverage == 1.0
        assert miss.mean() > 0.3 and full.mean() > 0.1
        np.testing.assert_array_equal(
            reference.radiance[miss], np.tile(np.float32(background), (miss.sum(), 1))
        )
        # The background lights nothing: a lone plane in a unit environment reflects rho = 0.5
        # (exactly, with zero variance, under "unshadowed"; within noise under "gi").
        if integrator == "unshadowed":
            np.testing.assert_allclose(reference.radiance[full], 0.5, rtol=1e-6)
        else:
            mean = reference.radiance[full].mean()
            standard_error = math.sqrt(reference.variance_of_mean[full].sum()) / full.sum() / 3
            assert abs(mean - 0.5) < 5 * standard_error + 1e-4, (mean, standard_error)


# ------------------------------------------------------------------------------ mapping records


def _base(materials, shapes=None, lights=(), **extra):
    return parse_scene(
        {
            "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40, "width": 8, "height": 8},
            "materials": materials,
            "shapes": shapes or [{"type": "sphere", "material": next(iter(materials))}],
            "lights": list(lights),
            **extra,
        }
    )


def test_physical_phong_and_blinn_map_exactly_to_the_plugins():
    scene = _base(
        {
            "p": {"k_d": 0.3, "k_s": 0.5, "shininess": 20, "normalization": "physical"},
            "b": {
                "k_d": 0.2,
                "k_s": 0.4,
                "shininess": 50,
                "specular": "blinn",
                "normalization": "physical",
                "two_sided": True,
            },
        },
        shapes=[{"type": "sphere", "material": "p"}, {"type": "disk", "material": "b"}],
    )
    d, mapping = scene_dict(scene, integrator="unshadowed", variant=None)
    assert mapping["materials.p"].status == "exact" and mapping["materials.b"].status == "exact"
    assert mapping.exact
    load_dict_bsdfs = [str(d["shape_0000"]["bsdf"]), str(d["shape_0001"]["bsdf"])]
    assert "ModifiedPhongBSDF" in load_dict_bsdfs[0] and "k_s=(0.5, 0.5, 0.5)" in load_dict_bsdfs[0]
    assert "TwoSided" in load_dict_bsdfs[1] and "BlinnPhongBSDF" in load_dict_bsdfs[1]
    assert "normalization=approximate" in load_dict_bsdfs[1]


@pytest.mark.parametrize(
    ("specular", "n", "factor"), [("phong", 20.0, 2.0 / 22.0), ("blinn", 40.0, 8.0 / 48.0)]
)
def test_classic_lobe_is_recorded_as_approximated_with_peak_matching_k_s(specular, n, factor):
    scene = _base({"c": {"k_d": 0.5, "k_s": 0.6, "shininess": n, "specular": specular}})
    d, mapping = scene_dict(scene, integrator="direct", variant=None)
    entry = mapping["materials.c"]
    assert entry.status == "approximated" and "classic" in entry.note
    assert f"k_s' = {'2/(n+2)' if specular == 'phong' else '8/(n+8)'} k_s" in entry.note
    expected = 0.6 * factor
    assert f"{expected:.6g}" in entry.note
    import mitsuba as mi

    k_s = np.asarray(mi.traverse(d["shape_0000"]["bsdf"])["k_s"], dtype=np.float64).ravel()
    np.testing.assert_allclose(k_s, expected, rtol=1e-6)


def test_classic_k_s_is_lowered_to_conserve_energy():
    scene = _base({"c": {"k_d": 0.9, "k_s": 1.0, "shininess": 1.0}})
    _, mapping = scene_dict(scene, integrator="direct", variant=None)
    # 2/(1+2) * 1.0 = 0.667 > 1 - k_d = 0.1
    assert "lowered to 0.1" in mapping["materials.c"].note


def test_non_physical_items_are_recorded_not_represented():
    scene = _base(
        {"d": {"k_d": 0.5}},
        lights=[
            {"type": "point", "position": [1, 1, 1], "intensity": 1.0, "attenuation": [0.25, 0.5, 0.25]},
            {"type": "point", "position": [1, 1, 1], "intensity": 1.0, "clamp": True},
            {"type": "spot", "position": [0, 0, 3], "target": [0, 0, 0], "intensity": 1.0, "exponent": 4.0},
        ],
        depth_cue={"front": 1.0, "back": 9.0},
    )
    _, mapping = scene_dict(scene, integrator="unshadowed", variant=None)
    assert mapping["lights[0]"].status == "not represented"
    assert "1/(0.25 + 0.5 d + 0.25 d^2)" in mapping["lights[0]"].note
    assert mapping["lights[1]"].status == "not represented" and "clamp" in mapping["lights[1]"].note
    assert mapping["lights[2]"].status == "exact" and "localillum_warn_spot" in mapping["lights[2]"].note
    assert mapping["depth_cue"].status == "not represented"
    assert len(mapping.not_represented) == 3 and len(mapping.notes()) == 3
    assert Mapping.from_json(mapping.to_json()) == mapping


def test_ambient_mapping_depends_on_material_and_integrator():
    ambient = [{"type": "ambient", "intensity": 0.5}]
    exact = _base({"d": {"k_d": 0.5}}, lights=ambient)
    assert scene_dict(exact, integrator="unshadowed", variant=None)[1]["ambient"].status == "exact"
    occluded = scene_dict(exact, integrator="gi", variant=None)[1]["ambient"]
    assert occluded.status == "approximated" and "occludes" in occluded.note
    other_k_a = _base({"d": {"k_d": 0.5, "k_a": 0.2}}, lights=ambient)
    entry = scene_dict(other_k_a, integrator="unshadowed", variant=None)[1]["ambient"]
    assert entry.status == "approximated" and "k_a = 0.2 != k_d = 0.5" in entry.note


def test_mapping_entry_rejects_unknown_status():
    with pytest.raises(ValueError, match="status"):
        MappingEntry("x", "roughly", "")


def test_unknown_integrator_is_refused():
    with pytest.raises(ValueError, match="integrator must be one of"):
        scene_dict(_base({"d": {"k_d": 0.5}}), integrator="bidir", variant=None)


# ------------------------------------------------------------------------------------ geometry


def test_analytic_shapes_become_mitsuba_shapes_with_the_same_transform():
    scene = _base(
        {"d": {"k_d": 0.5}},
        shapes=[
            {
                "type": "sphere",
                "material": "d",
                "center": [0.1, 0.2, 0.3],
                "radius": 0.4,
                "transform": [{"rotate": {"axis": [0, 1, 0], "angle": 30}}, {"scale": 2.0}],
            },
            {"type": "rectangle", "material": "d", "flip_normals": True, "transform": [{"scale": [2, 1, 1]}]},
            {"type": "box", "material": "d", "transform": [{"scale": [1, 2, 0.5]}]},
            {"type": "disk", "material": "d"},
            {"type": "cylinder", "material": "d", "p0": [0, 0, 0], "p1": [0, 1, 0], "radius": 0.5},
        ],
    )
    mi_scene, mapping = mitsuba_scene(scene, integrator="unshadowed", variant=None)
    kinds = {s.id(): str(s).split("[")[0].strip() for s in mi_scene.shapes()}
    assert kinds == {
        "shape_0000": "Sphere",
        "shape_0001": "Rectangle",
        "shape_0002": "Cube",
        "shape_0003": "Disk",
        "shape_0004": "Cylinder",
    }
    assert all(mapping[f"shapes[{i}]"].status == "exact" for i in range(5))
    sphere = next(s for s in mi_scene.shapes() if s.id() == "shape_0000")
    box = sphere.bbox()
    # world centre = 2 * R_y(30) (0.1, 0.2, 0.3), world radius 0.8
    c = np.array([0.1, 0.2, 0.3])
    a = math.radians(30)
    rotated = np.array(
        [c[0] * math.cos(a) + c[2] * math.sin(a), c[1], -c[0] * math.sin(a) + c[2] * math.cos(a)]
    )
    np.testing.assert_allclose([box.center().x, box.center().y, box.center().z], 2 * rotated, atol=1e-5)
    np.testing.assert_allclose(box.extents().x, 1.6, rtol=1e-5)


def test_non_uniformly_scaled_sphere_falls_back_to_a_recorded_mesh():
    scene = _base(
        {"d": {"k_d": 0.5}}, shapes=[{"type": "sphere", "material": "d", "transform": [{"scale": [1, 2, 1]}]}]
    )
    mi_scene, mapping = mitsuba_scene(scene, integrator="unshadowed", variant=None)
    assert str(mi_scene.shapes()[0]).startswith("TriangleMesh") or mi_scene.shapes()[0].is_mesh()
    entry = mapping["shapes[0]"]
    assert entry.status == "approximated" and str(FALLBACK_TESSELLATION) in entry.note


def test_mesh_uses_exactly_the_rasterizer_arrays(tmp_path: Path):
    import mitsuba as mi

    obj = tmp_path / "octahedron.obj"
    obj.write_text(
        "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n"
        "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n"
    )
    raw = {
        "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40, "width": 8, "height": 8},
        "materials": {"d": {"k_d": 0.5}},
        "shapes": [
            {
                "type": "mesh",
                "material": "d",
                "file": str(obj),
                "flip_normals": True,
                "transform": [{"rotate": {"axis": [1, 1, 0], "angle": 40}}, {"translate": [0.5, 0, 0]}],
            }
        ],
    }
    scene = parse_scene(raw)
    for normals in ("analytic", "face", "area"):
        settings = RenderSettings(normals=normals)
        mi_scene, mapping = mitsuba_scene(scene, integrator="unshadowed", settings=settings, variant=None)
        params = mi.traverse(mi_scene.shapes()[0])
        world = build_world(scene, settings)
        np.testing.assert_array_equal(
            np.asarray(params["vertex_positions"]).reshape(-1, 3), world.p_world.astype(np.float32)
        )
        np.testing.assert_array_equal(np.asarray(params["faces"]).reshape(-1, 3), world.faces)
        np.testing.assert_array_equal(
            np.asarray(params["vertex_normals"]).reshape(-1, 3), world.n_world.astype(np.float32)
        )
        assert mapping["shapes[0]"].status == "exact"


def test_integrator_dictionaries():
    assert INTEGRATORS["gi"]["max_depth"] == -1 and INTEGRATORS["direct"]["max_depth"] == 2
    assert all(entry["hide_emitters"] for entry in INTEGRATORS.values())
    d, _ = scene_dict(_base({"d": {"k_d": 0.5}}), integrator="gi", variant=None)
    assert d["integrator"] == {"type": "path", "max_depth": -1, "hide_emitters": True}
    assert d["sensor"]["film"]["rfilter"] == {"type": "box"}
