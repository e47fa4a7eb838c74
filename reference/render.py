"""Mitsuba 3 references of localillum scenes: radiance with its measured noise, and geometry AOVs.

Rungs of the reference ladder (``integrator``; dictionaries in ``reference.translate.INTEGRATORS``):

- ``"unshadowed"``: direct light without visibility (``reference.integrators``): what the local
  model computes, exactly;
- ``"direct"``: ``path`` with ``max_depth = 2``: direct light with shadows;
- ``"gi"``: ``path`` with ``max_depth = -1``: full global illumination (Russian roulette from
  Mitsuba's default ``rr_depth = 5``).

Noise is measured, not guessed: a reference of ``spp`` samples per pixel is rendered as K
independent batches (K = min(16, spp) by default; batch k has n_k = spp // K or one more samples
and the Mitsuba seed ``seed * 1024 + k``, so two references with different seeds share no batch).
With m_k the batch means,

    radiance         = sum_k n_k m_k / N                          (N = spp)
    variance_of_mean = sum_k n_k (m_k - radiance)^2 / ((K - 1) N)

the second being the unbiased estimate of the per-sample variance (from the batch means) divided
by N: the variance of ``radiance`` itself, per pixel and channel, in linear RGB (no XYZ detour as
with Mitsuba's ``moment`` integrator). It has K - 1 degrees of freedom; a z-test against it is a
t-test with K - 1 degrees of freedom (at K = 16 a 4.9-sigma threshold is passed by chance with
probability ~2e-4 rather than 1e-6).

Background: every integrator runs with ``hide_emitters`` and each batch is composited
L + (1 - alpha) * background (alpha = the fraction of the batch's samples in the pixel that hit a
surface), so misses show the scene background and it lights nothing (``reference.translate``).

Time budget: every reference render runs under ``time_budget`` seconds (default
:func:`default_time_budget`: a fixed part for loading Mitsuba and compiling its kernels plus a part
per pixel-sample, larger for the scalar variants; ``localillum reference --time-budget``). Between
batches, a render whose next batch would end past the budget stops with :class:`ReferenceTimeout`
(a ``localillum.errors.RunFailure``: exit 1, one line naming the scene, the integrator and the
setting). A single Mitsuba call cannot be interrupted from Python, so a batch still running when
the budget is spent is ended by a watchdog thread, which prints the same line and exits the
process with status 1 rather than let it run on.

Signals: the Python handler of SIGINT or SIGTERM runs only between bytecodes of the main thread,
never inside a Mitsuba call, which can last minutes. While one runs, :class:`reference.stopping.SignalStop` listens
on the interpreter's signal wake-up file descriptor (``signal.set_wakeup_fd``, written by the C
handler the moment the signal arrives): if the call has not returned ``SIGNAL_GRACE`` seconds
later, it prints ``<scene>: interrupted during the Mitsuba render`` and exits with status 130
(nothing of the reference is written before its render ends, so nothing is left half written);
if the call returns in time, the Python handler runs as usual (``KeyboardInterrupt``). Only in the
main thread, and only for signals that have a Python handler.

Geometry (:func:`render_aovs`): one camera ray per pixel **centre** from Mitsuba's own sensor
(``sensor.sample_ray`` at film position ((i + 0.5)/W, (j + 0.5)/H)) intersected by Mitsuba's ray
tracer with the exact shapes. The ``aov`` integrator would average jittered samples over the pixel
(and average primitive indices into meaningless fractions at triangle edges); centre rays sample
exactly where the rasterizer does, so the two agree everywhere except where the geometry itself
differs (the tessellated silhouette), and no sampling band is needed beyond that.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from localillum.database import build_world
from localillum.frozen import lock_arrays
from localillum.scene import Scene
from localillum.settings import RenderSettings
from reference import cache as reference_cache
from reference.plugins import register_plugins
from reference.result import Reference
from reference.stopping import (
    BUDGET_BASE,
    BUDGET_PER_SAMPLE,
    SIGNAL_GRACE,
    ReferenceTimeout,
    SignalStop,
    Watchdog,
    default_time_budget,
)
from reference.translate import (
    INTEGRATORS,
    emission_scene,
    mitsuba_scene,
    shape_index_from_key,
    translation_settings,
)
from reference.variant import import_mitsuba, mitsuba_lock, select_variant

__all__ = [
    "BUDGET_BASE",
    "BUDGET_PER_SAMPLE",
    "DEFAULT_BATCHES",
    "SEED_STRIDE",
    "SIGNAL_GRACE",
    "Aovs",
    "BatchSums",
    "ReferenceTimeout",
    "batch_plan",
    "composite",
    "converge",
    "default_time_budget",
    "relative_noise",
    "render_batch",
]

#: Batches a reference is split into for its variance estimate (at most; never more than spp).
DEFAULT_BATCHES = 16
#: Mitsuba seed of batch k of a reference with seed s: s * SEED_STRIDE + k.
SEED_STRIDE = 1024
_MAX_SEED = (1 << 32) // SEED_STRIDE


def batch_plan(spp: int, batches: int | None = None) -> list[int]:
    """Samples per batch: K = min(batches or DEFAULT_BATCHES, spp) sizes summing to spp."""
    if isinstance(spp, bool) or not isinstance(spp, (int, np.integer)) or spp < 2:
        raise ValueError(
            f"render_reference: spp must be an integer >= 2 (the variance is measured "
            f"from at least two batches), got {spp!r}"
        )
    wanted = DEFAULT_BATCHES if batches is None else batches
    if (
        isinstance(wanted, bool)
        or not isinstance(wanted, (int, np.integer))
        or not 2 <= wanted <= SEED_STRIDE
    ):
        raise ValueError(
            f"render_reference: batches must be an integer in [2, {SEED_STRIDE}], got {batches!r}"
        )
    count = min(int(wanted), int(spp))
    base, extra = divmod(int(spp), count)
    return [base + (1 if k < extra else 0) for k in range(count)]


def _check_args(scene: Scene, integrator: str, seed: int) -> None:
    if not isinstance(scene, Scene):
        raise TypeError(
            f"render_reference: scene must be a localillum.scene.Scene, got {type(scene).__name__}"
        )
    if integrator not in INTEGRATORS:
        raise ValueError(
            f"render_reference: integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}"
        )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < _MAX_SEED:
        raise ValueError(f"render_reference: seed must be an integer in [0, {_MAX_SEED}), got {seed!r}")


def _mitsuba(variant: str | None):
    mi = import_mitsuba(variant)
    register_plugins(mi)
    return mi


def _progress(total: int, description: str, enabled: bool) -> tqdm:
    return tqdm(
        total=total, unit="spp", desc=description, leave=False, disable=not (enabled and sys.stderr.isatty())
    )


def render_reference(
    scene: Scene,
    integrator: str = "gi",
    spp: int = 256,
    seed: int = 0,
    *,
    variant: str | None = None,
    cache_dir=None,
    progress: bool = True,
    settings: RenderSettings | None = None,
    batches: int | None = None,
    time_budget: float | None = None,
    verbose: bool = False,
) -> Reference:
    """Render (or fetch from the cache) a Mitsuba reference of ``scene``.

    integrator: "gi", "direct" or "unshadowed" (module docstring). spp: samples per pixel >= 2.
    seed: integer in [0, 2^22); the same seed, spp, batches and variant give bitwise identical
    arrays. variant: Mitsuba variant (default: ``reference.variant.select_variant()``, LLVM when it
    works). cache_dir: directory of the reference cache (``reference.cache``); None or False: no
    cache (``reference.cache.default_cache_dir()`` is the default one). progress: tqdm bar over the
    samples (shown only on a terminal). settings: render settings that affect the translation
    (``normals`` of meshes). batches: K (default :data:`DEFAULT_BATCHES`). time_budget: seconds
    (default :func:`default_time_budget`); exceeded: :class:`ReferenceTimeout` (module docstring).
    verbose: a line on stderr before each batch (``<scene>: <integrator> batch k of K ...``).
    """
    _check_args(scene, integrator, seed)
    if time_budget is not None and not (math.isfinite(float(time_budget)) and float(time_budget) > 0):
        raise ValueError(
            f"render_reference: time_budget must be a finite number of seconds > 0, got {time_budget!r}"
        )
    plan = batch_plan(spp, batches)
    chosen = select_variant(variant)
    pixels = scene.camera.width * scene.camera.height
    budget = default_time_budget(pixels, int(spp), chosen) if time_budget is None else float(time_budget)
    mi = _mitsuba(chosen)
    key = reference_cache.reference_key(
        scene, integrator, int(spp), int(seed), chosen, mi.__version__, settings, len(plan)
    )
    use_cache = cache_dir is not None and cache_dir is not False
    if use_cache:
        cached = reference_cache.load_reference(cache_dir, key, scene)
        if cached is not None:
            return cached
    reference = _render(
        mi, scene, integrator, plan, int(seed), chosen, settings, key, progress, budget, verbose
    )
    if use_cache:
        reference_cache.store_reference(cache_dir, reference)
    return reference


def _render(
    mi,
    scene: Scene,
    integrator: str,
    plan: list[int],
    seed: int,
    variant: str,
    settings: RenderSettings | None,
    key: str,
    progress: bool,
    budget: float,
    verbose: bool = False,
) -> Reference:
    start = time.perf_counter()
    over = (
        f"{scene.source}: the {integrator} reference exceeds its time budget of {budget:g} s "
        f"(--time-budget; or lower --spp or the image size)"
    )
    with mitsuba_lock():
        mi_scene, mapping = mitsuba_scene(scene, integrator=integrator, settings=settings, variant=variant)
        emitters = emission_scene(scene, settings=settings, variant=variant)
    sums = BatchSums(scene)
    stop = SignalStop(str(scene.source))
    left = budget - (time.perf_counter() - start)
    if left <= 0.0:  # spent on the translation already: stop before the first Mitsuba call
        raise ReferenceTimeout(f"{over}: the scene's translation took {budget - left:.1f} s")
    with _progress(sum(plan), f"{scene.name} {integrator}", progress) as bar, Watchdog(left, over), stop:
        for k, samples in enumerate(plan):
            elapsed = time.perf_counter() - start
            if k and elapsed + elapsed / k > budget:  # the next batch would end past the budget
                raise ReferenceTimeout(f"{over}: {k} of {len(plan)} batches took {elapsed:.1f} s")
            if verbose:
                print(
                    f"{scene.source}: {integrator} batch {k + 1} of {len(plan)} ({samples} spp)",
                    file=sys.stderr,
                    flush=True,
                )
            batch = render_batch(mi, mi_scene, emitters, seed * SEED_STRIDE + k, samples, stop.call)
            sums.add(*batch, samples)
            bar.update(samples)
    return sums.reference(
        integrator=integrator,
        seed=seed,
        variant=variant,
        mitsuba_version=mi.__version__,
        key=key,
        seconds=time.perf_counter() - start,
        mapping=mapping,
        settings=translation_settings(scene, settings),
    )


def render_batch(
    mi,
    mi_scene,
    emitters,
    mitsuba_seed: int,
    samples: int,
    call: Callable[[], AbstractContextManager[object]] = nullcontext,
) -> tuple[np.ndarray, np.ndarray | None]:
    """One batch of ``samples`` spp with the Mitsuba seed ``mitsuba_seed``: the (H, W, 4) float64
    RGBA of the scene (surfaces only, ``reference.translate.mitsuba_scene``) and the (H, W, 3)
    float64 RGB of the visible emitters (``emission_scene``; None when ``emitters`` is None).
    :meth:`BatchSums.add` composites them.

    Each ``mi.render`` runs inside ``call()`` (``SignalStop.call``: a signal's grace period) and
    holds :func:`reference.variant.mitsuba_lock`: two threads rendering at once crash Dr.Jit."""
    with mitsuba_lock(), call():
        image = np.asarray(mi.render(mi_scene, seed=mitsuba_seed, spp=samples), dtype=np.float64)
    if emitters is None:
        return image, None
    with mitsuba_lock(), call():
        emitted = np.asarray(mi.render(emitters, seed=mitsuba_seed, spp=samples), dtype=np.float64)
    return image, emitted[..., :3]


def composite(image: np.ndarray, emitted: np.ndarray | None, background: np.ndarray) -> np.ndarray:
    """(H, W, 3) float64 radiance of one batch (:func:`render_batch`): L + (1 - alpha) * background,
    alpha the batch's surface coverage, plus the visible emitters."""
    batch: np.ndarray = image[..., :3] + (1.0 - image[..., 3])[..., None] * background
    return batch if emitted is None else batch + emitted


class BatchSums:
    """The running sums of a reference's batches, from which its mean and variance of the mean
    follow (the formulas of the module docstring). Each batch is composited over the scene's
    background (L + (1 - alpha) * background, alpha the batch's surface coverage). Shifted sums
    (shift = the first batch) keep memory at O(1) images and make pixels whose batches are all
    equal (background, zero-variance lighting) come out with variance exactly 0.

    :func:`render_reference` adds its batches here; a progressive renderer (``localillum lab``)
    adds them one at a time and reads :meth:`mean` or :meth:`reference` in between, so that after
    K batches of its plan it holds exactly what ``render_reference`` returns for that plan.
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self._background = np.asarray(scene.background, dtype=np.float64)
        height, width = scene.camera.height, scene.camera.width
        self._shift: np.ndarray | None = None
        self._sum_d = np.zeros((height, width, 3))
        self._sum_d2 = np.zeros((height, width, 3))
        self._coverage = np.zeros((height, width))
        self.batches = 0
        self.spp = 0

    def add(self, image: np.ndarray, emitted: np.ndarray | None, samples: int) -> None:
        """Add one batch of ``samples`` spp (``image``, ``emitted``: :func:`render_batch`)."""
        alpha = image[..., 3]
        batch = composite(image, emitted, self._background)
        if self._shift is None:
            self._shift = batch
        d = batch - self._shift
        self._sum_d += samples * d
        self._sum_d2 += samples * d * d
        self._coverage += samples * alpha
        self.batches += 1
        self.spp += samples

    def mean(self) -> np.ndarray:
        """(H, W, 3) float64 mean radiance over the batches so far (at least one)."""
        if self._shift is None:
            raise ValueError("BatchSums.mean: no batch added yet")
        mean: np.ndarray = self._shift + self._sum_d / self.spp
        return mean

    def variance_of_mean(self) -> np.ndarray:
        """(H, W, 3) float64 variance of :meth:`mean` (at least two batches)."""
        if self.batches < 2:
            raise ValueError(f"BatchSums.variance_of_mean: needs two batches, has {self.batches}")
        spread = np.maximum(self._sum_d2 - self._sum_d * self._sum_d / self.spp, 0.0)
        variance: np.ndarray = spread / ((self.batches - 1) * self.spp)
        return variance

    def reference(
        self,
        *,
        integrator: str,
        seed: int,
        variant: str,
        mitsuba_version: str,
        key: str,
        seconds: float,
        mapping,
        settings: dict,
    ) -> Reference:
        """The :class:`Reference` of the batches so far (float32 arrays; at least two batches)."""
        mean = self.mean()
        variance_of_mean = self.variance_of_mean()
        if not (np.isfinite(mean).all() and np.isfinite(variance_of_mean).all()):
            bad = int((~np.isfinite(mean)).sum() + (~np.isfinite(variance_of_mean)).sum())
            raise FloatingPointError(
                f"render_reference: Mitsuba returned {bad} non-finite values for "
                f"scene {self.scene.source!r} ({integrator}, {self.spp} spp, seed {seed})"
            )
        return Reference(
            radiance=mean.astype(np.float32),
            variance_of_mean=variance_of_mean.astype(np.float32),
            coverage=(self._coverage / self.spp).astype(np.float32),
            spp=self.spp,
            seed=seed,
            batches=self.batches,
            integrator=integrator,
            variant=variant,
            mitsuba_version=mitsuba_version,
            scene_hash=self.scene.content_hash(),
            key=key,
            seconds=seconds,
            mapping=mapping,
            settings=settings,
            cache_hit=False,
        )


def relative_noise(reference: Reference, *, exclude=None, epsilon: float = 1e-2) -> float:
    """RMS relative standard error: sqrt(mean(variance_of_mean / (radiance^2 + epsilon))).

    The mean runs over pixel-channels not in ``exclude`` ((H, W) bool, True = left out); epsilon
    [(W m^-2 sr^-1)^2] keeps dark pixels from dominating. Its square is the relative mean squared
    error relMSE(x, y) = mean((x - y)^2 / (y^2 + epsilon)) over the same pixel-channels that the
    reference's own noise contributes against its converged value y (E[(x - y)^2] =
    variance_of_mean), so it can be set directly against a relMSE measured between two images with
    the same epsilon.
    """
    var = np.asarray(reference.variance_of_mean, dtype=np.float64)
    L = np.asarray(reference.radiance, dtype=np.float64)
    ratio = var / (L * L + epsilon)
    if exclude is not None:
        keep = ~np.asarray(exclude, dtype=bool)
        if not keep.any():
            raise ValueError("relative_noise: exclude leaves no pixel")
        ratio = ratio[keep]
    return float(math.sqrt(ratio.mean()))


def converge(
    scene: Scene,
    integrator: str,
    target: float,
    *,
    start_spp: int = 16,
    max_spp: int = 1 << 16,
    seed: int = 0,
    variant: str | None = None,
    cache_dir=None,
    progress: bool = True,
    settings: RenderSettings | None = None,
    exclude=None,
    epsilon: float = 1e-2,
) -> tuple[Reference, int]:
    """Render with spp = start_spp * 2^k until :func:`relative_noise` <= ``target``, no further.

    target: the RMS relative standard error wanted (e.g. 0.1 x the sqrt(relMSE) of the difference
    being measured). Since the variance of the mean falls as 1/spp, each step jumps to the
    smallest power-of-two multiple of the current spp that the measured noise predicts to meet
    the target (at least a doubling), then measures again; it stops at ``max_spp`` even if the
    target is not met (check ``relative_noise`` of the result). Returns (reference, spp).
    """
    if not (isinstance(target, (int, float)) and target > 0 and math.isfinite(target)):
        raise ValueError(f"converge: target must be a positive finite number, got {target!r}")
    if start_spp < 2 or max_spp < start_spp:
        raise ValueError(f"converge: need 2 <= start_spp <= max_spp, got {start_spp}, {max_spp}")
    spp = int(start_spp)
    while True:
        reference = render_reference(
            scene,
            integrator,
            spp,
            seed,
            variant=variant,
            cache_dir=cache_dir,
            progress=progress,
            settings=settings,
        )
        noise = relative_noise(reference, exclude=exclude, epsilon=epsilon)
        if noise <= target or spp >= max_spp:
            return reference, spp
        steps = max(1, math.ceil(math.log2((noise / target) ** 2)))
        spp = min(spp << steps, int(max_spp))


# ---------------------------------------------------------------------------------------- AOVs


@dataclass(frozen=True, eq=False)
class Aovs:
    """Mitsuba's geometry at the pixel centres (H x W, row 0 at the top).

    depth: (H, W) float32 view depth d = (p - eye) . forward [scene units], +inf on a miss (the
        ray parameter t is measured from the near plane in Mitsuba; the view depth is computed
        from the hit point, so it is the rasterizer's ``Image.depth`` quantity).
    normal: (H, W, 3) float32 unit world-frame shading normal, 0 on a miss.
    position: (H, W, 3) float32 world hit point, 0 on a miss.
    shape_id: (H, W) int32 surface id as the rasterizer's ``Image`` numbers it: the scene shape index,
        ``len(scene.shapes) + k`` on the rectangle of area light k (0-based among the scene's area
        lights, in scene order; docs/CONVENTIONS.md), -1 on a miss.
    prim_index: (H, W) int32 Mitsuba's primitive index within its shape, -1 on a miss.
    face: (H, W) int32 index into ``build_world(scene, settings).faces`` (the rasterizer's
        ``Image.face``) on mesh shapes, whose triangles are the rasterizer's own; -1 on
        analytic shapes (exact in Mitsuba, they have no triangles) and misses.
    """

    depth: np.ndarray
    normal: np.ndarray
    position: np.ndarray
    shape_id: np.ndarray
    prim_index: np.ndarray
    face: np.ndarray
    variant: str

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def _centre_hits_jit(mi, mi_scene, width: int, height: int, shape_count: int):
    import drjit as dr  # lazy: Dr.Jit comes with the optional Mitsuba; loaded only to render

    index = dr.arange(mi.UInt32, width * height)
    x = mi.Float(index % width) + 0.5
    y = mi.Float(index // width) + 0.5
    sensor = mi_scene.sensors()[0]
    ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(x / width, y / height), mi.Point2f(0.5, 0.5))
    si = mi_scene.ray_intersect(ray)
    registry = np.asarray(dr.reinterpret_array(mi.UInt32, si.shape)).astype(np.int64)
    valid = np.asarray(si.is_valid()).astype(bool)
    shapes = mi_scene.shapes()
    ids = np.asarray(dr.reinterpret_array(mi.UInt32, mi_scene.shapes_dr())).astype(np.int64)
    lookup = {int(r): shape_index_from_key(s.id(), shape_count) for r, s in zip(ids, shapes, strict=True)}
    # Only a handful of distinct registry ids: one vectorised comparison each.
    shape_index = np.full(registry.shape, -1, dtype=np.int64)
    for r, s in lookup.items():
        shape_index[registry == r] = s
    p = np.stack([np.asarray(si.p.x), np.asarray(si.p.y), np.asarray(si.p.z)], -1)
    n = np.stack([np.asarray(si.sh_frame.n.x), np.asarray(si.sh_frame.n.y), np.asarray(si.sh_frame.n.z)], -1)
    prim = np.asarray(si.prim_index).astype(np.int64)
    return valid, p.astype(np.float64), n.astype(np.float64), shape_index, prim


def _centre_hits_scalar(mi, mi_scene, width: int, height: int, shape_count: int):
    sensor = mi_scene.sensors()[0]
    count = width * height
    valid = np.zeros(count, dtype=bool)
    p = np.zeros((count, 3))
    n = np.zeros((count, 3))
    shape_index = np.full(count, -1, dtype=np.int64)
    prim = np.full(count, -1, dtype=np.int64)
    for j in range(height):
        for i in range(width):
            ray, _ = sensor.sample_ray(
                0.0, 0.5, mi.Point2f((i + 0.5) / width, (j + 0.5) / height), mi.Point2f(0.5, 0.5)
            )
            si = mi_scene.ray_intersect(ray)
            if not si.is_valid():
                continue
            k = j * width + i
            valid[k] = True
            p[k] = [si.p.x, si.p.y, si.p.z]
            n[k] = [si.sh_frame.n.x, si.sh_frame.n.y, si.sh_frame.n.z]
            shape_index[k] = shape_index_from_key(si.shape.id(), shape_count)
            prim[k] = int(si.prim_index)
    return valid, p, n, shape_index, prim


def render_aovs(scene: Scene, settings: RenderSettings | None = None, *, variant: str | None = None) -> Aovs:
    """Mitsuba's depth, shading normal, shape and primitive ids at the pixel centres.

    settings: as for :func:`render_reference` (mesh normals) and to number mesh triangles as
    ``localillum.database.build_world(scene, settings)`` does. See the module docstring for why
    centre rays rather than the jittered ``aov`` integrator.
    """
    settings = settings or RenderSettings()
    chosen = select_variant(variant)
    mi = _mitsuba(chosen)
    width, height = scene.camera.width, scene.camera.height
    hits = _centre_hits_scalar if chosen.startswith("scalar") else _centre_hits_jit
    with mitsuba_lock():
        mi_scene, _ = mitsuba_scene(
            scene, integrator=INTEGRATORS["unshadowed"], settings=settings, variant=chosen
        )
        valid, p, n, shape_index, prim = hits(mi, mi_scene, width, height, len(scene.shapes))
    shape_index = np.where(valid, shape_index, -1)
    prim = np.where(valid, prim, -1)
    camera = scene.camera
    forward = camera.forward
    depth = np.where(valid, (p - np.asarray(camera.origin, np.float64)) @ forward, np.inf)
    triangle = np.full(valid.shape, -1, dtype=np.int64)
    area_lights = sum(light.kind == "area" for light in scene.lights)
    if scene.shapes:
        world = build_world(scene, settings)
        counts = np.bincount(world.face_shape.astype(np.int64), minlength=len(scene.shapes) + area_lights)
        offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        # Area-light rectangles (ids len(shapes) + k) are exact Mitsuba rectangles: no triangles.
        is_mesh = np.array([s.kind == "mesh" for s in scene.shapes] + [False] * area_lights, dtype=bool)
        safe = np.clip(shape_index, 0, None)
        on_mesh = valid & (shape_index >= 0) & is_mesh[safe]
        triangle = np.where(on_mesh, offsets[safe] + prim, -1)
    shape_hw = (height, width)
    return Aovs(
        depth=depth.reshape(shape_hw).astype(np.float32),
        normal=np.where(valid[:, None], n, 0.0).reshape(*shape_hw, 3).astype(np.float32),
        position=np.where(valid[:, None], p, 0.0).reshape(*shape_hw, 3).astype(np.float32),
        shape_id=shape_index.reshape(shape_hw).astype(np.int32),
        prim_index=prim.reshape(shape_hw).astype(np.int32),
        face=triangle.reshape(shape_hw).astype(np.int32),
        variant=chosen,
    )
