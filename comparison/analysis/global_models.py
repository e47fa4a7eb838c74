"""The course page "Global models: radiosity vs path tracing", as numbers: a pure analysis.

:func:`analyse_global_models` draws one scene (the Cornell box by default, see
:mod:`comparison.site.global_models_page`) with the report's judged configuration plus
precomputed radiosity (``ReportConfig.chosen_for``, ``indirect`` vertex and lightmap) and measures it
against the converged Mitsuba GI reference of the report's reference cache. Every precomputation
goes through ``localillum.radiosity.precompute.load_or_precompute`` in that cache (the sweep's
solutions are reused). It returns a frozen :class:`GlobalModels`:

- patch ladder: at each ``config.sweep_radiosity_patches`` target (hemicube resolution
  ``max(config.sweep_hemicube_resolutions)``): patch count, shots, relMSE of the vertex and the
  light-map display, their per-frame seconds, and the precomputation split (patches, direct
  first shot, form factors = the hemicubes, solve = the solver's time without the hemicubes,
  storage); the rate (:func:`patch_rate`) is the least-squares slope of log relMSE (vertex) on
  log patch count over at least three distinct patch counts, else None (a target below the
  mesh's triangle count gives no new patch count: the Cornell box's 482 triangles at t16);
- shot ladder: at the middle patch target, the solver stopped after k shots
  (``radiosity_max_iterations`` = k: P/8, P/4, P/2, P, 2P of its patch count P, capped at the shots
  it needed to converge, and the converged solution), relMSE (vertex) against GI; and the
  converged solution's own history (unshot power fraction after each shot);
- the image pair (vertex radiosity at the largest patch target, GI), the relMSE error map and the
  local model without radiosity for scale.

relMSE is :func:`comparison.measures.metrics.relmse` with the emitter pixels left out as in the report
(:func:`comparison.analysis.scene.emitter_mask`), against the very GI reference of the scene's own page
(:func:`comparison.sweep.noise_target.scene_gi`: the spp its noise target chose), whose noise level
``gi_noise`` the page states beside the errors. Times are this machine's, measured in this run per frame
(median of ``config.repeats`` after a warm-up); precomputation times are those measured when each
solution was computed (also on a cache hit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from localillum.radiosity.precompute import Baked, load_or_precompute
from localillum.render import render
from localillum.settings import RenderSettings

from ..measures.metrics import relmse
from ..study.config import ReportConfig
from ..sweep.noise_target import scene_gi
from ..sweep.timing import time_call
from .scene import emitter_mask

__all__ = ["GlobalModels", "PatchLevel", "ShotLevel", "analyse_global_models", "cost_split", "patch_rate"]


@dataclass(frozen=True)
class PatchLevel:
    """One rung of the patch ladder. precompute: job -> seconds (patches, direct, form_factors,
    solve, storage, total); frame_vertex / frame_lightmap: per-frame seconds."""

    target: int
    patches: int
    shots: int
    converged: bool
    relmse_vertex: float
    relmse_lightmap: float
    frame_vertex: float
    frame_lightmap: float
    precompute: dict[str, float]


@dataclass(frozen=True)
class ShotLevel:
    """The solver stopped after ``shots`` shots: unshot power fraction left, relMSE (vertex)."""

    shots: int
    unshot_fraction: float
    relmse: float


@dataclass(frozen=True, eq=False)
class GlobalModels:
    """The page's numbers (module docstring) and its images.

    radiosity, gi: (H, W, 3) float64 linear radiance (vertex radiosity at the largest patch
    target; the converged GI reference). error_map: (H, W) float64 per-pixel relMSE
    (``relmse(...).error_map``, averaged over channels), 0 on excluded pixels. exclude: (H, W) bool
    emitter pixels left out, or None. history: the unshot fraction after each shot of the shot
    ladder's converged solution (empty where the cached solution predates its recording).
    """

    scene: str
    size: tuple[int, int]
    settings: dict[str, Any]
    gi_spp: int
    gi_seconds: float
    gi_noise: float
    local_relmse: float
    local_frame: float
    levels: tuple[PatchLevel, ...]
    rate: float | None
    shots: tuple[ShotLevel, ...]
    shot_patches: int
    history: tuple[float, ...]
    radiosity: np.ndarray = field(repr=False)
    gi: np.ndarray = field(repr=False)
    error_map: np.ndarray = field(repr=False)
    exclude: np.ndarray | None = field(repr=False, default=None)

    @property
    def best(self) -> PatchLevel:
        """The rung of the image pair: the largest patch target."""
        return self.levels[-1]

    def to_json(self) -> dict[str, Any]:
        """The numbers (no arrays), JSON-ready."""
        return {
            "scene": self.scene,
            "size": list(self.size),
            "settings": dict(self.settings),
            "gi_spp": self.gi_spp,
            "gi_seconds": self.gi_seconds,
            "gi_noise": self.gi_noise,
            "local_relmse": self.local_relmse,
            "local_frame": self.local_frame,
            "levels": [dict(level.__dict__) for level in self.levels],
            "rate": self.rate,
            "shots": [dict(s.__dict__) for s in self.shots],
            "shot_patches": self.shot_patches,
            "history": list(self.history),
            "excluded_pixels": 0 if self.exclude is None else int(self.exclude.sum()),
        }


def patch_rate(levels: Sequence[PatchLevel]) -> float | None:
    """The least-squares slope of log relMSE (vertex) on log patch count over ``levels``, or None
    with fewer than three distinct patch counts (a two-point "rate" is no fit) or a zero error."""
    counts = np.array([level.patches for level in levels], dtype=np.float64)
    errors = np.array([level.relmse_vertex for level in levels], dtype=np.float64)
    if np.unique(counts).size < 3 or not np.all(errors > 0):
        return None
    return float(np.polyfit(np.log(counts), np.log(errors), 1)[0])


def cost_split(baked: Baked) -> dict[str, float]:
    """The precomputation of ``baked`` by job [s]: patches, direct (first shot of the point, spot
    and directional lights), form_factors (the hemicubes), solve (the solver without the
    hemicubes), storage (vertex values and light maps), total."""
    seconds = baked.stats["seconds"]
    hemicubes = float(seconds.get("hemicubes", 0.0))
    return {
        "patches": float(seconds["patches"]),
        "direct": float(seconds["direct"]),
        "form_factors": hemicubes,
        "solve": max(float(seconds["solve"]) - hemicubes, 0.0),
        "storage": float(seconds["storage"]),
        "total": float(seconds["total"]),
    }


def _frame(
    scene: Any, settings: RenderSettings, baked: Baked | None, config: ReportConfig
) -> tuple[np.ndarray, float]:
    image, timing = time_call(
        lambda: render(scene, settings, radiosity=baked).radiance,
        repeats=config.repeats,
        warmup=config.warmup,
        max_seconds=config.max_timing_seconds,
    )
    return np.asarray(image, dtype=np.float64), timing.seconds


def analyse_global_models(scene: Any, config: ReportConfig, references: Any) -> GlobalModels:
    """The page's analysis of ``scene`` (resized as the report draws it); ``references``: the
    report's :class:`comparison.report.scene.References` (its cache holds GI and the radiosity)."""
    cache_dir = getattr(references, "cache_dir", None)
    chosen = config.chosen_for(scene)
    exclude = emitter_mask(render(scene, config.fine), scene)
    gi_ref, gi_noise = scene_gi(scene, config, references, exclude)
    gi = np.asarray(gi_ref.radiance, dtype=np.float64)
    local, local_frame = _frame(scene, chosen, None, config)
    hemicube = int(max(config.sweep_hemicube_resolutions))
    targets = sorted(set(config.sweep_radiosity_patches))
    levels, image = [], None
    for target in targets:
        settings = chosen.replace(radiosity_patches=int(target), hemicube_resolution=hemicube)
        baked = load_or_precompute(scene, settings, cache_dir)
        vertex, frame_vertex = _frame(scene, settings.replace(indirect="vertex"), baked, config)
        lightmap, frame_lightmap = _frame(scene, settings.replace(indirect="lightmap"), baked, config)
        levels.append(
            PatchLevel(
                int(target),
                baked.patches.count,
                int(baked.stats["iterations"]),
                bool(baked.stats["converged"]),
                relmse(gi, vertex, exclude=exclude).value,
                relmse(gi, lightmap, exclude=exclude).value,
                frame_vertex,
                frame_lightmap,
                cost_split(baked),
            )
        )
        image = vertex
    rate = patch_rate(levels)
    middle = targets[(len(targets) - 1) // 2]
    base = chosen.replace(radiosity_patches=int(middle), hemicube_resolution=hemicube)
    converged = load_or_precompute(scene, base, cache_dir)
    count, needed = converged.patches.count, int(converged.stats["iterations"])
    caps = sorted(
        {min(max(1, math.ceil(count * f)), needed) for f in (0.125, 0.25, 0.5, 1.0, 2.0)} | {needed}
    )
    shots = []
    for cap in caps:
        capped = base if cap == needed else base.replace(radiosity_max_iterations=cap)
        baked = converged if cap == needed else load_or_precompute(scene, capped, cache_dir)
        radiance = render(scene, capped.replace(indirect="vertex"), radiosity=baked).radiance
        shots.append(
            ShotLevel(
                int(baked.stats["iterations"]),
                float(baked.stats["final_fraction"]),
                relmse(gi, radiance, exclude=exclude).value,
            )
        )
    assert image is not None
    error = np.asarray(relmse(gi, image, exclude=exclude).error_map, dtype=np.float64)
    if error.ndim == 3:
        error = error.mean(axis=2)
    if exclude is not None:
        error = np.where(exclude, 0.0, error)
    described = {
        "shading": chosen.shading,
        "tessellation": chosen.tessellation,
        "normals": chosen.normals,
        "hemicube_resolution": hemicube,
        "radiosity_solver": chosen.radiosity_solver,
        "radiosity_tolerance": chosen.radiosity_tolerance,
    }
    return GlobalModels(
        scene=scene.name,
        size=(scene.camera.width, scene.camera.height),
        settings=described,
        gi_spp=int(gi_ref.spp),
        gi_seconds=float(gi_ref.seconds),
        gi_noise=gi_noise,
        local_relmse=relmse(gi, local, exclude=exclude).value,
        local_frame=local_frame,
        levels=tuple(levels),
        rate=rate,
        shots=tuple(shots),
        shot_patches=count,
        history=tuple(float(h) for h in converged.stats.get("history", ())),
        radiosity=image,
        gi=gi,
        error_map=error,
        exclude=exclude,
    )
