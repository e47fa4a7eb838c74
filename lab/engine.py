"""The lab without its web server: the scenes, the one render queue, the Mitsuba worker, and one
:class:`ClientSession` per browser (or notebook).

One render queue: every raster frame and every measurement runs on one worker thread
(:class:`LabEngine` ``queue``), so two browsers never render at the same time and the event loop
stays free. Each client has at most one job in that queue (the per-client cap): a job renders the
client's *latest* state when it starts, so the slider positions passed over while a frame was
rendering are dropped, never queued. While a raster frame renders, the Mitsuba worker waits.

A client's messages are dicts (already parsed from JSON): ``{"type": "set", "values": {...}}``,
``{"type": "preset", "name": ...}``, ``{"type": "snapshot"}``; :meth:`ClientSession.handle`
validates them and answers with dicts through the ``send`` callback given at creation (called from
any thread; the server hands them to its event loop).
"""

from __future__ import annotations

import base64
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from comparison.analysis.scene import display_exposure
from localillum.radiosity.precompute import load_or_precompute
from localillum.render import Image, render
from localillum.scene import Scene, SceneError

from .controls import CONTROLS, LabInputError
from .measures import Measures, measure
from .presets import PRESETS, preset
from .progressive import ReferenceSpec, ReferenceUpdate, ReferenceWorker
from .state import (
    LabState,
    SceneLibrary,
    applicable,
    apply_changes,
    control_values,
    initial_state,
    lab_scene,
    reference_identity,
    render_settings,
)

__all__ = ["ClientSession", "LabEngine", "RasterFrame", "encode_image"]

#: Messages a client may send per second (sustained); more are refused with an error.
MAX_MESSAGES_PER_SECOND = 60


def encode_image(rgb: np.ndarray) -> str:
    """Base64 of an (H, W, 3) or (H, W) image as little-endian float32, rows top to bottom: the
    encoding of the report viewer's ``.values.js`` files (``comparison.figures.viewer_files``)."""
    return base64.b64encode(np.ascontiguousarray(np.asarray(rgb, dtype="<f4")).tobytes()).decode("ascii")


@dataclass(frozen=True, eq=False)
class RasterFrame:
    """One raster frame: the image, the scene and state it shows, and its frame time [s]
    (the render alone; radiosity precomputation, when any, apart in ``precompute``)."""

    image: Image
    scene: Scene
    state: LabState
    seconds: float
    precompute: float


class LabEngine:
    """Scenes, the render queue and the Mitsuba worker shared by every client.

    cache_dir: the reference (and radiosity) cache, None for none. mitsuba_threads: Dr.Jit's
    threads (default 1: on a 2-core machine the raster keeps a core). snapshot_dir: where "save
    this state" writes its pages. reference: False runs without Mitsuba (the raster alone).
    """

    def __init__(
        self,
        library: SceneLibrary,
        *,
        cache_dir: Path | None,
        snapshot_dir: Path,
        mitsuba_threads: int = 1,
        reference: bool = True,
        size: int = 256,
        variant: str | None = None,
        default_scene: str | None = None,
    ) -> None:
        self.library = library
        self.default_scene = default_scene if default_scene in library.names else library.names[0]
        self.cache_dir = cache_dir
        self.snapshot_dir = Path(snapshot_dir)
        self.size = size
        self.queue = ThreadPoolExecutor(max_workers=1, thread_name_prefix="lab-render")
        self._sessions: dict[int, ClientSession] = {}
        self._lock = threading.Lock()
        self._scenes: dict[tuple, Scene] = {}
        self.worker: ReferenceWorker | None = None
        if reference:
            self.worker = ReferenceWorker(
                self._on_reference, cache_dir=cache_dir, threads=mitsuba_threads, variant=variant
            )
            self.worker.start()

    def close(self) -> None:
        if self.worker is not None:
            self.worker.stop()
        self.queue.shutdown(wait=True, cancel_futures=True)

    def session(self, send: Callable[[dict[str, Any]], None], scene: str | None = None) -> ClientSession:
        """A new client; its first messages (init, state) are sent at once and its first frame queued."""
        name = scene or self.default_scene
        session = ClientSession(self, send, initial_state(self.library, name, self.size))
        with self._lock:
            self._sessions[id(session)] = session
        session.start()
        return session

    def forget(self, session: ClientSession) -> None:
        with self._lock:
            self._sessions.pop(id(session), None)
        if self.worker is not None:
            self.worker.release(id(session))

    def scene_of(self, state: LabState) -> Scene:
        """The edited scene of ``state`` (cached by its edits: the same edits, the same object)."""
        key = state.edits_key()
        scene = self._scenes.get(key)
        if scene is None:
            scene = lab_scene(self.library, state)
            if len(self._scenes) > 64:
                self._scenes.clear()
            self._scenes[key] = scene
        return scene

    def raster(self, state: LabState) -> RasterFrame:
        """Render the raster frame of ``state`` (on the calling thread)."""
        scene = self.scene_of(state)
        settings = render_settings(state)
        baked, precompute = None, 0.0
        if settings.indirect != "none":
            start = time.perf_counter()
            baked = load_or_precompute(scene, settings, self.cache_dir)
            precompute = time.perf_counter() - start
        start = time.perf_counter()
        image = render(scene, settings, radiosity=baked)
        return RasterFrame(image, scene, state, time.perf_counter() - start, precompute)

    def _on_reference(self, client: Any, update: ReferenceUpdate) -> None:
        with self._lock:
            session = self._sessions.get(client)
        if session is not None:
            session.on_reference(update)


