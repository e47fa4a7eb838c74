"""What a raster configuration costs per frame: the NumPy raster, a real raster engine (OpenGL), and
the work a static scene does once (issue 20).

The NumPy rasterizer is the accuracy oracle of the empirical side, not a real-time engine: at the
report's ~128^2 pixels its frame time is mostly Python overhead. The report's speed axis therefore
times each raster configuration on a real raster engine, the OpenGL peer (``peers.opengl``: Mesa
llvmpipe through OSMesa here, the GPU through EGL where an NVIDIA driver is present), and uses
that time only where the GL image agrees with the NumPy image of the same configuration (the
validation gate, ``peers.opengl.validation.agreement``); a point whose gate fails, or that GL
cannot express exactly (``peers.opengl.unsupported_reason``), keeps its NumPy time, flagged.

Per raster point (``SweepPoint.costs``):

- ``numpy``: the NumPy frame (median of the timed repeats after the warm-up, scene to image,
  tessellation included), and the part of it that renders light views (``Image.timings``'
  "shadows" stage: shadow maps, or the vertex-visibility ray cast);
- ``gl``: GL's frame (``GLImage.timings``: ``frame`` every pass of a frame, ``frame_static``
  without the passes static lights over static geometry need once, ``light_passes`` those
  passes; ``glFinish`` before each clock stops; geometry upload, shader compilation and the
  read-back are outside the frame), the gate's verdict, or why GL refused;
- ``precompute``: one-off work [s] a real engine does once per scene (radiosity: patches, form
  factors, solve; static lighting);
- ``engine``: the engine whose time is the point's ``seconds``, and ``flag`` when it is not the
  one asked for.

The point's ``seconds`` (what the Pareto front, the budget pick, the crossover and the charts
read) is the selected engine's frame for **static lights** (light passes done once) plus the
light passes and the precomputation amortised over ``ReportConfig.amortise_frames`` frames:

    seconds = frame_static + (light_passes + sum(precompute)) / amortise_frames

and ``costs["dynamic"]`` is the frame for moving lights: ``frame + sum(precompute) /
amortise_frames`` (the light passes every frame). Reference points are timed as warm Mitsuba
frames (``reference.frames``: the scene loaded once; one frame is one ``mi.render``).
"""

from __future__ import annotations

import functools
import statistics
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .timing import Timing, time_call

__all__ = [
    "COST_ENGINES",
    "Engine",
    "FrameCost",
    "engine_for",
    "gl_frame_cost",
    "numpy_frame_cost",
    "point_cost",
    "select_engine",
]

#: Engines the report can time the raster side on (``--cost-engine``).
COST_ENGINES = ("gl", "numpy")


@dataclass(frozen=True)
class Engine:
    """The raster cost engine of a run.

    requested: the engine asked for (``ReportConfig.cost_engine``). name: the engine used, "gl"
    or "numpy" (GL falls back to NumPy where it cannot run, with ``note`` saying why).
    renderer, version: ``GL_RENDERER`` and ``GL_VERSION`` of the GL engine (None for NumPy).
    """

    requested: str
    name: str
    renderer: str | None = None
    version: str | None = None
    note: str | None = None

    def describe(self) -> str:
        if self.name == "gl":
            return f"OpenGL {self.version} on {self.renderer}"
        return "the NumPy rasterizer (localillum, Python + NumPy on the CPU)"

    def to_dict(self) -> dict[str, Any]:
        return {
            "requested": self.requested,
            "name": self.name,
            "renderer": self.renderer,
            "version": self.version,
            "note": self.note,
            "description": self.describe(),
        }


@functools.cache
def engine_for(requested: str) -> Engine:
    """:func:`select_engine`, once per process (GL's availability does not change within one)."""
    return select_engine(requested)


