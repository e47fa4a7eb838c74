"""Numbers for the artefacts the lecture names: Mach bands, missed highlights, silhouette faceting,
orientation and perspective dependence, "refine the triangulation", and stability of sweeps.

Every measure is a pure function of images or arrays (NumPy/SciPy), never of the renderer, so each
can be pinned on a synthetic case whose answer is known in closed form (``tests/comparison/test_artefacts.py``).
Image conventions are those of :class:`localillum.render.Image`: arrays (H, W) or (H, W, C), row 0
at the top, pixel (row i, col j) centred at raster (j + 0.5, i + 0.5). Where a measure needs one
value per pixel, colour images are reduced to the Rec. 709 luminance of linear RGB (:func:`luminance`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.ndimage
import scipy.special

from localillum.radiometry import REC709_LUMINANCE

__all__ = [
    "ConvergenceFit",
    "DifferenceStats",
    "HighlightError",
    "HighlightPeak",
    "MachBands",
    "OrientationDependence",
    "RefinementKnee",
    "SilhouetteError",
    "dog_kernel",
    "fit_convergence_order",
    "highlight_peak",
    "is_finite_bounded",
    "luminance",
    "mach_band_overshoot",
    "max_relative_jump",
    "missed_highlight_error",
    "orientation_dependence",
    "perspective_error",
    "refinement_knee",
    "roll_up_vector",
    "rotate_image",
    "rotate_image_back",
    "screen_linear_max_error",
    "silhouette_band_error",
    "split_quad_gap",
]

REC709 = np.asarray(REC709_LUMINANCE)


def luminance(image: np.ndarray) -> np.ndarray:
    """Rec. 709 / sRGB luminance Y of linear RGB.

    image: (..., 3) linear RGB (any unit) -> (...) float64 in the same unit.
    """
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ValueError(f"luminance: expected (..., 3) linear RGB, got shape {a.shape}")
    return a @ REC709


def _scalar_image(image: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 3:
        if a.shape[-1] == 1:
            return a[..., 0]
        if a.shape[-1] == 3:
            return luminance(a)
    if a.ndim != 2:
        raise ValueError(f"{what}: expected an (H, W), (H, W, 1) or (H, W, 3) image, got shape {a.shape}")
    return a


# ------------------------------------------------------------------------------------------------
# Mach bands
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MachBands:
    """Result of :func:`mach_band_overshoot`.

    response: (..., N) float64 centre-surround (DoG) response along the profile, in the profile's
    unit. overshoot: max(response) >= 0 (bright band); undershoot: max(-response) >= 0 (dark band),
    both over the valid samples (over all profiles of a batch). overshoot_index / undershoot_index:
    the sample index along the last axis where they occur.
    """

    response: np.ndarray
    overshoot: float
    undershoot: float
    overshoot_index: int
    undershoot_index: int

    @property
    def magnitude(self) -> float:
        """max(overshoot, undershoot): the strength of the strongest band."""
        return max(self.overshoot, self.undershoot)


def dog_kernel(sigma: float, radius: int | None = None) -> np.ndarray:
    """Unit-sum discrete Gaussian whose taps are the Gaussian integrated over each pixel.

    w_m = Phi((m + 1/2)/sigma) - Phi((m - 1/2)/sigma), m = -radius..radius (radius defaults to
    ceil(6 sigma) + 1; the taps are renormalised to sum 1, a change below 1e-9). Treating a sample
    as the average over its pixel makes the response to a step between two pixels exactly
    Phi(x/sigma) at distance x from the edge, and the taps are symmetric with unit sum, so
    constant and linear profiles pass unchanged.
    """
    if not (sigma > 0 and math.isfinite(sigma)):
        raise ValueError(f"dog_kernel: sigma must be a finite number > 0, got {sigma!r}")
    radius = math.ceil(6.0 * sigma) + 1 if radius is None else int(radius)
    m = np.arange(-radius, radius + 1, dtype=np.float64)
    w = scipy.special.ndtr((m + 0.5) / sigma) - scipy.special.ndtr((m - 0.5) / sigma)
    return w / w.sum()


def mach_band_overshoot(
    profile: np.ndarray,
    *,
    sigma_center: float = 1.0,
    sigma_surround: float = 3.0,
    reference: np.ndarray | None = None,
    valid: np.ndarray | None = None,
) -> MachBands:
    """Mach-band strength: the lateral-inhibition response along a scan line.

    Model (difference of Gaussians, centre minus surround: the lateral-inhibition account of Mach bands):
    R = (G_c - G_s) * I, with G_c, G_s unit-sum Gaussians of standard deviations ``sigma_center``
    and ``sigma_surround`` in pixels (defaults 1 and 3 px; the measure depends on the image scale
    through them) built by :func:`dog_kernel`. Because both kernels have unit sum and are
    symmetric, R = 0 exactly on constant and linear stretches: it answers only where the profile's
    value or slope changes. Perceived brightness is I + R, so max(R) is the bright band the eye adds
    and max(-R) the dark band (both in the profile's unit; divide by the step or contrast yourself
    for a relative figure).

    Closed forms (continuous profile, s_c = sigma_center, s_s = sigma_surround):
    * unit step at x = 0: R(x) = Phi(x/s_c) - Phi(x/s_s); its peak is at
      x* = s_c s_s sqrt(2 ln(s_s/s_c) / (s_s^2 - s_c^2)). Sampled at pixel centres with the edge on a
      pixel boundary the response is R(j + 1/2) (to 1e-9, the kernels' truncation).
    * kink of slope s at 0 (s x for x > 0, 0 before): R(0) = -s (s_s - s_c)/sqrt(2 pi) (a dark band
      at a convex corner, a bright one at a concave corner).
    * smooth profile: R ~ (s_c^2 - s_s^2)/2 I'', so a smooth (Phong-like) profile gives a response of
      the order of its curvature only; a sinusoid of period P is scaled by
      sinc(1/P) (exp(-2 pi^2 s_c^2/P^2) - exp(-2 pi^2 s_s^2/P^2)).
    So flat shading (steps) gives O(step) bands, Gouraud (slope breaks) O(slope change x sigma),
    Phong (smooth) nearly none.

    profile: (N,) or (..., N) values along a scan line (e.g. ``luminance(image)[row]``); N >= 2.
    reference: same shape; if given, the response of profile - reference (R is linear), so that
    the true shading's own curvature is not counted as an artefact.
    valid: bool mask of the profile's shape; only valid samples count for the extremes (e.g. the
    object's coverage on that row). Outside the profile the signal is extended linearly from its
    two end samples, so a ramp that reaches the border gives no false band there.
    """
    I = np.asarray(profile, dtype=np.float64)
    if I.ndim == 0 or I.shape[-1] < 2:
        raise ValueError(
            f"mach_band_overshoot: expected a profile of at least 2 samples, got shape {I.shape}"
        )
    if reference is not None:
        ref = np.asarray(reference, dtype=np.float64)
        if ref.shape != I.shape:
            raise ValueError(f"mach_band_overshoot: reference shape {ref.shape} != profile shape {I.shape}")
        I = I - ref
    if not np.all(np.isfinite(I)):
        raise ValueError("mach_band_overshoot: the profile has NaN or Inf values")
    if not (0 < sigma_center < sigma_surround):
        raise ValueError(
            "mach_band_overshoot: expected 0 < sigma_center < sigma_surround, got "
            f"{sigma_center!r}, {sigma_surround!r}"
        )
    g_c = dog_kernel(sigma_center)
    g_s = dog_kernel(sigma_surround)
    pad = g_s.size // 2
    k = np.arange(1, pad + 1, dtype=np.float64)
    left = I[..., :1] - (I[..., 1:2] - I[..., :1]) * k[::-1]
    right = I[..., -1:] + (I[..., -1:] - I[..., -2:-1]) * k
    padded = np.concatenate([left, I, right], axis=-1)
    centre_radius = g_c.size // 2
    kernel = np.zeros_like(g_s)
    kernel[pad - centre_radius : pad + centre_radius + 1] += g_c
    kernel -= g_s
    response = scipy.ndimage.correlate1d(padded, kernel, axis=-1, mode="nearest")[
        ..., pad : pad + I.shape[-1]
    ]
    mask = (
        np.ones(I.shape, dtype=bool)
        if valid is None
        else np.broadcast_to(np.asarray(valid, dtype=bool), I.shape)
    )
    if not mask.any():
        raise ValueError("mach_band_overshoot: no valid sample")
    masked_hi = np.where(mask, response, -np.inf)
    masked_lo = np.where(mask, -response, -np.inf)
    i_hi = int(np.argmax(masked_hi))
    i_lo = int(np.argmax(masked_lo))
    over = max(float(masked_hi.reshape(-1)[i_hi]), 0.0)
    under = max(float(masked_lo.reshape(-1)[i_lo]), 0.0)
    n = I.shape[-1]
    return MachBands(response, over, under, i_hi % n, i_lo % n)


# ------------------------------------------------------------------------------------------------
# Missed highlights
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HighlightPeak:
    """Brightest pixel of an image region and its sub-pixel position.

    value: the largest pixel value (the image's unit; luminance for RGB). row, col: its pixel.
    y, x: sub-pixel position in pixel-index coordinates (pixel centres at integers): a 3-point
    fit through the peak and its 4-neighbours (see :func:`highlight_peak`).
    """

    value: float
    row: int
    col: int
    y: float
    x: float


@dataclass(frozen=True)
class HighlightError:
    """Result of :func:`missed_highlight_error` (test against reference)."""

    test: HighlightPeak
    reference: HighlightPeak
    relative_peak_error: float
    offset_px: float
    offset_yx: tuple[float, float]


def _three_point_offset(m: float, c: float, p: float, fit: str) -> float:
    """Vertex offset in (-1/2, 1/2) of the parabola through (-1, m), (0, c), (1, p)."""
    if fit == "gaussian" and m > 0 and c > 0 and p > 0:
        m, c, p = math.log(m), math.log(c), math.log(p)
    denominator = m - 2.0 * c + p
    if denominator >= 0:  # not a strict maximum along this axis (plateau or one-sided)
        return 0.0
    return float(np.clip(0.5 * (m - p) / denominator, -0.5, 0.5))


def highlight_peak(
    image: np.ndarray, mask: np.ndarray | None = None, *, fit: str = "gaussian"
) -> HighlightPeak:
    """The highlight's peak value and position.

    Method: the brightest pixel inside ``mask`` (ties: the first in row-major order); its sub-pixel
    position from a 3-point fit along each axis through the peak and its two neighbours:
    ``fit="gaussian"`` fits a parabola to log values (exact for a sampled Gaussian lobe, the shape
    of a cos^n highlight near its peak: cos^n a ~ exp(-n a^2 / 2)), ``"parabola"`` to the values
    themselves, ``"none"`` keeps the pixel centre. Neighbours outside the image or the mask, or a
    non-strict maximum, give no shift along that axis.

    image: (H, W) or (H, W, 3) (luminance is used), e.g. a render's radiance or its specular part.
    mask: (H, W) bool, e.g. the highlighted object's coverage; None = whole image.
    """
    if fit not in ("gaussian", "parabola", "none"):
        raise ValueError(f"highlight_peak: fit must be gaussian, parabola or none, got {fit!r}")
    a = _scalar_image(image, "highlight_peak")
    m = np.ones(a.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if m.shape != a.shape:
        raise ValueError(f"highlight_peak: mask shape {m.shape} != image shape {a.shape}")
    usable = m & np.isfinite(a)
    if not usable.any():
        raise ValueError("highlight_peak: no finite pixel inside the mask")
    masked = np.where(usable, a, -np.inf)
    index = int(np.argmax(masked))
    row, col = divmod(index, a.shape[1])
    value = float(a[row, col])
    offsets = [0.0, 0.0]
    if fit != "none":
        for axis, (dr, dc) in enumerate(((1, 0), (0, 1))):
            r0, c0, r1, c1 = row - dr, col - dc, row + dr, col + dc
            if (
                r0 >= 0
                and c0 >= 0
                and r1 < a.shape[0]
                and c1 < a.shape[1]
                and usable[r0, c0]
                and usable[r1, c1]
            ):
                offsets[axis] = _three_point_offset(a[r0, c0], value, a[r1, c1], fit)
    return HighlightPeak(value, row, col, row + offsets[0], col + offsets[1])


def missed_highlight_error(
    image_true: np.ndarray,
    image_test: np.ndarray,
    mask: np.ndarray | None = None,
    *,
    mask_true: np.ndarray | None = None,
    fit: str = "gaussian",
) -> HighlightError:
    """How far a highlight is missed: relative peak error and position offset.

    relative_peak_error = (peak_test - peak_ref) / peak_ref (negative: the highlight is too dim or
    missed, as Gouraud does when the highlight falls inside a polygon); offset_px = Euclidean
    distance between the sub-pixel peak positions of :func:`highlight_peak` (same ``fit``);
    offset_yx = test - reference. image_true is the reference, image_test the image judged (the
    argument order of every comparison function, as in scikit-image). mask restricts the test
    image (and the reference too unless mask_true is given). Raises ValueError if the reference
    peak is not > 0.
    """
    t = highlight_peak(image_test, mask, fit=fit)
    r = highlight_peak(image_true, mask if mask_true is None else mask_true, fit=fit)
    if not r.value > 0:
        raise ValueError(f"missed_highlight_error: reference peak must be > 0, got {r.value!r}")
    dy, dx = t.y - r.y, t.x - r.x
    return HighlightError(t, r, (t.value - r.value) / r.value, math.hypot(dy, dx), (dy, dx))


# ------------------------------------------------------------------------------------------------
# Silhouettes and convergence order
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SilhouetteError:
    """Result of :func:`silhouette_band_error`.

    mean_abs, rms: mean and root-mean-square of |test - reference| (channel mean) over the band.
    sum_abs: the sum over the band (pixel-units x image unit): for binary coverage images it is the
    number of pixels whose coverage differs, i.e. the area error in pixels.
    mismatched: band pixels whose coverage (id) differs between test and reference.
    band_pixels: pixels in the band. outside_mean_abs: mean |test - reference| over pixels outside
    the band (NaN when there are none), for contrast with the interior error.
    """

    mean_abs: float
    rms: float
    sum_abs: float
    mismatched: int
    band_pixels: int
    outside_mean_abs: float


def _ids(ids: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(ids)
    if a.ndim != 2 or a.dtype.kind not in "biu":
        raise ValueError(
            f"silhouette_band_error: {what} must be an (H, W) bool or integer array, "
            f"got shape {a.shape} dtype {a.dtype}"
        )
    return a.astype(np.int64)


def silhouette_band_error(
    image_true: np.ndarray,
    image_test: np.ndarray,
    ids_test: np.ndarray,
    ids_true: np.ndarray | None = None,
    width: int = 2,
) -> SilhouetteError:
    """Error in a band around the silhouettes (the lecture's "polygon silhouette").

    Method: the band is the union of :func:`comparison.metrics.silhouette_band` of both id maps
    (every pixel within ``width`` pixels, Chebyshev, of a pixel carrying another id) and of every
    pixel whose id differs between test and reference, so both outlines and the whole region
    between them count however far the silhouette moved. Ids are coverage masks (bool) or
    per-object ids with -1 for background, such as ``Image.shape_id``; do not pass ``Image.face``,
    whose ids change at every triangle edge. Against tessellation level n, an inscribed polygon's
    area deficit falls as n^-2 (:func:`fit_convergence_order`).

    image_true (the reference), image_test: (H, W) or (H, W, C) images of the same shape.
    ids_test: (H, W) ids of image_test; ids_true (of the reference) defaults to ids_test (a
    reference without its own ids, e.g. one path-traced image).
    """
    from .metrics import silhouette_band

    t = np.asarray(image_test, dtype=np.float64)
    r = np.asarray(image_true, dtype=np.float64)
    if t.shape != r.shape or t.ndim not in (2, 3):
        raise ValueError(
            f"silhouette_band_error: image_test {t.shape} and image_true {r.shape} must be "
            "equal (H, W) or (H, W, C) images"
        )
    a = _ids(ids_test, "ids_test")
    b = a if ids_true is None else _ids(ids_true, "ids_true")
    if a.shape != t.shape[:2] or b.shape != t.shape[:2]:
        raise ValueError(
            f"silhouette_band_error: id maps {a.shape}, {b.shape} must match the image {t.shape[:2]}"
        )
    band = silhouette_band(a, width) | silhouette_band(b, width) | (a != b)
    diff = np.abs(t - r)
    if diff.ndim == 3:
        diff = diff.mean(axis=-1)
    if not np.all(np.isfinite(diff)):
        raise ValueError("silhouette_band_error: the images have NaN or Inf values")
    count = int(band.sum())
    inside = diff[band]
    outside = diff[~band]
    return SilhouetteError(
        mean_abs=float(inside.mean()) if count else 0.0,
        rms=float(np.sqrt(np.mean(inside**2))) if count else 0.0,
        sum_abs=float(inside.sum()),
        mismatched=int(np.sum((a != b) & band)),
        band_pixels=count,
        outside_mean_abs=float(outside.mean()) if outside.size else float("nan"),
    )


@dataclass(frozen=True)
class ConvergenceFit:
    """error ~ constant * level^-order, fitted by least squares in log-log.

    residual_rms: RMS of the log(error) residuals (0 for an exact power law).
    """

    order: float
    constant: float
    residual_rms: float

    def predict(self, level) -> np.ndarray:
        return self.constant * np.asarray(level, dtype=np.float64) ** (-self.order)


def fit_convergence_order(levels: Sequence[float], errors: Sequence[float]) -> ConvergenceFit:
    """Order p of error ~ C n^-p: ordinary least squares of log(error) on log(level).

    levels: (K,) > 0, e.g. tessellation levels; errors: (K,) > 0 and finite. K >= 2 distinct levels.
    Non-positive or non-finite errors raise ValueError (an error that reached exactly 0 has no
    order: drop it, or fit above the noise floor).
    """
    n = np.asarray(levels, dtype=np.float64).reshape(-1)
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if n.shape != e.shape or n.size < 2:
        raise ValueError(
            f"fit_convergence_order: expected >= 2 levels and as many errors, got {n.size}, {e.size}"
        )
    if not (np.all(np.isfinite(n)) and np.all(n > 0)):
        raise ValueError("fit_convergence_order: levels must be finite and > 0")
    if not (np.all(np.isfinite(e)) and np.all(e > 0)):
        raise ValueError(f"fit_convergence_order: errors must be finite and > 0, got {e.tolist()}")
    x, y = np.log(n), np.log(e)
    if np.ptp(x) == 0:
        raise ValueError("fit_convergence_order: needs at least two distinct levels")
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    return ConvergenceFit(float(-slope), float(math.exp(intercept)), float(np.sqrt(np.mean(residual**2))))


# ------------------------------------------------------------------------------------------------
# Orientation dependence
# ------------------------------------------------------------------------------------------------


def _center(shape: tuple[int, ...], center: tuple[float, float] | None) -> tuple[float, float]:
    # The optical axis passes through raster (W/2, H/2) = index ((H-1)/2, (W-1)/2).
    return (
        ((shape[0] - 1) / 2.0, (shape[1] - 1) / 2.0)
        if center is None
        else (float(center[0]), float(center[1]))
    )


def rotate_image(
    image: np.ndarray,
    angle_deg: float,
    center: tuple[float, float] | None = None,
    *,
    order: int = 1,
    cval: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Rotate an image's content counter-clockwise on screen by ``angle_deg`` about ``center``.

    center: (row, col) in pixel-index coordinates (pixel centres at integers); default the image
    centre ((H-1)/2, (W-1)/2), where a centred pinhole's optical axis meets the image.
    order: spline order of :func:`scipy.ndimage.map_coordinates` (1 = bilinear).
    Returns (rotated, valid): valid (H, W) bool marks output pixels whose source point lies inside
    the image (others get ``cval``). Works on (H, W) and (H, W, C).
    """
    a = np.asarray(image, dtype=np.float64)
    if a.ndim not in (2, 3):
        raise ValueError(f"rotate_image: expected (H, W) or (H, W, C), got shape {a.shape}")
    cy, cx = _center(a.shape, center)
    theta = math.radians(angle_deg)
    c, s = math.cos(theta), math.sin(theta)
    rows, cols = np.meshgrid(
        np.arange(a.shape[0], dtype=np.float64), np.arange(a.shape[1], dtype=np.float64), indexing="ij"
    )
    # Screen axes: x right, y up (y = -(row - cy)). Output point q samples the source at R(-theta) q.
    x, y = cols - cx, cy - rows
    xs, ys = c * x + s * y, -s * x + c * y
    src_rows, src_cols = cy - ys, cx + xs
    eps = 1e-9
    valid = (
        (src_rows >= -eps)
        & (src_rows <= a.shape[0] - 1 + eps)
        & (src_cols >= -eps)
        & (src_cols <= a.shape[1] - 1 + eps)
    )
    coords = np.stack([src_rows, src_cols])
    if a.ndim == 2:
        out = scipy.ndimage.map_coordinates(a, coords, order=order, mode="constant", cval=cval)
    else:
        out = np.stack(
            [
                scipy.ndimage.map_coordinates(a[..., k], coords, order=order, mode="constant", cval=cval)
                for k in range(a.shape[2])
            ],
            axis=-1,
        )
    return out, valid


def rotate_image_back(
    image: np.ndarray, angle_deg: float, center: tuple[float, float] | None = None, *, order: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Undo a counter-clockwise screen rotation by ``angle_deg``: :func:`rotate_image` by -angle.

    Use it on an image rendered with the scene rotated by +angle about the view axis (CCW as seen
    by the viewer), e.g. with the camera rolled by :func:`roll_up_vector`. Returns (image, valid).
    """
    return rotate_image(image, -angle_deg, center, order=order)


def roll_up_vector(origin: np.ndarray, target: np.ndarray, up: np.ndarray, angle_deg: float) -> np.ndarray:
    """Camera up vector that makes the rendered content turn counter-clockwise by ``angle_deg``.

    Rotating the scene CCW about the view axis (as seen by the viewer) is the same image as rolling
    the camera clockwise: the new up is the old one rotated by -angle about the forward axis
    (Rodrigues). origin, target, up: (3,) world frame. Returns (3,) unit up, world frame.
    """
    forward = np.asarray(target, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    f = forward / np.linalg.norm(forward)
    u = np.asarray(up, dtype=np.float64)
    u = u - f * (u @ f)  # the part of up that the camera uses
    u = u / np.linalg.norm(u)
    # Seen by the viewer (looking along f), CCW screen rotation is a rotation about -f.
    theta = math.radians(-angle_deg)
    axis = -f
    rotated = (
        u * math.cos(theta) + np.cross(axis, u) * math.sin(theta) + axis * (axis @ u) * (1 - math.cos(theta))
    )
    return rotated / np.linalg.norm(rotated)


@dataclass(frozen=True)
class OrientationDependence:
    """Result of :func:`orientation_dependence`, one entry per angle.

    angles_deg: (K,). mean_abs, max_abs, rms: (K,) statistics of |rotated-back - unrotated| over the
    compared pixels (channel mean). pixels: (K,) number of compared pixels.
    """

    angles_deg: np.ndarray
    mean_abs: np.ndarray
    max_abs: np.ndarray
    rms: np.ndarray
    pixels: np.ndarray


def orientation_dependence(
    render_fn: Callable[[float], object],
    angles_deg: Sequence[float],
    *,
    mask: np.ndarray | None = None,
    center: tuple[float, float] | None = None,
    erode_px: int = 1,
) -> OrientationDependence:
    """Render rotated about the view axis, rotate the image back, compare with the unrotated render.

    render_fn(angle_deg) returns the image of the scene rotated CCW by angle_deg on screen, either
    an (H, W[, C]) array or a pair (image, coverage) with a (H, W) bool coverage. The image at angle
    0 is the baseline. Compared pixels: baseline coverage (or ``mask``) AND the rotated-back
    coverage (bilinear coverage >= 1 - 1e-6) AND inside the image after rotation, eroded by
    ``erode_px`` pixels so that the bilinear resampling of edges is not counted. A method whose
    image is covariant under rotation (any triangle rasterizer on a fixed mesh, Phong shading)
    scores the resampling error only; the lecture's scan-line interpolation of a polygon does not
    (for a quad with corner twist k it moves from bilinear at 0 degrees to a diagonal split at
    45 degrees: mean gap |k|/12, :func:`split_quad_gap`).
    """

    def call(angle: float) -> tuple[np.ndarray, np.ndarray | None]:
        result = render_fn(angle)
        if isinstance(result, tuple):
            image, coverage = result
            return np.asarray(image, dtype=np.float64), np.asarray(coverage, dtype=bool)
        return np.asarray(result, dtype=np.float64), None

    base, base_cov = call(0.0)
    region = np.ones(base.shape[:2], dtype=bool)
    if mask is not None:
        region &= np.asarray(mask, dtype=bool)
    elif base_cov is not None:
        region &= base_cov
    angles = np.asarray(list(angles_deg), dtype=np.float64)
    stats = np.zeros((4, angles.size))
    for i, angle in enumerate(angles):
        image, coverage = call(float(angle))
        if image.shape != base.shape:
            raise ValueError(
                f"orientation_dependence: image at {angle} deg has shape {image.shape}, expected {base.shape}"
            )
        back, valid = rotate_image_back(image, float(angle), center)
        compare = region & valid
        if coverage is not None:
            cov_back, _ = rotate_image_back(coverage.astype(np.float64), float(angle), center)
            compare &= cov_back >= 1.0 - 1e-6
        if erode_px > 0:
            compare = scipy.ndimage.binary_erosion(compare, iterations=int(erode_px), border_value=0)
        diff = np.abs(back - base)
        if diff.ndim == 3:
            diff = diff.mean(axis=-1)
        values = diff[compare]
        if values.size == 0:
            raise ValueError(f"orientation_dependence: no pixel left to compare at {angle} deg")
        stats[:, i] = values.mean(), values.max(), np.sqrt(np.mean(values**2)), values.size
    return OrientationDependence(angles, stats[0], stats[1], stats[2], stats[3].astype(np.int64))


def split_quad_gap(c00: float, c10: float, c01: float, c11: float) -> dict[str, float]:
    """Closed-form mean gaps between the interpolations of a quad's four corner values.

    Corners c_uv at (u, v) in {0, 1}^2; twist k = c00 - c10 - c01 + c11. Bilinear interpolation B
    and the split along the diagonal (0,0)-(1,1) (T1) differ by B - T1 = -k min(u, v) (1 - max(u, v)),
    whose mean over the unit square is |k| * 2 * integral_0^1 u^2 (1 - u)/2 du = |k|/12; the other
    diagonal gives the same by symmetry, and the two splits differ by
    T1 - T2 = k [f(u, v) + f(1 - u, v)], f = min(u, v)(1 - max(u, v)) >= 0, mean |k|/6.
    Means are over the quad's parameter square (equal to screen-area means when the quad is seen
    head-on, as an affine image of a square). Returns {"twist", "bilinear_vs_split",
    "split_vs_split"}.
    """
    k = float(c00) - float(c10) - float(c01) + float(c11)
    return {"twist": k, "bilinear_vs_split": abs(k) / 12.0, "split_vs_split": abs(k) / 6.0}


# ------------------------------------------------------------------------------------------------
# Perspective dependence
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DifferenceStats:
    """Masked statistics of |test - reference| (channel mean per pixel).

    mean_abs, max_abs, rms: over the masked pixels; relative = mean_abs / mean |reference| (NaN when
    the reference is 0 there); pixels: number of masked pixels.
    """

    mean_abs: float
    max_abs: float
    rms: float
    relative: float
    pixels: int


def perspective_error(
    screen_linear: np.ndarray, perspective_correct: np.ndarray, mask: np.ndarray | None = None
) -> DifferenceStats:
    """Perspective dependence: screen-linear vs perspective-correct interpolation, masked.

    Method: per-pixel |screen_linear - perspective_correct| (mean over channels), summarised over
    ``mask`` (e.g. the coverage of both renders; default all pixels). Along a span whose end points
    are at view depths w0 and w1 = r w0, screen-linear interpolation of an attribute u returns
    u(alpha) where the correct value is u(t), t = alpha / (alpha + r (1 - alpha)) for the screen
    fraction alpha; the largest gap is (sqrt(r) - 1)/(sqrt(r) + 1) of the attribute's range
    (:func:`screen_linear_max_error`) and the mean over alpha is
    1/2 - 1/(1 - r) + r ln(1/r)/(1 - r)^2.

    screen_linear, perspective_correct: (...) arrays of equal shape, e.g. (H, W, 3) renders or a
    (N,) attribute along a scan line. mask: bool of the leading (pixel) shape.
    """
    t = np.asarray(screen_linear, dtype=np.float64)
    r = np.asarray(perspective_correct, dtype=np.float64)
    if t.shape != r.shape:
        raise ValueError(f"perspective_error: shapes differ: {t.shape} vs {r.shape}")
    diff = np.abs(t - r)
    ref = np.abs(r)
    if diff.ndim == 3:
        diff, ref = diff.mean(axis=-1), ref.mean(axis=-1)
    m = np.ones(diff.shape, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if m.shape != diff.shape:
        raise ValueError(f"perspective_error: mask shape {m.shape} != pixel shape {diff.shape}")
    values = diff[m]
    if values.size == 0:
        raise ValueError("perspective_error: empty mask")
    if not np.all(np.isfinite(values)):
        raise ValueError("perspective_error: NaN or Inf inside the mask")
    mean_ref = float(ref[m].mean())
    return DifferenceStats(
        float(values.mean()),
        float(values.max()),
        float(np.sqrt(np.mean(values**2))),
        float(values.mean() / mean_ref) if mean_ref > 0 else float("nan"),
        int(values.size),
    )


def screen_linear_max_error(depth_ratio: float) -> float:
    """Largest error of screen-linear interpolation along a span, as a fraction of the range.

    With end depths w0 and w1 = r w0, the gap alpha - t(alpha), t = alpha/(alpha + r (1 - alpha)),
    equals alpha (1 - alpha)(r - 1)/(alpha + r (1 - alpha)); it peaks at alpha = sqrt(r)/(1 + sqrt(r))
    with value (sqrt(r) - 1)/(sqrt(r) + 1). Symmetric in r <-> 1/r; 0 for r = 1.
    """
    r = float(depth_ratio)
    if not (r > 0 and math.isfinite(r)):
        raise ValueError(f"screen_linear_max_error: depth ratio must be finite and > 0, got {depth_ratio!r}")
    q = math.sqrt(r)
    return abs(q - 1.0) / (q + 1.0)


# ------------------------------------------------------------------------------------------------
# Refinement: when does "refine the triangulation" stop paying?
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RefinementKnee:
    """Result of :func:`refinement_knee`.

    level: the level at which refining stops paying (an entry of ``levels``); index: its position
    in the sorted levels. gain_per_doubling: (K-1,) relative error reduction per doubling of the
    level (or of the cost), one per step. reached: False when every step still paid (level is then
    the finest level tried). reason: "noise floor", "gain below threshold" or "not reached".
    """

    level: float
    index: int
    gain_per_doubling: np.ndarray
    reached: bool
    reason: str


def _gain(error_coarse: float, error_fine: float, cost_ratio: float) -> float:
    """Fraction of the error removed per doubling of x between two levels (0 errors: no gain)."""
    if error_coarse <= 0:
        return 0.0
    return 1.0 - (error_fine / error_coarse) ** (1.0 / math.log2(cost_ratio))


def refinement_knee(
    levels: Sequence[float],
    errors: Sequence[float],
    costs: Sequence[float] | None = None,
    *,
    min_gain: float = 0.1,
    noise_floor: float | None = None,
) -> RefinementKnee:
    """The level at which refining the triangulation stops paying.

    Rule: sort by level. For each step i -> i+1 the gain per doubling is
    g_i = 1 - (e_{i+1}/e_i)^(1 / log2(x_{i+1}/x_i)), the fraction of the error removed per doubling
    of x, where x is the level, or the cost when ``costs`` are given (so a step that costs 4x must
    remove more error to pay). The knee is the first level i at which either its error is already at
    or below ``noise_floor`` (e.g. the reference's noise: further gains cannot be shown), or no
    finer level j pays: the gain per doubling from i to j, 1 - (e_j/e_i)^(1 / log2(x_j/x_i)), is
    below ``min_gain`` (default 10 % per doubling; negative gains, i.e. the error grew, count as not
    paying) for every j > i. Looking past the next step matters where the error plateaus or rises
    before it falls (shading_lowpoly: a flat t4 -> t8 step that gains nothing, then t64 10x better;
    issue 12, item 7). If every level has a finer one that pays, the knee is not reached and the
    finest level is returned with reached = False. ``gain_per_doubling`` stays the next-step gain.

    levels: (K,) > 0 distinct; errors: (K,) >= 0 finite; costs: (K,) > 0 increasing with level.
    """
    n = np.asarray(levels, dtype=np.float64).reshape(-1)
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if n.size < 2 or e.shape != n.shape:
        raise ValueError(f"refinement_knee: expected >= 2 levels and as many errors, got {n.size}, {e.size}")
    if not (np.all(np.isfinite(n)) and np.all(n > 0)) or np.unique(n).size != n.size:
        raise ValueError("refinement_knee: levels must be finite, > 0 and distinct")
    if not (np.all(np.isfinite(e)) and np.all(e >= 0)):
        raise ValueError(f"refinement_knee: errors must be finite and >= 0, got {e.tolist()}")
    order = np.argsort(n)
    n, e = n[order], e[order]
    if costs is None:
        x = n
    else:
        x = np.asarray(costs, dtype=np.float64).reshape(-1)
        if x.shape != n.shape or not (np.all(np.isfinite(x)) and np.all(x > 0)):
            raise ValueError("refinement_knee: costs must be finite, > 0, one per level")
        x = x[order]
        if np.any(np.diff(x) <= 0):
            raise ValueError("refinement_knee: costs must increase with the level")
    doublings = np.log2(x[1:] / x[:-1])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(e[:-1] > 0, e[1:] / np.where(e[:-1] > 0, e[:-1], 1.0), 1.0)
        gain = 1.0 - ratio ** (1.0 / doublings)
    for i in range(n.size):
        if noise_floor is not None and e[i] <= noise_floor:
            return RefinementKnee(float(n[i]), i, gain, True, "noise floor")
        pays_later = any(_gain(e[i], e[j], x[j] / x[i]) >= min_gain for j in range(i + 1, n.size))
        if i < gain.size and not pays_later:
            return RefinementKnee(float(n[i]), i, gain, True, "gain below threshold")
    return RefinementKnee(float(n[-1]), n.size - 1, gain, False, "not reached")


# ------------------------------------------------------------------------------------------------
# Stability
# ------------------------------------------------------------------------------------------------


def max_relative_jump(values: np.ndarray, *, floor: float = 1e-12) -> tuple[float, int]:
    """Largest relative change between neighbouring entries of a sweep.

    values: (K, ...) results along the sweep (axis 0), e.g. one number or one image per parameter
    value. The jump between entries i and i+1 is |v_{i+1} - v_i| / max(|v_i|, |v_{i+1}|, floor),
    maximised over the remaining axes: symmetric, in [0, 2], 1 when a value drops to 0, 2 on a sign
    flip. Returns (jump, i) for the worst step i -> i+1. A NaN or Inf anywhere is the worst
    possible result: (inf, index of the first entry holding it). K < 2 gives (0.0, 0).
    """
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 0:
        raise ValueError("max_relative_jump: expected a sweep (K, ...) of values")
    v = v.reshape(v.shape[0], -1)
    bad = ~np.isfinite(v)
    if bad.any():
        return float("inf"), int(np.flatnonzero(bad.any(axis=1))[0])
    if v.shape[0] < 2:
        return 0.0, 0
    a, b = v[:-1], v[1:]
    jump = np.abs(b - a) / np.maximum(np.maximum(np.abs(a), np.abs(b)), floor)
    per_step = jump.max(axis=1)
    i = int(np.argmax(per_step))
    return float(per_step[i]), i


def is_finite_bounded(array: np.ndarray, bound: float, *, lower: float | None = None) -> bool:
    """True when every entry is finite and within [lower, bound] (lower defaults to -bound).

    For radiance images pass lower=0 to also require non-negative values.
    """
    a = np.asarray(array, dtype=np.float64)
    low = -float(bound) if lower is None else float(lower)
    return bool(np.all(np.isfinite(a)) and np.all(a <= bound) and np.all(a >= low))
