"""Claim measures of the viewing and shading models on a scene: view (in)dependence, highlights
(shininess, Blinn vs Phong, Gouraud vs Phong), Mach bands, the interpolation problems, the
non-local viewer and the mirror. Each is ``ClaimContext -> Measured``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.ndimage

from comparison import artefacts as art
from localillum.camera import camera_position
from localillum.render import render

from ..artefact_measures.context import ArtefactContext
from ..artefact_measures.interpolation import highlight, mach_bands, silhouette
from ..measures.convergence import noise_level
from ..measures.metrics import delta_e2000
from ..study.table import study_of
from ..study.variants import scene_variant
from .claims import Measured
from .context import LUMINANCE, ClaimContext, luminance, relmse_with_noise
from .optimisations import highlight_shift
from .viewpoint import orbit, view_change

__all__ = [
    "bad_vertex_normals",
    "blinn_four_n",
    "close_up",
    "flat_mach_bands",
    "gouraud_misses_highlight",
    "highlight_area",
    "mirror_cube_map",
    "nonlocal_viewer_undetectable",
    "orientation_scanline",
    "orientation_split",
    "perspective_dependent",
    "refine_triangulation",
    "shininess_narrows",
    "silhouette_polygonal",
    "view_dependence",
]

#: The camera turn of the view-dependence claims [degrees].
ORBIT_DEGREES = 20.0
#: Pixels per side of a highlight close-up.
CLOSE_UP = 192


def _artefact_context(ctx: ClaimContext) -> ArtefactContext:
    return ArtefactContext(ctx.scene, ctx.config, ctx.refs, ctx.chosen, ctx.scene_dir, ctx.scene, ctx.exclude)


def view_dependence(ctx: ClaimContext, key: str) -> Measured:
    """The radiance at the same surface points from the scene's camera and one turned by
    :data:`ORBIT_DEGREES`, on Mitsuba's direct reference (comparison.course.viewpoint)."""
    turned = orbit(ctx.scene, ORBIT_DEGREES)
    spp = ctx.config.direct_spp
    a = ctx.refs["direct"]
    b = ctx.references.converged(turned, "direct", spp, ctx.config.seed)
    geometry = ctx.config.fine
    ga, gb = ctx.render(geometry), ctx.render(geometry, turned)
    reference = view_change(
        a.radiance, a.variance_of_mean, b.radiance, b.variance_of_mean, ga, gb, ctx.scene, turned
    )
    raster = view_change(ga.radiance, None, gb.radiance, None, ga, gb, ctx.scene, turned)
    return Measured(
        key,
        reference.value,
        reference.noise,
        f"Over {reference.pixels} surface points seen from both cameras, the reference's radiance changes by "
        f"{100 * reference.value:.2f}% RMS (raw {100 * reference.raw:.2f}%, of which noise "
        f"{100 * reference.noise_level:.2f}%); the rasterizer's model (fine Phong shading) by "
        f"{100 * raster.value:.2f}%, which for a view-independent model is the bilinear resampling alone.",
        (
            ctx.png(f"claim_{key}_a", a.radiance, "camera A"),
            ctx.png(f"claim_{key}_b", b.radiance, f"camera B (turned {ORBIT_DEGREES:g} degrees)"),
        ),
        {"raster": raster.value, "pixels": reference.pixels},
    )


def _sphere(scene: Any, name: str) -> tuple[int, np.ndarray, float]:
    for index, shape in enumerate(scene.shapes):
        if shape.name == name and shape.kind == "sphere":
            m = np.asarray(shape.world_from_object, np.float64)
            centre = m[:3, :3] @ np.asarray(shape.center, np.float64) + m[:3, 3]
            return index, centre, float(shape.radius * np.cbrt(abs(np.linalg.det(m[:3, :3]))))
    raise ValueError(f"{scene.name}: no sphere named {name!r}")


def close_up(scene: Any, name: str, size: int = CLOSE_UP) -> Any:
    """The scene seen by a camera on the line from sphere ``name``'s centre towards the scene's
    camera, 3 radii away, the sphere filling about 80% of a ``size`` x ``size`` image (the view
    direction at the sphere, and so its highlight, nearly as in the scene)."""
    _, centre, radius = _sphere(scene, name)
    toward = camera_position(scene.camera) - centre
    origin = centre + 3.0 * radius * toward / np.linalg.norm(toward)
    fov = 2.0 * math.degrees(math.asin(1.0 / 3.0)) / 0.8
    return scene.with_camera(origin=origin, target=centre, fov=fov, fov_axis="x", width=size, height=size)