def select_engine(requested: str) -> Engine:
    """The engine for ``requested`` ("gl" or "numpy"): GL when it runs in this process, else
    NumPy with a note (never an error: the report still has the NumPy times)."""
    if requested not in COST_ENGINES:
        raise ValueError(f"cost engine must be one of {', '.join(COST_ENGINES)}, got {requested!r}")
    if requested == "numpy":
        return Engine("numpy", "numpy")
    try:
        # lazy: the OpenGL peer is the optional `opengl` extra
        import peers.opengl as gl
    except ImportError as error:
        return Engine(requested, "numpy", note=f"OpenGL cannot be imported ({error}): NumPy times instead")
    reason = gl.unavailable_reason()
    if reason is not None:
        return Engine(requested, "numpy", note=f"OpenGL cannot run here ({reason}): NumPy times instead")
    info = gl.gl_info()
    return Engine("gl", "gl", info.get("renderer"), info.get("version"))


@dataclass(frozen=True)
class FrameCost:
    """One engine's frame times of a configuration [s].

    frame: median frame with every pass (moving lights). frame_static: median frame without the
    light passes (static lights over static geometry: shadow maps, vertex visibility done once).
    light_passes: median of those passes. samples, static_samples: the timed repeats behind the
    two medians, in order.
    """

    frame: float
    frame_static: float
    light_passes: float
    samples: tuple[float, ...]
    static_samples: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "frame": self.frame,
            "frame_static": self.frame_static,
            "light_passes": self.light_passes,
            "samples": list(self.samples),
            "static_samples": list(self.static_samples),
        }


def numpy_frame_cost(render_once: Callable[[], Any], config: Any) -> tuple[Any, FrameCost, Timing]:
    """Time ``render_once()`` (returns a ``localillum.Image``) with the report's protocol
    (:func:`comparison.sweep.timing.time_call`): ``(last image, FrameCost, Timing of the frames)``.

    The light passes of each repeat are its ``Image.timings["shadows"]`` (shadow-map rendering or
    the vertex ray cast; 0 without shadows); a static frame is the frame less them.
    """
    lights: list[float] = []

    def run() -> Any:
        image = render_once()
        lights.append(float(image.timings.get("shadows", 0.0)))
        return image

    image, timing = time_call(
        run, repeats=config.repeats, warmup=config.warmup, max_seconds=config.max_timing_seconds
    )
    timed = lights[len(lights) - len(timing.samples) :]
    static = tuple(max(t - s, 0.0) for t, s in zip(timing.samples, timed, strict=True))
    cost = FrameCost(
        timing.seconds, statistics.median(static), statistics.median(timed), timing.samples, static
    )
    return image, cost, timing


def gl_frame_cost(
    scene: Any,
    settings: Any,
    numpy_image: Any,
    config: Any,
    *,
    static: Any = None,
    radiosity: Any = None,
    extra_light_passes: float = 0.0,
    gate: bool = True,
) -> dict[str, Any]:
    """GL's cost of one configuration, checked against the NumPy image of the same one.

    Returns ``{"refused": reason}`` where GL cannot express the configuration exactly, else
    ``{"cost": FrameCost.to_dict(), "gate": Agreement.to_dict() or None, "passed": bool,
    "renderer": GL_RENDERER}``. extra_light_passes [s]: light-pass work done outside GL for this
    configuration (the vertex-visibility ray cast, done by NumPy and uploaded as a vertex
    attribute), added to GL's light passes. gate: compare with ``numpy_image`` (False: at a size
    the NumPy image was not rendered at; "passed" is then None).
    """
    # lazy: the OpenGL peer is the optional `opengl` extra (the engine was selected before)
    import peers.opengl as gl

    reason = gl.unsupported_reason(scene, settings)
    if reason is not None:
        return {"refused": reason}
    try:
        image = gl.render_opengl(
            scene,
            settings,
            repeats=max(int(config.gl_repeats), 1),
            warmup=max(int(config.warmup), 1),
            static=static,
            radiosity=radiosity,
        )
    except gl.GLUnsupported as error:
        return {"refused": str(error)}
    timings = image.timings
    frames = tuple(float(t) for t in timings.get("frame_runs", timings.get("draw_runs", ())))
    static_frames = tuple(float(t) for t in timings.get("frame_static_runs", frames))
    light = float(timings.get("light_passes", 0.0)) + float(extra_light_passes)
    cost = FrameCost(
        float(timings.get("frame", timings.get("draw", 0.0))) + extra_light_passes,
        float(timings.get("frame_static", timings.get("draw", 0.0))),
        light,
        tuple(t + extra_light_passes for t in frames),
        static_frames,
    )
    result: dict[str, Any] = {
        "cost": cost.to_dict(),
        "renderer": image.renderer,
        "passed": None,
        "gate": None,
    }
    if gate:
        from peers.opengl.validation import agreement

        verdict = agreement(image, numpy_image)
        result["gate"] = verdict.to_dict()
        result["passed"] = bool(verdict.passed)
    return result


