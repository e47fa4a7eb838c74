"""The Mitsuba side of the lab: one long-lived worker thread that renders references progressively.

Mitsuba is imported, its variant chosen (``reference.variant``, probed in a subprocess so that a
bad LLVM cannot abort the server) and its kernels compiled once, in this thread; every reference
after that starts at once. A reference is rendered in passes of ``pass_spp`` samples per pixel,
pass k with the Mitsuba seed ``seed * SEED_STRIDE + k`` and accumulated in a
``reference.render.BatchSums``, so after K passes the image and its variance are exactly those of
``render_reference(scene, rung, K * pass_spp, seed, batches=K)`` (the same batches, seeds and
sums), and a finished reference is stored in the reference cache under that key: a state visited
again is served from the cache at once.

Jobs are keyed by ``lab.state.reference_identity`` (what the pixels depend on, but the length).
Clients subscribe to one job each; jobs are refined one pass at a time, round robin over those
with a subscriber and not yet at their target, so that several browsers share the one worker
fairly. A client that moves on unsubscribes; its job is kept (at most :data:`KEPT_JOBS`, least
recently used dropped) so that coming back resumes it. While a raster frame is being rendered the
worker waits (:meth:`ReferenceWorker.pause`): the raster answers a slider first, the reference
refines while the page is idle. A job whose render fails reports its one-line error to its
subscribers and stops; the worker carries on with the others.

While a worker lives it must be the process's only thread that drives Mitsuba: a
``render_reference`` from another thread between two of its passes made the next pass crash
(a segmentation fault in a Python BSDF's ``eval_pdf``, or ``drjit.custom(_RenderOp)`` failing),
even with :func:`reference.variant.mitsuba_lock` serialising the calls. The lab keeps it so (its
raster is NumPy); the lock only keeps other code from rendering at the same instant.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from localillum.scene import Scene
from localillum.settings import RenderSettings
from reference import cache as reference_cache
from reference.plugins import register_plugins
from reference.render import SEED_STRIDE, BatchSums, render_batch
from reference.result import Reference
from reference.translate import emission_scene, mitsuba_scene, translation_settings
from reference.variant import import_mitsuba, mitsuba_lock, select_variant, set_thread_count

__all__ = ["KEPT_JOBS", "ReferenceSpec", "ReferenceUpdate", "ReferenceWorker"]

#: Unsubscribed jobs kept in memory for a return visit.
KEPT_JOBS = 8


@dataclass(frozen=True, eq=False)
class ReferenceSpec:
    """What to render: the scene, rung, seed, samples per pass, the target spp and the render
    settings of the translation; ``identity`` is ``lab.state.reference_identity``."""

    identity: tuple
    scene: Scene
    rung: str
    seed: int
    pass_spp: int
    spp: int
    settings: RenderSettings


@dataclass(frozen=True, eq=False)
class ReferenceUpdate:
    """One refinement sent to a job's subscribers.

    radiance: (H, W, 3) float32 mean so far; variance: (H, W, 3) float32 variance of the mean,
    None after one pass; spp, passes; done: the target spp is reached (and the reference cached);
    cache_hit: served from the cache; seconds: render time so far; error: a one-line message when
    the render failed (then the arrays are None). reference: the :class:`Reference` (two passes on).
    """

    identity: tuple
    radiance: np.ndarray | None
    variance: np.ndarray | None
    spp: int
    passes: int
    done: bool
    cache_hit: bool
    seconds: float
    error: str | None = None
    reference: Reference | None = None
    notes: tuple[str, ...] = ()


@dataclass(eq=False)
class _Job:
    spec: ReferenceSpec
    sums: BatchSums | None = None
    scenes: Any = None
    mapping: Any = None
    seconds: float = 0.0
    done: bool = False
    failed: str | None = None
    last: ReferenceUpdate | None = None
    published: float = 0.0
    subscribers: set = field(default_factory=set)


class ReferenceWorker:
    """The worker thread (module docstring). ``publish(client, update)`` is called from the worker
    thread for every refinement of a client's job; it must be quick and thread-safe (the server
    hands it to its event loop). cache_dir: the reference cache (None: none). threads: Dr.Jit
    threads (0: Dr.Jit's default). min_interval: seconds between two published refinements of one
    job (the last pass and the first two are always published)."""

    def __init__(
        self,
        publish: Callable[[Any, ReferenceUpdate], None],
        *,
        cache_dir: Path | None,
        threads: int = 1,
        variant: str | None = None,
        min_interval: float = 0.25,
    ) -> None:
        self._publish = publish
        self._cache_dir = cache_dir
        self._threads = threads
        self._variant_wanted = variant
        self._min_interval = min_interval
        self._jobs: OrderedDict[tuple, _Job] = OrderedDict()
        self._client_job: dict[Any, tuple] = {}
        self._lock = threading.Condition()
        self._paused = 0
        self._stopped = False
        self._turn = 0
        self.variant = ""  # the Mitsuba variant, once the worker has started
        self.ready = threading.Event()
        self.startup_error: str | None = None
        self._thread = threading.Thread(target=self._run, name="lab-mitsuba", daemon=True)

    # ------------------------------------------------------------------ called from other threads

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        with self._lock:
            self._stopped = True
            self._lock.notify_all()
        self._thread.join(timeout)

    def request(self, client: Any, spec: ReferenceSpec) -> None:
        """Subscribe ``client`` to the job of ``spec`` (created if new); its previous job loses it.
        A job already running keeps its passes (a raster-only change does not restart it)."""
        with self._lock:
            previous = self._client_job.get(client)
            if previous is not None and previous != spec.identity and previous in self._jobs:
                self._jobs[previous].subscribers.discard(client)
            job = self._jobs.get(spec.identity)
            if job is None:
                job = self._jobs[spec.identity] = _Job(spec)
            elif spec.spp != job.spec.spp:
                job.spec = replace(job.spec, spp=spec.spp)
                job.done = job.sums is not None and job.sums.spp >= spec.spp
            self._jobs.move_to_end(spec.identity)
            job.subscribers.add(client)
            self._client_job[client] = spec.identity
            last = job.last
            self._trim()
            self._lock.notify_all()
        if last is not None:
            self._publish(client, last)

    def release(self, client: Any) -> None:
        """``client`` left: unsubscribe it."""
        with self._lock:
            identity = self._client_job.pop(client, None)
            if identity is not None and identity in self._jobs:
                self._jobs[identity].subscribers.discard(client)

    @contextlib.contextmanager
    def pause(self) -> Iterator[None]:
        """No new pass starts inside this block (a pass already running finishes)."""
        with self._lock:
            self._paused += 1
        try:
            yield
        finally:
            with self._lock:
                self._paused -= 1
                self._lock.notify_all()

    # ---------------------------------------------------------------------------- worker thread

    def _trim(self) -> None:
        idle = [key for key, job in self._jobs.items() if not job.subscribers]
        for key in idle[: max(0, len(idle) - KEPT_JOBS)]:
            del self._jobs[key]

    def _next_job(self) -> _Job | None:
        ready = [j for j in self._jobs.values() if j.subscribers and not j.done and j.failed is None]
        if not ready:
            return None
        self._turn = (self._turn + 1) % len(ready)
        return ready[self._turn]

    def _run(self) -> None:
        try:
            self.variant = select_variant(self._variant_wanted)
            self._mi = import_mitsuba(self.variant)
            register_plugins(self._mi)
            if self._threads:
                set_thread_count(self._threads, self.variant)  # at least 2: one deadlocks EXR reads
        except Exception as error:  # the lab still serves the raster without Mitsuba
            self.startup_error = f"Mitsuba unavailable: {type(error).__name__}: {error}"
        finally:
            self.ready.set()
        while True:
            with self._lock:
                while not self._stopped and (self._paused or self._next_job_ready() is None):
                    self._lock.wait(0.5)
                if self._stopped:
                    return
                job = self._next_job()
            if job is None:
                continue
            self._step(job)

    def _next_job_ready(self) -> bool | None:
        if self.startup_error is not None:
            return None
        return any(j.subscribers and not j.done and j.failed is None for j in self._jobs.values()) or None

    def _key(self, job: _Job, spp: int, batches: int) -> str:
        spec = job.spec
        return reference_cache.reference_key(
            spec.scene, spec.rung, spp, spec.seed, self.variant, self._mi.__version__, spec.settings, batches
        )

    def _step(self, job: _Job) -> None:
        spec = job.spec
        try:
            if job.sums is None and self._from_cache(job):
                return
            start = time.perf_counter()
            if job.scenes is None:
                with mitsuba_lock():  # the lab's callers may render in other threads
                    scene, mapping = mitsuba_scene(
                        spec.scene, integrator=spec.rung, settings=spec.settings, variant=self.variant
                    )
                    emitters = emission_scene(spec.scene, settings=spec.settings, variant=self.variant)
                job.scenes, job.mapping, job.sums = (scene, emitters), mapping, BatchSums(spec.scene)
            assert job.sums is not None
            k = job.sums.batches
            scene, emitters = job.scenes
            image, emitted = render_batch(
                self._mi, scene, emitters, spec.seed * SEED_STRIDE + k, spec.pass_spp
            )
            job.sums.add(image, emitted, spec.pass_spp)
            job.seconds += time.perf_counter() - start
            done = job.sums.spp >= spec.spp
            update = self._update(job, done)
        except Exception as error:
            job.failed = f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"
            update = ReferenceUpdate(spec.identity, None, None, 0, 0, False, False, job.seconds, job.failed)
            self._send(job, update)
            return
        with self._lock:
            job.done = done
        if (
            done
            or job.sums.batches <= 2
            or job.last is None
            or (time.monotonic() - job.published >= self._min_interval)
        ):
            job.published = time.monotonic()
            self._send(job, update)
        else:
            job.last = update

    def _update(self, job: _Job, done: bool) -> ReferenceUpdate:
        spec, sums = job.spec, job.sums
        assert sums is not None
        reference = None
        variance = None
        if sums.batches >= 2:
            reference = sums.reference(
                integrator=spec.rung,
                seed=spec.seed,
                variant=self.variant,
                mitsuba_version=self._mi.__version__,
                key=self._key(job, sums.spp, sums.batches),
                seconds=job.seconds,
                mapping=job.mapping,
                settings=translation_settings(spec.scene, spec.settings),
            )
            variance = reference.variance_of_mean
            radiance = reference.radiance
            if done and self._cache_dir is not None:
                reference_cache.store_reference(self._cache_dir, reference)
        else:
            radiance = sums.mean().astype(np.float32)
        notes = tuple(e.line() for e in job.mapping.entries if e.status != "exact") if job.mapping else ()
        return ReferenceUpdate(
            spec.identity,
            radiance,
            variance,
            sums.spp,
            sums.batches,
            done,
            False,
            job.seconds,
            None,
            reference,
            notes,
        )

    def _from_cache(self, job: _Job) -> bool:
        if self._cache_dir is None:
            return False
        spec = job.spec
        batches = spec.spp // spec.pass_spp
        cached = reference_cache.load_reference(
            self._cache_dir, self._key(job, spec.spp, batches), spec.scene
        )
        if cached is None:
            return False
        notes = tuple(e.line() for e in cached.mapping.entries if e.status != "exact")
        update = ReferenceUpdate(
            spec.identity,
            cached.radiance,
            cached.variance_of_mean,
            cached.spp,
            cached.batches,
            True,
            True,
            cached.seconds,
            None,
            cached,
            notes,
        )
        with self._lock:
            job.done = True
        self._send(job, update)
        return True

    def _send(self, job: _Job, update: ReferenceUpdate) -> None:
        with self._lock:
            job.last = update
            clients = list(job.subscribers)
        for client in clients:
            self._publish(client, update)