class ClientSession:
    """One client: its state, its latest raster frame and reference, the chart of the error against
    the parameter last dragged, and its place in the render queue (module docstring)."""

    def __init__(self, engine: LabEngine, send: Callable[[dict[str, Any]], None], state: LabState) -> None:
        self.engine = engine
        self.send = send
        self.state = state
        self.frame: RasterFrame | None = None
        self.reference: ReferenceUpdate | None = None
        self.measures: Measures | None = None
        self.chart: dict[str, Any] = {"param": None, "points": {}}
        self._lock = threading.Lock()
        self._queued = False
        self._raster_dirty = True
        self._measure_dirty = False
        self._seq = 0
        self._times: list[float] = []
        self._identity: tuple | None = None

    # ----------------------------------------------------------------------------- messages in

    def start(self) -> None:
        self.send(
            {
                "type": "init",
                "controls": [c.to_json() for c in CONTROLS],
                "scenes": list(self.engine.library.names),
                "presets": [p.to_json() for p in PRESETS],
                "mitsuba": self.engine.worker is not None,
            }
        )
        self._state_changed(None)

    def handle(self, message: Any) -> None:
        """One message from the client; an invalid one is answered with an ``error`` message and
        changes nothing."""
        try:
            self._rate_limit()
            if not isinstance(message, dict):
                raise LabInputError(f"message: expected a JSON object, got {type(message).__name__}")
            kind = message.get("type")
            if kind == "set":
                extra = set(message) - {"type", "values", "seq"}
                if extra:
                    raise LabInputError(f"message: unexpected keys {sorted(extra)}")
                values = message.get("values")
                new = apply_changes(self.engine.library, self.state, values)
                assert isinstance(values, dict)  # apply_changes accepts nothing else
                dragged = next(iter(values)) if len(values) == 1 else None
                self._set_state(new, dragged)
            elif kind == "preset":
                chosen = preset(message.get("name"))
                new = apply_changes(self.engine.library, self.state, dict(chosen.changes))
                self._set_state(new, None)
                self.send({"type": "preset", "preset": chosen.to_json()})
            elif kind == "snapshot":
                self._snapshot()
            else:
                raise LabInputError(f"type: expected one of set, preset, snapshot, got {kind!r:.40}")
        except (LabInputError, SceneError) as error:
            self.send({"type": "error", "kind": "input", "message": str(error)})

    def _rate_limit(self) -> None:
        now = time.monotonic()
        self._times = [t for t in self._times if now - t < 1.0]
        if len(self._times) >= MAX_MESSAGES_PER_SECOND:
            raise LabInputError(f"too many messages: at most {MAX_MESSAGES_PER_SECOND} per second")
        self._times.append(now)

    def _set_state(self, new: LabState, dragged: str | None) -> None:
        old = self.state
        self.state = new
        if dragged is None or dragged != self.chart["param"] or self._others_changed(old, new, dragged):
            self.chart = {"param": dragged, "points": {}}
        self._state_changed(old)

    @staticmethod
    def _others_changed(old: LabState, new: LabState, dragged: str) -> bool:
        a = control_values_safe(old)
        b = control_values_safe(new)
        return any(a.get(k) != b.get(k) for k in set(a) | set(b) if k != dragged)

    def _state_changed(self, old: LabState | None) -> None:
        scene = self.engine.scene_of(self.state)
        self.send(
            {
                "type": "state",
                "values": control_values(scene, self.state),
                "applicable": applicable(scene, self.state),
                "materials": list(scene.materials),
                "lights": [f"{i}: {light.kind}" for i, light in enumerate(scene.lights)],
                "ranges": _ranges(scene),
                "description": scene.description,
                "size": [scene.camera.width, scene.camera.height],
            }
        )
        if self.engine.worker is not None:
            ref = self.state.reference
            spec = ReferenceSpec(
                reference_identity(scene, self.state),
                scene,
                ref["rung"],
                ref["seed"],
                ref["pass_spp"],
                ref["spp"],
                render_settings(self.state),
            )
            if self.reference is not None and self.reference.identity != spec.identity:
                self.reference = None
            self._identity = spec.identity
            self.engine.worker.request(id(self), spec)
        self._schedule(raster=True)

    # ------------------------------------------------------------------------------- the queue

    def _schedule(self, *, raster: bool = False, measures: bool = False) -> None:
        with self._lock:
            self._raster_dirty |= raster
            self._measure_dirty |= measures
            if self._queued:
                return
            self._queued = True
        self.engine.queue.submit(self._work)

    def _work(self) -> None:
        try:
            while True:
                with self._lock:
                    raster, self._raster_dirty = self._raster_dirty, False
                    measures, self._measure_dirty = self._measure_dirty, False
                    if not (raster or measures):
                        self._queued = False
                        return
                if raster:
                    self._render_raster()
                    measures = True
                if measures:
                    self._measure()
        except Exception as error:  # a failed frame: its one-line error, the session goes on
            with self._lock:
                self._queued = False
            line = str(error).splitlines()[0] if str(error) else ""
            self.send({"type": "error", "kind": "render", "message": f"{type(error).__name__}: {line}"})

    def _render_raster(self) -> None:
        state = self.state
        worker = self.engine.worker
        if worker is not None:
            with worker.pause():
                frame = self.engine.raster(state)
        else:
            frame = self.engine.raster(state)
        self.frame = frame
        self._seq += 1
        radiance = frame.image.radiance
        self.send(
            {
                "type": "raster",
                "seq": self._seq,
                "width": radiance.shape[1],
                "height": radiance.shape[0],
                "data": encode_image(radiance),
                "ms": frame.seconds * 1e3,
                "precompute_ms": frame.precompute * 1e3,
                "triangles": frame.image.triangle_count,
                "shading": frame.image.settings.shading,
                "exposure": display_exposure(radiance),
            }
        )

    def on_reference(self, update: ReferenceUpdate) -> None:
        """A refinement of this client's job (called from the Mitsuba worker thread)."""
        if update.identity != self._identity:
            return  # a late pass of the reference this client has left
        if update.error is not None:
            self.send({"type": "error", "kind": "reference", "message": f"Mitsuba: {update.error}"})
            return
        self.reference = update
        assert update.radiance is not None
        self.send(
            {
                "type": "reference",
                "width": update.radiance.shape[1],
                "height": update.radiance.shape[0],
                "data": encode_image(update.radiance),
                "spp": update.spp,
                "passes": update.passes,
                "done": update.done,
                "cache_hit": update.cache_hit,
                "seconds": update.seconds,
                "notes": list(update.notes),
            }
        )
        self._schedule(measures=True)

    def _measure(self) -> None:
        frame, reference = self.frame, self.reference
        if frame is None or reference is None or reference.radiance is None:
            return
        if reference.radiance.shape != frame.image.radiance.shape:
            return  # the reference of a previous size; the next refinement brings the new one
        result = measure(
            frame.scene,
            frame.image.radiance,
            frame.image.shape_id,
            reference.radiance,
            reference.variance,
            material=frame.state.material,
            error_kind=frame.state.error_map,
        )
        self.measures = result
        param = self.chart["param"]
        if param is not None:
            value = control_values_safe(frame.state).get(param)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                self.chart["points"][float(value)] = (result.relmse, result.noise)
        points = sorted(self.chart["points"].items())
        self.send(
            {
                "type": "measures",
                **result.to_json(),
                "spp": reference.spp,
                "passes": reference.passes,
                "raster_seq": self._seq,
                "error_data": encode_image(result.error_map),
                "error_width": result.error_map.shape[1],
                "error_height": result.error_map.shape[0],
                "chart": {"param": param, "points": [[v, e, n] for v, (e, n) in points]},
            }
        )

    def _snapshot(self) -> None:
        from .snapshot import write_snapshot  # lazy: only when a snapshot is asked for

        frame, reference = self.frame, self.reference
        if frame is None or reference is None or reference.radiance is None:
            raise LabInputError("snapshot: wait for the first raster and Mitsuba images")
        folder = write_snapshot(self.engine.snapshot_dir, frame, reference, self.measures)
        self.send({"type": "snapshot", "url": f"/snapshots/{folder.name}/index.html", "folder": str(folder)})


