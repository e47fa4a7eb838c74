"""The validation that matters: where theory says the empirical and the physical side agree, they do.

Two parts, both against Mitsuba itself (no mocks):

1. Geometry: Mitsuba's depth, shading normal, shape and triangle ids at the pixel centres
   (``reference.render.render_aovs``) against the rasterizer's buffers (``localillum.render``) on a
   finely tessellated scene, outside a one-pixel band around silhouettes. Depth and normals are
   bounded by the tessellation's closed-form sagitta.
2. Radiance: on scenes where the local model *is* the physics (convex objects, or the
   ``unshadowed`` integrator that drops visibility exactly as the local model does; physical
   normalisation; physical 1/d^2 attenuation) the rasterizer (Phong shading, tessellation 256,
   analytic normals) passes Mitsuba's per-pixel z-test against the unshadowed-direct reference:
   >= 99.75 % of pixel-channels accept, silhouette band excluded.

   A Mitsuba pixel is the box-filtered *area average* of its samples, a rasterizer pixel the value
   at its centre. The two differ by about (h^2 / 24) * Laplacian(L), which at 256 spp exceeds the
   reference noise on sharp highlights and on the kink of a linear spot falloff. The rasterizer is
   therefore compared at the reference's pixel footprint: ``samples_per_pixel = 16`` (4 x 4
   stratified samples per pixel, box-filtered like Mitsuba's reconstruction). The test also
   runs the 1-sample rasterizer and checks that each of its z-test rejections is accounted for by
   that footprint difference, and two negative controls show that the z-test has the power to
   reject a 1 % intensity error and a coarse tessellation.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from comparison.measures.metrics import mitsuba_variance_floor, silhouette_band, z_test
from localillum import RenderSettings, render
from localillum.scenefile import parse_scene
from reference.render import render_aovs, render_reference

EXTERNAL = Path(__file__).resolve().parents[2].parent / "shared" / "external"
SUPERSAMPLE = 4
SPP = 256
TESSELLATION = 256
CAMERA = {"origin": [0.0, 0.3, 4.5], "target": [0.0, 0.0, 0.0], "fov": 40.0, "width": 64, "height": 64}

MATERIALS = {
    "diffuse": {"k_d": [0.8, 0.5, 0.3], "normalization": "physical"},
    "phong": {"k_d": [0.5, 0.3, 0.2], "k_s": 0.4, "shininess": 30.0, "normalization": "physical"},
    "blinn": {
        "k_d": [0.3, 0.4, 0.5],
        "k_s": 0.5,
        "shininess": 60.0,
        "specular": "blinn",
        "normalization": "physical",
    },
}
LIGHTS = {
    "point": {"type": "point", "position": [2.0, 2.0, 3.0], "intensity": 5.0},
    "directional": {"type": "directional", "direction": [-0.4, -0.5, -1.0], "intensity": 1.0},
    "spot": {
        "type": "spot",
        "position": [1.0, 1.5, 3.0],
        "target": [0.0, 0.0, 0.0],
        "falloff": "linear",
        "cutoff": 20.0,
        "beam_width": 8.0,
        "intensity": 8.0,
    },
}


def sphere_scene(material: str, light: str) -> dict:
    return {
        "camera": dict(CAMERA),
        "materials": {material: MATERIALS[material]},
        "shapes": [{"type": "sphere", "material": material}],
        "lights": [dict(LIGHTS[light])],
    }


def two_objects_scene() -> dict:
    """A glossy sphere and a diffuse tilted box side by side, neither shadowing the other."""
    return {
        "camera": {
            "origin": [0.0, 0.5, 7.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 45.0,
            "width": 96,
            "height": 64,
        },
        "materials": {
            "phong": MATERIALS["phong"],
            "diffuse": {"k_d": [0.3, 0.7, 0.4], "normalization": "physical"},
        },
        "shapes": [
            {"type": "sphere", "material": "phong", "center": [-1.6, 0.0, 0.0], "radius": 1.0},
            {
                "type": "box",
                "material": "diffuse",
                "transform": [
                    {"scale": 0.7},
                    {"rotate": {"axis": [0, 1, 0], "angle": 35}},
                    {"rotate": {"axis": [1, 0, 0], "angle": 20}},
                    {"translate": [1.7, 0.0, 0.0]},
                ],
            },
        ],
        "lights": [
            {"type": "point", "position": [0.0, 3.0, 5.0], "intensity": [6.0, 5.0, 4.0]},
            {"type": "directional", "direction": [0.5, -0.3, -1.0], "intensity": [0.2, 0.3, 0.5]},
            {
                "type": "spot",
                "position": [-1.0, 2.5, 3.0],
                "target": [-1.6, 0.0, 0.0],
                "falloff": "linear",
                "cutoff": 25.0,
                "beam_width": 10.0,
                "intensity": [4.0, 2.0, 2.0],
            },
        ],
    }


def warn_spot_scene() -> dict:
    # The whole sphere lies inside the cutoff cone (asin(1/4.3) = 13.4 deg < 30 deg): the
    # cos^10 falloff shades it and the cone's edge (a discontinuity) is not on it.
    return {
        "camera": dict(CAMERA),
        "materials": {"phong": MATERIALS["phong"]},
        "shapes": [{"type": "sphere", "material": "phong"}],
        "lights": [
            {
                "type": "spot",
                "position": [1.5, 2.0, 3.5],
                "target": [0.3, 0.0, 0.0],
                "falloff": "warn",
                "exponent": 10.0,
                "cutoff": 30.0,
                "intensity": 12.0,
            }
        ],
    }


def ambient_scene() -> dict:
    # Ambient term vs a constant environment: k_a = k_d on a diffuse sphere, plus a point light.
    return {
        "camera": dict(CAMERA),
        "materials": {"diffuse": MATERIALS["diffuse"]},
        "shapes": [{"type": "sphere", "material": "diffuse"}],
        "lights": [{"type": "ambient", "intensity": 0.3}, dict(LIGHTS["point"])],
    }


def rasterize(scene, supersample: int = SUPERSAMPLE, tessellation: int = TESSELLATION):
    """The rasterizer's radiance box-averaged over supersample^2 stratified samples per pixel
    (``samples_per_pixel``), and the band to exclude: pixels whose sub-samples straddle a
    silhouette or a crease (shape ids differ or normals differ by more than 10 degrees), grown
    by one pixel; the band needs every sub-sample's ids, so it comes from the (s H, s W) frame."""
    settings = RenderSettings(shading="phong", tessellation=tessellation, normals="analytic")
    height, width = scene.camera.height, scene.camera.width
    s = supersample
    radiance = render(scene, settings.replace(samples_per_pixel=s * s)).radiance.astype(np.float64)
    image = render(scene.with_camera(width=width * s, height=height * s), settings)
    ids = image.shape_id.reshape(height, s, width, s)
    normals = image.normal.astype(np.float64).reshape(height, s, width, s, 3)
    mean_normal = normals.mean(axis=(1, 3))
    spread = np.einsum(
        "hawbc,hwc->hawb",
        normals,
        mean_normal / np.maximum(np.linalg.norm(mean_normal, axis=-1, keepdims=True), 1e-12),
    )
    crease = (spread < math.cos(math.radians(10.0))).any(axis=(1, 3)) & (ids >= 0).all(axis=(1, 3))
    mixed = (ids.max(axis=(1, 3)) != ids.min(axis=(1, 3))) | crease
    band = mixed | silhouette_band(mixed.astype(np.int32), 1)
    return radiance, band


