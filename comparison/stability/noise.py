"""Reference noise: variance and fireflies against spp, and the smallest trustworthy spp.

Renders with :func:`reference.render.render_reference`; importing :mod:`reference.render` does not
import Mitsuba (it is loaded when the first reference renders).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.ndimage

from localillum.scene import Scene
from reference.render import batch_plan, render_reference

from .bounds import loglog_slope
from .builders import _plane, _scene
from .options import StabilityConfig
from .results import Check, NoiseRung, StabilitySweep, Trust


def noise_scenes(config: StabilityConfig | None = None) -> dict[str, tuple[Scene, str]]:
    """The built-in cases of the reference noise study: name -> (scene, integrator).

    All at ``config.reference_resolution`` square, no ambient, background 0:
    ``diffuse_point``: Lambert sphere (k_d = 0.5) under a point light, direct; ``phong1000_point``:
    the same sphere in modified Phong n = 1000 (k_d = 0.2, k_s = 0.6, physical), direct;
    ``glossy_near_point``: a point light 1 cm above a glossy plane (modified Phong n = 100), direct;
    ``small_area_gi``: a 1 cm x 1 cm area light above a diffuse floor with an n = 1000 sphere on
    it, full GI (light reaches the floor through the glossy sphere: diffuse-glossy-light paths).
    """
    cfg = config or StabilityConfig()
    size = cfg.reference_resolution
    sphere_camera = {
        "origin": [0.0, 0.0, 4.0],
        "target": [0.0, 0.0, 0.0],
        "fov": 40.0,
        "width": size,
        "height": size,
    }
    point = {"type": "point", "position": [2.0, 2.0, 4.0], "intensity": 8.0}
    cases = {
        "diffuse_point": (
            _scene(
                "noise_diffuse_point",
                {
                    "camera": sphere_camera,
                    "materials": {"m": {"k_d": 0.5, "k_a": 0.0}},
                    "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
                    "lights": [point],
                },
            ),
            "direct",
        ),
        "phong1000_point": (
            _scene(
                "noise_phong1000_point",
                {
                    "camera": sphere_camera,
                    "materials": {
                        "m": {
                            "k_d": 0.2,
                            "k_a": 0.0,
                            "k_s": 0.6,
                            "shininess": 1000.0,
                            "normalization": "physical",
                        }
                    },
                    "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
                    "lights": [point],
                },
            ),
            "direct",
        ),
        "glossy_near_point": (
            _scene(
                "noise_glossy_near_point",
                {
                    "camera": {
                        "origin": [0.0, 1.2, 1.6],
                        "target": [0.0, 0.0, 0.0],
                        "fov": 40.0,
                        "width": size,
                        "height": size,
                    },
                    "materials": {
                        "m": {
                            "k_d": 0.3,
                            "k_a": 0.0,
                            "k_s": 0.5,
                            "shininess": 100.0,
                            "normalization": "physical",
                        }
                    },
                    "shapes": [_plane("m", 1.0)],
                    "lights": [{"type": "point", "position": [0.0, 0.01, 0.0], "intensity": 1e-3}],
                },
            ),
            "direct",
        ),
        "small_area_gi": (
            _scene(
                "noise_small_area_gi",
                {
                    "camera": {
                        "origin": [0.0, 1.5, 3.5],
                        "target": [0.0, 0.4, 0.0],
                        "fov": 45.0,
                        "width": size,
                        "height": size,
                    },
                    "materials": {
                        "floor": {"k_d": 0.5, "k_a": 0.0},
                        "glossy": {
                            "k_d": 0.1,
                            "k_a": 0.0,
                            "k_s": 0.8,
                            "shininess": 1000.0,
                            "normalization": "physical",
                        },
                    },
                    "shapes": [
                        _plane("floor", 2.0),
                        {"type": "sphere", "material": "glossy", "center": [0.0, 0.5, 0.0], "radius": 0.5},
                    ],
                    "lights": [
                        {
                            "type": "area",
                            "radiance": 2e4,
                            "transform": [
                                {"scale": [0.005, 0.005, 1.0]},
                                {"rotate": {"axis": [1.0, 0.0, 0.0], "angle": 90.0}},
                                {"translate": [0.8, 1.6, 0.4]},
                            ],
                        }
                    ],
                },
            ),
            "gi",
        ),
    }
    return cases


def _lit_mask(converged, lit_fraction: float) -> np.ndarray:
    """(H, W, 3) bool: pixel-channels fully covered (all samples hit, 1 px erosion: no silhouette
    pixel) whose converged value is >= lit_fraction x the 90th percentile over covered ones."""
    covered = np.asarray(converged.coverage) >= 1.0 - 1e-6
    covered = scipy.ndimage.binary_erosion(covered, iterations=1, border_value=0)
    L = np.asarray(converged.radiance, dtype=np.float64)
    if not covered.any():
        return np.zeros(L.shape, dtype=bool)
    floor = lit_fraction * float(np.percentile(L[covered], 90.0))
    return covered[..., None] & (L >= max(floor, 1e-30))  # noqa: SIM300 (L is the luminance array)


def _per_sample_variance(converged) -> np.ndarray:
    """(H, W, 3) per-sample variance of the converged render: max(own, 3 x 3 median).

    The own estimate has K - 1 = 15 degrees of freedom and falls below half the truth in about
    one pixel in 700; the 3 x 3 median pools 9 pixels where the variance is smooth, and the max
    keeps the pixel's own value where it is genuinely higher (a highlight one pixel wide).
    """
    own = np.asarray(converged.variance_of_mean, dtype=np.float64) * converged.spp
    pooled = scipy.ndimage.median_filter(own, size=(3, 3, 1), mode="nearest")
    return np.maximum(own, pooled)


def _measure(reference, converged, cfg: StabilityConfig) -> NoiseRung:
    lit = _lit_mask(converged, cfg.lit_fraction)
    var = np.asarray(reference.variance_of_mean, dtype=np.float64)[lit]
    L = np.asarray(reference.radiance, dtype=np.float64)[lit]
    Lc = np.asarray(converged.radiance, dtype=np.float64)[lit]
    var_c = np.asarray(converged.variance_of_mean, dtype=np.float64)[lit]
    if var.size == 0:
        raise ValueError(
            f"noise measure: no lit pixel in {converged.scene_hash[:8]} (lit_fraction {cfg.lit_fraction})"
        )
    rse = np.sqrt(var) / Lc
    predicted = _per_sample_variance(converged)[lit] / reference.spp + var_c
    z = (L - Lc) / np.sqrt(np.maximum(predicted, 1e-300))
    fireflies = float(np.mean(z > cfg.firefly_k))
    quantile = float(np.quantile(rse, cfg.quantile))
    effective = float(var.sum() ** 2 / max(np.sum(var * var), 1e-300))
    trust = bool(quantile <= cfg.target and fireflies <= cfg.max_firefly_fraction)
    return NoiseRung(
        int(reference.spp),
        int(reference.seed),
        float(reference.seconds),
        float(var.mean()),
        float(np.median(var)),
        float(rse.mean()),
        quantile,
        fireflies,
        float(np.max(L / Lc)),
        int(var.size),
        effective,
        trust,
    )


def _reference(scene: Scene, integrator: str, spp: int, seed: int, cfg: StabilityConfig):
    return render_reference(scene, integrator, int(spp), int(seed), variant=cfg.variant, progress=False)


def _criteria(cfg: StabilityConfig) -> str:
    return (
        f"the {cfg.quantile:g} quantile of the relative standard error sqrt(variance_of_mean) / L_conv over "
        f"lit pixel-channels <= {cfg.target:g}, and at most {cfg.max_firefly_fraction:g} of them fireflies "
        f"(z > {cfg.firefly_k:g} above the converged mean, z with the converged render's per-sample "
        f"variance); lit: fully covered, not on the silhouette, >= {cfg.lit_fraction:g} x the 90th "
        "percentile of the covered values"
    )


def trustworthy_spp(
    scene: Scene,
    integrator: str,
    target: float | None = None,
    *,
    config: StabilityConfig | None = None,
    start_spp: int | None = None,
    max_spp: int | None = None,
    name: str | None = None,
) -> Trust:
    """The smallest spp of the ladder start_spp * 4^k at which the reference is trustworthy.

    Definition (also in ``Trust.criteria``): a reference of N spp is trustworthy when, against an
    independent reference of 4N spp (another seed), the ``config.quantile`` quantile of its
    relative standard error over lit pixel-channels is <= ``target`` (default ``config.target``,
    2 %) and no more than ``config.max_firefly_fraction`` of them are fireflies (more than
    ``config.firefly_k`` standard deviations above the 4N mean). Each 4N render is reused as the
    next rung. Returns a :class:`Trust` (spp None when max_spp is reached first).
    """
    cfg = config or StabilityConfig()
    if target is not None:
        cfg = replace(cfg, target=float(target))
    spp = int(start_spp or cfg.spp_ladder[0])
    top = int(max_spp or cfg.max_spp)
    if spp < 2 or top < 4 * spp:
        raise ValueError(f"trustworthy_spp: need 2 <= start_spp and max_spp >= 4 start_spp, got {spp}, {top}")
    rungs = []
    seed = cfg.seed * 64
    current = _reference(scene, integrator, spp, seed, cfg)
    while 4 * spp <= top:
        seed += 1
        better = _reference(scene, integrator, 4 * spp, seed, cfg)
        rung = _measure(current, better, cfg)
        rungs.append(rung)
        if rung.trustworthy:
            return Trust(name or scene.name, integrator, spp, cfg.target, tuple(rungs), _criteria(cfg))
        current, spp = better, 4 * spp
    return Trust(name or scene.name, integrator, None, cfg.target, tuple(rungs), _criteria(cfg))


def noise_ladder(
    scene: Scene,
    integrator: str,
    config: StabilityConfig | None = None,
    *,
    name: str | None = None,
    slope_tolerance: float | None = None,
) -> StabilitySweep:
    """Variance and fireflies of references at ``config.spp_ladder`` against a converged one.

    Each rung has its own seed; the converged reference has ``converged_factor`` x the top rung
    and another seed. Checks: all references finite (``render_reference`` raises otherwise), and
    the log-log slope of the mean variance against spp within ``slope_tolerance`` of -1 (the
    variance of a mean of N independent samples is sigma^2 / N). Default tolerance: 4 standard
    errors of the fitted slope from the chi-square noise of the variance estimates (K - 1 degrees
    of freedom over ``effective_pixels`` pixel-channels per rung), plus 0.05 for the bias of the
    few-batch low rungs; heavy-tailed (firefly) estimators can still miss it: that is measured.
    """
    cfg = config or StabilityConfig()
    label = name or scene.name
    ladder = [int(s) for s in cfg.spp_ladder]
    converged = _reference(scene, integrator, ladder[-1] * cfg.converged_factor, cfg.seed * 64 + 63, cfg)
    rungs = [
        _measure(_reference(scene, integrator, spp, cfg.seed * 64 + 32 + k, cfg), converged, cfg)
        for k, spp in enumerate(ladder)
    ]
    spp = np.array(ladder, dtype=np.float64)
    variance = np.array([r.mean_variance for r in rungs])
    median_variance = np.array([r.median_variance for r in rungs])
    slope = loglog_slope(spp, variance)
    median_slope = loglog_slope(spp, median_variance)
    # Standard error of ln(mean variance) per rung: sqrt(2 / (K - 1)) / sqrt(effective pixels).
    dof = np.array([len(batch_plan(s)) - 1 for s in ladder], dtype=np.float64)
    sigma = np.sqrt(2.0 / dof) / np.sqrt(np.array([max(r.effective_pixels, 1.0) for r in rungs]))
    x = np.log(spp)
    weights = (x - x.mean()) / np.sum((x - x.mean()) ** 2)
    slope_se = float(np.sqrt(np.sum(weights**2 * sigma**2)))
    tolerance = slope_tolerance if slope_tolerance is not None else 4.0 * slope_se + 0.05
    trusted = next((r.spp for r in rungs if r.trustworthy), None)
    checks = (
        Check("references finite", True, 0.0, 0.0, "render_reference raises on non-finite Mitsuba output"),
        Check(
            "variance ~ 1/spp (log-log slope)",
            abs(slope + 1.0) <= tolerance,
            slope,
            -1.0,
            f"|slope + 1| <= {tolerance:.3f} (4 x the slope's standard error {slope_se:.3f} from the "
            "variance estimates' chi-square noise, + 0.05)",
        ),
    )
    headline = {
        "variance slope": slope,
        "slope tolerance": tolerance,
        "median variance slope": median_slope,
        # this ladder's rungs only (up to its top rung); the trust ladder (trustworthy_spp, to max_spp)
        # is a separate, longer search: the page names both (issue 12, item 6)
        f"trustworthy within this noise ladder (rungs up to {ladder[-1]} spp)": trusted
        if trusted
        else f"not within {ladder[-1]} spp (see the trust ladder)",
        "firefly share at the lowest rung": rungs[0].firefly_fraction,
        "max L / L_conv at the lowest rung": rungs[0].max_ratio,
        "quantile RSE at the top rung": rungs[-1].quantile_rse,
        "seconds at the top rung": rungs[-1].seconds,
    }
    method = (
        f"{label}: {integrator} references at {ladder} spp, {scene.camera.width}x{scene.camera.height} px, "
        f"each against a converged one of {converged.spp} spp (seed {converged.seed}). Trustworthy: "
        + _criteria(cfg)
        + "."
    )
    ideal = variance[0] * spp[0] / spp
    return StabilitySweep(
        f"noise_{label}",
        f"Reference noise against spp: {label} ({integrator})",
        "samples per pixel",
        tuple(float(s) for s in spp),
        {
            "mean variance": tuple(variance),
            "median variance": tuple(median_variance),
            "mean RSE": tuple(r.mean_rse for r in rungs),
            f"RSE q{cfg.quantile:g}": tuple(r.quantile_rse for r in rungs),
            "firefly share": tuple(r.firefly_fraction for r in rungs),
            "max L / L_conv": tuple(r.max_ratio for r in rungs),
        },
        {"1/spp from the first rung": tuple(ideal), "RSE target": (cfg.target,) * len(ladder)},
        checks,
        headline,
        method,
        extra={
            "rungs": [r.to_dict() for r in rungs],
            "converged_spp": int(converged.spp),
            "converged_seconds": float(converged.seconds),
            "variant": converged.variant,
        },
        hidden=("median variance", "max L / L_conv"),
    )