def _materials(scene: Any, **changes: Any) -> Any:
    """Every material with ``changes`` (``shininess_factor`` multiplies the shininess)."""
    factor = changes.pop("shininess_factor", 1.0)

    def edit(table: dict) -> None:
        for material in table["materials"].values():
            material.update(changes)
            if "shininess" in material:
                material["shininess"] = float(material["shininess"]) * factor

    return scene_variant(scene, f"materials {changes} x{factor:g}", edit)


def highlight_area(scene: Any, settings: Any, name: str) -> int:
    """Pixels of sphere ``name`` whose specular radiance is at least half its peak (the scene
    rendered with k_a = k_d = 0)."""
    index, _, _ = _sphere(scene, name)
    image = render_specular(scene, settings)
    y = np.where(np.asarray(image.shape_id) == index, luminance(image.radiance), 0.0)
    peak = float(y.max())
    if not peak > 0:
        raise ValueError(f"{scene.name}: no highlight on {name!r}")
    return int(np.count_nonzero(y >= 0.5 * peak))


def render_specular(scene: Any, settings: Any) -> Any:
    """``scene`` rendered with every material's k_a and k_d set to 0: the specular term alone."""
    return render(_materials(scene, k_d=0.0, k_a=0.0), settings)


def _area_ratio(a: int, b: int) -> tuple[float, float]:
    value = a / b
    return value, value * (1.0 / a + 1.0 / b)


def shininess_narrows(ctx: ClaimContext) -> Measured:
    fine = ctx.config.fine
    low, high = close_up(ctx.scene, "sphere_n10"), close_up(ctx.scene, "sphere_n100")
    a10, a100 = highlight_area(low, fine, "sphere_n10"), highlight_area(high, fine, "sphere_n100")
    value, noise = _area_ratio(a10, a100)
    return Measured(
        "shininess_narrows",
        value,
        noise,
        f"Highlight above half its peak: {a10} px at n = 10, {a100} px at n = 100 ({CLOSE_UP} x {CLOSE_UP} "
        "close-ups, Phong shading, fine tessellation).",
        (
            ctx.png("claim_shininess_a", ctx.render(fine, low).radiance, "n = 10"),
            ctx.png("claim_shininess_b", ctx.render(fine, high).radiance, "n = 100"),
        ),
    )


def blinn_four_n(ctx: ClaimContext) -> Measured:
    fine = ctx.config.fine
    view = close_up(ctx.scene, "sphere_n10")
    blinn4 = _materials(view, specular="blinn", shininess_factor=4.0)
    blinn1 = _materials(view, specular="blinn")
    phong = _materials(view, specular="phong")
    a_phong = highlight_area(phong, fine, "sphere_n10")
    a_blinn4 = highlight_area(blinn4, fine, "sphere_n10")
    a_blinn1 = highlight_area(blinn1, fine, "sphere_n10")
    ratio, noise = _area_ratio(a_blinn4, a_phong)
    return Measured(
        "blinn_four_n",
        abs(ratio - 1.0),
        noise,
        f"Highlight above half its peak: Phong n = 10 {a_phong} px, Blinn-Phong n = 40 {a_blinn4} px "
        f"(ratio {ratio:.3g}), Blinn-Phong n = 10 {a_blinn1} px (ratio {a_blinn1 / a_phong:.3g}).",
        (
            ctx.png("claim_blinn_a", ctx.render(fine, phong).radiance, "Phong n = 10"),
            ctx.png("claim_blinn_b", ctx.render(fine, blinn4).radiance, "Blinn-Phong n = 40"),
            ctx.png("claim_blinn_c", ctx.render(fine, blinn1).radiance, "Blinn-Phong n = 10"),
        ),
        {"phong": a_phong, "blinn_4n": a_blinn4, "blinn_n": a_blinn1},
    )