def point_cost(
    numpy_cost: FrameCost,
    gl: Mapping[str, Any] | None,
    precompute: Mapping[str, float],
    engine: Engine,
    amortise_frames: int,
    warmup: int = 1,
) -> tuple[float, Timing, dict[str, Any]]:
    """A raster point's ``seconds``, its ``Timing`` (the selected engine's static frames, shifted
    by the amortised one-off work) and its ``costs`` record (module docstring)."""
    if amortise_frames < 1:
        raise ValueError(f"amortise_frames must be >= 1, got {amortise_frames}")
    once = float(sum(precompute.values()))
    flag = None
    chosen, used = numpy_cost, "numpy"
    if engine.name == "gl" and gl is not None:
        if "refused" in gl:
            flag = f"GL cannot render this configuration exactly ({gl['refused']}): NumPy time"
        elif gl.get("passed") is False:
            worst = (gl.get("gate") or {}).get("worst")
            flag = (
                f"GL image disagrees with the NumPy image (worst interior difference {worst:.3g}): NumPy time"
            )
        else:
            c = gl["cost"]
            chosen = FrameCost(
                c["frame"],
                c["frame_static"],
                c["light_passes"],
                tuple(c["samples"]),
                tuple(c["static_samples"]),
            )
            used = "gl"
    elif engine.name != engine.requested:
        flag = engine.note
    shift = (chosen.light_passes + once) / amortise_frames
    samples = tuple(s + shift for s in chosen.static_samples)
    seconds = chosen.frame_static + shift
    timing = Timing(seconds, samples, warmup, _host())
    costs = {
        "engine": used,
        "flag": flag,
        "numpy": numpy_cost.to_dict(),
        "gl": None if gl is None else dict(gl),
        "precompute": dict(precompute),
        "amortise_frames": int(amortise_frames),
        "static": seconds,
        "dynamic": chosen.frame + once / amortise_frames,
    }
    return seconds, timing, costs


def _host() -> str:
    import platform

    return platform.node()


def recost(point: Any, engine: str, amortise_frames: int) -> Any:
    """A sweep point (``comparison.sweep.points.SweepPoint``) costed again from its recorded ``costs``
    on ``engine`` ("gl" or "numpy") and ``amortise_frames``: what the same measurements give under
    another cost engine (``benchmarks/bench_cost_engines.py``). Reference points are returned as
    they are; a raster point without a usable GL time keeps its NumPy cost (flagged)."""
    from dataclasses import replace

    costs = point.costs or {}
    if point.renderer != "rasterizer" or "numpy" not in costs:
        return point
    n = costs["numpy"]
    numpy_cost = FrameCost(
        n["frame"], n["frame_static"], n["light_passes"], tuple(n["samples"]), tuple(n["static_samples"])
    )
    chosen = Engine(engine, engine) if engine == "numpy" or costs.get("gl") else Engine(engine, "numpy")
    seconds, timing, new = point_cost(
        numpy_cost, costs.get("gl"), costs.get("precompute") or {}, chosen, amortise_frames
    )
    return replace(point, seconds=seconds, timing=timing, costs={**costs, **new})
