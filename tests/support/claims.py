"""What the claim tests share: a :class:`comparison.course.context.ClaimContext` of a small scene,
built from real renders (the rasterizer and, where a claim needs one, Mitsuba references at a
few samples per pixel), the way the report's claims stage builds it from a scene's analysis."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from comparison.course.claims import judge
from comparison.course.context import ClaimContext
from comparison.course.registry import CLAIMS_BY_KEY
from comparison.course.scene_measures import MEASURES
from comparison.study.config import quick_config
from comparison.study.variants import resized_scene, scene_variant
from localillum import scenes
from localillum.scenefile import load_scene


def builtin(name: str, size: int = 32) -> Any:
    """The built-in scene ``name`` at about ``size``^2 pixels."""
    return resized_scene(load_scene(scenes.path(name)), size)


def edited(scene: Any, label: str, edit) -> Any:
    return scene_variant(scene, label, edit)


def context(
    scene: Any,
    folder: Path,
    integrators: tuple[str, ...] = (),
    spp: int = 16,
    *,
    artefacts: dict | None = None,
    gap: dict | None = None,
    chosen: Any = None,
) -> ClaimContext:
    """The claim context of ``scene`` with converged-enough references of ``integrators`` (cached
    under ``folder``/cache); the judged settings are the scene's study's unless ``chosen``."""
    config = quick_config(size=max(scene.camera.width, scene.camera.height)).replace(direct_spp=spp)
    refs = {}
    references = None
    if integrators:
        # lazy: Mitsuba only for the claims that need a reference
        from comparison.report.scene import References

        references = References(folder / "cache", progress=False)
        refs = {name: references.converged(scene, name, spp, 0) for name in integrators}
    scene_dir = folder / "scene"
    scene_dir.mkdir(parents=True, exist_ok=True)
    return ClaimContext(
        scene=scene,
        config=config,
        chosen=chosen or config.chosen_for(scene),
        scene_dir=scene_dir,
        refs=refs,
        arrays={},
        artefacts=artefacts,
        gap=gap,
        references=references,
    )


def verdict(key: str, ctx: ClaimContext) -> tuple[str, Any]:
    """(verdict, measurement) of claim ``key`` measured on ``ctx``; its A/B images must exist and
    be as many as the registry declares (report-level claims aside)."""
    claim = CLAIMS_BY_KEY[key]
    measured = MEASURES[key](ctx)
    assert measured.claim == key
    assert len(measured.images) == len(claim.ab), (key, measured.images)
    for picture in measured.images:
        assert (ctx.scene_dir / picture.png).is_file(), picture
    assert np.isfinite(measured.noise) and measured.noise >= 0
    return judge(claim.rule, measured.value, measured.noise), measured