def flat_mach_bands(ctx: ClaimContext) -> Measured:
    data = ctx.measure("mach_bands") or mach_bands(_artefact_context(ctx))
    values = data["values"]
    flat, gouraud = values["flat"]["relative"], values["gouraud"]["relative"]
    # 1e-6 of the row's peak: below it there is no band to see (two band-free images give 1)
    return Measured(
        "flat_mach_bands",
        (flat + 1e-6) / (gouraud + 1e-6),
        0.0,
        f"Mach-band strength relative to the scan line's peak: flat {flat:.3g}, Gouraud {gouraud:.3g}, "
        f"Phong {values.get('phong', {}).get('relative', math.nan):.3g} (tessellation {ctx.chosen.tessellation}).",
        (
            ctx.png("claim_mach_a", ctx.render(ctx.chosen.replace(shading="flat")).radiance, "flat shading"),
            ctx.png(
                "claim_mach_b", ctx.render(ctx.chosen.replace(shading="gouraud")).radiance, "Gouraud shading"
            ),
        ),
    )


def _nearest(levels: dict[str, Any], level: int) -> str:
    return min(levels, key=lambda k: abs(int(k) - level))


def gouraud_misses_highlight(ctx: ClaimContext) -> Measured:
    data = ctx.measure("highlight") or highlight(_artefact_context(ctx))
    truth, variance = ctx.reference("unshadowed")
    y, var_y = luminance(truth), variance @ LUMINANCE**2
    ids = np.asarray(ctx.render(ctx.config.fine).shape_id)
    gaps, noises, parts = [], [], []
    for name, shadings in data.get("values", {}).items():
        key = _nearest(shadings["gouraud"], ctx.chosen.tessellation)
        g = shadings["gouraud"][key]["relative_peak_error"]
        p = shadings["phong"][key]["relative_peak_error"]
        gaps.append(abs(g) - abs(p))
        index = next(i for i, s in enumerate(ctx.scene.shapes) if s.name == name)
        inside = np.where(ids == index, y, -np.inf)
        peak = np.unravel_index(int(np.argmax(inside)), inside.shape)
        noises.append(math.sqrt(float(var_y[peak])) / max(float(y[peak]), 1e-12))
        parts.append(f"{name}: Gouraud {g:+.1%}, Phong {p:+.1%}")
    if not gaps:
        raise ValueError(f"{ctx.scene.name}: no glossy shape measured")
    level = int(key)
    noise = math.sqrt(2.0) * float(np.mean(noises)) / math.sqrt(len(gaps))
    return Measured(
        "gouraud_misses_highlight",
        float(np.mean(gaps)),
        noise,
        f"Peak error against the unshadowed reference at tessellation {level}: " + "; ".join(parts) + ".",
        (
            ctx.png(
                "claim_gouraud_a",
                ctx.render(ctx.chosen.replace(shading="gouraud", tessellation=level)).radiance,
                "Gouraud shading",
            ),
            ctx.png(
                "claim_gouraud_b",
                ctx.render(ctx.chosen.replace(shading="phong", tessellation=level)).radiance,
                "Phong shading",
            ),
            ctx.png("claim_gouraud_c", truth, "Mitsuba reference"),
        ),
    )


def silhouette_polygonal(ctx: ClaimContext) -> Measured:
    data = ctx.measure("silhouette") or silhouette(_artefact_context(ctx))
    values = data["values"]
    by_level = {str(level): m for level, m in zip(values["levels"], values["mismatched"], strict=True)}
    key = _nearest(by_level, ctx.chosen.tessellation)
    return Measured(
        "silhouette_polygonal",
        float(by_level[key]),
        0.0,
        f"At tessellation {key}: {by_level[key]} pixels see another surface than in Mitsuba's exact scene; "
        + ", ".join(f"t{k} {v} px" for k, v in by_level.items())
        + ".",
        (
            ctx.png(
                "claim_silhouette_a",
                ctx.render(ctx.chosen.replace(tessellation=int(key))).radiance,
                f"rasterizer, tessellation {key}",
            ),
            ctx.png("claim_silhouette_b", ctx.reference("unshadowed")[0], "Mitsuba, exact sphere"),
        ),
    )


def _turn_shapes(table: dict) -> None:
    for shape in table["shapes"]:
        shape["transform"] = [
            {"rotate": {"axis": [0.0, 0.0, 1.0], "angle": 90.0}},
            *shape.get("transform", []),
        ]


