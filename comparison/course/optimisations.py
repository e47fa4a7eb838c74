"""The lecture's "Lighting Optimization 1-8": each measured for speed and error against the same
configuration without it, in the same run.

:func:`measure_optimisations` renders every pair (unoptimised, optimised) of :data:`OPTIMISATIONS`
on one scene, timed in interleaved pairs until the speed-up's interval excludes 1 or a cap
(:func:`comparison.course.speedup.paired_speedup`, issue 21: single best-of-2 timings flipped 7 of
8 verdicts between two runs), and returns an :class:`OptimisationStudy` (frozen, ``to_json``): the
speed-up of the frame with its interval and of the stage the optimisation acts on, the error of
the optimised image against the unoptimised one (relMSE, max |difference|, CIEDE2000, FLIP) and,
when a GI reference is given, both images' relMSE against it. Optimisation 3's highlight shift is
measured in pixels (:func:`highlight_shift`) and against a just-noticeable difference: mean
CIEDE2000 of 1.0 (Sharma, Wu & Dalal 2005, "The CIEDE2000 color-difference formula", the unit of
the formula is scaled so that 1 is about one just-noticeable difference), stated on the page.
Optimisation 8 is timed per frame over a camera path (``frames`` positions on an arc), its
precomputation spread over the frames. Three rows beside the lecture's numbers: "2b" a grey
against a coloured light, "2c" one light against four, "5b" Gouraud against Phong shading (the
lecture's "Phong shader: computationally expensive").
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from localillum import RenderSettings, Scene, render
from localillum.database import WorldGeometry, build_world
from localillum.radiometry import REC709_LUMINANCE
from localillum.render import Image
from localillum.scenefile import parse_scene, scene_table
from localillum.static_lighting import precompute_static_lighting

from ..measures import metrics
from .speedup import SpeedUp, paired_speedup

__all__ = [
    "JND_DELTA_E2000",
    "OPTIMISATIONS",
    "Optimisation",
    "OptimisationRow",
    "OptimisationStudy",
    "highlight_shift",
    "image_errors",
    "measure_optimisations",
    "optimisation_pairs",
]

#: Mean CIEDE2000 below which a difference is taken as not noticeable (Sharma et al. 2005).
JND_DELTA_E2000 = 1.0


@dataclass(frozen=True)
class Optimisation:
    """One of the lecture's optimisations: number, key, the lecture's words, the stages it shrinks
    ("+"-joined names of ``Image.timings``: their sum is what is timed), and whether the claim says
    the image stays the same."""

    number: str
    key: str
    claim: str
    stage: str
    same_image: bool


OPTIMISATIONS = (
    Optimisation(
        "1",
        "baked_floor",
        "Is lighting needed? ... colors at the vertices ... Example: background polygon",
        "shading+bake",
        False,
    ),
    Optimisation(
        "2",
        "light_constants",
        "Directional light source gives normalised vector; Spot light: in-cone "
        "test for vertices; Gray-scale light source is faster than a colored light source",
        "shading",
        True,
    ),
    Optimisation(
        "3",
        "non_local_viewer",
        "Non-local viewer trick (camera at infinity) ... the error (slight "
        "shift in the locations of the specular highlights) ... is not usually detectable",
        "shading",
        False,
    ),
    Optimisation(
        "4",
        "prenormalised_normals",
        "If the model will be not scaled during rendering all normals should be normalised as a preprocess",
        "database",
        True,
    ),
    Optimisation("5", "flat", "Flat shading is faster than the Gouraud one", "shading", False),
    Optimisation(
        "6",
        "one_sided",
        "If a non needed lighting is computed for both sides of a polygon then turn this feature off",
        "shading",
        True,
    ),
    Optimisation(
        "7",
        "zero_specular",
        "If possible, set the material specular component to (0,0,0) to "
        "supress the expensive higlight calculations",
        "shading",
        True,
    ),
    Optimisation(
        "2b",
        "grey_light",
        "Gray-scale light source is faster than a colored light source",
        "shading",
        False,
    ),
    Optimisation(
        "2c",
        "one_light",
        "The number of light sources (some graphics accelerators are optimized for lighting "
        "calculations with only one source)",
        "shading",
        False,
    ),
    Optimisation(
        "5b",
        "gouraud_not_phong",
        "Phong Shader ... Con: computationally expensive",
        "shading",
        False,
    ),
    Optimisation(
        "8",
        "static_lighting",
        "If the light sources are static with respect to geometry ... the "
        "diffuse and ambient lighting can be precomputed and stored as colors at the vertices",
        "shading+bake",
        True,
    ),
)


@dataclass(frozen=True)
class OptimisationRow:
    """Measured figures of one optimisation: ``speed`` (the timed pairs, their speed-up and its
    interval; seconds are medians per frame), the image errors of the optimised frame against the
    unoptimised one, and the verdict."""

    number: str
    key: str
    claim: str
    speed: SpeedUp
    relmse: float
    max_abs: float
    delta_e2000: float
    flip: float
    gi_relmse_without: float | None
    gi_relmse_with: float | None
    highlight_shift_px: float | None
    same_image_claimed: bool
    verdict: str

    @property
    def speedup(self) -> float:
        return self.speed.speedup

    @property
    def seconds_without(self) -> float:
        return self.speed.seconds_without

    @property
    def seconds_with(self) -> float:
        return self.speed.seconds_with

    @property
    def stage(self) -> str | None:
        return self.speed.stage

    def to_json(self) -> dict[str, Any]:
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "speed"}
        data.update(speed=self.speed.to_json(), speedup=self.speedup)
        return data


@dataclass(frozen=True)
class OptimisationStudy:
    """Every optimisation on one scene at one size; ``images`` maps key -> (without, with) radiance
    (H, W, 3) float32 (not serialised)."""

    scene: str
    width: int
    height: int
    triangles: int
    frames: int
    rows: tuple[OptimisationRow, ...]
    images: dict[str, tuple[np.ndarray, np.ndarray]] = dataclasses.field(compare=False, repr=False)

    def to_json(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "width": self.width,
            "height": self.height,
            "triangles": self.triangles,
            "frames": self.frames,
            "rows": [r.to_json() for r in self.rows],
            "jnd_delta_e2000": JND_DELTA_E2000,
        }


def highlight_shift(image_true: np.ndarray, image_test: np.ndarray, mask: np.ndarray) -> float:
    """Distance in pixels between the brightest pixels (Rec. 709 luminance) of two images inside
    ``mask`` (H, W) bool: where the highlight moved."""
    weights = np.asarray(REC709_LUMINANCE)
    positions = []
    for image in (image_true, image_test):
        y = np.where(mask, np.asarray(image, dtype=np.float64) @ weights, -np.inf)
        positions.append(np.array(np.unravel_index(int(np.argmax(y)), y.shape), dtype=np.float64))
    return float(np.linalg.norm(positions[0] - positions[1]))


def _with_material(scene: Scene, name: str, **keys: Any) -> Scene:
    table = scene_table(scene)
    table["materials"][name].update(keys)
    return parse_scene(table, scene.source)


def _with_lights(
    scene: Scene, count: int | None = None, tint: tuple[float, float, float] | None = None
) -> Scene:
    """The scene's non-ambient lights repeated to ``count`` (each at 1/count of its intensity, so
    the image keeps its brightness), or each tinted by ``tint`` (normalised to the same luminance)."""
    table = scene_table(scene)
    ambient = [e for e in table["lights"] if e["type"] == "ambient"]
    lit = [e for e in table["lights"] if e["type"] != "ambient"]
    if count is not None:
        scale = len(lit) / count
        lit = [dict(lit[k % len(lit)]) for k in range(count)]
        for entry in lit:
            entry["intensity"] = (np.asarray(entry["intensity"], np.float64) * scale).tolist()
    if tint is not None:
        weights = np.asarray(REC709_LUMINANCE)
        factor = np.asarray(tint, np.float64) / float(np.asarray(tint) @ weights)
        for entry in lit:
            entry["intensity"] = (
                np.broadcast_to(np.asarray(entry["intensity"], np.float64), 3) * factor
            ).tolist()
    table["lights"] = ambient + lit
    return parse_scene(table, scene.source)


def _camera_path(scene: Scene, frames: int) -> list[Scene]:
    """``frames`` cameras on an arc about the target, at the camera's height and distance."""
    cam = scene.camera
    offset = cam.origin - cam.target
    radius, height = float(np.hypot(offset[0], offset[2])), float(offset[1])
    start = math.atan2(offset[0], offset[2])
    path = []
    for k in range(frames):
        angle = start + 0.5 * math.sin(2 * math.pi * k / frames)  # a +-0.5 rad swing
        origin = cam.target + np.array([radius * math.sin(angle), height, radius * math.cos(angle)])
        path.append(scene.with_camera(origin=origin))
    return path


