"""The issue's target: the shadow-mapped raster against Mitsuba's *direct* light (with shadows, not
the unshadowed rung) on the lights_* scenes, per-pixel variance-aware z-test outside a 2-pixel band
of the shadow edge (and of silhouettes and creases, as in ``test_validation``).

The raster is compared at the reference's pixel footprint (4 x 4 centre samples box-averaged, see
``test_validation``). The shadow edge is where the shadowed and the unshadowed raster disagree on
some but not all of a pixel's sub-samples; the band is those pixels grown by 2 pixels. A negative
control shows that the unshadowed raster fails on the pixels in shadow: the z-test sees the shadow.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from comparison.measures.metrics import mitsuba_variance_floor, silhouette_band, z_test
from localillum import RenderSettings, load_scene, render
from reference.render import render_reference

ROOT = Path(__file__).resolve().parents[2]
SUPERSAMPLE = 4
SPP = 256
SHADOWED = {
    "shading": "phong",
    "tessellation": 256,
    "normals": "analytic",
    "shadows": "map",
    "shadow_map_resolution": 2048,
    "shadow_pcf": 3,
}


def raster(scene, settings: RenderSettings):
    s = SUPERSAMPLE
    height, width = scene.camera.height, scene.camera.width
    image = render(scene.with_camera(width=width * s, height=height * s), settings)
    return image, image.radiance.astype(np.float64).reshape(height, s, width, s, 3).mean(axis=(1, 3))


def bands(image, shadowed_sub: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(silhouette/crease band, shadow-edge band), (H, W) bool, as described in the docstring."""
    s = SUPERSAMPLE
    ids = image.shape_id.reshape(height, s, width, s)
    normals = image.normal.astype(np.float64).reshape(height, s, width, s, 3)
    mean = normals.mean(axis=(1, 3))
    mean /= np.maximum(np.linalg.norm(mean, axis=-1, keepdims=True), 1e-12)
    spread = np.einsum("hawbc,hwc->hawb", normals, mean)
    crease = (spread < math.cos(math.radians(10.0))).any(axis=(1, 3)) & (ids >= 0).all(axis=(1, 3))
    mixed = (ids.max(axis=(1, 3)) != ids.min(axis=(1, 3))) | crease
    silhouette = mixed | silhouette_band(mixed.astype(np.int32), 1)
    sub = shadowed_sub.reshape(height, s, width, s)
    edge = sub.any(axis=(1, 3)) & ~sub.all(axis=(1, 3))
    return silhouette, ndimage.binary_dilation(edge, iterations=2)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lights_point", "lights_directional", "lights_spot_linear"])
def test_shadow_mapped_raster_agrees_with_mitsuba_direct_light(name):
    scene = load_scene(ROOT / "scenes" / f"{name}.toml")
    reference = render_reference(scene, "direct", spp=SPP, seed=0, progress=False)
    floor = mitsuba_variance_floor(reference.spp)
    height, width = scene.camera.height, scene.camera.width
    image, shadowed = raster(scene, RenderSettings(**SHADOWED))
    plain_image, plain = raster(scene, RenderSettings(**{**SHADOWED, "shadows": "none"}))
    # Sub-samples that the shadows darkened (any channel, beyond float32 rounding).
    darker = (image.radiance < plain_image.radiance * (1 - 1e-6)).any(axis=2)
    silhouette, edge = bands(image, darker, height, width)
    exclude = silhouette | edge
    result = z_test(
        image_true=reference.radiance,
        image_test=shadowed,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=floor,
        exclude=exclude,
    )
    control = z_test(
        image_true=reference.radiance,
        image_test=plain,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=floor,
        exclude=exclude,
    )
    in_shadow = darker.reshape(height, SUPERSAMPLE, width, SUPERSAMPLE).all(axis=(1, 3)) & ~exclude
    print(
        f"\n{name}: shadow map 2048^2 + 3x3 PCF vs Mitsuba direct: {result.summary()}; "
        f"edge band {edge.mean():.1%}, silhouette band {silhouette.mean():.1%} of pixels, "
        f"{int(in_shadow.sum())} tested pixels in shadow; unshadowed raster: {control.summary()}"
    )
    shadow_accepted = float(result.accepted[in_shadow].mean())
    control_accepted = float(control.accepted[in_shadow].mean())
    print(
        f"{name}: in shadow, {shadow_accepted:.2%} accepted with shadow maps, {control_accepted:.2%} without"
    )
    assert in_shadow.sum() > 100  # the test does look at shadowed pixels
    assert result.accepted_fraction >= 0.99, f"{name}: {result.summary()}"
    assert shadow_accepted >= 0.99
    # Negative control: without shadows the z-test rejects the shadowed pixels.
    assert control_accepted < 0.5