def control_values_safe(state: LabState) -> dict[str, Any]:
    """Every control value of ``state`` in a comparable form (its edits flattened)."""
    values: dict[str, Any] = {"scene": state.scene, "size": state.size, "material": state.material}
    values.update(
        light=state.light, error_map=state.error_map, **dict(state.settings), **dict(state.reference)
    )
    for name, edits in state.materials.items():
        for key, value in edits.items():
            values[key if name == state.material else f"{name}.{key}"] = value
    for index, edits in state.lights.items():
        for key, value in edits.items():
            values[key if index == state.light else f"{index}.{key}"] = value
    return values


def _ranges(scene: Scene) -> dict[str, list[float]]:
    """Slider ranges that suit the scene: positions within two camera distances of its target,
    intensities within a factor 100 of the scene's own."""
    target = np.asarray(scene.camera.target, np.float64)
    reach = 2.0 * float(np.linalg.norm(scene.camera.origin - scene.camera.target)) or 10.0
    ranges = {
        f"position_{a}": [float(t - reach), float(t + reach)] for a, t in zip("xyz", target, strict=True)
    }
    peaks = [float(np.max(light.intensity)) for light in scene.lights if np.max(light.intensity) > 0]
    top = max(peaks) if peaks else 1.0
    ranges["intensity"] = [max(1e-3, top / 100.0), min(1e4, top * 100.0)]
    return ranges
