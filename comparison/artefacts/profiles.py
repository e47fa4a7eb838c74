"""Mach bands: the overshoot of a luminance profile seen through a difference-of-Gaussians filter.

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.ndimage
import scipy.special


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
