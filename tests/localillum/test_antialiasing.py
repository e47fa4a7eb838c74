"""``RenderSettings.samples_per_pixel``: n x n stratified samples, box-filtered, against closed forms.

The expected values are computed here from geometry alone (a half-plane's area in a unit square,
a Lambert plane's radiance integrated with Gauss-Legendre quadrature), never by the renderer.
"""

from __future__ import annotations

import importlib
import math
import tracemalloc

import numpy as np
import pytest

from localillum import RenderSettings, parse_scene, render

render_module = importlib.import_module("localillum.render")  # the module; localillum.render is the function

SIZE = 16
FOV = 50.0
DISTANCE = 3.0


def _camera() -> dict:
    return {"origin": [0, 0, DISTANCE], "target": [0, 0, 0], "fov": FOV, "width": SIZE, "height": SIZE}


def _square_area_below(a: float, b: float, c: float, i: int, j: int) -> float:
    """Area of the pixel [i, i+1] x [j, j+1] where a x + b y < c (square clipped by a line)."""
    corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
    kept = []
    for k in range(4):
        p, q = corners[k], corners[(k + 1) % 4]
        fp, fq = c - a * p[0] - b * p[1], c - a * q[0] - b * q[1]
        if fp > 0:
            kept.append(p)
        if (fp > 0) != (fq > 0):
            t = fp / (fp - fq)
            kept.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    if len(kept) < 3:
        return 0.0
    x, y = np.array(kept).T
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@pytest.mark.parametrize("spp", [4, 16])
def test_coverage_of_a_half_plane_edge_equals_its_area(spp):
    # A large constant-radiance (ambient only) rectangle covering the world half-plane
    # cos(a) X + sin(a) Y < 0 at z = 0, seen head-on: its edge runs through the image centre
    # (on the view axis) and, the image plane being parallel, at the same angle in raster space
    # (x right, y down): cos(a) (x - c) - sin(a) (y - c) < 0 with c = SIZE / 2.
    alpha = 0.37
    scene = parse_scene(
        {
            "camera": _camera(),
            "materials": {"m": {"k_d": 0.0, "k_a": 1.0}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [
                        {"scale": 4.0},
                        {"translate": [-4.0, 0.0, 0.0]},
                        {"rotate": {"axis": [0, 0, 1], "angle": math.degrees(alpha)}},
                    ],
                }
            ],
            "lights": [{"type": "ambient", "intensity": 1.0}],
        }
    )
    image = render(scene, RenderSettings(samples_per_pixel=spp, tessellation=4))
    single = render(scene, RenderSettings(tessellation=4))
    a, b = math.cos(alpha), -math.sin(alpha)
    c = (a + b) * SIZE / 2
    area = np.array([[_square_area_below(a, b, c, i, j) for i in range(SIZE)] for j in range(SIZE)])
    fraction = image.radiance[..., 0].astype(np.float64)
    edge = (area > 0) & (area < 1)
    n = math.isqrt(spp)
    error = np.abs(fraction - area)
    print(
        f"\nspp {spp}: max |coverage - area| {error.max():.4f} (bound 1/(2n) = {0.5 / n:.4f}), "
        f"mean over {int(edge.sum())} edge pixels {error[edge].mean():.4f} (1/spp = {1 / spp:.4f}); "
        f"1 spp mean {np.abs(single.radiance[..., 0] - area)[edge].mean():.4f}"
    )
    # Each of the n sample rows counts its covered length to within half a sample (1/(2n) of
    # the row): the worst pixel is within 1/(2n) (not 1/spp: a nearly axis-aligned edge makes
    # every row err the same way); on average over the edge pixels the errors cancel to < 1/spp.
    assert error.max() <= 0.5 / n + 1e-6
    assert error[edge].mean() < 1.0 / spp
    assert np.array_equal(fraction[~edge], area[~edge])  # fully in or out: exact
    # The geometry buffers take the sample nearest the centre; coverage follows it.
    assert image.face.shape == (SIZE, SIZE) and image.depth.dtype == np.float32


def _lambert_radiance(
    x: np.ndarray, y: np.ndarray, light: np.ndarray, k_d: float, power: float
) -> np.ndarray:
    """Closed form of a Lambert plane z = 0 under a point light with 1/d^2 falloff, at raster
    positions (x, y): L = k_d I cos(theta) / d^2 = k_d I h / d^3."""
    half = DISTANCE * math.tan(math.radians(FOV) / 2.0)
    X = (x - SIZE / 2) / (SIZE / 2) * half
    Y = -(y - SIZE / 2) / (SIZE / 2) * half
    d2 = (X - light[0]) ** 2 + (Y - light[1]) ** 2 + light[2] ** 2
    return k_d * power * light[2] / d2**1.5


