"""The GI reference's noise target (issue 12, item 6): how many samples per pixel the converged
GI reference of a scene needs, decided once for the in-process analysis
(:func:`comparison.analysis.scene.analyse_scene`) and for a distributed run's sweep inputs
(:func:`comparison.analysis.scene.sweep_inputs`), so that both score against the same reference.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from localillum.radiosity.precompute import load_or_precompute
from localillum.render import render

from ..measures.convergence import noise_level, smallest_error
from ..measures.metrics import relmse
from ..study.config import ReportConfig
from ..study.table import study_of
from ..study.variants import physical_scene
from .points import shadowed_grid

__all__ = ["converged_gi", "scene_gi"]


def _likely_best(scene: Any, config: ReportConfig, references: Any) -> list[np.ndarray]:
    """(H, W, 3) images of the sweep configurations that usually score best (measured on the
    built-in scenes): the finest supersampled Phong, the finest shadow-mapped Phong (the best point
    of the lights_* scenes) and the radiosity configuration of the gap chain (the Cornell box's
    best; its precomputation is cached and shared with the sweep)."""
    finest = config.fine.replace(
        tessellation=int(max(config.sweep_levels(scene))),
        samples_per_pixel=int(max(config.sweep_samples_per_pixel)),
    )
    images = [render(scene, finest).radiance]
    maps = [params for _, params in shadowed_grid(config, scene) if params["shadows"] == "map"]
    if maps:
        best_map = max(maps, key=lambda p: (p["tessellation"], p["shadow_map_resolution"]))
        images.append(render(scene, config.chosen_for(scene).replace(**best_map)).radiance)
    if study_of(scene).radiosity:
        settings = config.radiosity_for(scene)
        baked = load_or_precompute(scene, settings, getattr(references, "cache_dir", None))
        images.append(render(scene, settings, radiosity=baked).radiance)
    return images


def converged_gi(
    scene: Any,
    config: ReportConfig,
    references: Any,
    rasters: Sequence[np.ndarray],
    exclude: np.ndarray | None,
) -> tuple[Any, list[tuple[int, float]], list[float]]:
    """The GI reference at its noise target: from ``config.gi_spp``, 4x the spp at a time (up to
    ``config.max_gi_spp``) while its noise level is above ``config.noise_target_fraction`` times
    the smallest relMSE of the candidate images against it. Candidates: ``rasters`` ((H, W, 3)
    linear images: the chain's I0, I1, I2) and the sweep configurations that are usually its best
    (:func:`_likely_best`), which predict the page's smallest raster error. Returns the reference,
    the (spp, noise level) history and the candidates' errors at the final spp (``rasters`` first)."""
    images = [np.asarray(image, np.float64) for image in rasters]
    images += [np.asarray(image, np.float64) for image in _likely_best(scene, config, references)]
    spp = config.gi_spp
    gi = references.converged(scene, "gi", spp, config.seed)

    def errors(reference: Any) -> list[float]:
        truth = np.asarray(reference.radiance, dtype=np.float64)
        return [relmse(truth, image, exclude=exclude).value for image in images]

    candidates = errors(gi)
    history = [(spp, noise_level(np.asarray(gi.radiance, np.float64), gi.variance_of_mean, exclude))]
    while (
        history[-1][1] > config.noise_target_fraction * (smallest_error(candidates) or 0.0)
        and spp * 4 <= config.max_gi_spp
    ):
        spp *= 4
        gi = references.converged(scene, "gi", spp, config.seed)
        candidates = errors(gi)
        history.append((spp, noise_level(np.asarray(gi.radiance, np.float64), gi.variance_of_mean, exclude)))
    return gi, history, candidates


def scene_gi(
    scene: Any, config: ReportConfig, references: Any, exclude: np.ndarray | None
) -> tuple[Any, float]:
    """The converged GI reference of a scene page (the same one: :func:`converged_gi` from the gap
    chain's I0, I1 and I2, cached) and its noise level; for the pages that score against a scene's
    reference without its analysis (the global models page)."""
    physical, _ = physical_scene(scene)
    rasters = [
        render(scene, config.chosen_for(scene)).radiance,
        render(scene, config.fine).radiance,
        render(physical, config.fine).radiance,
    ]
    gi, history, _ = converged_gi(scene, config, references, rasters, exclude)
    return gi, float(history[-1][1])
