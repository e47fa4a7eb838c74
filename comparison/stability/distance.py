"""Light distance sweep: a point light 1e-3 .. 1e3 above a plane, 1/d^2 against the empirical
1/(c1 + c2 d + c3 d^2), with and without the clamp min(., 1)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from comparison.artefacts import max_relative_jump

from .bounds import (
    _REL,
    _closeness_check,
    _finite_check,
    _ratio_check,
    _step_jumps,
    log_step_bound,
    loglog_slope,
)
from .builders import _camera, _plane, _render, _scene
from .options import StabilityConfig
from .results import Check, StabilitySweep

#: Attenuation models of the distance sweep: name -> (c1, c2, c3, clamp).
ATTENUATION_MODELS = {
    "physical 1/d^2": (0.0, 0.0, 1.0, False),
    "empirical 1/(c1 + c2 d + c3 d^2)": (0.25, 0.5, 0.25, False),
    "clamped min(1/(...), 1)": (0.25, 0.5, 0.25, True),
}


def _f_att(d: np.ndarray, c1: float, c2: float, c3: float, clamp: bool) -> np.ndarray:
    f = 1.0 / (c1 + c2 * d + c3 * d * d)
    return np.minimum(f, 1.0) if clamp else f


def distance_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None, far_from: float = 100.0
) -> StabilitySweep:
    """Peak and mean radiance of a Lambert plane under a point light at height d (1e-3 .. 1e3).

    Scene: the ``scenes/attenuation.toml`` set-up (a 4 x 4 plane y = 0, k_d = 0.8, camera at
    (0, 2.6, 3.2) looking at the origin, I_p = 1, no ambient), light at (0, d, 0), for each model of
    :data:`ATTENUATION_MODELS`. The centre pixel sees the origin, the foot of the light, where
    L = k_d I_p f_att(d) is the image maximum. ``far_from``: the d from which the log-log slope of
    the 1/d^2 curves is fitted.
    """
    cfg = config or StabilityConfig()
    d_values = np.asarray(values if values is not None else np.logspace(-3.0, 3.0, 37), dtype=np.float64)
    if d_values.size < 2 or np.any(d_values <= 0) or np.any(np.diff(d_values) <= 0):
        raise ValueError("distance_sweep: values must be increasing and > 0")
    k_d, i_p, half = 0.8, 1.0, 2.0
    settings = cfg.settings(tessellation=16)
    centre = cfg.resolution // 2
    series, bounds, checks, headline, extra = {}, {}, [], {}, {}
    rho_max = half * math.sqrt(2.0)  # farthest plane point from the foot of the light
    step_bound = log_step_bound(d_values, 2.0)
    for label, (c1, c2, c3, clamp) in ATTENUATION_MODELS.items():
        frames: list[np.ndarray] = []
        for d in d_values:
            scene = _scene(
                "distance",
                {
                    "camera": _camera([0.0, 2.6, 3.2], [0, 0, 0], cfg.resolution, fov=55.0),
                    "materials": {"diffuse": {"k_d": k_d, "k_a": 0.0}},
                    "shapes": [_plane("diffuse", half)],
                    "lights": [
                        {
                            "type": "point",
                            "position": [0.0, float(d), 0.0],
                            "intensity": i_p,
                            "attenuation": [c1, c2, c3],
                            "clamp": clamp,
                        }
                    ],
                },
            )
            radiance, image, _ = _render(scene, settings)
            frames.append(radiance)
        stack = np.stack(frames)
        covered = image.coverage
        peak = stack.max(axis=(1, 2, 3))
        mean = stack[:, covered].mean(axis=(1, 2))
        expected_peak = k_d * i_p * _f_att(d_values, c1, c2, c3, clamp)
        short = label.split(" ")[0]
        series[f"{short} peak"] = tuple(peak)
        series[f"{short} mean"] = tuple(mean)
        checks.append(_finite_check(stack, short))
        checks.append(
            _closeness_check(
                f"{short} peak = k_d I_p f_att(d) at the foot",
                stack[:, centre, centre, 0],
                expected_peak,
                "closed form at the centre pixel (n.l = 1, distance d)",
                rtol=_REL,
            )
        )
        checks.append(
            _ratio_check(
                f"{short} peak is the foot pixel",
                peak,
                stack[:, centre, centre, :].max(axis=1),
                "cos(theta) f_att(r) / ... is largest where r = d (directly below the light)",
            )
        )
        if c1 > 0:
            top = k_d * i_p * (1.0 if clamp else 1.0 / c1)
            bounds[f"{short} bound k_d I_p {'(clamp)' if clamp else '/ c1'}"] = (top,) * d_values.size
            checks.append(
                _ratio_check(
                    f"{short} peak <= k_d I_p {'(clamp)' if clamp else '/ c1'}",
                    peak,
                    np.full(d_values.size, top),
                    "min(f, 1) <= 1" if clamp else "c1 + c2 d + c3 d^2 >= c1 for d >= 0",
                )
            )
        checks.append(
            _ratio_check(
                f"{short} per-pixel relative step <= 1 - exp(-2 dln d)",
                _step_jumps(stack),
                step_bound,
                "L = k_d I_p (d/r) f_att(r), r^2 = d^2 + rho^2: d ln L / d ln d = 1 - x + s x, "
                "x = d^2/r^2 in (0, 1], s = d ln f_att / d ln r in [-2, 0], so |.| <= 2",
                slack=1e-4,
            )
        )
        far = d_values >= far_from
        slope_mean = loglog_slope(d_values[far], mean[far])
        slope_peak = loglog_slope(d_values[far], peak[far])
        extra[f"{short} slopes"] = {"mean": slope_mean, "peak": slope_peak}
        if c2 == 0 and c1 == 0:
            d_a = float(d_values[far].min())
            upper = -2.0 + 3.0 * rho_max**2 / (d_a**2 + rho_max**2)
            checks.append(
                Check(
                    f"{short} peak slope = -2 for d >= {far_from:g}",
                    abs(slope_peak + 2.0) <= 1e-4,
                    slope_peak,
                    -2.0,
                    "closed form k_d I_p / d^2 at the foot pixel (|slope + 2| <= 1e-4)",
                )
            )
            checks.append(
                Check(
                    f"{short} mean slope in [-2, {upper:.4f}] for d >= {far_from:g}",
                    -2.0 - 1e-4 <= slope_mean <= upper + 1e-4,
                    slope_mean,
                    upper,
                    "per pixel d ln L / d ln d = -2 + 3 rho^2 / r^2 <= -2 + 3 rho_max^2/(d^2 + rho_max^2); "
                    "a least-squares slope is a positive average of the local slopes",
                )
            )
            headline["1/d^2 peak growth peak(1e-3)/peak(1)"] = float(
                _interp_log(d_values, peak, 1e-3) / _interp_log(d_values, peak, 1.0)
            )
            headline["1/d^2 peak at d_min"] = float(peak[0])
            headline["1/d^2 fitted slope of the mean (far)"] = slope_mean
            headline["1/d^2 fitted slope of the peak (far)"] = slope_peak
        else:
            headline[f"{short} peak at d_min"] = float(peak[0])
            headline[f"{short} fitted slope of the mean (far)"] = slope_mean
        jump, _ = max_relative_jump(peak)
        headline[f"{short} max relative jump of the peak"] = jump
    headline["allowed relative step 1 - exp(-2 dln d)"] = float(step_bound.max())
    method = (
        f"Plane 4 x 4 (k_d = 0.8) seen from (0, 2.6, 3.2), {cfg.resolution}^2 px, Phong "
        f"shading; point light at height d above the centre, {d_values.size} values log-spaced. "
        "Peak = max over pixels = the foot pixel (checked = k_d I_p f_att(d) to float32 precision); "
        "mean over the plane's pixels. The 1/d^2 peak grows without bound as d -> 0 but stays finite; "
        "the empirical model is bounded by k_d I_p / c1 and the clamp by k_d I_p. Smoothness: "
        "|d ln L / d ln d| <= 2 for every pixel and model, so neighbouring values differ by at most "
        "1 - exp(-2 dln d) relatively. Far from the plane the 1/d^2 curve follows d^-2: the fitted "
        "slope for d >= far_from lies in [-2, -2 + 3 rho_max^2 / (d^2 + rho_max^2)]."
    )
    return StabilitySweep(
        "distance",
        "Light distance 1e-3 .. 1e3 above a plane",
        "light height d [m]",
        tuple(float(v) for v in d_values),
        series,
        bounds,
        tuple(checks),
        headline,
        method,
        extra=extra,
    )


def _interp_log(x: np.ndarray, y: np.ndarray, at: float) -> float:
    """y at ``at`` by log-log interpolation (exact at a sample)."""
    return float(np.exp(np.interp(math.log(at), np.log(x), np.log(np.maximum(y, 1e-300)))))
