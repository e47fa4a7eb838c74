"""The mirror measure (issue 12, item 8: the lecture's reflection kinds and its non-local viewer
trick): how well the rasterizer's cube environment map (``localillum.environment``) stands in for
a perfect mirror, on the mirror's pixels, against a Mitsuba GI reference.

Rows: no environment map (the local model: the k_a, k_d, k_s terms alone), the cube-map
resolution ladder, the local against the non-local viewer (v = the constant direction to the
camera), and parallax: the environment (every shape but the mirrors, and the lights) scaled k times
about the mirror's centre, point/spot intensities times k^2. That scaling leaves the cube map itself
unchanged (the same image from the centre: a diffuse scene lit by I k^2 at k times the distance has
the same radiance), so only the mirror's size relative to its environment changes, and the map's
error must fall toward what the map cannot show at any distance (the mirror's own shadow,
interreflection): it is exact only for an environment at infinity.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from localillum.database import build_world
from localillum.environment import mirror_centre, mirror_shapes
from localillum.render import render
from localillum.scene import Scene
from localillum.settings import RenderSettings

from ..measures.convergence import noise_level
from ..measures.metrics import relmse

__all__ = ["MirrorErrors", "mirror_effect", "mirror_errors", "mirror_mask", "scaled_environment"]

#: Cube-map resolutions of the ladder (texels per face side).
RESOLUTIONS = (16, 32, 64, 128, 256)
#: Environment distance factors of the parallax rows.
DISTANCES = (1.0, 2.0, 4.0)


@dataclass(frozen=True)
class MirrorErrors:
    """relMSE (epsilon 1e-2) of the raster against the GI reference on the mirror mask.

    pixels: mask size (mirror pixels, one-pixel silhouette band left out). reference_noise: the
    reference's own relMSE noise there, mean(Var[mean] / (L^2 + 0.01)). no_map: environment maps
    off. ladder: (resolution, relMSE) with the local viewer. local_viewer / non_local_viewer: at
    ``resolution``. parallax: (k, relMSE at ``resolution``, local viewer, reference noise) for the
    environment k times farther. supersampled: (samples per pixel, relMSE at ``resolution``): the
    lookup has no mip-mapping, so at one sample per pixel a fine map aliases where a pixel's
    reflected footprint spans many texels; more samples per pixel average that footprint.
    """

    mirror: int
    pixels: int
    resolution: int
    reference_noise: float
    no_map: float
    ladder: tuple[tuple[int, float], ...]
    local_viewer: float
    non_local_viewer: float
    parallax: tuple[tuple[float, float, float], ...]
    supersampled: tuple[int, float] = (16, float("nan"))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def mirror_mask(image_shape_id: np.ndarray, index: int) -> np.ndarray:
    """(H, W) bool: pixels of shape ``index`` whose 4-neighbours are too (the one-pixel band at the
    silhouette, where the reference's box filter mixes in the surroundings, left out)."""
    inside = np.asarray(image_shape_id) == index
    padded = np.pad(inside, 1, constant_values=False)
    return inside & padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:]


def scaled_environment(scene: Scene, k: float, settings: RenderSettings) -> Scene:
    """``scene`` with every non-mirror shape and every light scaled by ``k`` about the centre of
    the first mirror shape (positions and sizes; point and spot intensities times k^2, area
    radiance and directional irradiance unchanged). The camera stays."""
    mirrors = mirror_shapes(scene)
    centre = mirror_centre(scene, mirrors[0], build_world(scene, settings))
    about = np.eye(4)
    about[:3, :3] *= k
    about[:3, 3] = (1.0 - k) * centre
    shapes = tuple(
        shape
        if i in mirrors
        else dataclasses.replace(shape, world_from_object=about @ shape.world_from_object)
        for i, shape in enumerate(scene.shapes)
    )
    lights = []
    for light in scene.lights:
        changes: dict[str, Any] = {}
        if light.position is not None:
            changes["position"] = about[:3, :3] @ light.position + about[:3, 3]
        if light.world_from_object is not None:
            changes["world_from_object"] = about @ light.world_from_object
        if light.kind in ("point", "spot"):
            changes["intensity"] = light.intensity * k * k
        lights.append(dataclasses.replace(light, **changes))
    far = max(scene.camera.far, k * scene.camera.far)
    return dataclasses.replace(
        scene, shapes=shapes, lights=tuple(lights), camera=dataclasses.replace(scene.camera, far=far)
    )