def check_agreement(label, raw, *, min_fraction=0.9975):
    scene = parse_scene(raw)
    reference = render_reference(scene, "unshadowed", spp=SPP, seed=0, progress=False)
    floor = mitsuba_variance_floor(reference.spp)
    raster, band = rasterize(scene)
    result = z_test(
        image_true=reference.radiance,
        image_test=raster,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=floor,
        exclude=band,
    )
    keep = ~band
    residual = np.abs(raster - reference.radiance)[keep]
    peak = float(reference.radiance[keep].max())
    print(
        f"\n{label}: {result.summary()}; band {band.mean():.1%} of pixels; max |raster - ref| "
        f"{residual.max():.3g} ({residual.max() / peak:.2%} of peak {peak:.3g})"
    )
    assert result.accepted_fraction >= min_fraction, f"{label}: {result.summary()}"

    # The 1-sample rasterizer: each rejection must be explained by the footprint difference
    # |L(centre) - mean over the pixel| (measured with the 4 x 4 image) plus noise.
    centre, _ = rasterize(scene, supersample=1)
    single = z_test(
        image_true=reference.radiance,
        image_test=centre,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=floor,
        exclude=band,
    )
    footprint = np.abs(centre - raster)
    sigma = np.sqrt(np.maximum(reference.variance_of_mean, floor))
    rejected = ~single.accepted
    explained = np.abs(centre - reference.radiance) <= footprint + 5.0 * sigma
    print(
        f"{label} (1 sample per pixel): {single.summary()}; {int(rejected.sum())} rejections, "
        f"{int((rejected & explained).sum())} explained by the pixel footprint"
    )
    assert (explained | ~rejected).all(), label
    return scene, reference, raster, band


