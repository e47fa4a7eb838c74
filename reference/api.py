"""The package's short entry point for notebooks and scripts: :func:`render`.

``reference.render(scene, "gi", spp=256, seed=0)`` returns a :class:`~reference.result.Reference`
(``radiance`` and ``variance_of_mean``, (H, W, 3) float32, plus everything that made it), shown as a
tone-mapped image in Jupyter. It wraps :func:`reference.render.render_reference` and the cache of
:mod:`reference.cache`. No Mitsuba is imported until a reference is actually rendered.
"""

from __future__ import annotations

import os
from pathlib import Path

from localillum.scene import Scene
from localillum.scenefile import load_scene
from localillum.settings import RenderSettings
from reference.cache import default_cache_dir
from reference.render import render_reference
from reference.result import Reference

__all__ = ["RUNGS", "render"]

#: The rungs of the reference ladder (``reference.render``), cheapest first.
RUNGS = ("unshadowed", "direct", "gi")


def render(
    scene: Scene | str | os.PathLike[str],
    rung: str = "gi",
    *,
    spp: int = 256,
    seed: int = 0,
    cache: bool | str | os.PathLike[str] = True,
    variant: str | None = None,
    settings: RenderSettings | None = None,
    progress: bool = False,
) -> Reference:
    """A Mitsuba reference of ``scene`` (a Scene or a scene file) on ``rung`` of the ladder.

    rung: "unshadowed" (what the local model computes), "direct" (with shadows) or "gi".
    spp >= 2 samples per pixel, seed: the explicit seed (same seed, same pixels). cache: True = the
    default cache directory (``reference.cache.default_cache_dir()``), False = render without
    cache, a path = that cache directory. variant: the Mitsuba variant (default: probed).
    settings: the render settings that shape the translation (mesh normals).
    """
    if rung not in RUNGS:
        raise ValueError(f"reference.render: rung must be one of {', '.join(RUNGS)}, got {rung!r}")
    loaded = scene if isinstance(scene, Scene) else load_scene(Path(scene))
    cache_dir: Path | None
    if cache is True:
        cache_dir = default_cache_dir()
    elif cache is False:
        cache_dir = None
    else:
        cache_dir = Path(cache)
    return render_reference(
        loaded, rung, spp, seed, variant=variant, cache_dir=cache_dir, progress=progress, settings=settings
    )