def mirror_errors(
    scene: Scene,
    settings: RenderSettings,
    reference: Callable[[Scene], Any],
    *,
    resolution: int = 128,
    resolutions: Sequence[int] = RESOLUTIONS,
    distances: Sequence[float] = DISTANCES,
    samples_per_pixel: int = 16,
) -> MirrorErrors:
    """The rows of :class:`MirrorErrors` for the first mirror shape of ``scene``.

    reference(scene) -> an object with ``radiance`` and ``variance_of_mean`` (H, W, 3) (e.g.
    ``reference.render(scene, "gi", spp=..., seed=...)``); called once per distance factor.
    The mask is taken from the raster image at factor 1 (the camera and the mirror do not move).
    """
    mirrors = mirror_shapes(scene)
    if not mirrors:
        raise ValueError(f"mirror_errors: scene {scene.name!r} has no mirror (no material with k_m > 0)")
    index = mirrors[0]
    base = settings.replace(environment_maps=True, environment_resolution=resolution, local_viewer=True)
    truth = reference(scene)
    gi = np.asarray(truth.radiance, np.float64)
    first = render(scene, base)
    mask = mirror_mask(first.shape_id, index)
    exclude = ~mask

    def error(image: Any, against: np.ndarray = gi) -> float:
        return relmse(against, np.asarray(image.radiance, np.float64), exclude=exclude).value

    ladder = tuple((n, error(render(scene, base.replace(environment_resolution=n)))) for n in resolutions)
    parallax = []
    for k in distances:
        if k == 1.0:
            parallax.append((1.0, error(first), noise_level(gi, truth.variance_of_mean, exclude)))
            continue
        far = scaled_environment(scene, k, settings)
        far_truth = reference(far)
        far_gi = np.asarray(far_truth.radiance, np.float64)
        parallax.append(
            (
                float(k),
                error(render(far, base), far_gi),
                noise_level(far_gi, far_truth.variance_of_mean, exclude),
            )
        )
    return MirrorErrors(
        mirror=index,
        pixels=int(mask.sum()),
        resolution=resolution,
        reference_noise=noise_level(gi, truth.variance_of_mean, exclude),
        no_map=error(render(scene, base.replace(environment_maps=False))),
        ladder=ladder,
        local_viewer=error(first),
        non_local_viewer=error(render(scene, base.replace(local_viewer=False))),
        parallax=tuple(parallax),
        supersampled=(
            samples_per_pixel,
            error(render(scene, base.replace(samples_per_pixel=samples_per_pixel))),
        ),
    )


def mirror_effect(ctx: Any) -> dict[str, Any]:
    """The report section (artefact-context duck type: ``scene``, ``chosen``, ``references``,
    ``config``): the :class:`MirrorErrors` table and what holds."""
    scene = ctx.scene
    if not mirror_shapes(scene):
        return {"name": "mirror", "title": "Mirror reflection", "notes": ["the scene has no mirror material"]}
    from reference.api import render as reference_render  # the report side: Mitsuba is there

    spp = int(getattr(ctx.config, "gi_spp", 256))
    seed = int(getattr(ctx.config, "seed", 0))
    given = ctx.references.get("gi") if hasattr(ctx.references, "get") else None

    def reference(target: Scene) -> Any:
        if given is not None and target is scene:
            return given
        # Uncached: two small renders, and the report checkpoints the whole section anyway.
        return reference_render(target, "gi", spp=spp, seed=seed, cache=False)

    result = mirror_errors(scene, ctx.chosen, reference)
    rows: list[list[Any]] = [["no environment map (local model)", result.no_map]]
    rows += [[f"cube map {n} x {n} per face", value] for n, value in result.ladder]
    rows += [
        [f"local viewer ({result.resolution})", result.local_viewer],
        [f"non-local viewer ({result.resolution})", result.non_local_viewer],
    ]
    rows += [[f"environment {k:g} x farther ({result.resolution})", value] for k, value, _ in result.parallax]
    spp_raster, supersampled = result.supersampled
    rows.append([f"cube map {result.resolution}, {spp_raster} samples per pixel", supersampled])
    rows.append(["reference noise on the mask", result.reference_noise])
    best = min(value for _, value in result.ladder)
    values = [value for _, value in result.ladder]
    finer_worse = values[-1] > min(values)
    footprint = (
        f" Finer maps are not better at one sample per pixel ({values[-1]:.3g} at "
        f"{result.ladder[-1][0]} against {min(values):.3g}): the lookup has no mip-mapping, so a pixel "
        "whose reflected footprint spans many texels samples one point of a fine map (texture "
        "minification aliasing; Mitsuba averages the footprint). With "
        f"{spp_raster} samples per pixel the {result.resolution} map gives {supersampled:.3g}."
        if finer_worse
        else ""
    )
    falling = all(b[1] <= a[1] for a, b in zip(result.parallax, result.parallax[1:], strict=False))
    headline = (
        f"On the mirror's {result.pixels} pixels the local model (no map) has relMSE {result.no_map:.3g}; "
        f"the cube map brings it to {best:.3g} (best of {', '.join(str(n) for n, _ in result.ladder)} texels), "
        f"{result.no_map / max(best, 1e-12):.0f} x lower. The non-local viewer gives "
        f"{result.non_local_viewer:.3g} against {result.local_viewer:.3g} with the local one. "
        + (
            "Moving the environment farther lowers the error "
            if falling
            else "Moving the environment farther does not lower the error monotonically "
        )
        + "("
        + ", ".join(f"{value:.3g} at {k:g} x" for k, value, _ in result.parallax)
        + "): the map is exact only for an environment at infinity; what remains is the mirror's "
        "own shadow and the interreflection the map's local image lacks." + footprint
    )
    return {
        "name": "mirror",
        "title": "Mirror reflection: cube environment map against a perfect mirror",
        "method": (
            "relMSE (epsilon 0.01) of the raster against the scene's Mitsuba GI reference (the mirror "
            "a conductor with material 'none' times k_m) on the mirror's pixels, the one-pixel "
            "silhouette band left out. Cube maps rendered by the rasterizer at the mirror's centre "
            "without the mirror (localillum.environment), bilinear lookup; the environment moved "
            "k times farther by scaling every other shape and the lights about the mirror's centre "
            "(intensities times k^2: the cube map stays the same), each with its own GI reference "
            f"({spp} spp, seed {seed})."
        ),
        "table": {"columns": ["configuration", "relMSE on the mirror"], "rows": rows},
        "headline": headline,
        "data": result.to_dict(),
    }