def test_box_averaged_lambert_plane_matches_the_pixel_area_average():
    light = np.array([0.3, 0.2, 0.45])
    scene = parse_scene(
        {
            "camera": _camera(),
            "materials": {"m": {"k_d": 0.8}},
            "shapes": [{"type": "rectangle", "material": "m", "transform": [{"scale": 3.0}]}],
            "lights": [
                {"type": "point", "position": light.tolist(), "intensity": 1.0, "attenuation": [0, 0, 1]}
            ],
        }
    )
    j, i = np.mgrid[0:SIZE, 0:SIZE].astype(np.float64)
    centre = _lambert_radiance(i + 0.5, j + 0.5, light, 0.8, 1.0)
    nodes, weights = np.polynomial.legendre.leggauss(12)
    nodes, weights = 0.5 * (nodes + 1.0), 0.5 * weights
    average = np.zeros((SIZE, SIZE))
    for u, wu in zip(nodes, weights, strict=True):
        for v, wv in zip(nodes, weights, strict=True):
            average += wu * wv * _lambert_radiance(i + u, j + v, light, 0.8, 1.0)

    one = render(scene, RenderSettings(tessellation=4)).radiance[..., 0].astype(np.float64)
    boxed = render(scene, RenderSettings(tessellation=4, samples_per_pixel=16)).radiance[..., 0]
    # The 1-spp image is the closed form at the centres (the renderer is right), and it differs
    # from the pixel average by the footprint error (h^2 / 24) laplacian L.
    np.testing.assert_allclose(one, centre, rtol=1e-5)
    error_one = np.abs(one - average).max()
    error_boxed = np.abs(boxed - average).max()
    print(
        f"\nmax |image - pixel average|: 1 spp {error_one:.3e}, 16 spp {error_boxed:.3e} "
        f"(ratio {error_one / error_boxed:.1f}; midpoint-rule theory 16)"
    )
    # The n x n midpoint rule cuts the footprint error n^2 = 16-fold; allow a factor 2 for the
    # higher-order terms near the light's peak.
    assert error_boxed * 8.0 < error_one


def test_samples_per_pixel_must_be_a_perfect_square():
    for bad in (0, 2, 8, -4):
        with pytest.raises(ValueError, match="samples_per_pixel"):
            RenderSettings(samples_per_pixel=bad)


def test_supersampled_render_is_repeatable_for_any_thread_count():
    scene = parse_scene(
        {
            "camera": _camera(),
            "materials": {"m": {"k_d": 0.5, "k_s": 0.4, "shininess": 30}},
            "shapes": [{"type": "sphere", "material": "m"}],
            "lights": [{"type": "point", "position": [2, 2, 3], "intensity": 5.0}],
        }
    )
    a = render(scene, RenderSettings(samples_per_pixel=9, tessellation=16, threads=1))
    b = render(scene, RenderSettings(samples_per_pixel=9, tessellation=16, threads=2, max_fragments=4096))
    for name in ("radiance", "depth", "normal", "face", "shape_id"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    # n = 3 is odd: the geometry buffers are the 1-spp frame's own (the centre sample).
    centre = render(scene, RenderSettings(tessellation=16))
    assert np.array_equal(a.face, centre.face) and np.array_equal(a.depth, centre.depth)


def _sphere_scene(size: int):
    camera = dict(_camera(), width=size, height=size)
    return parse_scene(
        {
            "camera": camera,
            "materials": {"m": {"k_d": 0.5, "k_s": 0.4, "shininess": 30}},
            "shapes": [{"type": "sphere", "material": "m"}],
            "lights": [{"type": "point", "position": [2, 2, 3], "intensity": 5.0}],
        }
    )


def test_supersampling_splits_large_frames_and_bounds_peak_memory():
    # 520^2 pixels x 16 spp = 4.3M samples > the 2^22 a frame may hold: the samples are drawn as
    # 2 x 2 frames of 2x resolution, so the peak traced memory stays near 4x the 1-spp frame's
    # (one (4 H, 4 W) frame would hold 16x the fragments and buffers).
    scene = _sphere_scene(520)
    peaks = {}
    for spp in (1, 16):
        settings = RenderSettings(samples_per_pixel=spp, tessellation=16, threads=1)
        render(scene, settings)  # warm caches (thread pools, lazy imports) outside the trace
        tracemalloc.start()
        render(scene, settings)
        peaks[spp] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    print(f"\npeak traced memory: 1 spp {peaks[1] / 2**20:.1f} MiB, 16 spp {peaks[16] / 2**20:.1f} MiB")
    assert peaks[16] < 8 * peaks[1]


@pytest.mark.parametrize("frame_samples", [1, 4 * 48 * 48])
def test_split_sample_frames_agree_with_one_frame(monkeypatch, frame_samples):
    # The same 16 sample positions drawn as one (4 H, 4 W) frame, as 2 x 2 frames of (2 H, 2 W)
    # or as 16 shifted (H, W) frames: only the 1/256-pixel snapping differs (it is relative to
    # each frame's pixels), so coverage may differ at a few edge samples and nothing else.
    scene = _sphere_scene(48)
    settings = RenderSettings(samples_per_pixel=16, tessellation=24, threads=1)
    one = render(scene, settings)
    monkeypatch.setattr(render_module, "_FRAME_SAMPLES", frame_samples)
    split = render(scene, settings)
    same = one.face == split.face
    assert same.mean() > 0.99
    difference = np.abs(split.radiance - one.radiance)
    interior = same & (one.face >= 0)
    assert np.quantile(difference[interior], 0.9) < 1e-5 * max(1.0, float(one.radiance.max()))
    assert difference.mean() < 1e-3 * float(one.radiance.max())
    np.testing.assert_allclose(split.depth[interior], one.depth[interior], rtol=1e-5)
