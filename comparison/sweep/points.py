"""Speed against accuracy: rasterizer and reference sweeps, Pareto front, budget pick, crossover.

Every configuration is timed in the same run (warm-up, then the median of repeats): a raster
configuration on the NumPy rasterizer and on the run's cost engine (OpenGL where it runs and its
image agrees with NumPy's; :mod:`comparison.sweep.cost`), a reference rung as a warm Mitsuba frame
(:mod:`reference.frames`). Its image (the NumPy raster's, or Mitsuba's) is measured against the
converged GI reference with relMSE (:func:`comparison.measures.metrics.relmse`, the primary error) plus the metrics
named in ``ReportConfig.metrics`` (HDR-FLIP, CIEDE2000).

Definitions
-----------
- Pareto front: the points not dominated by another point, where p dominates q when
  time_p <= time_q and error_p <= error_q with at least one strict (both minimised).
- Budget pick (:func:`comparison.sweep.budget.pick_within_budget`): of the configurations with error <=
  budget ("model no more than the scene needs"), the simplest whose timed repeats overlap those of
  the fastest (:func:`cheapest_within_budget`); None when no configuration meets the budget.
  Time is per frame, static lights: light passes (shadow maps, vertex visibility) and one-off
  precomputation (radiosity, :func:`radiosity_grid`) are amortised over
  ``ReportConfig.amortise_frames`` frames (:mod:`comparison.sweep.cost`); the precomputation is also the
  point's ``precompute_seconds``, shown beside it.
- Crossover (:func:`crossover`): for renderer r let t_r(e) = min time over r's configurations
  with error <= e (inf if none). The rasterizer is the faster way to an error level e when
  t_rast(e) < t_ref(e). The crossover level e* is the largest measured error level at which the
  reference is at least as fast: t_ref(e*) <= t_rast(e*). Above e* (to the largest measured error)
  the rasterizer is strictly faster; at e* and below, the reference is at least as fast or the only
  renderer that gets there. e* is None when the rasterizer is faster at every measured level (it
  never stops being faster within the sweep) and equals the largest measured error when the
  reference is never slower.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from comparison.measures.metrics import evaluate_metrics, flip_hdr, relmse
from localillum.radiometry import REC709_LUMINANCE
from localillum.settings import RenderSettings

from ..study.table import study_of
from .budget import BudgetPick, pick_within_budget, within_budget
from .timing import Timing, time_call

__all__ = [
    "Crossover",
    "SweepPoint",
    "SweepResult",
    "cheapest_within_budget",
    "crossover",
    "discussed_points",
    "measure",
    "pareto_front",
    "radiosity_grid",
    "rasterizer_grid",
    "shadowed_grid",
    "summarise",
    "sweep_settings",
    "time_and_measure",
    "with_secondary_metrics",
]


@dataclass(frozen=True)
class SweepPoint:
    """One timed configuration. seconds: its cost per frame [s] on the run's cost engine
    (:mod:`comparison.sweep.cost`: a raster point's static-light frame on GL or NumPy plus its one-off
    work amortised; a reference point's warm Mitsuba frame). relmse: against the converged GI
    reference. metrics: secondary metric values (None where a metric is undefined).
    precompute_seconds: the one-off precomputation of the configuration (radiosity: patches, form
    factors, solve); None where there is none. costs: a raster point's cost record
    (:func:`comparison.sweep.cost.point_cost`: NumPy and GL frames, the gate, the engine used, the
    amortisation; ``costs["hd"]`` the same at about 1920 x 1080 pixels where measured); a
    reference point's ``{"engine": "mitsuba", "variant", "load_seconds", ...}``. topic_error: the
    scene's topic budget measure of the image (:mod:`comparison.sweep.topic_budget`), None without one."""

    renderer: str  # "rasterizer" or "reference"
    label: str
    params: dict
    seconds: float
    relmse: float
    metrics: dict = field(default_factory=dict)
    timing: Timing | None = None
    precompute_seconds: float | None = None
    costs: dict | None = None
    topic_error: float | None = None

    def to_dict(self) -> dict:
        return {
            "renderer": self.renderer,
            "label": self.label,
            "params": self.params,
            "seconds": self.seconds,
            "relmse": self.relmse,
            "metrics": self.metrics,
            "timing": self.timing.to_dict() if self.timing else None,
            "precompute_seconds": self.precompute_seconds,
            "costs": self.costs,
            "topic_error": self.topic_error,
        }

    @staticmethod
    def from_dict(data: dict) -> SweepPoint:
        timing = data.get("timing")
        return SweepPoint(
            data["renderer"],
            data["label"],
            data["params"],
            data["seconds"],
            data["relmse"],
            data.get("metrics", {}),
            Timing(timing["seconds"], tuple(timing["samples"]), timing["warmup"], timing.get("host"))
            if timing
            else None,
            data.get("precompute_seconds"),
            data.get("costs"),
            data.get("topic_error"),
        )


def _check_points(times: Sequence[float], errors: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(times, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"expected equally long 1-D times and errors, got {t.shape} and {e.shape}")
    if not (np.isfinite(t).all() and np.isfinite(e).all()):
        raise ValueError("times and errors must be finite")
    return t, e


def pareto_front(times: Sequence[float], errors: Sequence[float]) -> list[int]:
    """Indices of the non-dominated points (both minimised), sorted by increasing time.

    Of exact duplicates (same time and error) the first index is kept.
    """
    t, e = _check_points(times, errors)
    order = np.lexsort((np.arange(t.size), e, t))  # by time, then error, then index
    front: list[int] = []
    best_error = math.inf
    for i in order:
        if e[i] < best_error:
            front.append(int(i))
            best_error = e[i]
    return front


def cheapest_within_budget(times: Sequence[float], errors: Sequence[float], budget: float) -> int | None:
    """Index of the fastest point with error <= budget (ties: lower error, then lower index)."""
    t, e = _check_points(times, errors)
    ok = np.flatnonzero(e <= budget)
    if ok.size == 0:
        return None
    return int(min(ok, key=lambda i: (t[i], e[i], i)))


@dataclass(frozen=True)
class Crossover:
    """Where the rasterizer stops being the faster way to an error level (module docstring).

    error: e*, or None (the rasterizer is faster at every measured level). rasterizer_floor: the
    lowest error any rasterizer configuration reaches. rasterizer_seconds_at / reference_seconds_at:
    t_rast(e*) and t_ref(e*) (inf where the renderer cannot reach e*). statement: one sentence.
    reference_seconds_for_floor: time the reference needs for the rasterizer's best error,
    interpolated log-log between GI rungs (the fastest rung's time when it already reaches it; None
    when no rung does). kind: "speed" (both renderers reach e* and the reference is at least as
    fast there: a real crossover of the two speed curves), "floor" (the reference is faster only at
    levels the rasterizer cannot reach at all: e* is then just the reference's cheapest rung below the
    rasterizer's floor, not a crossover), "always" (the reference is never slower) or "never" (the
    rasterizer is faster at every measured level; e* is None).
    """

    error: float | None
    rasterizer_floor: float | None
    rasterizer_seconds_at: float | None
    reference_seconds_at: float | None
    reference_seconds_for_floor: float | None
    statement: str
    kind: str = "speed"

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _staircase(t: np.ndarray, e: np.ndarray, level: float) -> float:
    ok = e <= level
    return float(t[ok].min()) if ok.any() else math.inf


def _interpolate_time(t: np.ndarray, e: np.ndarray, level: float) -> float | None:
    """Time at which the (time-sorted, log-log piecewise linear) curve reaches ``level``."""
    if t.size == 0:
        return None
    order = np.argsort(t)
    t, e = t[order], e[order]
    for i in range(t.size):
        if e[i] <= level:
            if i == 0:
                return float(t[0])  # already the fastest rung is good enough: an upper bound
            if min(e[i], t[i], t[i - 1]) <= 0:
                return float(t[i])
            frac = (math.log(level) - math.log(e[i - 1])) / (math.log(e[i]) - math.log(e[i - 1]))
            return float(math.exp(math.log(t[i - 1]) + frac * (math.log(t[i]) - math.log(t[i - 1]))))
    return None


def crossover(points: Sequence[SweepPoint], *, gi_only_fit: bool = True) -> Crossover:
    """The crossover error level of a sweep (module docstring)."""
    rast = [p for p in points if p.renderer == "rasterizer"]
    ref = [p for p in points if p.renderer == "reference"]
    if not rast or not ref:
        return Crossover(None, None, None, None, None, "needs points of both renderers")
    t_r, e_r = _check_points([p.seconds for p in rast], [p.relmse for p in rast])
    t_m, e_m = _check_points([p.seconds for p in ref], [p.relmse for p in ref])
    levels = np.unique(np.concatenate([e_r, e_m]))[::-1]  # largest first
    floor = float(e_r.min())
    gi = [p for p in ref if p.params.get("integrator") == "gi"] if gi_only_fit else ref
    t_gi = np.array([p.seconds for p in gi]) if gi else np.zeros(0)
    e_gi = np.array([p.relmse for p in gi]) if gi else np.zeros(0)
    ref_for_floor = _interpolate_time(t_gi, e_gi, floor)
    star = None
    for level in levels:
        if _staircase(t_m, e_m, level) <= _staircase(t_r, e_r, level):
            star = float(level)
            break
    if star is None:
        statement = (
            f"The rasterizer is the faster way to every measured error level (its best "
            f"relMSE {floor:.3g} is below what the reference ladder reached)."
        )
        return Crossover(None, floor, None, None, ref_for_floor, statement, "never")
    tr, tm = _staircase(t_r, e_r, star), _staircase(t_m, e_m, star)
    if star >= float(levels[0]):
        statement = (
            f"The reference is at least as fast as the rasterizer at every measured error "
            f"level (at relMSE {star:.3g}: reference {tm * 1e3:.3g} ms vs rasterizer "
            f"{_ms(tr)})."
        )
        kind = "always"
    elif math.isinf(tr):
        statement = (
            f"The rasterizer stops being the faster way at relMSE {star:.3g}: its best "
            f"configuration reaches only {floor:.3g}, so below that only the reference "
            f"gets there (reference {tm * 1e3:.3g} ms at {star:.3g}). That level is the "
            f"reference's cheapest rung below the rasterizer's floor, not a crossing of the "
            f"two speed curves: at every level the rasterizer reaches, it is faster."
        )
        kind = "floor"
    else:
        statement = (
            f"The rasterizer stops being the faster way at relMSE {star:.3g}: there the "
            f"reference takes {tm * 1e3:.3g} ms and the rasterizer {tr * 1e3:.3g} ms; "
            f"at looser error levels the rasterizer is faster."
        )
        kind = "speed"
    return Crossover(star, floor, tr if math.isfinite(tr) else None, tm, ref_for_floor, statement, kind)


def _ms(seconds: float) -> str:
    return "cannot reach it" if math.isinf(seconds) else f"{seconds * 1e3:.3g} ms"


# ----------------------------------------------------------------------------------------------
# the sweeps


def rasterizer_grid(config, scene) -> list[tuple[str, dict]]:
    """(label, RenderSettings fields) of the unshadowed rasterizer configurations the report sweeps
    (the shadowed ones are :func:`shadowed_grid`)."""
    from ..study.variants import has_area_light

    area = config.sweep_area_samples if has_area_light(scene) else (None,)
    grid = []
    for shading in config.sweep_shading:
        for tessellation in config.sweep_levels(scene):
            for local in config.sweep_local_viewer:
                for samples in area:
                    params = {
                        "shading": shading,
                        "tessellation": int(tessellation),
                        "local_viewer": bool(local),
                    }
                    label = f"{shading} t{tessellation} {'local' if local else 'non-local'}"
                    if samples is not None:
                        params["area_light_samples"] = int(samples)
                        label += f" area{samples}x{samples}"
                    grid.append((label, params))
    # Supersampled rungs: the Phong, local-viewer configurations at every tessellation level.
    for spp in config.sweep_samples_per_pixel:
        if spp == 1:
            continue
        grid += [
            (f"{label} spp{spp}", {**params, "samples_per_pixel": int(spp)})
            for label, params in list(grid)
            if params["shading"] == "phong" and params["local_viewer"] and " spp" not in label
        ]
    return grid


def shadowed_grid(config, scene) -> list[tuple[str, dict]]:
    """(label, RenderSettings fields) of the sweep's shadowed raster configurations: shadow maps
    (``config.sweep_shadow_maps``: resolution, PCF) with Phong at the two finest sweep levels, and
    the lecture's vertex visibility with Gouraud and Phong at the levels up to
    ``config.max_vertex_level`` (both local viewer; area lights with
    ``config.sweep_shadow_area_samples``^2 samples, each casting its own shadow)."""
    from ..study.variants import has_area_light

    levels = config.sweep_levels(scene)
    extra = {"area_light_samples": int(config.sweep_shadow_area_samples)} if has_area_light(scene) else {}
    suffix = f" area{extra['area_light_samples']}x{extra['area_light_samples']}" if extra else ""
    grid = []
    for tessellation in levels[-2:]:
        for resolution, pcf in config.sweep_shadow_maps:
            params = {
                "shading": "phong",
                "tessellation": int(tessellation),
                "local_viewer": True,
                "shadows": "map",
                "shadow_map_resolution": int(resolution),
                "shadow_pcf": int(pcf),
                **extra,
            }
            grid.append((f"phong t{tessellation} map{resolution} pcf{pcf}{suffix}", params))
    if config.sweep_vertex_shadows:
        for shading in ("gouraud", "phong"):
            for tessellation in (t for t in levels if t <= config.max_vertex_level):
                params = {
                    "shading": shading,
                    "tessellation": int(tessellation),
                    "local_viewer": True,
                    "shadows": "vertex",
                    **extra,
                }
                grid.append((f"{shading} t{tessellation} vertex-shadows{suffix}", params))
    return grid


def radiosity_grid(config, scene) -> list[tuple[str, dict]]:
    """(label, RenderSettings fields) of the sweep's radiosity configurations, for scenes whose
    study asks for them (``study.radiosity``; else none): the judged configuration (shading,
    tessellation, normals of the study) drawn with precomputed radiosity, ``indirect`` vertex and
    lightmap, at each ``config.sweep_radiosity_patches`` x ``config.sweep_hemicube_resolutions``.
    The two displays of one (patches, hemicube) share one precomputation. A target below the
    world's triangle count at the study's tessellation gives one patch per triangle (the Cornell
    box at t16: 482), so such targets give the same mesh (each is still solved: the key differs)."""
    study = study_of(scene)
    if not study.radiosity:
        return []
    grid = []
    for hemicube in config.sweep_hemicube_resolutions:
        for patches in config.sweep_radiosity_patches:
            for storage in ("vertex", "lightmap"):
                params = {
                    "shading": study.shading,
                    "tessellation": int(study.tessellation),
                    "normals": study.normals,
                    "indirect": storage,
                    "radiosity_patches": int(patches),
                    "hemicube_resolution": int(hemicube),
                }
                label = f"{study.shading} t{study.tessellation} radiosity {storage} p{patches} hc{hemicube}"
                grid.append((label, params))
    return grid


def sweep_settings(config: Any, scene: Any) -> list[tuple[str, dict[str, Any], RenderSettings]]:
    """(label, varied fields, full RenderSettings) of every rasterizer configuration of the sweep.

    Every field the grid does not vary comes from the judged configuration
    (``config.chosen_for(scene)``: the scene's ``[study]`` shading, tessellation and normals over
    ``config.fine``), so a scene that studies e.g. averaged normals is swept with them (issue 12:
    the sweep used ``config.fine`` and dropped ``normals``).
    """
    chosen = config.chosen_for(scene)
    return [(label, params, chosen.replace(**params)) for label, params in rasterizer_grid(config, scene)]


#: x_max of FLIP's ACES tone mapper: flip-evaluator's automatic bracket is
#: start = log2(x_max / Y_max), stop = log2(x_max / Y_median) of the reference's luminance Y;
#: x_max = Y_max * 2^start read off flip-evaluator 1.7 on two scenes (2.117, 2.119).
FLIP_X_MAX = 2.118


def flip_exposure_bracket(image_true: np.ndarray) -> tuple[float, float] | None:
    """HDR-FLIP's own exposure bracket, with the median over the non-black pixels only.

    flip-evaluator takes the median over all pixels: on a scene with mostly black background the
    median is ~0, the bracket spans 20+ stops (20+ LDR-FLIP evaluations, seconds per image) and most
    of them judge an image that is black everywhere. None for an all-black reference.
    """
    Y = np.asarray(image_true, dtype=np.float64) @ np.asarray(REC709_LUMINANCE)
    lit = Y[Y > 0]
    if lit.size == 0 or not lit.max() > 1e-6:
        return None
    start = math.log2(FLIP_X_MAX / float(lit.max()))
    stop = math.log2(FLIP_X_MAX / float(np.median(lit)))
    return start, max(stop, start)


def metric_result(image_true: np.ndarray, image_test: np.ndarray, name: str, exclude=None):
    """One :mod:`comparison.measures.metrics` result; display metrics on the Reinhard tone map, HDR-FLIP
    with :func:`flip_exposure_bracket`. exclude: (H, W) bool pixels left out of the value.
    Raises ValueError where the metric is undefined."""
    if name == "flip_hdr":
        lit = image_true if exclude is None else np.where(exclude[..., None], 0.0, image_true)
        bracket = flip_exposure_bracket(lit)
        if bracket is None:
            raise ValueError("HDR-FLIP: the reference is black")
        return flip_hdr(
            image_true, image_test, start_exposure=bracket[0], stop_exposure=bracket[1], exclude=exclude
        )
    return evaluate_metrics(image_true, image_test, [name], tonemap="reinhard", exclude=exclude)[name]


def measure(
    image_true: np.ndarray, image_test: np.ndarray, metric_names: Sequence[str], exclude=None
) -> tuple[float, dict]:
    """relMSE and the secondary metrics of ``image_test`` against ``image_true`` ((H, W, 3) linear)."""
    value = relmse(image_true, image_test, exclude=exclude).value
    metrics: dict = {}
    for name in metric_names:
        try:
            metrics[name] = float(metric_result(image_true, image_test, name, exclude).value)
        except ValueError:
            # e.g. HDR-FLIP of an all-black reference: undefined, recorded as None.
            metrics[name] = None
    return value, metrics


def time_and_measure(
    renderer: str,
    label: str,
    params: dict,
    run: Callable[[], np.ndarray],
    image_true: np.ndarray,
    config,
    exclude=None,
) -> tuple[SweepPoint, np.ndarray]:
    """Time ``run()`` (returns the (H, W, 3) image) and measure the relMSE of its last image
    against ``image_true`` (``exclude``: pixels left out). Returns the point (no secondary metrics
    yet) and the image."""
    image, timing = time_call(
        run, repeats=config.repeats, warmup=config.warmup, max_seconds=config.max_timing_seconds
    )
    image = np.asarray(image)
    value = relmse(image_true, image, exclude=exclude).value
    return SweepPoint(renderer, label, params, timing.seconds, value, {}, timing), image


def discussed_points(
    points: Sequence[SweepPoint], budget: float, topic_limit: float | None = None
) -> list[int]:
    """Sorted indices of the points the report discusses: the Pareto front, the budget pick (and
    the fastest point within the relMSE budget) and each renderer's most accurate point."""
    times = [p.seconds for p in points]
    errors = [p.relmse for p in points]
    chosen = set(pareto_front(times, errors))
    picked = pick_within_budget(points, budget, topic_limit=topic_limit).index
    for pick in (cheapest_within_budget(times, errors, budget), picked):
        if pick is not None:
            chosen.add(pick)
    for renderer in {p.renderer for p in points}:
        own = [i for i, p in enumerate(points) if p.renderer == renderer]
        chosen.add(min(own, key=lambda i: errors[i]))
    return sorted(chosen)


def with_secondary_metrics(
    points: Sequence[SweepPoint],
    images: Sequence[np.ndarray],
    image_true: np.ndarray,
    metric_names: Sequence[str],
    budget: float,
    exclude=None,
    topic_limit: float | None = None,
) -> list[SweepPoint]:
    """Add the secondary metrics to the points that the report discusses
    (:func:`discussed_points`; HDR-FLIP costs ~0.25 s per 128^2 image, too much for every point of
    every sweep). Other points keep ``metrics = {}``."""
    result = list(points)
    for i in discussed_points(points, budget, topic_limit):
        _, metrics = measure(
            image_true=image_true, image_test=images[i], metric_names=metric_names, exclude=exclude
        )
        p = points[i]
        result[i] = replace(p, metrics=metrics)
    return result


@dataclass(frozen=True)
class SweepResult:
    """A scene's sweep: points, Pareto front (indices into points), budget pick, crossover.

    noise_floor_relmse: mean(w Var[GI]) of the converged reference, the expected relMSE of a
    perfect image against it (errors near it are not resolved). engines: what timed the points:
    ``{"raster": comparison.sweep.cost.Engine.to_dict(), "mitsuba": {"variant", "threads"},
    "amortise_frames": N}`` (None where not recorded). topic: (measure, limit) of the scene's topic
    budget, or None. in_budget: indices of the points that meet the budget (relMSE and topic).
    """

    points: tuple[SweepPoint, ...]
    front: tuple[int, ...]
    budget: float
    pick: int | None
    crossover: Crossover
    noise_floor_relmse: float
    pick_detail: BudgetPick | None = None
    engines: dict | None = None
    topic: tuple[str, float] | None = None
    in_budget: tuple[int, ...] | None = None

    def to_dict(self) -> dict:
        return {
            "engines": self.engines,
            "topic_budget": None
            if self.topic is None
            else {"measure": self.topic[0], "limit": self.topic[1]},
            "in_budget": None if self.in_budget is None else list(self.in_budget),
            "points": [p.to_dict() for p in self.points],
            "front": list(self.front),
            "budget": self.budget,
            "pick": self.pick,
            "pick_label": None if self.pick is None else self.points[self.pick].label,
            "crossover": self.crossover.to_dict(),
            "noise_floor_relmse": self.noise_floor_relmse,
            "pick_detail": None if self.pick_detail is None else self.pick_detail.to_dict(),
        }


def summarise(
    points: Sequence[SweepPoint],
    budget: float,
    noise_floor: float = 0.0,
    engines: dict | None = None,
    topic: tuple[str, float] | None = None,
) -> SweepResult:
    """Pareto front, budget pick and crossover of a list of measured points.

    noise_floor: the reference's own relMSE (finite, >= 0); recorded, it does not move the choice.
    engines: recorded (:class:`SweepResult`). topic: (measure, limit) of the scene's topic
    budget (:mod:`comparison.sweep.topic_budget`): the pick also needs ``topic_error`` <= limit.
    """
    if not (math.isfinite(noise_floor) and noise_floor >= 0):
        raise ValueError(f"summarise: noise_floor {noise_floor!r} must be a finite relMSE >= 0")
    times = [p.seconds for p in points]
    errors = [p.relmse for p in points]
    _check_points(times, errors)
    limit = None if topic is None else topic[1]
    detail = pick_within_budget(points, budget, [p.label for p in points], limit)
    return SweepResult(
        tuple(points),
        tuple(pareto_front(times, errors)),
        budget,
        detail.index,
        crossover(points),
        noise_floor,
        detail,
        engines,
        topic,
        tuple(i for i, p in enumerate(points) if within_budget(p, budget, limit)),
    )
