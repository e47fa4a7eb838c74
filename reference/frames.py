"""Warm Mitsuba frames: a scene translated and loaded once, then rendered frame after frame.

What the report's speed axis times for the physical side (``comparison.sweep.cost``): the same thing
it times for a raster engine, a frame of a scene already resident (Mitsuba: the scene loaded
by ``mi.load_dict``, its kernels compiled by a warm-up frame; a raster engine: its geometry
uploaded, its shaders compiled). One frame is one ``mi.render`` of ``spp`` samples per pixel
(plus the directly visible emitters where the scene has area lights), converted to a NumPy
array, which waits for the render to finish (the analogue of a raster engine's ``glFinish``
and read-back). Scene translation and loading are not inside a frame; they are
:attr:`PreparedReference.load_seconds`.

The image of a frame is a one-batch reference: :func:`reference.render.render_batch` with the
Mitsuba seed ``seed * SEED_STRIDE`` (the first batch of ``render_reference`` with the same seed),
composited by :func:`reference.render.composite`.
"""

from __future__ import annotations

import time

import numpy as np

from localillum.scene import Scene
from localillum.settings import RenderSettings
from reference.plugins import register_plugins
from reference.render import SEED_STRIDE, composite, render_batch
from reference.translate import emission_scene, mitsuba_scene
from reference.variant import import_mitsuba, mitsuba_lock, select_variant

__all__ = ["PreparedReference", "prepare", "thread_count"]


class PreparedReference:
    """A scene loaded into Mitsuba for one integrator, ready to render frames.

    variant: the Mitsuba variant it was loaded with. load_seconds: translation and loading time
    [s] (outside every frame). width, height: the image size in pixels.
    """

    def __init__(
        self,
        scene: Scene,
        integrator: str,
        variant: str | None = None,
        settings: RenderSettings | None = None,
    ) -> None:
        start = time.perf_counter()
        self.variant = select_variant(variant)
        self._mi = import_mitsuba(self.variant)
        register_plugins(self._mi)
        with mitsuba_lock():  # Dr.Jit is not safe for two threads at once (mitsuba_lock)
            self._scene, _ = mitsuba_scene(
                scene, integrator=integrator, settings=settings, variant=self.variant
            )
            self._emitters = emission_scene(scene, settings=settings, variant=self.variant)
        self._background = np.asarray(scene.background, dtype=np.float64)
        self.integrator = integrator
        self.width, self.height = scene.camera.width, scene.camera.height
        self.load_seconds = time.perf_counter() - start

    def render(self, spp: int, seed: int) -> np.ndarray:
        """One frame: (H, W, 3) float64 linear radiance of ``spp`` samples per pixel, seed ``seed``."""
        if spp < 1 or seed < 0:
            raise ValueError(f"PreparedReference.render: expected spp >= 1 and seed >= 0, got {spp}, {seed}")
        image, emitted = render_batch(
            self._mi, self._scene, self._emitters, int(seed) * SEED_STRIDE, int(spp)
        )
        return composite(image, emitted, self._background)


def prepare(
    scene: Scene, integrator: str, variant: str | None = None, settings: RenderSettings | None = None
) -> PreparedReference:
    """:class:`PreparedReference` of ``scene`` for ``integrator`` ("unshadowed", "direct", "gi")."""
    return PreparedReference(scene, integrator, variant, settings)


def thread_count(variant: str | None = None) -> int | None:
    """Dr.Jit's worker thread count for a CPU (LLVM) variant; None for CUDA and scalar variants
    (scalar renders on Mitsuba's own thread pool of one thread per core)."""
    chosen = select_variant(variant)
    if not chosen.startswith("llvm"):
        return None
    import_mitsuba(chosen)
    import drjit as dr  # lazy: loaded by import_mitsuba above, after its LLVM path was set

    return int(dr.thread_count())