@pytest.mark.parametrize("material", list(MATERIALS))
@pytest.mark.parametrize("light", list(LIGHTS))
def test_rasterizer_agrees_with_unshadowed_reference_on_a_sphere(material, light):
    check_agreement(f"sphere {material} / {light}", sphere_scene(material, light))


def test_rasterizer_agrees_on_two_objects_with_three_coloured_lights():
    check_agreement("sphere + box / point + directional + spot", two_objects_scene())


def test_rasterizer_agrees_with_the_warn_spot_emitter():
    check_agreement("sphere phong / Warn spot cos^10", warn_spot_scene())


def test_ambient_term_equals_constant_environment_on_a_convex_diffuse_object():
    _, reference, _, _ = check_agreement("sphere diffuse / ambient + point", ambient_scene())
    assert reference.mapping["ambient"].status == "exact"
    # Without the point light the reference is rho * L_env with zero variance: the ambient term.
    ambient_only = parse_scene(dict(ambient_scene(), lights=[{"type": "ambient", "intensity": 0.3}]))
    only = render_reference(ambient_only, "unshadowed", spp=16, seed=0, progress=False)
    full = only.coverage == 1.0
    expected = 0.3 * np.asarray(MATERIALS["diffuse"]["k_d"])
    np.testing.assert_allclose(
        only.radiance[full], np.broadcast_to(expected, only.radiance[full].shape), rtol=1e-6
    )


@pytest.mark.skipif(
    not (EXTERNAL / "meshes" / "bunny.ply").is_file(), reason="../shared/external/meshes/bunny.ply is absent"
)
def test_rasterizer_agrees_on_a_non_convex_mesh_without_visibility():
    # The unshadowed integrator drops visibility exactly as the local model does, so even the
    # (non-convex) bunny must agree: same triangles, same vertex normals on both sides.
    raw = {
        "camera": {
            "origin": [0.0, 0.1, 0.4],
            "target": [-0.02, 0.1, 0.0],
            "fov": 40.0,
            "width": 64,
            "height": 64,
        },
        "materials": {"phong": MATERIALS["phong"]},
        "shapes": [{"type": "mesh", "material": "phong", "file": str(EXTERNAL / "meshes" / "bunny.ply")}],
        "lights": [
            {"type": "point", "position": [0.3, 0.4, 0.5], "intensity": 0.3},
            {"type": "directional", "direction": [-0.3, -0.2, -1.0], "intensity": 0.3},
        ],
    }
    check_agreement("bunny phong / point + directional", raw)