def _verdict(row: dict[str, Any], claim_same: bool, speed: SpeedUp) -> str:
    faster = speed.direction
    if claim_same:
        same = row["max_abs"] <= 1e-5
        return (
            f"holds: {faster}, same image"
            if same and faster == "faster"
            else f"{'same image' if same else 'image changed'}, {faster} here"
        )
    if row.get("highlight_shift_px") is not None:
        noticed = row["delta_e2000"] > JND_DELTA_E2000
        return (
            f"{faster}; highlight moved {row['highlight_shift_px']:.1f} px, mean dE00 "
            f"{row['delta_e2000']:.2f} {'above' if noticed else 'below'} the JND {JND_DELTA_E2000:g}"
        )
    return f"{faster}; image changes (relMSE {row['relmse']:.2g})"


def image_errors(without: Image, with_: Image, gi: np.ndarray | None) -> dict[str, Any]:
    """relMSE, max |difference|, mean CIEDE2000 and FLIP of the optimised frame against the
    unoptimised one, and both frames' relMSE against ``gi`` ((H, W, 3) or None)."""
    a, b = without.radiance.astype(np.float64), with_.radiance.astype(np.float64)
    out: dict[str, Any] = {
        "relmse": metrics.relmse(a, b).value,
        "max_abs": float(np.abs(a - b).max()),
        "delta_e2000": metrics.delta_e2000(a, b).value,
        "flip": metrics.flip(a, b).value,
        "gi_relmse_without": None,
        "gi_relmse_with": None,
    }
    if gi is not None and gi.shape == a.shape:
        out["gi_relmse_without"] = metrics.relmse(gi, a).value
        out["gi_relmse_with"] = metrics.relmse(gi, b).value
    return out


