"""Golden regression cases, written by ``python tests/regenerate_goldens.py``.

Rasterizer goldens (CASES): built-in scenes at 64 x 64, one setting each; each EXR is the
rasterizer's output, written only after the same scene rendered by OpenGL (Mesa llvmpipe,
peers/opengl/) agreed with it on every pixel both assign to the same triangle.

Reference goldens (REFERENCE_CASES): Mitsuba references of lambert_sphere at 32 x 32 and
REFERENCE_GOLDEN_SPP samples, with their variance of the mean; each is written only after it
passed the z-test against the closed form L = k_d I_p cos(theta) / d^2 averaged over 8 x 8
sub-pixel rays (a box-filtered pixel, as Mitsuba's film computes it). The tests compare a fresh
low-spp reference to them with the variance-aware z-test. The provenance in each header says how
closely each golden was checked.
"""

from pathlib import Path

from localillum import RenderSettings, load_scene
from support.pinhole import camera_directions

ROOT = Path(__file__).resolve().parents[2]
GOLDEN_DIR = Path(__file__).resolve().parents[1] / "goldens"
SIZE = 64

CASES = {
    "lambert_sphere_gouraud": ("lambert_sphere", RenderSettings(shading="gouraud", tessellation=16)),
    "shading_lowpoly_flat": ("shading_lowpoly", RenderSettings(shading="flat", tessellation=8)),
    "phong_highlights_phong": ("phong_highlights", RenderSettings(shading="phong", tessellation=16)),
    "depth_cueing_gouraud": ("depth_cueing", RenderSettings(shading="gouraud", tessellation=12)),
    "lights_spot_phong": ("lights_spot", RenderSettings(shading="phong", tessellation=16)),
    "steep_plane_screen": (
        "interpolation_steep_plane",
        RenderSettings(shading="gouraud", tessellation=8, interpolation="screen"),
    ),
}


def case_scene(scene_name: str):
    scene = load_scene(ROOT / "scenes" / f"{scene_name}.toml")
    return scene.with_camera(width=SIZE, height=SIZE)


REFERENCE_SIZE = 32
REFERENCE_GOLDEN_SPP = 4096
REFERENCE_TEST_SPP = 256
REFERENCE_CASES = {
    "lambert_sphere_unshadowed": ("lambert_sphere", "unshadowed"),
    "lambert_sphere_direct": ("lambert_sphere", "direct"),
}


def reference_case_scene(scene_name: str):
    return load_scene(ROOT / "scenes" / f"{scene_name}.toml").with_camera(
        width=REFERENCE_SIZE, height=REFERENCE_SIZE
    )


def lambert_sphere_closed_form(scene, subsamples: int = 8):
    """(H, W, 3) box-filtered closed-form radiance of a lone diffuse sphere under one point light:
    the mean over subsamples^2 pixel-centred sub-pixel rays of k_d I_p cos(theta) / d^2 (0 where a
    ray misses). Written from the camera convention of docs/CONVENTIONS.md, not from the renderers."""
    import numpy as np

    cam = scene.camera
    (sphere,), (light,) = scene.shapes, scene.lights
    k_d = scene.materials[sphere.material].k_d
    offsets = (np.arange(subsamples) + 0.5) / subsamples
    x = (np.arange(cam.width)[:, None] + offsets[None, :]).ravel()
    y = (np.arange(cam.height)[:, None] + offsets[None, :]).ravel()
    yy, xx = np.meshgrid(y, x, indexing="ij")
    d = camera_directions(cam, np.stack([xx, yy], axis=-1))
    o = cam.origin - sphere.center
    b = d @ o
    disc = b * b - (o @ o - sphere.radius**2)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    p = o + t[..., None] * d
    n = p / sphere.radius
    to_light = (light.position - sphere.center) - p
    dist2 = np.einsum("...c,...c->...", to_light, to_light)
    cos = np.maximum(np.einsum("...c,...c->...", n, to_light) / np.sqrt(dist2), 0.0)
    value = np.where(hit, cos / dist2, 0.0)[..., None] * (k_d * light.intensity)
    h, w = cam.height, cam.width
    return value.reshape(h, subsamples, w, subsamples, 3).mean(axis=(1, 3))