def test_negative_controls_show_the_z_test_has_power():
    scene = parse_scene(sphere_scene("diffuse", "point"))
    reference = render_reference(scene, "unshadowed", spp=SPP, seed=0, progress=False)
    floor = mitsuba_variance_floor(reference.spp)
    raster, band = rasterize(scene)
    brighter = z_test(
        image_true=reference.radiance,
        image_test=raster * 1.01,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=floor,
        exclude=band,
    )
    coarse, _ = rasterize(scene, tessellation=12)
    faceted = z_test(
        image_true=reference.radiance,
        image_test=coarse,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=floor,
        exclude=band,
    )
    print(f"\n1 % brighter: {brighter.summary()}\ntessellation 12: {faceted.summary()}")
    assert not brighter.passed and not faceted.passed


# ------------------------------------------------------------------------------------ geometry


def _icosphere_obj(path: Path, subdivisions: int = 3) -> Path:
    """A unit icosphere with exact vertex normals, written as OBJ (an independent mesh source)."""
    t = (1 + 5**0.5) / 2
    v = [
        [-1, t, 0],
        [1, t, 0],
        [-1, -t, 0],
        [1, -t, 0],
        [0, -1, t],
        [0, 1, t],
        [0, -1, -t],
        [0, 1, -t],
        [t, 0, -1],
        [t, 0, 1],
        [-t, 0, -1],
        [-t, 0, 1],
    ]
    f = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ]
    vertices = [np.array(p, float) / np.linalg.norm(p) for p in v]

    def middle(a, b, cache):
        key = (min(a, b), max(a, b))
        if key not in cache:
            m = vertices[a] + vertices[b]
            vertices.append(m / np.linalg.norm(m))
            cache[key] = len(vertices) - 1
        return cache[key]

    for _ in range(subdivisions):
        cache, faces = {}, []
        for a, b, c in f:
            ab, bc, ca = middle(a, b, cache), middle(b, c, cache), middle(c, a, cache)
            faces += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        f = faces
    lines = [f"v {p[0]:.9f} {p[1]:.9f} {p[2]:.9f}" for p in vertices]
    lines += [f"vn {p[0]:.9f} {p[1]:.9f} {p[2]:.9f}" for p in vertices]
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_geometry_buffers_agree_with_mitsuba_aovs(tmp_path: Path):
    mesh = _icosphere_obj(tmp_path / "icosphere.obj")
    raw = {
        "camera": {
            "origin": [0.5, 1.5, 7.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 50.0,
            "width": 96,
            "height": 80,
        },
        "materials": {"d": {"k_d": 0.5}},
        "shapes": [
            {"type": "sphere", "material": "d", "center": [-1.8, 0.8, 0.0], "radius": 0.9},
            {
                "type": "box",
                "material": "d",
                "transform": [
                    {"scale": [0.6, 0.4, 0.5]},
                    {"rotate": {"axis": [0, 1, 0], "angle": 30}},
                    {"translate": [0.2, 0.9, -0.5]},
                ],
            },
            {
                "type": "cylinder",
                "material": "d",
                "p0": [1.9, -0.2, 0.0],
                "p1": [1.9, 1.6, 0.3],
                "radius": 0.5,
            },
            {
                "type": "disk",
                "material": "d",
                "transform": [
                    {"scale": [1.5, 0.8, 1.0]},
                    {"rotate": {"axis": [1, 0, 0], "angle": -70}},
                    {"translate": [-0.3, -1.2, 1.0]},
                ],
            },
            {
                "type": "mesh",
                "material": "d",
                "file": str(mesh),
                "transform": [{"scale": 0.7}, {"translate": [1.6, -1.2, 0.5]}],
            },
            {
                "type": "rectangle",
                "material": "d",
                "transform": [{"scale": [4.0, 3.0, 1.0]}, {"translate": [0.0, 0.0, -2.5]}],
            },
        ],
    }
    scene = parse_scene(raw)
    # No culling: Mitsuba intersects back faces (here the inside of the open cylinder, seen
    # through its top), the rasterizer culls those of one-sided materials by default.
    settings = RenderSettings(shading="phong", tessellation=TESSELLATION, culling=False)
    image = render(scene, settings)
    aovs = render_aovs(scene, settings)
    band = silhouette_band(image.shape_id, 1) | silhouette_band(aovs.shape_id, 1)
    keep = ~band
    assert keep.mean() > 0.8

    # Shape ids agree everywhere outside the band (including the background).
    assert (image.shape_id[keep] == aovs.shape_id[keep]).all()

    hit = keep & (aovs.shape_id >= 0)
    eye = np.asarray(scene.camera.origin, float)
    ray = aovs.position.astype(np.float64) - eye
    ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
    cos_view = np.abs(np.einsum("hwc,hwc->hw", ray, aovs.normal.astype(np.float64)))
    depth_error = np.where(
        hit, np.abs(np.where(hit, image.depth, 0.0).astype(np.float64) - np.where(hit, aovs.depth, 0.0)), 0.0
    )
    # atan2(|a x b|, a . b): arccos loses ~0.03 deg to float32 rounding near 1.
    n_raster, n_mitsuba = image.normal.astype(np.float64), aovs.normal.astype(np.float64)
    angle = np.degrees(
        np.arctan2(
            np.linalg.norm(np.cross(n_raster, n_mitsuba), axis=-1),
            np.einsum("hwc,hwc->hw", n_raster, n_mitsuba),
        )
    )
    # Closed-form sagitta of the inscribed tessellation (vertices on the surface): a sphere cell
    # spans 2 pi / n in both angles, its diagonal half-angle is sqrt(2) pi / n; a cylinder
    # facet spans 2 pi / n around the axis only. Along the ray the gap grows as 1 / cos(view).
    n = TESSELLATION
    sagitta = {0: 0.9 * (1 - math.cos(math.sqrt(2) * math.pi / n)), 2: 0.5 * (1 - math.cos(math.pi / n))}
    for index, shape in enumerate(scene.shapes):
        mask = hit & (aovs.shape_id == index)
        bound = sagitta.get(index, 0.0) / np.maximum(cos_view[mask], 0.05) + 2e-6 * aovs.depth[mask]
        print(
            f"shape {index} ({shape.kind}): {mask.sum()} px, max depth error "
            f"{depth_error[mask].max():.3g} (bound {bound.max():.3g}), median normal angle "
            f"{np.median(angle[mask]):.3g} deg, 99th percentile {np.percentile(angle[mask], 99):.3g} "
            f"deg, max {angle[mask].max():.3g} deg"
        )
        assert (depth_error[mask] <= bound).all(), shape.kind
        # Flat shapes and the mesh carry exactly Mitsuba's normals (float32 rounding); on curved
        # shapes the normalised linear interpolation of exact vertex normals errs to second order
        # in the angular spacing 2 pi / n: below (2 pi / n)^2 rad = 0.035 deg at n = 256.
        limit = (
            1e-3
            if shape.kind in ("box", "disk", "rectangle", "mesh")
            else math.degrees((2 * math.pi / n) ** 2)
        )
        assert angle[mask].max() <= limit, shape.kind

    # The mesh's triangles are the rasterizer's own: the same triangle at every pixel centre
    # except within a pixel of a triangle edge (the rasterizer snaps vertices to 1/256 px).
    on_mesh = hit & (aovs.shape_id == 4)
    same = image.face[on_mesh] == aovs.face[on_mesh]
    edges = silhouette_band(image.face, 1)[on_mesh]
    print(
        f"mesh: {on_mesh.sum()} px, triangle ids agree at {same.mean():.2%}, all others within "
        f"1 px of a triangle edge: {bool(edges[~same].all())}"
    )
    assert same.mean() > 0.99 and edges[~same].all()
    assert (aovs.face[hit & (aovs.shape_id != 4)] == -1).all()