def optimisation_pairs(
    scene: Scene, base: RenderSettings, floor: str = "floor"
) -> dict[str, tuple[tuple[Scene, RenderSettings], tuple[Scene, RenderSettings]]]:
    """key -> ((scene, settings) without, (scene, settings) with) of every optimisation but 8."""
    return {
        "baked_floor": ((scene, base), (_with_material(scene, floor, lighting="baked"), base)),
        "light_constants": (
            (scene, base.replace(local_viewer=False, light_constants=False)),
            (scene, base.replace(local_viewer=False)),
        ),
        "grey_light": ((_with_lights(scene, tint=(1.2, 1.0, 0.7)), base), (scene, base)),
        "one_light": ((_with_lights(scene, count=4), base), (_with_lights(scene, count=1), base)),
        "non_local_viewer": ((scene, base), (scene, base.replace(local_viewer=False))),
        "prenormalised_normals": ((scene, base), (scene, base.replace(prenormalised_normals=True))),
        "flat": ((scene, base.replace(shading="gouraud")), (scene, base.replace(shading="flat"))),
        "gouraud_not_phong": (
            (scene, base.replace(shading="phong")),
            (scene, base.replace(shading="gouraud")),
        ),
        "one_sided": ((scene, base), (scene, base.replace(one_sided_lighting=True))),
        "zero_specular": ((scene, base.replace(skip_zero_specular=False)), (scene, base)),
    }


