"""Pins for comparison.artefacts: each measure on a synthetic case whose answer is derived here in
closed form (or bounded in closed form), independently of the implementation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtr

from comparison import artefacts as A
from localillum.camera import project_points
from localillum.scene import Camera

# ------------------------------------------------------------------------------------------------
# Mach bands
# ------------------------------------------------------------------------------------------------


def _dog_step(x, s_c, s_s):
    """Continuous DoG response to a unit step at 0: Phi(x/s_c) - Phi(x/s_s)."""
    return ndtr(x / s_c) - ndtr(x / s_s)


@pytest.mark.parametrize(("s_c", "s_s"), [(1.0, 3.0), (1.5, 4.0)])
def test_mach_step_matches_closed_form(s_c, s_s):
    n, edge = 200, 100
    height = 0.7
    profile = np.where(np.arange(n) >= edge, height, 0.0)
    result = A.mach_band_overshoot(profile, sigma_center=s_c, sigma_surround=s_s)
    # The edge lies on the boundary between pixels edge-1 and edge: sample j is at x = j - edge + 1/2.
    x = np.arange(n) - edge + 0.5
    expected = height * _dog_step(x, s_c, s_s)
    np.testing.assert_allclose(result.response, expected, atol=1e-9)
    assert result.overshoot == pytest.approx(expected.max(), abs=1e-9)
    assert result.undershoot == pytest.approx(expected.max(), abs=1e-9)  # antisymmetric
    # Continuous peak at x* = s_c s_s sqrt(2 ln(s_s/s_c) / (s_s^2 - s_c^2)); the sampled peak is at
    # the sample nearest x* and is at most the continuous one.
    x_star = s_c * s_s * math.sqrt(2 * math.log(s_s / s_c) / (s_s**2 - s_c**2))
    peak = height * _dog_step(x_star, s_c, s_s)
    assert result.overshoot <= peak + 1e-12
    assert result.overshoot > 0.98 * peak
    assert result.overshoot_index == edge + round(x_star - 0.5)
    assert result.undershoot_index == edge - 1 - round(x_star - 0.5)


def test_mach_kink_matches_superposition_of_steps():
    # Ramp of slope s starting at sample 100. Samples are pixel averages, so the signal is the
    # staircase with steps of height s at x = m + 1/2 (m >= 0); its Gaussian blur is
    # s * sum_m Phi((x - m - 1/2)/sigma).
    n, kink, s = 220, 100, 0.05
    s_c, s_s = 1.0, 3.0
    k = np.arange(n)
    profile = s * np.maximum(k - kink, 0)
    result = A.mach_band_overshoot(profile, sigma_center=s_c, sigma_surround=s_s)
    m = np.arange(0, 400)
    x = (k - kink)[:, None]

    def blur(sigma):
        return s * ndtr((x - m[None, :] - 0.5) / sigma).sum(axis=1)

    expected = blur(s_c) - blur(s_s)
    np.testing.assert_allclose(result.response, expected, atol=1e-9)
    # Convex corner: a dark band at the kink. Continuous closed form -s (s_s - s_c)/sqrt(2 pi).
    continuous = s * (s_s - s_c) / math.sqrt(2 * math.pi)
    assert result.undershoot_index == kink
    assert result.undershoot == pytest.approx(continuous, rel=0.03)
    # Far from the kink the ramp is linear: no response.
    assert np.all(np.abs(result.response[kink + 25 :]) < 1e-9)
    assert np.all(np.abs(result.response[: kink - 25]) < 1e-9)


def test_mach_sinusoid_transfer_function():
    # DoG of sin(2 pi k/P): the pixel-integrated Gaussian has transfer sinc(f) exp(-2 pi^2 s^2 f^2).
    P, n, amp = 64, 512, 0.5
    s_c, s_s = 1.0, 3.0
    k = np.arange(n)
    profile = amp * np.sin(2 * np.pi * k / P)
    valid = (k > 64) & (k < n - 64)  # the linear extension past the ends is not a sinusoid
    result = A.mach_band_overshoot(profile, sigma_center=s_c, sigma_surround=s_s, valid=valid)
    f = 1.0 / P
    gain = np.sinc(f) * (
        math.exp(-2 * math.pi**2 * s_c**2 * f**2) - math.exp(-2 * math.pi**2 * s_s**2 * f**2)
    )
    assert result.overshoot == pytest.approx(amp * gain, rel=1e-6)
    # Smooth is "zero-ish": far below the band of a step of the same range.
    step = A.mach_band_overshoot(np.where(k >= n // 2, 2 * amp, 0.0))
    assert result.overshoot < 0.1 * step.overshoot


def test_mach_constant_and_linear_profiles_give_no_band():
    k = np.arange(100, dtype=np.float64)
    for profile in (np.full(100, 3.0), 0.2 + 0.01 * k, 5.0 - 0.3 * k):
        result = A.mach_band_overshoot(profile)
        assert result.magnitude < 1e-12


def test_mach_flat_gouraud_phong_ordering():
    # Shading of cos(theta) across 8 facets of 16 px: flat = facet-centre value (steps),
    # Gouraud = linear between facet vertices (slope breaks), Phong = the exact function.
    facets, width = 8, 16
    n = facets * width
    x = (np.arange(n) + 0.5) / n  # pixel centres in [0, 1]
    theta = (x - 0.5) * np.pi * 0.9
    exact = np.cos(theta)
    vertices = np.linspace(0, 1, facets + 1)
    gouraud = np.interp(x, vertices, np.cos((vertices - 0.5) * np.pi * 0.9))
    centres = (np.floor(x * facets) + 0.5) / facets
    flat = np.cos((centres - 0.5) * np.pi * 0.9)
    inner = (np.arange(n) >= width) & (np.arange(n) < n - width)
    bands = {
        name: A.mach_band_overshoot(p, reference=exact, valid=inner).magnitude
        for name, p in (("flat", flat), ("gouraud", gouraud), ("phong", exact))
    }
    assert bands["phong"] == 0.0
    assert bands["flat"] > 3 * bands["gouraud"] > 0.0
    # Batch along rows gives the same extremes as the single row.
    batch = A.mach_band_overshoot(
        np.stack([flat, flat]), reference=np.stack([exact, exact]), valid=np.stack([inner, inner])
    )
    assert batch.magnitude == pytest.approx(bands["flat"])


def test_mach_bad_input():
    with pytest.raises(ValueError, match="NaN or Inf"):
        A.mach_band_overshoot(np.array([0.0, np.nan, 1.0]))
    with pytest.raises(ValueError, match="at least 2"):
        A.mach_band_overshoot(np.array([1.0]))
    with pytest.raises(ValueError, match="sigma_center < sigma_surround"):
        A.mach_band_overshoot(np.zeros(10), sigma_center=3.0, sigma_surround=1.0)
    with pytest.raises(ValueError, match="no valid sample"):
        A.mach_band_overshoot(np.zeros(10), valid=np.zeros(10, bool))


def test_dog_kernel_unit_sum_symmetric_and_pixel_integrated():
    w = A.dog_kernel(2.0)
    assert w.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(w, w[::-1], atol=1e-17)
    centre = w.size // 2
    assert w[centre] == pytest.approx(ndtr(0.25) - ndtr(-0.25), rel=1e-9)


# ------------------------------------------------------------------------------------------------
# Highlights
# ------------------------------------------------------------------------------------------------


def _blob(shape, y0, x0, amp, sigma):
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    return amp * np.exp(-((yy - y0) ** 2 + (xx - x0) ** 2) / (2 * sigma**2))


def test_highlight_peak_gaussian_fit_is_exact_for_a_gaussian_lobe():
    image = _blob((48, 64), 20.3, 31.7, 2.0, 2.5)
    peak = A.highlight_peak(image)
    assert (peak.row, peak.col) == (20, 32)
    assert peak.value == pytest.approx(2.0 * math.exp(-(0.3**2 + 0.3**2) / (2 * 2.5**2)), rel=1e-12)
    assert peak.y == pytest.approx(20.3, abs=1e-9)
    assert peak.x == pytest.approx(31.7, abs=1e-9)
    rough = A.highlight_peak(image, fit="parabola")
    assert abs(rough.y - 20.3) < 0.05 and abs(rough.x - 31.7) < 0.05
    centre = A.highlight_peak(image, fit="none")
    assert (centre.y, centre.x) == (20.0, 32.0)


def test_highlight_peak_respects_mask_and_uses_luminance():
    image = _blob((40, 40), 10, 10, 1.0, 2.0) + _blob((40, 40), 30, 30, 5.0, 2.0)
    mask = np.zeros((40, 40), bool)
    mask[:20, :20] = True
    peak = A.highlight_peak(np.repeat(image[..., None], 3, axis=-1), mask)
    assert (peak.row, peak.col) == (10, 10)
    assert peak.value == pytest.approx(1.0, rel=1e-12)  # grey RGB: Y = sum of weights = 1
    red = np.zeros((40, 40, 3))
    red[..., 0] = image
    assert A.highlight_peak(red).value == pytest.approx(5.0 * 0.2126, rel=1e-12)


def test_missed_highlight_error_closed_form():
    reference = _blob((48, 64), 20.0, 31.0, 2.0, 2.0)
    test = _blob((48, 64), 22.0, 30.0, 1.2, 3.0)
    err = A.missed_highlight_error(image_true=reference, image_test=test)
    assert err.relative_peak_error == pytest.approx(-0.4, abs=1e-12)
    assert err.offset_yx == pytest.approx((2.0, -1.0), abs=1e-9)
    assert err.offset_px == pytest.approx(math.sqrt(5.0), abs=1e-9)
    with pytest.raises(ValueError, match="reference peak"):
        A.missed_highlight_error(image_true=np.zeros_like(reference), image_test=test)
    with pytest.raises(ValueError, match="mask shape"):
        A.highlight_peak(test, np.ones((3, 3), bool))


# ------------------------------------------------------------------------------------------------
# Silhouettes and convergence order
# ------------------------------------------------------------------------------------------------


RADIUS = 150.0


def _disc_and_polygon(n_sides, size=320, centre=(160.3, 159.6), phase=0.1, supersample=4):
    """Disc of radius RADIUS and its inscribed n-gon: centre-sampled masks and pixel coverages.

    Coverage is the fraction of a supersample x supersample grid of points inside each pixel.
    """
    k = supersample
    offsets = (np.arange(k) + 0.5) / k - 0.5
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float64)

    def shapes(y, x):
        y, x = y - centre[0], x - centre[1]
        disc = x**2 + y**2 <= RADIUS**2
        polygon = np.ones_like(disc)
        apothem = RADIUS * math.cos(math.pi / n_sides)
        for i in range(n_sides):
            mid = phase + (i + 0.5) * 2 * math.pi / n_sides
            polygon &= x * math.cos(mid) + y * math.sin(mid) <= apothem
        return disc, polygon

    disc_mask, polygon_mask = shapes(yy, xx)
    disc_cov = np.zeros((size, size))
    polygon_cov = np.zeros((size, size))
    for dy in offsets:
        for dx in offsets:
            d, p = shapes(yy + dy, xx + dx)
            disc_cov += d
            polygon_cov += p
    return disc_mask, polygon_mask, disc_cov / k**2, polygon_cov / k**2


def _deficit(n_sides):
    """Area of the disc minus its inscribed n-gon: r^2 (pi - (n/2) sin(2 pi/n))."""
    return RADIUS**2 * (math.pi - n_sides / 2 * math.sin(2 * math.pi / n_sides))


@pytest.mark.parametrize("n_sides", [8, 32])
def test_silhouette_band_error_is_the_polygon_area_deficit(n_sides):
    disc, polygon, disc_cov, polygon_cov = _disc_and_polygon(n_sides)
    # Centre-sampled binary images: the error is the mismatched pixel count.
    binary = A.silhouette_band_error(
        image_true=disc.astype(float),
        image_test=polygon.astype(float),
        ids_test=polygon,
        ids_true=disc,
        width=2,
    )
    assert binary.sum_abs == binary.mismatched
    # Pixel coverages (the area-averaged image an ideal renderer makes): the band's summed error
    # is the area deficit, up to the 4x4 supersampling of the coverage.
    test = polygon_cov.copy()
    test[150:170, 150:170] += 0.5  # an interior error far from the silhouette must not count
    err = A.silhouette_band_error(
        image_true=disc_cov, image_test=test, ids_test=polygon, ids_true=disc, width=2
    )
    assert err.sum_abs == pytest.approx(_deficit(n_sides), rel=0.01)
    assert err.outside_mean_abs > 0
    assert err.band_pixels < 0.2 * disc.sum()


def test_silhouette_convergence_order_is_two():
    levels = [8, 16, 32, 64]
    errors = []
    for n_sides in levels:
        disc, polygon, disc_cov, polygon_cov = _disc_and_polygon(n_sides)
        errors.append(
            A.silhouette_band_error(
                image_true=disc_cov, image_test=polygon_cov, ids_test=polygon, ids_true=disc
            ).sum_abs
        )
    exact = [_deficit(n) for n in levels]
    np.testing.assert_allclose(errors, exact, rtol=0.02)
    fit = A.fit_convergence_order(levels, errors)
    assert fit.order == pytest.approx(2.0, abs=0.03)
    exact_fit = A.fit_convergence_order(levels, exact)
    assert fit.constant == pytest.approx(exact_fit.constant, rel=0.03)
    # The deficit's leading term is (2 pi^3 / 3) r^2 / n^2: the exact fit approaches it.
    assert _deficit(1024) * 1024**2 == pytest.approx(2 * math.pi**3 / 3 * RADIUS**2, rel=1e-5)
    assert exact_fit.constant == pytest.approx(2 * math.pi**3 / 3 * RADIUS**2, rel=0.06)


def test_silhouette_band_error_input_checks():
    img = np.zeros((8, 8))
    with pytest.raises(ValueError, match="must match"):
        A.silhouette_band_error(image_true=img, image_test=img, ids_test=np.zeros((4, 4), bool))
    with pytest.raises(ValueError, match="bool or integer"):
        A.silhouette_band_error(image_true=img, image_test=img, ids_test=np.zeros((8, 8), float))
    bad = img.copy()
    bad[0, 0] = np.nan
    ids = np.zeros((8, 8), bool)
    ids[2:6, 2:6] = True
    with pytest.raises(ValueError, match="NaN or Inf"):
        A.silhouette_band_error(image_true=img, image_test=bad, ids_test=ids)


def test_fit_convergence_order_exact_and_noisy():
    n = np.array([4, 8, 16, 32, 64, 128], dtype=float)
    fit = A.fit_convergence_order(n, 3.0 * n**-2)
    assert fit.order == pytest.approx(2.0, abs=1e-12)
    assert fit.constant == pytest.approx(3.0, rel=1e-12)
    assert fit.residual_rms < 1e-12
    np.testing.assert_allclose(fit.predict(n), 3.0 * n**-2, rtol=1e-12)
    wobble = np.array([1.05, 0.95, 1.04, 0.96, 1.05, 0.95])
    assert A.fit_convergence_order(n, 3.0 * n**-2 * wobble).order == pytest.approx(2.0, abs=0.05)
    with pytest.raises(ValueError, match="finite and > 0"):
        A.fit_convergence_order([1, 2], [1.0, 0.0])
    with pytest.raises(ValueError, match=">= 2 levels"):
        A.fit_convergence_order([1], [1.0])
    with pytest.raises(ValueError, match="distinct"):
        A.fit_convergence_order([2, 2], [1.0, 0.5])


# ------------------------------------------------------------------------------------------------
# Orientation dependence
# ------------------------------------------------------------------------------------------------


def test_rotate_image_turns_counter_clockwise_on_screen():
    image = np.zeros((41, 41))
    image[20, 30] = 1.0  # 10 px right of the centre (20, 20)
    rotated, valid = A.rotate_image(image, 90.0)
    assert np.unravel_index(np.argmax(rotated), rotated.shape) == (10, 20)  # now 10 px up
    assert rotated.max() == pytest.approx(1.0, abs=1e-9)
    assert valid.all()  # a square image rotated by 90 degrees about its centre maps onto itself
    back, _ = A.rotate_image_back(rotated, 90.0)
    np.testing.assert_allclose(back, image, atol=1e-9)


def test_roll_up_vector_rotates_projected_points_counter_clockwise():
    origin, target = np.array([1.0, 2.0, 5.0]), np.array([0.2, -0.3, 0.0])
    up = np.array([0.0, 1.0, 0.0])
    base = Camera(origin, target, up, 50.0, "x", 65, 65, 0.01, 100.0)
    points = np.array([[0.5, 0.1, 0.3], [-0.7, 0.4, -0.2], [0.3, -0.8, 0.9]])
    xy, _ = project_points(base, points)
    angle = 30.0
    rolled = Camera(
        origin, target, A.roll_up_vector(origin, target, up, angle), 50.0, "x", 65, 65, 0.01, 100.0
    )
    xy_rolled, _ = project_points(rolled, points)
    # Expected: rotate the raster offset CCW on screen (screen y up = -raster y).
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    dx, dy_up = xy[:, 0] - 32.5, -(xy[:, 1] - 32.5)
    expected = np.stack([32.5 + c * dx - s * dy_up, 32.5 - (s * dx + c * dy_up)], axis=1)
    np.testing.assert_allclose(xy_rolled, expected, atol=1e-9)


def test_orientation_dependence_zero_for_a_rotation_invariant_image():
    size, s = 81, 12.0
    yy, xx = np.mgrid[0:size, 0:size] - (size - 1) / 2
    radial = np.exp(-(xx**2 + yy**2) / (2 * s**2))
    result = A.orientation_dependence(lambda angle: radial, [0.0, 15.0, 30.0, 45.0, 90.0])
    # Bilinear resampling error bound: (h^2/8)(|f_xx| + |f_yy|) <= 1/(4 s^2) for this Gaussian.
    assert np.all(result.max_abs <= 1.0 / (4 * s**2))
    assert result.mean_abs[0] == 0.0
    assert np.all(result.pixels > 0.5 * size * size)


def _quad_render(angle, corners, mode, size=481, half=160.0):
    """Synthetic renderer of a head-on square quad rotated CCW by ``angle`` on screen.

    mode "scanline": the lecture's scan-line interpolation of the quad itself, which equals
    bilinear interpolation at 0 degrees and the split along the diagonal that is horizontal on
    screen at 45 degrees (the scan lines then cross the two edges meeting at the top vertex, then
    the two meeting at the bottom one); only those two angles are needed here.
    mode "mesh": a fixed triangulation along the (0,0)-(1,1) diagonal that turns with the quad.
    """
    c00, c10, c01, c11 = corners
    centre = (size - 1) / 2
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float64)
    x, y = xx - centre, centre - yy
    t = math.radians(angle)
    # Quad frame: undo the rotation, then map [-half, half]^2 to (u, v) in [0, 1]^2.
    xq, yq = math.cos(t) * x + math.sin(t) * y, -math.sin(t) * x + math.cos(t) * y
    u, v = (xq + half) / (2 * half), (yq + half) / (2 * half)
    inside = (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    bilinear = c00 * (1 - u) * (1 - v) + c10 * u * (1 - v) + c01 * (1 - u) * v + c11 * u * v
    split_main = np.where(
        u >= v, c00 + (c10 - c00) * u + (c11 - c10) * v, c00 + (c11 - c01) * u + (c01 - c00) * v
    )
    # Diagonal (1,0)-(0,1): triangles (0,0),(1,0),(0,1) where u + v <= 1, else (1,0),(1,1),(0,1).
    split_anti = np.where(
        u + v <= 1,
        c00 + (c10 - c00) * u + (c01 - c00) * v,
        c11 + (c11 - c01) * (u - 1) + (c11 - c10) * (v - 1),
    )
    if mode == "mesh":
        image = split_main
    elif angle == 0.0:
        image = bilinear
    elif angle == 45.0:
        # At 45 degrees CCW the corners (u, v) = (0, 1) and (1, 0) are the left and right vertices.
        image = split_anti
    else:
        raise ValueError(angle)
    return np.where(inside, image, 0.0), inside


def test_orientation_dependence_of_scanline_quad_is_twist_over_twelve():
    corners = (1.0, 0.0, 0.0, 1.0)  # twist k = 2
    result = A.orientation_dependence(lambda a: _quad_render(a, corners, "scanline"), [45.0])
    expected = A.split_quad_gap(*corners)["bilinear_vs_split"]
    assert expected == pytest.approx(2.0 / 12.0)
    # The quad (half side 160 px, half diagonal 226 px) stays inside the 481 px image at every
    # angle. The compared region stops about 2 px inside its edge, where the gap vanishes: that
    # lifts the mean by about 4 x 2/320 x (1 - 1/2) = 1.3 % here.
    assert result.mean_abs[0] == pytest.approx(expected, rel=0.03)
    # A triangle mesh that turns with the quad is covariant: resampling error only.
    mesh = A.orientation_dependence(lambda a: _quad_render(a, corners, "mesh"), [10.0, 30.0, 45.0])
    assert np.all(mesh.mean_abs < 0.01 * expected)


def test_split_quad_gap_matches_numerical_integration():
    rng = np.random.default_rng(5)
    m = 1000
    u, v = np.meshgrid((np.arange(m) + 0.5) / m, (np.arange(m) + 0.5) / m)
    for _ in range(3):
        c00, c10, c01, c11 = rng.uniform(-1, 2, 4)
        bilinear = c00 * (1 - u) * (1 - v) + c10 * u * (1 - v) + c01 * (1 - u) * v + c11 * u * v
        t1 = np.where(
            u >= v, c00 + (c10 - c00) * u + (c11 - c10) * v, c00 + (c11 - c01) * u + (c01 - c00) * v
        )
        t2 = np.where(
            u + v <= 1,
            c00 + (c10 - c00) * u + (c01 - c00) * v,
            c11 + (c11 - c01) * (u - 1) + (c11 - c10) * (v - 1),
        )
        gap = A.split_quad_gap(c00, c10, c01, c11)
        assert gap["twist"] == pytest.approx(c00 - c10 - c01 + c11)
        assert np.mean(np.abs(bilinear - t1)) == pytest.approx(gap["bilinear_vs_split"], rel=1e-4)
        assert np.mean(np.abs(bilinear - t2)) == pytest.approx(gap["bilinear_vs_split"], rel=1e-4)
        assert np.mean(np.abs(t1 - t2)) == pytest.approx(gap["split_vs_split"], rel=1e-4)


# ------------------------------------------------------------------------------------------------
# Perspective dependence
# ------------------------------------------------------------------------------------------------


def _mean_gap(r):
    """Mean over the screen fraction of alpha - t(alpha): 1/2 - 1/(1-r) + r ln(1/r)/(1-r)^2."""
    return 0.5 - 1.0 / (1.0 - r) + r * math.log(1.0 / r) / (1.0 - r) ** 2


def test_perspective_error_on_an_exact_plane():
    # View space: camera at the origin looking down -z; the scan column x = 0 meets the plane
    # z = a + b y. The ray through screen coordinate s (= y / -z) hits it at depth
    # w = -a / (1 + b s), at y = s w. The attribute u = y is linear on the plane, so
    # perspective-correct interpolation reproduces u(s) = s w(s) exactly.
    a, b = -2.0, 3.0
    s0, s1 = -0.25, 0.3
    s = np.linspace(s0, s1, 20001)
    w = -a / (1 + b * s)
    u_correct = s * w
    u0, u1 = u_correct[0], u_correct[-1]
    u_screen = u0 + (s - s0) / (s1 - s0) * (u1 - u0)
    r = w[-1] / w[0]
    stats = A.perspective_error(u_screen, u_correct)
    span = abs(u1 - u0)
    assert stats.max_abs == pytest.approx(span * A.screen_linear_max_error(r), rel=1e-6)
    assert stats.mean_abs == pytest.approx(span * abs(_mean_gap(r)), rel=1e-4)
    assert stats.pixels == s.size
    # Masking half of the span keeps only that half.
    half = s < (s0 + s1) / 2
    assert A.perspective_error(u_screen, u_correct, half).pixels == int(half.sum())


@pytest.mark.parametrize("r", [0.1, 2.0, 10.0, 100.0])
def test_screen_linear_max_error_matches_brute_force(r):
    alpha = np.linspace(0, 1, 200001)
    t = alpha / (alpha + r * (1 - alpha))
    assert A.screen_linear_max_error(r) == pytest.approx(np.max(np.abs(alpha - t)), abs=1e-9)
    mean = np.trapezoid(alpha - t, alpha)
    assert abs(mean) == pytest.approx(abs(_mean_gap(r)), rel=1e-6)


def test_perspective_error_images_and_checks():
    correct = np.ones((4, 5, 3))
    screen = correct.copy()
    screen[0, 0] = [1.3, 1.3, 1.3]
    stats = A.perspective_error(screen, correct)
    assert stats.max_abs == pytest.approx(0.3)
    assert stats.mean_abs == pytest.approx(0.3 / 20)
    assert stats.relative == pytest.approx(0.3 / 20)
    with pytest.raises(ValueError, match="shapes differ"):
        A.perspective_error(screen, correct[:2])
    with pytest.raises(ValueError, match="empty mask"):
        A.perspective_error(screen, correct, np.zeros((4, 5), bool))
    with pytest.raises(ValueError, match="finite and > 0"):
        A.screen_linear_max_error(0.0)
    assert A.screen_linear_max_error(1.0) == 0.0
    assert A.screen_linear_max_error(4.0) == pytest.approx(1.0 / 3.0)
    assert A.screen_linear_max_error(0.25) == pytest.approx(1.0 / 3.0)


# ------------------------------------------------------------------------------------------------
# Refinement knee
# ------------------------------------------------------------------------------------------------


def test_refinement_knee_gain_threshold_and_noise_floor():
    levels = [4, 8, 16, 32, 64, 128]
    errors = [1.0, 0.25, 0.0625, 0.06, 0.059, 0.0589]
    knee = A.refinement_knee(levels, errors)
    np.testing.assert_allclose(knee.gain_per_doubling[:3], [0.75, 0.75, 1 - 0.06 / 0.0625])
    assert (knee.level, knee.index, knee.reached, knee.reason) == (16.0, 2, True, "gain below threshold")
    floor = A.refinement_knee(levels, errors, noise_floor=0.3)
    assert (floor.level, floor.reason) == (8.0, "noise floor")
    # Shuffled input is sorted by level first.
    order = [3, 0, 5, 1, 4, 2]
    shuffled = A.refinement_knee([levels[i] for i in order], [errors[i] for i in order])
    assert shuffled.level == 16.0


def test_refinement_knee_power_law_never_stops_and_costs_count():
    n = np.array([4, 8, 16, 32, 64], dtype=float)
    e = n**-2
    free = A.refinement_knee(n, e)
    assert (free.level, free.reached, free.reason) == (64.0, False, "not reached")
    np.testing.assert_allclose(free.gain_per_doubling, 0.75)
    # Cost ~ n^4: one level doubling is four cost doublings; the gain per cost doubling is
    # 1 - (1/4)^(1/4) = 1 - 2^-1/2.
    priced = A.refinement_knee(n, e, costs=n**4, min_gain=0.3)
    np.testing.assert_allclose(priced.gain_per_doubling, 1 - 2**-0.5)
    assert (priced.level, priced.reason) == (4.0, "gain below threshold")
    assert not A.refinement_knee(n, e, costs=n**4, min_gain=0.25).reached
    # An error that grows does not pay.
    assert A.refinement_knee([1, 2, 4], [1.0, 0.5, 0.6]).level == 2.0
    with pytest.raises(ValueError, match="costs must increase"):
        A.refinement_knee(n, e, costs=n[::-1])
    with pytest.raises(ValueError, match="distinct"):
        A.refinement_knee([1, 1], [1.0, 0.5])


# ------------------------------------------------------------------------------------------------
# Stability helpers
# ------------------------------------------------------------------------------------------------


def test_max_relative_jump():
    assert A.max_relative_jump([1.0, 1.1, 1.21, 5.0]) == (pytest.approx(3.79 / 5.0), 2)
    assert A.max_relative_jump([1.0, -1.0]) == (2.0, 0)
    assert A.max_relative_jump([3.0, 0.0]) == (1.0, 0)
    assert A.max_relative_jump([0.0, 0.0, 0.0]) == (0.0, 0)
    assert A.max_relative_jump([2.0]) == (0.0, 0)
    assert A.max_relative_jump([1.0, np.nan, 1.0]) == (math.inf, 1)
    assert A.max_relative_jump([1.0, 2.0, np.inf]) == (math.inf, 2)
    # A smooth sweep: f(n) = 1/n on a log grid with ratio q jumps by 1 - 1/q at every step.
    q = 10 ** (4 / 49)
    n = q ** np.arange(50)
    jump, _ = A.max_relative_jump(1.0 / n)
    assert jump == pytest.approx(1 - 1 / q, rel=1e-12)
    # Images along a sweep: the worst pixel counts.
    images = np.ones((3, 4, 4))
    images[2, 1, 1] = 1.5
    assert A.max_relative_jump(images) == (pytest.approx(0.5 / 1.5), 1)


def test_is_finite_bounded():
    assert A.is_finite_bounded([0.0, 1.0, 2.0], 2.0)
    assert not A.is_finite_bounded([0.0, 1.0, 2.0], 1.5)
    assert not A.is_finite_bounded([0.0, np.nan], 10.0)
    assert not A.is_finite_bounded([0.0, np.inf], 10.0)
    assert not A.is_finite_bounded([-1e-3, 1.0], 10.0, lower=0.0)
    assert A.is_finite_bounded([-3.0, 3.0], 3.0)


def test_luminance():
    assert A.luminance(np.array([[1.0, 0.0, 0.0]]))[0] == pytest.approx(0.2126)
    assert A.luminance(np.ones((2, 2, 3))) == pytest.approx(np.ones((2, 2)))
    with pytest.raises(ValueError, match="linear RGB"):
        A.luminance(np.ones((4, 4)))


def test_comparison_functions_take_image_true_then_image_test():
    """Positional order (image_true, image_test) everywhere: a swap changes these values."""
    from comparison.measures.metrics import relmse
    from comparison.sweep.points import measure

    reference = _blob((48, 64), 20.0, 31.0, 2.0, 2.0)  # peak 2.0
    test = _blob((48, 64), 22.0, 30.0, 1.2, 3.0)  # peak 1.2
    assert A.missed_highlight_error(reference, test).relative_peak_error == pytest.approx(-0.4, abs=1e-12)
    # Swapped: (2.0 - 1.2) / 1.2 = +2/3, a brighter highlight instead of a dimmer one.
    assert A.missed_highlight_error(test, reference).relative_peak_error == pytest.approx(2 / 3, abs=1e-12)
    # relMSE weighs by the truth: true 1, test 2 gives 1 / (1 + 0.01); swapped 1 / (4 + 0.01).
    one, two = np.ones((4, 4, 3)), np.full((4, 4, 3), 2.0)
    assert relmse(one, two).value == pytest.approx(1 / 1.01, rel=1e-12)
    assert measure(one, two, [])[0] == pytest.approx(1 / 1.01, rel=1e-12)
    assert measure(two, one, [])[0] == pytest.approx(1 / 4.01, rel=1e-12)
