"""Claim measures of light transport on a scene: first order vs global, cost, ambient, the light
mappings (Lambert's cosine law, 1/d^2, the abstract lights), attenuation near the light, depth
cueing per object, area lights, shadows by rays vs maps, radiosity. Each is a function
``ClaimContext -> Measured`` (:mod:`comparison.course.context`, :mod:`comparison.course.claims`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.ndimage

from localillum.radiosity.precompute import load_or_precompute
from localillum.render import render

from ..gap.chain import fit_ambient
from ..measures.convergence import noise_level
from ..measures.metrics import relmse, silhouette_band
from ..study.variants import physical_scene, scene_variant, with_ambient
from ..sweep.timing import time_call
from .claims import Measured
from .context import LUMINANCE, ClaimContext, luminance, relmse_with_noise

__all__ = [
    "ambient_stands_in",
    "area_penumbra",
    "attenuation_blowup",
    "distant_darker",
    "empirical_attenuation_bounded",
    "global_expensive",
    "light_mapping",
    "local_first_order",
    "radiosity_recovers",
    "shadow_rays",
]


def _keep(ctx: ClaimContext) -> np.ndarray:
    shape = ctx.scene.camera.height, ctx.scene.camera.width
    return np.ones(shape, bool) if ctx.exclude is None else ~ctx.exclude


def local_first_order(ctx: ClaimContext) -> Measured:
    gi, var_gi = ctx.reference("gi")
    direct, var_direct = ctx.reference("direct")
    keep = _keep(ctx)
    y_gi, y_direct = luminance(gi)[keep], luminance(direct)[keep]
    mean = float(y_gi.mean())
    spread = (var_gi @ LUMINANCE**2)[keep].sum() + (var_direct @ LUMINANCE**2)[keep].sum()
    value = (mean - float(y_direct.mean())) / mean
    noise = math.sqrt(float(spread)) / y_gi.size / mean
    return Measured(
        "local_first_order",
        value,
        noise,
        f"Mean luminance {mean:.4g} with all bounces, {float(y_direct.mean()):.4g} with direct light only: "
        f"{100 * value:.1f}% of the light in this image comes from the second and later bounces.",
        (
            ctx.png("claim_local_first_order_a", direct, "I4: direct light with shadows"),
            ctx.png("claim_local_first_order_b", gi, "I5: global illumination"),
        ),
    )


def global_expensive(ctx: ClaimContext) -> Measured:
    image, timing = time_call(lambda: ctx.render(), repeats=7, warmup=1)
    reference = ctx.refs["gi"]
    seconds = float(reference.seconds)
    samples = np.asarray(timing.samples)
    value = seconds / timing.seconds
    # robust spread (the machine may be loaded): 1.4826 MAD of the repeats
    noise = value * 1.4826 * float(np.median(np.abs(samples - timing.seconds))) / timing.seconds
    return Measured(
        "global_expensive",
        value,
        noise,
        f"The rasterizer's frame: {1e3 * timing.seconds:.3g} ms (median of {samples.size}); the converged GI "
        f"reference at {reference.spp} spp: {seconds:.3g} s (its own render time, on this machine's "
        f"report run that made it).",
        (
            ctx.png("claim_global_expensive_a", image.radiance, "the rasterizer, judged configuration"),
            ctx.png("claim_global_expensive_b", ctx.reference("gi")[0], f"Mitsuba GI, {reference.spp} spp"),
        ),
        {"raster_seconds": timing.seconds, "reference_seconds": seconds, "reference_spp": reference.spp},
    )


def ambient_stands_in(ctx: ClaimContext) -> Measured:
    physical, _ = physical_scene(ctx.scene)
    fine = ctx.config.fine
    base = render(with_ambient(physical, None), fine).radiance.astype(np.float64)
    basis = render(with_ambient(physical, 1.0), fine).radiance.astype(np.float64) - base
    gi, var_gi = ctx.reference("gi")
    fit = fit_ambient(
        image_true=gi,
        base=base,
        basis=basis,
        scene_ambient=ctx.scene.ambient,
        base_name="I2",
        exclude=ctx.exclude,
    )
    noise = noise_level(gi, var_gi, ctx.exclude) / fit.relmse_without if fit.relmse_without > 0 else math.inf
    best = base + fit.best_ambient * basis
    return Measured(
        "ambient_stands_in",
        fit.recovered,
        noise,
        f"relMSE against GI {fit.relmse_without:.3g} without ambient, {fit.relmse_best:.3g} with the best "
        f"constant I_a = {fit.best_ambient:.3g}: {100 * fit.recovered:.1f}% of the error removed.",
        (
            ctx.png("claim_ambient_a", base, "I2 without ambient"),
            ctx.png("claim_ambient_b", best, f"I2 + best I_a = {fit.best_ambient:.3g}"),
            ctx.png("claim_ambient_c", gi, "I5: global illumination"),
        ),
        {
            "best_ambient": fit.best_ambient,
            "relmse_without": fit.relmse_without,
            "relmse_best": fit.relmse_best,
        },
    )


def light_mapping(ctx: ClaimContext, key: str) -> Measured:
    """The raster's light model (physical BRDF, fine Phong: I2) against the unshadowed reference
    (I3), the 1 px silhouette band left out (the pixel-area average vs centre sample is not the
    light's mapping), debiased by the reference's noise."""
    physical, _ = physical_scene(ctx.scene)
    image = render(physical, ctx.config.fine)
    truth, variance = ctx.reference("unshadowed")
    band = silhouette_band(image.shape_id, 1)
    exclude = band if ctx.exclude is None else band | ctx.exclude
    raw = relmse(truth, image.radiance, exclude=exclude).value
    value, spread = relmse_with_noise(truth, variance, image.radiance, exclude)
    return Measured(
        key,
        value,
        spread,
        f"relMSE {raw:.3g} over {int((~exclude).sum())} pixels (silhouette band of {int(band.sum())} px left "
        f"out), {value:.2g} after removing the reference's own noise {noise_level(truth, variance, exclude):.2g}.",
        (
            ctx.png(f"claim_{key}_a", image.radiance, "I2: rasterizer"),
            ctx.png(f"claim_{key}_b", truth, "I3: Mitsuba, no shadows"),
        ),
    )


def _light_at(
    scene: Any, height: float, law: tuple[float, float, float] | None = None, clamp: bool | None = None
):
    """The scene with its first point light ``height`` above the floor (the first rectangle's
    height: the attenuation scenes' plane), optionally with another attenuation law, seen by a
    64 x 64 camera 1.5 m straight above the point below the light (8 degrees: 3 mm pixels, so
    that the brightest pixel is the spot's peak however small the spot)."""
    lights = [light for light in scene.lights if light.kind == "point"]
    if not lights:
        raise ValueError(f"{scene.name}: no point light")
    position = np.asarray(lights[0].position, np.float64)
    floor_y = 0.0
    for shape in scene.shapes:
        if shape.kind == "rectangle":
            floor_y = float(shape.world_from_object[1, 3])
            break

    def edit(table: dict) -> None:
        for entry in table["lights"]:
            if entry["type"] == "point":
                entry["position"] = [float(position[0]), floor_y + height, float(position[2])]
                if law is not None:
                    entry["attenuation"] = list(law)
                if clamp is not None:
                    entry["clamp"] = clamp
                break

    variant = scene_variant(scene, f"point light {height:g} above the floor", edit)
    below = np.array([position[0], floor_y, position[2]])
    return variant.with_camera(
        origin=below + np.array([0.0, 1.5, 0.0]),
        target=below,
        up=np.array([0.0, 0.0, -1.0]),
        fov=8.0,
        fov_axis="x",
        width=64,
        height=64,
    )


def attenuation_blowup(scene: Any, settings: Any, law=None, clamp=None, near: float = 0.05, far: float = 1.0):
    """(peak radiance near / peak far, near image, far image): the brightest pixel's luminance
    below the point light ``near`` and ``far`` above the floor (:func:`_light_at`'s close-up)."""
    images = [
        render(_light_at(scene, h, law, clamp), settings).radiance.astype(np.float64) for h in (near, far)
    ]
    peaks = [float(luminance(i).max()) for i in images]
    return peaks[0] / peaks[1], images[0], images[1]


def empirical_attenuation_bounded(ctx: ClaimContext) -> Measured:
    value, near, _ = attenuation_blowup(ctx.scene, ctx.chosen)
    physical, physical_near, _ = attenuation_blowup(ctx.scene, ctx.chosen, law=(0.0, 0.0, 1.0), clamp=False)
    return Measured(
        "empirical_attenuation_bounded",
        value,
        0.0,
        f"Moving the light from 1 m to 5 cm above the floor makes the brightest pixel {value:.3g} x brighter "
        f"under the scene's law, {physical:.3g} x under 1/d^2.",
        (
            ctx.png("claim_attenuation_a", physical_near, "1/d^2, light 5 cm above the floor"),
            ctx.png("claim_attenuation_b", near, "the scene's law, same position"),
        ),
        {"inverse_square": physical},
    )


def _objects(image: Any, scene: Any) -> list[tuple[int, float, float]]:
    """(shape id, mean view depth, mean luminance) of the compact objects in view: shapes with at
    least 20 pixels (eroded 1 px) whose depth range (5th-95th percentile) is under 20% of their
    mean depth (a floor spanning the view is no object)."""
    out = []
    ids, depth = np.asarray(image.shape_id), np.asarray(image.depth)
    y = luminance(image.radiance)
    for index in range(len(scene.shapes)):
        mask = scipy.ndimage.binary_erosion(ids == index, iterations=1)
        if mask.sum() < 20:
            continue
        d = depth[mask]
        low, high = np.percentile(d, (5, 95))
        if high - low < 0.2 * float(d.mean()):
            out.append((index, float(d.mean()), float(y[mask].mean())))
    return sorted(out, key=lambda o: o[1])


def distant_darker(ctx: ClaimContext) -> Measured:
    cue = ctx.scene.depth_cue
    if cue is None:
        raise ValueError(f"{ctx.scene.name}: no [depth_cue]")

    def without(table: dict) -> None:
        table.pop("depth_cue", None)

    def black(table: dict) -> None:
        table["depth_cue"]["colour"] = [0.0, 0.0, 0.0]

    cued = ctx.render()
    uncued = ctx.render(scene=scene_variant(ctx.scene, "no depth cueing", without))
    dark = ctx.render(scene=scene_variant(ctx.scene, "black I_b", black))
    objects = _objects(cued, ctx.scene)
    if len(objects) < 2:
        raise ValueError(f"{ctx.scene.name}: fewer than two objects in view")
    (near_id, near_d, near_y), (far_id, far_d, far_y) = objects[0], objects[-1]
    dark_objects = {i: y for i, _, y in _objects(dark, ctx.scene)}
    plain = {i: y for i, _, y in _objects(uncued, ctx.scene)}
    value = far_y / near_y
    names = ctx.scene.shapes
    return Measured(
        "distant_darker",
        value,
        0.0,
        f"Nearest object {names[near_id].name} (depth {near_d:.3g}) luminance {near_y:.3g}, farthest "
        f"{names[far_id].name} (depth {far_d:.3g}) {far_y:.3g}; without the cue {plain.get(near_id, math.nan):.3g} "
        f"and {plain.get(far_id, math.nan):.3g}; with a black I_b the farthest is "
        f"{dark_objects.get(far_id, math.nan) / dark_objects.get(near_id, math.nan):.3g} x the nearest.",
        (
            ctx.png("claim_depth_cue_a", uncued.radiance, "without depth cueing"),
            ctx.png("claim_depth_cue_b", cued.radiance, "cued with the scene's I_b"),
            ctx.png("claim_depth_cue_c", dark.radiance, "cued with black I_b"),
        ),
        {"objects": [[names[i].name, d, y] for i, d, y in objects]},
    )


def error_ratio(
    truth: np.ndarray, variance: np.ndarray, a: np.ndarray, b: np.ndarray, exclude
) -> tuple[float, float, float, float]:
    """(e_a / e_b, its noise, e_a, e_b): the debiased relMSEs of ``a`` and ``b`` against a noisy
    ``truth`` (:func:`relmse_with_noise`) and their ratio, the two errors' noises taken as
    independent."""
    e_a, s_a = relmse_with_noise(truth, variance, a, exclude)
    e_b, s_b = relmse_with_noise(truth, variance, b, exclude)
    # an error within its noise of 0 counts as its noise (the ratio of two such is ~1 +- ~1.4)
    e_a, e_b = max(e_a, s_a, 1e-12), max(e_b, s_b, 1e-12)
    value = e_a / e_b
    return value, value * math.hypot(s_a / e_a, s_b / e_b), e_a, e_b


def shadow_rays(ctx: ClaimContext) -> Measured:
    truth, variance = ctx.reference("direct")
    base = ctx.config.fine
    none = render(ctx.scene, base).radiance
    mapped = render(ctx.scene, base.replace(shadows="map", shadow_map_resolution=1024, shadow_pcf=3)).radiance
    value, spread, e_none, e_map = error_ratio(truth, variance, none, mapped, ctx.exclude)
    noise = noise_level(truth, variance, ctx.exclude)
    return Measured(
        "shadow_rays",
        value,
        spread,
        f"relMSE against the direct reference (shadow rays, its noise {noise:.2g} removed): {e_none:.3g} "
        f"without shadows, {e_map:.3g} with the shadow map.",
        (
            ctx.png("claim_shadow_rays_a", none, "no shadows (local model)"),
            ctx.png("claim_shadow_rays_b", mapped, "shadow map 1024, PCF 3"),
            ctx.png("claim_shadow_rays_c", truth, "Mitsuba: shadow rays"),
        ),
        {"relmse_none": e_none, "relmse_map": e_map},
    )


def area_penumbra(ctx: ClaimContext) -> Measured:
    truth, variance = ctx.reference("direct")
    shadowed = ctx.chosen.replace(shadows="map", shadow_map_resolution=1024, shadow_pcf=3)
    one = render(ctx.scene, shadowed.replace(area_light_samples=1)).radiance
    many = render(ctx.scene, shadowed.replace(area_light_samples=4)).radiance
    value, spread, e_one, e_many = error_ratio(truth, variance, one, many, ctx.exclude)
    noise = noise_level(truth, variance, ctx.exclude)
    return Measured(
        "area_penumbra",
        value,
        spread,
        f"relMSE against the direct reference (its noise {noise:.2g} removed): {e_one:.3g} with one point "
        f"light, {e_many:.3g} with 4 x 4 (both shadow-mapped).",
        (
            ctx.png("claim_area_a", one, "1 point light: hard shadow"),
            ctx.png("claim_area_b", many, "4 x 4 point lights"),
            ctx.png("claim_area_c", truth, "Mitsuba area light"),
        ),
        {"relmse_one": e_one, "relmse_many": e_many},
    )


def radiosity_recovers(ctx: ClaimContext) -> Measured:
    data = (ctx.gap or {}).get("radiosity")
    if not data:
        raise ValueError(f"{ctx.scene.name}: no radiosity comparison (study radiosity = false)")
    gi, var_gi = ctx.reference("gi")
    settings = ctx.config.radiosity_for(ctx.scene)
    baked = load_or_precompute(ctx.scene, settings, getattr(ctx.references, "cache_dir", None))
    image = render(ctx.scene, settings, radiosity=baked).radiance
    share = float(data["indirect_share"])
    noise = noise_level(gi, var_gi, ctx.exclude) / share if share > 0 else math.inf
    return Measured(
        "radiosity_recovers",
        float(data["indirect_recovered"]),
        noise,
        f"{data['label']}: relMSE {data['relmse']:.3g} against GI (I0: {data['total_relmse']:.3g}); it recovers "
        f"{100 * float(data['indirect_recovered']):.0f}% of the indirect cause (share {share:.3g}); "
        f"precomputed in {float(data['precompute_seconds']):.3g} s, {1e3 * float(data['frame_seconds']):.3g} ms per frame.",
        (
            ctx.png("claim_radiosity_a", ctx.render().radiance, "I0: the local model"),
            ctx.png("claim_radiosity_b", image, "I0 + vertex radiosity"),
            ctx.png("claim_radiosity_c", gi, "I5: global illumination"),
        ),
    )
