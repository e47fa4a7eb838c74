"""Image metrics, the variance-aware z-test and silhouette bands.

Every metric has the signature ``metric(image_true, image_test, *, exclude=None, ...)``:

- ``image_true`` : (H, W, 3) linear sRGB radiance of the reference ("truth"), finite;
- ``image_test`` : (H, W, 3) linear radiance of the image being judged, same shape, finite;
- ``exclude`` : optional (H, W) bool, True = pixel left out of the summary value (e.g. a
  :func:`silhouette_band`). Error maps are computed for every pixel regardless.

and returns a :class:`MetricResult` (``value``: the scalar over the included pixels, ``error_map``:
(H, W) float64 per-pixel map). NaN/Inf inputs raise ``ValueError``.

Definitions (t = test, r = true, per pixel and channel; "mean" = over included pixels and channels):

=============  ==========================================================================================
``mse``        mean((t - r)^2), linear values. Map: per-pixel mean over channels.
``relmse``     mean((t - r)^2 / (r^2 + 1e-2)), linear values (the epsilon keeps black pixels finite;
               it is the ``epsilon`` parameter). Map: per-pixel mean over channels.
``psnr``       10 log10(peak^2 / mse) dB with a fixed ``peak = 1.0`` on *linear* values (not the image
               maximum, so numbers are comparable between scenes); identical images give ``math.inf``.
               Map: the squared-error map of ``mse``.
``ssim``       scikit-image ``structural_similarity`` on the display images (:func:`to_display_srgb`,
               sRGB-encoded), ``data_range=1.0``, ``channel_axis=-1``, its defaults otherwise (7x7
               uniform window, K1 = 0.01, K2 = 0.03). Map: local SSIM averaged over channels
               (1 = identical, higher is better); value: mean of the map over included pixels at least
               3 px from the border (without ``exclude`` this is exactly scikit-image's mean SSIM).
``delta_e2000`` CIEDE2000 via colour-science: display-linear values (:func:`to_display_linear`) ->
               ``RGB_to_XYZ(., "sRGB")`` -> ``XYZ_to_Lab`` (sRGB's D65 white) -> ``delta_E(method=
               "CIE 2000")``. Map: per-pixel Delta E_00; value: its mean.
``flip_hdr``   HDR-FLIP (flip-evaluator) on the linear images (must be >= 0), its automatic exposure
               range unless ``start_exposure``/``stop_exposure`` are given. Map: per-pixel FLIP.
``flip_ldr``   LDR-FLIP on the sRGB display images (:func:`to_display_srgb`). Map: per-pixel FLIP.
=============  ==========================================================================================

The display tone mapping (``exposure``, ``tonemap``) is the one of :mod:`localillum.imageio`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.ndimage

from localillum.imageio import to_display_linear, to_display_srgb
from localillum.radiometry import REC709_LUMINANCE
from localillum.testing import relmse_map
from localillum.ztest import ZTestResult, mitsuba_variance_floor, z_test

__all__ = [
    "METRICS",
    "MetricResult",
    "MetricSpec",
    "ZTestResult",
    "compute_metrics",
    "delta_e2000",
    "evaluate_metrics",
    "flip",
    "flip_hdr",
    "flip_ldr",
    "mitsuba_variance_floor",
    "mse",
    "psnr",
    "relmse",
    "silhouette_band",
    "ssim",
    "z_test",
]


@dataclass(frozen=True)
class MetricResult:
    """One metric evaluated on one image pair.

    value : the scalar summary over the included pixels (float; ``math.inf`` for PSNR of equal images).
    error_map : (H, W) float64, per-pixel map over *all* pixels (see the module table).
    higher_is_better : True for PSNR and SSIM, False for the error measures.
    """

    name: str
    value: float
    error_map: np.ndarray
    higher_is_better: bool = False
    info: Mapping = field(default_factory=dict)


# ----------------------------------------------------------------------------------------------
# validation


def _check_image(image: np.ndarray, what: str) -> np.ndarray:
    a = np.asarray(image)
    if a.dtype.kind not in "biuf":
        raise ValueError(f"{what}: dtype {a.dtype}; expected a real-valued (H, W, 3) array")
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"{what}: shape {a.shape}; expected (H, W, 3) linear RGB")
    bad = ~np.isfinite(a)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{what}: {int(bad.sum())} non-finite values (NaN/Inf), first at {first}")
    return a.astype(np.float64)


def _check_pair(image_true, image_test) -> tuple[np.ndarray, np.ndarray]:
    r = _check_image(image_true, "image_true")
    t = _check_image(image_test, "image_test")
    if r.shape != t.shape:
        raise ValueError(f"image_true has shape {r.shape} but image_test {t.shape}; expected equal shapes")
    return r, t


def _include_mask(exclude, shape_hw: tuple[int, int]) -> np.ndarray:
    """(H, W) bool, True = pixel counted. Refuses masks that leave nothing to measure."""
    if exclude is None:
        return np.ones(shape_hw, dtype=bool)
    e = np.asarray(exclude)
    if e.dtype != bool:
        raise ValueError(f"exclude has dtype {e.dtype}; expected a bool (H, W) array (True = leave out)")
    if e.shape != tuple(shape_hw):
        raise ValueError(f"exclude has shape {e.shape}; expected {tuple(shape_hw)}")
    include = ~e
    if not include.any():
        raise ValueError("exclude leaves out every pixel; nothing to measure")
    return include


def _masked_mean(error_map: np.ndarray, include: np.ndarray) -> float:
    return float(np.mean(error_map[include], dtype=np.float64))


# ----------------------------------------------------------------------------------------------
# pixel-wise metrics on linear values


def mse(image_true, image_test, *, exclude=None) -> MetricResult:
    """Mean squared error on linear values (module table). Images: (H, W, 3) linear RGB."""
    r, t = _check_pair(image_true, image_test)
    error_map = np.mean((t - r) ** 2, axis=-1)
    return MetricResult("mse", _masked_mean(error_map, _include_mask(exclude, r.shape[:2])), error_map)


def relmse(image_true, image_test, *, exclude=None, epsilon: float = 1e-2) -> MetricResult:
    """Relative MSE: mean((t - r)^2 / (r^2 + epsilon)), epsilon = 1e-2 by default, linear values.

    r is ``image_true`` (the reference), so the measure is not symmetric.
    """
    if not (epsilon > 0 and math.isfinite(epsilon)):
        raise ValueError(f"epsilon {epsilon!r} must be a positive finite number")
    r, t = _check_pair(image_true, image_test)
    error_map = relmse_map(r, t, epsilon)
    return MetricResult(
        "relmse",
        _masked_mean(error_map, _include_mask(exclude, r.shape[:2])),
        error_map,
        info={"epsilon": epsilon},
    )


def psnr(image_true, image_test, *, exclude=None, peak: float = 1.0) -> MetricResult:
    """PSNR = 10 log10(peak^2 / MSE) in dB, fixed ``peak = 1.0`` on linear values; inf if MSE = 0."""
    if not (peak > 0 and math.isfinite(peak)):
        raise ValueError(f"peak {peak!r} must be a positive finite number")
    m = mse(image_true, image_test, exclude=exclude)
    value = math.inf if m.value == 0.0 else 10.0 * math.log10(peak * peak / m.value)
    return MetricResult("psnr", value, m.error_map, higher_is_better=True, info={"peak": peak})


# ----------------------------------------------------------------------------------------------
# perceptual metrics on the display image


_SSIM_WIN_SIZE = 7


def ssim(
    image_true, image_test, *, exclude=None, exposure: float = 0.0, tonemap: str = "clip"
) -> MetricResult:
    """Mean SSIM of the sRGB display images (scikit-image, data_range=1, channel_axis=-1, 7x7 window).

    Needs H, W >= 7. Map: local SSIM averaged over channels (higher is better).
    """
    from skimage.metrics import structural_similarity

    r, t = _check_pair(image_true, image_test)
    if min(r.shape[:2]) < _SSIM_WIN_SIZE:
        raise ValueError(
            f"ssim needs images of at least {_SSIM_WIN_SIZE}x{_SSIM_WIN_SIZE} pixels, got {r.shape[:2]}"
        )
    include = _include_mask(exclude, r.shape[:2])
    r_display = to_display_srgb(r, exposure, tonemap)
    t_display = to_display_srgb(t, exposure, tonemap)
    mean_ssim, s_map = structural_similarity(
        r_display, t_display, win_size=_SSIM_WIN_SIZE, data_range=1.0, channel_axis=-1, full=True
    )
    error_map = np.asarray(np.mean(s_map, axis=-1, dtype=np.float64))
    if exclude is None:
        value = float(mean_ssim)
    else:
        # scikit-image averages only where the window fits inside the image; keep that rule.
        pad = (_SSIM_WIN_SIZE - 1) // 2
        interior = np.zeros_like(include)
        interior[pad:-pad, pad:-pad] = True
        counted = include & interior
        if not counted.any():
            raise ValueError("exclude leaves no pixel at least 3 px from the border for ssim")
        value = _masked_mean(error_map, counted)
    return MetricResult(
        "ssim",
        value,
        error_map,
        higher_is_better=True,
        info={"data_range": 1.0, "win_size": _SSIM_WIN_SIZE, "exposure": exposure, "tonemap": tonemap},
    )


def delta_e2000(
    image_true, image_test, *, exclude=None, exposure: float = 0.0, tonemap: str = "clip"
) -> MetricResult:
    """Mean CIEDE2000 between the display images (colour-science; pipeline in the module table)."""
    import colour

    r, t = _check_pair(image_true, image_test)
    include = _include_mask(exclude, r.shape[:2])
    white = colour.RGB_COLOURSPACES["sRGB"].whitepoint

    def lab(image: np.ndarray) -> np.ndarray:
        xyz = colour.RGB_to_XYZ(to_display_linear(image, exposure, tonemap), "sRGB")
        return colour.XYZ_to_Lab(xyz, illuminant=white)

    error_map = np.asarray(colour.delta_E(lab(r), lab(t), method="CIE 2000"), dtype=np.float64)
    return MetricResult(
        "delta_e2000",
        _masked_mean(error_map, include),
        error_map,
        info={"exposure": exposure, "tonemap": tonemap},
    )


# FLIP's automatic exposure range is log2(x_max / Y_max) .. log2(x_max / max(Y_median, FLT_EPSILON)):
# a reference whose peak luminance is below ~FLT_EPSILON gives start > stop and flip-evaluator calls
# exit() from C++, killing the whole process. Refuse such references well above that limit.
_FLIP_MIN_PEAK_LUMINANCE = 1e-6
_LUMINANCE_WEIGHTS = np.asarray(REC709_LUMINANCE)


def flip(
    image_true,
    image_test,
    *,
    mode: str = "HDR",
    exclude=None,
    exposure: float = 0.0,
    tonemap: str = "clip",
    start_exposure: float | None = None,
    stop_exposure: float | None = None,
) -> MetricResult:
    """FLIP via flip-evaluator; arguments are validated first because it ``sys.exit``s on bad ones.

    mode "HDR": linear images (>= 0) passed as float32 RGB, FLIP's own exposure bracket
    (``start_exposure``/``stop_exposure`` override it; give both or neither, start <= stop).
    mode "LDR": the sRGB display images (``exposure``, ``tonemap``), passed as sRGB.
    Raises ``ValueError`` for an HDR reference darker than 1e-6 peak luminance without an explicit
    exposure bracket (flip-evaluator would abort the process).
    """
    import flip_evaluator

    mode_key = str(mode).upper()
    if mode_key not in ("HDR", "LDR"):
        raise ValueError(f"flip mode {mode!r}; expected 'HDR' or 'LDR'")
    r, t = _check_pair(image_true, image_test)
    include = _include_mask(exclude, r.shape[:2])
    parameters: dict = {}
    if mode_key == "HDR":
        for what, a in (("image_true", r), ("image_test", t)):
            if (a < 0).any():
                raise ValueError(f"flip HDR: {what} has {int((a < 0).sum())} negative values; expected >= 0")
        if (start_exposure is None) != (stop_exposure is None):
            raise ValueError("flip HDR: give both start_exposure and stop_exposure, or neither")
        if start_exposure is not None:
            assert stop_exposure is not None  # both or neither (checked above)
            start, stop = float(start_exposure), float(stop_exposure)
            if not (math.isfinite(start) and math.isfinite(stop) and start <= stop):
                raise ValueError(f"flip HDR: exposures ({start}, {stop}) must be finite with start <= stop")
            parameters = {"startExposure": start, "stopExposure": stop}
        else:
            peak = float((r @ _LUMINANCE_WEIGHTS).max())
            if peak < _FLIP_MIN_PEAK_LUMINANCE:
                raise ValueError(
                    f"flip HDR: reference peak luminance {peak:.3g} < {_FLIP_MIN_PEAK_LUMINANCE}: FLIP's "
                    "automatic exposure range is undefined; pass start_exposure and stop_exposure"
                )
        reference = np.ascontiguousarray(r, dtype=np.float32)
        test = np.ascontiguousarray(t, dtype=np.float32)
        error_map, _, used = flip_evaluator.evaluate(
            reference, test, "HDR", applyMagma=False, parameters=parameters
        )
    else:
        reference = np.ascontiguousarray(to_display_srgb(r, exposure, tonemap), dtype=np.float32)
        test = np.ascontiguousarray(to_display_srgb(t, exposure, tonemap), dtype=np.float32)
        error_map, _, used = flip_evaluator.evaluate(reference, test, "LDR", inputsRGB=True, applyMagma=False)
    error_map = np.asarray(error_map, dtype=np.float64).reshape(r.shape[:2])
    info = {k: (v if not isinstance(v, np.generic) else v.item()) for k, v in dict(used).items()}
    if mode_key == "LDR":
        info.update(exposure=exposure, tonemap=tonemap)
    name = "flip_hdr" if mode_key == "HDR" else "flip_ldr"
    return MetricResult(name, _masked_mean(error_map, include), error_map, info=info)


def flip_hdr(
    image_true, image_test, *, exclude=None, start_exposure=None, stop_exposure=None
) -> MetricResult:
    """HDR-FLIP of linear images: :func:`flip` with mode "HDR"."""
    return flip(
        image_true,
        image_test,
        mode="HDR",
        exclude=exclude,
        start_exposure=start_exposure,
        stop_exposure=stop_exposure,
    )


def flip_ldr(
    image_true, image_test, *, exclude=None, exposure: float = 0.0, tonemap: str = "clip"
) -> MetricResult:
    """LDR-FLIP of the sRGB display images: :func:`flip` with mode "LDR"."""
    return flip(image_true, image_test, mode="LDR", exclude=exclude, exposure=exposure, tonemap=tonemap)


# ----------------------------------------------------------------------------------------------
# registry


@dataclass(frozen=True)
class MetricSpec:
    """A registered metric: calling it calls ``function``; ``uses_display`` says whether it takes
    the display tone-mapping options (``exposure``, ``tonemap``)."""

    function: Callable[..., MetricResult]
    higher_is_better: bool
    uses_display: bool
    description: str

    def __call__(self, image_true, image_test, **options) -> MetricResult:
        return self.function(image_true, image_test, **options)


METRICS: dict[str, MetricSpec] = {
    "mse": MetricSpec(mse, False, False, "mean squared error, linear"),
    "relmse": MetricSpec(relmse, False, False, "mean((t-r)^2/(r^2+1e-2)), linear"),
    "psnr": MetricSpec(psnr, True, False, "PSNR [dB], peak 1.0 on linear values"),
    "ssim": MetricSpec(ssim, True, True, "mean SSIM of the sRGB display images"),
    "delta_e2000": MetricSpec(delta_e2000, False, True, "mean CIEDE2000 of the display images"),
    "flip_hdr": MetricSpec(flip_hdr, False, False, "mean HDR-FLIP of the linear images"),
    "flip_ldr": MetricSpec(flip_ldr, False, True, "mean LDR-FLIP of the sRGB display images"),
}


def evaluate_metrics(
    image_true,
    image_test,
    names: Iterable[str] | None = None,
    *,
    exclude=None,
    exposure: float = 0.0,
    tonemap: str = "clip",
) -> dict[str, MetricResult]:
    """Run the named metrics of :data:`METRICS` (all when ``names`` is None), maps included."""
    selected = list(METRICS) if names is None else list(names)
    unknown = [n for n in selected if n not in METRICS]
    if unknown:
        raise ValueError(f"unknown metric(s) {unknown}; expected names from {sorted(METRICS)}")
    results = {}
    for name in selected:
        spec = METRICS[name]
        options = {"exclude": exclude}
        if spec.uses_display:
            options.update(exposure=exposure, tonemap=tonemap)
        results[name] = spec(image_true, image_test, **options)
    return results


def compute_metrics(
    image_true,
    image_test,
    names: Iterable[str] | None = None,
    *,
    exclude=None,
    exposure: float = 0.0,
    tonemap: str = "clip",
) -> dict[str, float]:
    """``{name: value}`` of :func:`evaluate_metrics` (PSNR may be ``math.inf``)."""
    results = evaluate_metrics(
        image_true, image_test, names, exclude=exclude, exposure=exposure, tonemap=tonemap
    )
    return {name: result.value for name, result in results.items()}


# ----------------------------------------------------------------------------------------------
# variance-aware z-test: ``z_test``, ``ZTestResult`` and ``mitsuba_variance_floor`` are those of
# localillum.ztest (imported above), the one home of the formula, shared with localillum.testing.


# ----------------------------------------------------------------------------------------------
# silhouettes


def silhouette_band(ids, width_px: int) -> np.ndarray:
    """Pixels within ``width_px`` (Chebyshev distance) of a pixel carrying a different id.

    ids : (H, W) integer or bool array, e.g. primitive/object ids or a coverage mask (-1 for
        background is fine). width_px : int >= 0; 0 gives an empty band, 1 marks both pixels of every
        4- or 8-neighbour pair whose ids differ. The image border is not an id change.
    Returns (H, W) bool, True inside the band (pass it as ``exclude=`` to the metrics and z-test).
    """
    a = np.asarray(ids)
    if a.ndim != 2:
        raise ValueError(f"silhouette_band: ids have shape {a.shape}; expected (H, W)")
    if a.dtype.kind not in "biu":
        raise ValueError(f"silhouette_band: ids have dtype {a.dtype}; expected integer or bool ids")
    if isinstance(width_px, bool) or int(width_px) != width_px or width_px < 0:
        raise ValueError(f"silhouette_band: width_px {width_px!r} must be an integer >= 0")
    width_px = int(width_px)
    if width_px == 0 or a.size == 0:
        return np.zeros(a.shape, dtype=bool)
    a = a.astype(np.int64)
    size = 2 * width_px + 1
    # Some id within the window differs from the centre iff the window's max and min differ.
    high = scipy.ndimage.maximum_filter(a, size=size, mode="nearest")
    low = scipy.ndimage.minimum_filter(a, size=size, mode="nearest")
    return high != low