def orientation_split(ctx: ClaimContext) -> Measured:
    settings = ctx.chosen.replace(shading="gouraud")
    a = ctx.render(settings)
    b = ctx.render(settings, scene_variant(ctx.scene, "other diagonal", _turn_shapes))
    both = a.coverage & b.coverage
    diff = np.abs(a.radiance.astype(np.float64) - b.radiance).mean(axis=-1)[both]
    mean = float(a.radiance[both].mean())
    return Measured(
        "orientation_split",
        float(diff.mean()) / mean,
        0.0,
        f"Mean |difference| between the two splits {float(diff.mean()):.3g} (max {float(diff.max()):.3g}) over "
        f"{int(both.sum())} px, mean radiance {mean:.3g}.",
        (
            ctx.png("claim_split_a", a.radiance, "split along one diagonal"),
            ctx.png("claim_split_b", b.radiance, "split along the other"),
        ),
    )


def _turned_back(ctx: ClaimContext, settings: Any, angle: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(unturned image, turned-back image, compared pixels) of a render turned ``angle`` on screen."""
    camera = ctx.scene.camera
    base = ctx.render(settings)
    up = art.roll_up_vector(camera.origin, camera.target, camera.up, angle)
    turned = ctx.render(settings, ctx.scene.with_camera(up=up))
    back, valid = art.rotate_image_back(turned.radiance.astype(np.float64), angle)
    cover, _ = art.rotate_image_back(turned.coverage.astype(np.float64), angle)
    region = scipy.ndimage.binary_erosion(valid & (cover >= 1 - 1e-6) & base.coverage, iterations=1)
    return base.radiance.astype(np.float64), back, region


def orientation_scanline(ctx: ClaimContext) -> Measured:
    scan = ctx.chosen.replace(shading="gouraud", interpolation="scanline")
    a, b, region = _turned_back(ctx, scan, 45.0)
    ta, tb, tregion = _turned_back(ctx, scan.replace(interpolation="perspective"), 45.0)
    mean = float(a[region].mean())
    value = float(np.abs(a - b).mean(axis=-1)[region].mean()) / mean
    floor = float(np.abs(ta - tb).mean(axis=-1)[tregion].mean()) / float(ta[tregion].mean())
    return Measured(
        "orientation_scanline",
        value,
        floor,
        f"Turned 45 degrees and back, the scan-line quad changes by {100 * value:.2f}% of its mean radiance; "
        f"the same quad as two perspective-correct triangles by {100 * floor:.3f}% (bilinear resampling).",
        (
            ctx.png("claim_scanline_a", a, "scan-line quad at 0 degrees"),
            ctx.png("claim_scanline_b", b, "scan-line quad at 45 degrees, turned back"),
        ),
    )


def perspective_dependent(ctx: ClaimContext) -> Measured:
    settings = ctx.chosen.replace(shading="phong")
    correct, screen = ctx.render(settings), ctx.render(settings.replace(interpolation="screen"))
    stats = art.perspective_error(screen.radiance, correct.radiance, correct.coverage & screen.coverage)
    return Measured(
        "perspective_dependent",
        float(stats.relative),
        0.0,
        f"Mean |screen-linear - perspective-correct| {float(stats.mean_abs):.3g}, {100 * float(stats.relative):.1f}% "
        f"of the mean radiance (Phong, tessellation {settings.tessellation}).",
        (
            ctx.png("claim_perspective_a", correct.radiance, "Phong, perspective-correct"),
            ctx.png("claim_perspective_b", screen.radiance, "Phong, screen-linear"),
        ),
    )


def _error_ratio(ctx: ClaimContext, a: np.ndarray, b: np.ndarray) -> tuple[float, float, float, float, float]:
    """(e_a / e_b, its noise, e_a, e_b, the reference's noise level) against the unshadowed
    reference, debiased (comparison.course.context.relmse_with_noise)."""
    truth, variance = ctx.reference("unshadowed")
    e_a, s_a = relmse_with_noise(truth, variance, a, ctx.exclude)
    e_b, s_b = relmse_with_noise(truth, variance, b, ctx.exclude)
    # an error within its noise of 0 counts as its noise (comparison.course.light_measures.error_ratio)
    e_a, e_b = max(e_a, s_a, 1e-12), max(e_b, s_b, 1e-12)
    value = e_a / e_b
    return (
        value,
        value * math.hypot(s_a / e_a, s_b / e_b),
        e_a,
        e_b,
        noise_level(truth, variance, ctx.exclude),
    )


def bad_vertex_normals(ctx: ClaimContext) -> Measured:
    flat = ctx.render(ctx.chosen.replace(shading="flat")).radiance
    smooth = ctx.render(ctx.chosen.replace(shading="gouraud")).radiance
    value, spread, e_smooth, e_flat, noise = _error_ratio(ctx, smooth, flat)
    return Measured(
        "bad_vertex_normals",
        value,
        spread,
        f"relMSE against the unshadowed reference with {ctx.chosen.normals} normals at tessellation "
        f"{ctx.chosen.tessellation}: flat {e_flat:.3g}, Gouraud {e_smooth:.3g}; reference noise {noise:.2g} removed.",
        (
            ctx.png("claim_normals_a", flat, "flat shading"),
            ctx.png("claim_normals_b", smooth, "Gouraud with the scene's vertex normals"),
            ctx.png("claim_normals_c", ctx.reference("unshadowed")[0], "Mitsuba reference"),
        ),
    )


def refine_triangulation(ctx: ClaimContext) -> Measured:
    levels = sorted(set(study_of(ctx.scene).tessellation_levels))
    coarse = ctx.render(ctx.chosen.replace(tessellation=levels[0])).radiance
    fine = ctx.render(ctx.chosen.replace(tessellation=levels[-1])).radiance
    value, spread, e_coarse, e_fine, noise = _error_ratio(ctx, coarse, fine)
    return Measured(
        "refine_triangulation",
        value,
        spread,
        f"relMSE against the unshadowed reference, {ctx.chosen.shading} shading: {e_coarse:.3g} at tessellation "
        f"{levels[0]}, {e_fine:.3g} at {levels[-1]}; reference noise {noise:.2g} removed.",
        (
            ctx.png("claim_refine_a", coarse, f"tessellation {levels[0]}"),
            ctx.png("claim_refine_b", fine, f"tessellation {levels[-1]}"),
        ),
    )


def nonlocal_viewer_undetectable(ctx: ClaimContext) -> Measured:
    local = ctx.render(ctx.chosen.replace(local_viewer=True))
    distant = ctx.render(ctx.chosen.replace(local_viewer=False))
    covered = local.coverage
    value = delta_e2000(local.radiance, distant.radiance, exclude=~covered).value
    shift = highlight_shift(local.radiance, distant.radiance, covered)
    return Measured(
        "nonlocal_viewer_undetectable",
        value,
        0.0,
        f"Mean CIEDE2000 over the {int(covered.sum())} covered pixels {value:.3g} (1 = about one just-noticeable "
        f"difference); the brightest pixel moves {shift:.1f} px.",
        (
            ctx.png("claim_nonlocal_a", local.radiance, "local viewer"),
            ctx.png("claim_nonlocal_b", distant.radiance, "non-local viewer"),
        ),
        {"highlight_shift_px": shift},
    )


def mirror_cube_map(ctx: ClaimContext) -> Measured:
    measure = ctx.measure("mirror")
    if measure is None:
        raise ValueError(f"{ctx.scene.name}: the mirror measure did not run")
    data = measure["data"]
    best_n, best = min(data["ladder"], key=lambda item: item[1])
    # errors below the reference's noise there count as that noise (nothing is resolved below it)
    floor = max(float(data["reference_noise"]), 1e-12)
    no_map, best_error = max(float(data["no_map"]), floor), max(float(best), floor)
    value = no_map / best_error
    noise = value * math.hypot(floor / no_map, floor / best_error)
    settings = ctx.chosen.replace(environment_maps=True, environment_resolution=int(best_n))
    return Measured(
        "mirror_cube_map",
        value,
        noise,
        f"On the mirror's {data['pixels']} pixels: relMSE {data['no_map']:.3g} without a map, {best:.3g} with the "
        f"{best_n} x {best_n} cube map (the best of the ladder); the reference's noise there {data['reference_noise']:.2g}.",
        (
            ctx.png(
                "claim_mirror_a",
                ctx.render(ctx.chosen.replace(environment_maps=False)).radiance,
                "no environment map (local model)",
            ),
            ctx.png("claim_mirror_b", ctx.render(settings).radiance, f"cube map {best_n} per face"),
            ctx.png("claim_mirror_c", ctx.reference("gi")[0], "Mitsuba: perfect mirror"),
        ),
    )