def measure_optimisations(
    scene: Scene,
    base: RenderSettings,
    *,
    frames: int = 30,
    gi: np.ndarray | None = None,
    floor: str = "floor",
    max_seconds: float = 20.0,
    k: float = 3.0,
) -> OptimisationStudy:
    """Render every optimisation of :data:`OPTIMISATIONS` against its unoptimised twin on ``scene``.

    base: the unoptimised settings (Phong unless a pair says otherwise). gi: (H, W, 3) GI reference
    radiance of ``scene`` at its size, or None. floor: the material baked by optimisation 1 (the
    lecture's "background polygon"). max_seconds, k: the cap of each optimisation's timed pairs
    and the interval's width in standard errors (:func:`comparison.course.speedup.paired_speedup`).
    """
    world = build_world(scene, base)
    pairs = optimisation_pairs(scene, base, floor)
    rows, images = [], {}
    for spec in OPTIMISATIONS:
        if spec.key == "static_lighting":
            row, pair = _static_row(spec, scene, base.replace(shading="gouraud"), frames, gi, max_seconds, k)
        else:
            (s0, c0), (s1, c1) = pairs[spec.key]
            # Stage 1 is shared unless the optimisation acts on it.
            shared = spec.stage != "database"
            w0 = (world if s0 is scene else build_world(s0, c0)) if shared else None
            w1 = (world if s1 is scene else build_world(s1, c1)) if shared else None

            def frame(scene_k: Scene, settings_k: RenderSettings, world_k: WorldGeometry | None) -> Image:
                return render(scene_k, settings_k, world=world_k)

            speed = paired_speedup(
                partial(_frame_at, frame, s0, c0, w0),
                partial(_frame_at, frame, s1, c1, w1),
                stages=tuple(spec.stage.split("+")),
                max_seconds=max_seconds,
                k=k,
            )
            i0, i1 = frame(s0, c0, w0), frame(s1, c1, w1)
            fields = image_errors(i0, i1, gi)
            fields["highlight_shift_px"] = (
                highlight_shift(i0.radiance, i1.radiance, i0.face >= 0)
                if spec.key == "non_local_viewer"
                else None
            )
            row = OptimisationRow(
                spec.number,
                spec.key,
                spec.claim,
                speed,
                same_image_claimed=spec.same_image,
                verdict=_verdict(fields, spec.same_image, speed),
                **fields,
            )
            pair = (i0.radiance, i1.radiance)
        rows.append(row)
        images[spec.key] = pair
    return OptimisationStudy(
        scene.name,
        scene.camera.width,
        scene.camera.height,
        world.triangle_count,
        frames,
        tuple(rows),
        images,
    )


def _frame_at(
    frame: Callable[..., Image], scene: Scene, settings: RenderSettings, world: Any, _index: int
) -> Image:
    """One frame of a timed pair (the pair's index is not needed: the camera stays)."""
    return frame(scene, settings, world)


def _static_row(
    spec: Optimisation,
    scene: Scene,
    settings: RenderSettings,
    frames: int,
    gi: np.ndarray | None,
    max_seconds: float,
    k: float,
) -> tuple[OptimisationRow, tuple[np.ndarray, np.ndarray]]:
    """Optimisation 8: time per frame over a camera path, static lighting against full lighting;
    the precomputation is paid once, spread over the ``frames`` of the path. On the lecture's
    condition: "polygonal data attached to a material without specular parameters" (every k_s
    set to 0; with specular materials the highlight is still evaluated per frame)."""
    table = scene_table(scene)
    for material in table["materials"].values():
        material["k_s"] = 0.0
    scene = parse_scene(table, f"{scene.source} [no specular]")
    path = _camera_path(scene, frames)
    world = build_world(scene, settings)
    start = time.perf_counter()
    static = precompute_static_lighting(scene, settings, world)
    t_pre = time.perf_counter() - start
    speed = paired_speedup(
        lambda i: render(path[i % frames], settings, world=world),
        lambda i: render(path[i % frames], settings, static=static),
        stages=tuple(spec.stage.split("+")),
        max_seconds=max_seconds,
        k=k,
        extra_with=t_pre / frames,
    )
    full = [render(frame, settings, world=world) for frame in path[:: max(1, frames // 6)]]
    fast = [render(frame, settings, static=static) for frame in path[:: max(1, frames // 6)]]
    fields = image_errors(full[0], fast[0], None)
    fields["max_abs"] = max(
        float(np.abs(a.radiance - b.radiance).max()) for a, b in zip(full, fast, strict=True)
    )
    fields["highlight_shift_px"] = None
    if gi is not None:
        first = image_errors(render(scene, settings, world=world), render(scene, settings, static=static), gi)
        fields["gi_relmse_without"], fields["gi_relmse_with"] = (
            first["gi_relmse_without"],
            first["gi_relmse_with"],
        )
    row = OptimisationRow(
        spec.number,
        spec.key,
        spec.claim,
        speed,
        same_image_claimed=True,
        verdict=_verdict(fields, True, speed),
        **fields,
    )
    return row, (full[0].radiance, fast[0].radiance)
