"""Shininess sweep: n = 1 .. 1e4 on a Phong-shaded sphere, classic and physical lobes."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from comparison.artefacts import max_relative_jump

from .bounds import _REL, _closeness_check, _finite_check, _ratio_check, _step_changes
from .builders import _camera, _render, _scene
from .options import StabilityConfig
from .results import StabilitySweep


def shininess_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None
) -> StabilitySweep:
    """Peak and mean radiance of a Phong-shaded sphere for shininess n (default 30 values, 1..1e4).

    Scene: unit sphere at the origin, camera on +z at distance 4 (odd resolution: the centre
    pixel's ray hits the sphere's pole vertex at (0, 0, 1)), a directional light travelling -z
    (l = v = n at that point, so the mirror direction is sampled exactly), I_p = 1, k_d = 0.3,
    k_s = 0.6, no ambient. Classic lobe k_s (r.v)^n, physical lobe k_s (n+2)/2 (r.v)^n (n.l).
    """
    cfg = config or StabilityConfig()
    n_values = np.asarray(values if values is not None else np.logspace(0.0, 4.0, 30), dtype=np.float64)
    if n_values.size < 2 or np.any(n_values < 1) or np.any(np.diff(n_values) <= 0):
        raise ValueError("shininess_sweep: values must be increasing and >= 1")
    k_d, k_s, i_p = 0.3, 0.6, 1.0
    settings = cfg.settings()
    images: dict[str, list[np.ndarray]] = {"classic": [], "physical": []}
    for normalization in images:
        for n in n_values:
            scene = _scene(
                f"shininess_{normalization}_{n:g}",
                {
                    "camera": _camera([0, 0, 4], [0, 0, 0], cfg.resolution, fov=40.0),
                    "materials": {
                        "m": {
                            "k_d": k_d,
                            "k_a": 0.0,
                            "k_s": k_s,
                            "shininess": float(n),
                            "normalization": normalization,
                        }
                    },
                    "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
                    "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
                },
            )
            radiance, image, _ = _render(scene, settings)
            images[normalization].append(radiance)
        coverage = image.coverage
    stacks = {k: np.stack(v) for k, v in images.items()}
    peak = {k: s.max(axis=(1, 2, 3)) for k, s in stacks.items()}
    mean = {k: s[:, coverage].mean(axis=(1, 2)) for k, s in stacks.items()}
    bound_classic = np.full(n_values.size, i_p * (k_d + k_s))
    bound_physical = i_p * (k_d + k_s * (n_values + 2.0) / 2.0)
    centre = cfg.resolution // 2
    mirror = {k: s[:, centre, centre, :].max(axis=1) for k, s in stacks.items()}
    log_step = np.abs(np.diff(np.log(n_values)))
    dn = np.diff(n_values)
    step_classic = k_s * i_p * log_step / math.e
    step_physical = k_s * i_p * (dn / 2.0 + (dn + 2.0 * log_step) / (2.0 * math.e))
    changes = {k: _step_changes(s) for k, s in stacks.items()}
    checks = (
        _finite_check(stacks["classic"], "classic"),
        _finite_check(stacks["physical"], "physical"),
        _ratio_check(
            "classic peak <= I_p (k_d + k_s)",
            peak["classic"],
            bound_classic,
            "n.l <= 1 and (r.v)^n <= 1 in L = I_p [k_d (n.l) + k_s (r.v)^n]",
        ),
        _ratio_check(
            "physical peak <= I_p (k_d + k_s (n+2)/2)",
            peak["physical"],
            bound_physical,
            "n.l <= 1 and (r.v)^n <= 1 in L = I_p (n.l) [k_d + k_s (n+2)/2 (r.v)^n]",
        ),
        _closeness_check(
            "classic mirror pixel = I_p (k_d + k_s)",
            mirror["classic"],
            bound_classic,
            "closed form at the centre pixel, where n = l = v = r",
            rtol=_REL,
        ),
        _closeness_check(
            "physical mirror pixel = I_p (k_d + k_s (n+2)/2)",
            mirror["physical"],
            bound_physical,
            "closed form at the centre pixel: the bound is attained, peak grows like (n+2)/2",
            rtol=_REL,
        ),
        _ratio_check(
            "classic per-pixel step <= k_s I_p dln(n)/e",
            changes["classic"],
            step_classic,
            "|d (c^n) / d ln n| = n c^n |ln c| <= 1/e for c in [0, 1]; diffuse term does not "
            "depend on n; integrated over the step",
            slack=1e-4,
        ),
        _ratio_check(
            "physical per-pixel step <= k_s I_p [dn/2 + (dn + 2 dln n)/(2e)]",
            changes["physical"],
            step_physical,
            "d/d ln n [(n+2)/2 c^n] = (n/2) c^n + (n+2)/2 n c^n ln c, |.| <= n/2 + (n+2)/(2e); "
            "integrated over the step",
            slack=1e-4,
        ),
    )
    # The highlight half-width in alpha is sqrt(2 ln 2 / n) rad (cos^n = 1/2); near the pole the
    # normal turns by 1/R_px rad per pixel and alpha = 2 x that angle.
    radius_px = (cfg.resolution / 2.0) / (math.tan(math.radians(20.0)) * math.sqrt(15.0))
    n_unresolved = math.log(2.0) * radius_px**2 / 2.0
    jump_classic_mean, at_c = max_relative_jump(mean["classic"])
    jump_physical_mean, at_p = max_relative_jump(mean["physical"])
    jump_classic_peak, _ = max_relative_jump(peak["classic"])
    headline = {
        "classic max relative jump of the peak": jump_classic_peak,
        "classic max relative jump of the mean": jump_classic_mean,
        "classic worst mean step at n": float(n_values[at_c]),
        "physical max relative jump of the mean": jump_physical_mean,
        "physical worst mean step at n": float(n_values[at_p]),
        "physical peak growth peak(n_max)/peak(1)": float(peak["physical"][-1] / peak["physical"][0]),
        "(n_max+2)/2 / (1+2)/2 closed form growth": float(bound_physical[-1] / bound_physical[0]),
        "classic mean(n_max)/mean(1)": float(mean["classic"][-1] / mean["classic"][0]),
        "highlight below one pixel above n": n_unresolved,
        "worst per-pixel step / bound (classic)": checks[6].measured,
        "worst per-pixel step / bound (physical)": checks[7].measured,
    }
    method = (
        f"Unit sphere, {cfg.resolution}^2 px, Phong shading at tessellation {cfg.tessellation}, "
        "directional light along the view axis (l = v), I_p = 1, k_d = 0.3, k_s = 0.6, no ambient; "
        f"{n_values.size} shininess values log-spaced. Peak = max over pixels; mean over the sphere's "
        "pixels. Bounds: classic L <= I_p (k_d + k_s); physical L <= I_p (k_d + k_s (n+2)/2), attained "
        "at the mirror pixel (checked to float32 precision), so the physical peak grows like (n+2)/2. "
        "Smoothness: per pixel, the change between neighbouring n is at most the integral over the step "
        "of |dL/d ln n|: k_s I_p / e per unit ln n (classic), k_s I_p [n/2 + (n+2)/(2e)] (physical). "
        f"Above n ~ {n_unresolved:.0f} the highlight is narrower than a pixel: the mean is then a "
        "point sample of the lobe, not its integral (aliasing, a property of centre sampling)."
    )
    return StabilitySweep(
        "shininess",
        "Shininess n = 1 .. 1e4 (Phong-shaded sphere)",
        "shininess n",
        tuple(float(v) for v in n_values),
        {
            "classic peak": tuple(peak["classic"]),
            "classic mean": tuple(mean["classic"]),
            "physical peak": tuple(peak["physical"]),
            "physical mean": tuple(mean["physical"]),
        },
        {
            "classic bound": tuple(bound_classic),
            "physical bound I_p(k_d + k_s(n+2)/2)": tuple(bound_physical),
        },
        checks,
        headline,
        method,
        extra={
            "per_pixel_step_classic": changes["classic"].tolist(),
            "per_pixel_step_physical": changes["physical"].tolist(),
            "step_bound_classic": step_classic.tolist(),
            "step_bound_physical": step_physical.tolist(),
        },
    )
