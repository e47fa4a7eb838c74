"""The lecture's polygon pipeline on ``heavy``, stage by stage (issue 21, scope 3): per-frame
timings of the pipeline's own stages (``localillum.Image.timings``), with a camera whose near
plane cuts the floor, and one picture of what each stage does.

The camera (:func:`clipping_camera`) sits low among the spheres, so that the floor's triangles
under and behind it cross the near plane: clipping then cuts faces (from the scene's own camera it
cuts none). The pictures come from the stage functions themselves (``localillum.database``,
``projection``, ``culling``, ``clipping``, ``rasterizer``), not from a re-implementation:

- wireframe: the edges of every projected (clipped) triangle over the frame;
- back faces: the faces the culling stage drops, rasterized alone, tinted red (the far half of
  every sphere, seen from inside);
- clipped polygons: pixels of the triangles the near plane cut, tinted yellow over the frame;
- depth buffer: the z-buffer's value z in [0, 1] (near -> 0, far -> 1; stretched over the covered
  pixels' range) and the view depth d, linear.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from localillum.camera import camera_position
from localillum.clipping import clip_triangles
from localillum.culling import cull_mask, facing
from localillum.database import build_world
from localillum.projection import to_clip, to_raster
from localillum.rasterizer import rasterize
from localillum.render import render
from localillum.scene import Scene
from localillum.settings import RenderSettings

from ..artefact_measures.lecture import depth_step, z_fighting_scene

__all__ = ["LECTURE_STAGES", "PipelineStudy", "clipping_camera", "study_pipeline"]

#: Image.timings stage -> the lecture's step.
LECTURE_STAGES = (
    ("database", "1. extract polygons from the database (tessellate, world transform, normals)"),
    ("transform", "2. transform to WC and VRC (clip coordinates)"),
    ("culling", "3. backface culling"),
    ("clipping", "4. clip against the visible volume"),
    ("projection", "5. projection of the clipped polygons (divide, viewport)"),
    ("rasterization", "6.1-6.2 rasterize with the z-buffer (one pass: depth test in the scan)"),
    ("output", "frame buffer set-up"),
    ("shading", "6.3 shading (Phong) and depth cueing"),
)


def clipping_camera(scene: Scene) -> Scene:
    """``scene`` seen from above the front edge of its floor (1.3 m up, looking down the grid), so
    that the near plane cuts the floor's triangles under and behind the camera."""
    return scene.with_camera(origin=np.array([0.3, 1.3, 1.6]), target=np.array([-0.1, 0.1, -2.4]))


@dataclass(frozen=True, eq=False)
class PipelineStudy:
    """stages: (stage, the lecture's step, median seconds, 1.4826 MAD seconds) per stage of
    ``Image.timings``; frame: median seconds per frame; frames: timed frames; counts: the
    stages' own counts (triangles, back-facing, kept, clipped...); z_fighting: (depth steps apart,
    fraction wrong); images: picture name -> (H, W, 3) float64 display-ready linear RGB."""

    scene: str
    size: tuple[int, int]
    tessellation: int
    frame: float
    frames: int
    stages: tuple[tuple[str, str, float, float], ...]
    counts: dict[str, int]
    depth_range: tuple[float, float]
    z_step: float
    z_fighting: tuple[tuple[float, float], ...]
    images: dict[str, np.ndarray] = field(repr=False, default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "size": list(self.size),
            "tessellation": self.tessellation,
            "frame": self.frame,
            "frames": self.frames,
            "stages": [list(s) for s in self.stages],
            "counts": dict(self.counts),
            "depth_range": list(self.depth_range),
            "z_step": self.z_step,
            "z_fighting": [list(z) for z in self.z_fighting],
        }


def _face_shade(p_world: np.ndarray, faces: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(F,) |cos| between each face's normal and the direction to the eye: a light-free shading."""
    a, b, c = (p_world[faces[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    v = eye - (a + b + c) / 3.0
    v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-30)
    return np.abs(np.sum(n * v, axis=1))


def _lines(image: np.ndarray, xy: np.ndarray, colour: tuple[float, float, float]) -> None:
    """Draw the edges of (T, 3, 2) raster triangles into (H, W, 3) ``image`` (point samples every
    half pixel along each edge)."""
    height, width = image.shape[:2]
    for k in range(3):
        p, q = xy[:, k], xy[:, (k + 1) % 3]
        steps = int(np.clip(np.ceil(2 * np.abs(q - p).max()), 1, 4 * max(width, height)))
        t = np.linspace(0.0, 1.0, steps + 1)
        points = p[:, None, :] + t[None, :, None] * (q - p)[:, None, :]
        x = np.floor(points[..., 0]).astype(np.int64).ravel()
        y = np.floor(points[..., 1]).astype(np.int64).ravel()
        inside = (x >= 0) & (x < width) & (y >= 0) & (y < height)
        image[y[inside], x[inside]] = colour


def _normalised(value: np.ndarray, mask: np.ndarray) -> np.ndarray:
    out = np.zeros(value.shape)
    if mask.any():
        low, high = float(value[mask].min()), float(value[mask].max())
        out[mask] = (value[mask] - low) / (high - low) if high > low else 0.5
    return out


def study_pipeline(
    scene: Scene, settings: RenderSettings, frames: int = 7, picture_tessellation: int = 12
) -> PipelineStudy:
    """Time ``frames`` frames of ``scene`` (after a warm-up) stage by stage, count what the stages
    do at ``settings`` and draw the stage pictures at ``picture_tessellation`` (coarse, so that
    the triangles are visible); ``scene`` should be seen by a camera that clips
    (:func:`clipping_camera`)."""
    render(scene, settings)
    timed = [render(scene, settings) for _ in range(frames)]
    names = [n for n, _ in LECTURE_STAGES]
    stages = []
    for stage, words in LECTURE_STAGES:
        values = [float(f.timings.get(stage, 0.0)) for f in timed]
        centre = statistics.median(values)
        stages.append((stage, words, centre, 1.4826 * statistics.median(abs(v - centre) for v in values)))
    others = [float(sum(v for k, v in f.timings.items() if k not in names)) for f in timed]
    if max(others) > 0:
        stages.append(("other", "other stages", statistics.median(others), 0.0))
    frame = statistics.median(float(sum(f.timings.values())) for f in timed)
    image = timed[-1]
    camera = scene.camera
    counts = _counts(scene, settings)
    coarse = settings.replace(tessellation=picture_tessellation)
    pictures = _pictures(scene, coarse, render(scene, coarse))
    depth = np.asarray(image.depth, np.float64)
    covered = np.isfinite(depth)
    near, far = float(camera.near), float(camera.far)
    z = np.where(covered, far / (far - near) * (1.0 - near / np.where(covered, depth, 1.0)), 1.0)
    z_img = np.repeat(_normalised(z, covered)[..., None], 3, axis=2)
    d_img = np.repeat(_normalised(depth, covered)[..., None], 3, axis=2)
    d_far = float(depth[covered].max()) if covered.any() else 1.0
    step = depth_step(d_far, near, far)
    fighting = []
    for factor in (4.0, 0.25):
        twin = z_fighting_scene(scene, d_far, factor * step)
        picture = render(twin, settings.replace(shading="flat"))
        seen = picture.shape_id[picture.shape_id >= 0]
        fighting.append((factor, float(np.mean(seen == 0)) if seen.size else 0.0))
        pictures[f"z_fighting_{factor:g}"] = np.asarray(picture.radiance, np.float64)
    return PipelineStudy(
        scene.name,
        (camera.width, camera.height),
        settings.tessellation,
        frame,
        frames,
        tuple(stages),
        counts,
        (float(depth[covered].min()) if covered.any() else 0.0, d_far),
        step,
        tuple(fighting),
        {
            "frame": np.asarray(image.radiance, np.float64),
            **pictures,
            "depth_buffer": z_img,
            "view_depth": d_img,
        },
    )


def _stages_run(scene: Scene, settings: RenderSettings) -> dict[str, Any]:
    """The pipeline's stages 1-6.2 run one by one (the stage functions of ``localillum``)."""
    camera = scene.camera
    world = build_world(scene, settings)
    eye = camera_position(camera)
    clip = to_clip(world.p_world, camera)
    front = facing(world.p_world, world.faces, eye)
    kept = cull_mask(front, world.materials.two_sided[world.face_material], settings.culling)
    clipped = clip_triangles(clip.p_clip, world.faces, np.flatnonzero(kept))
    cut = ~np.all(np.abs(clipped.weights - np.eye(3)) == 0, axis=(1, 2))
    screen = to_raster(clipped.p_clip, clipped.source_face, clipped.weights, camera)
    fragments = rasterize(screen, camera.width, camera.height, threads=settings.threads)
    return {
        "world": world,
        "eye": eye,
        "clip": clip,
        "front": front,
        "kept": kept,
        "clipped": clipped,
        "cut": cut,
        "screen": screen,
        "fragments": fragments,
    }


def _counts(scene: Scene, settings: RenderSettings) -> dict[str, int]:
    run = _stages_run(scene, settings)
    kept, clipped, cut = run["kept"], run["clipped"], run["cut"]
    return {
        "triangles": int(run["world"].faces.shape[0]),
        "back_facing": int((~run["front"]).sum()),
        "kept_after_culling": int(kept.sum()),
        "after_clipping": int(clipped.p_clip.shape[0]),
        "faces_cut": int(np.unique(clipped.source_face[cut]).size),
        "triangles_from_cuts": int(cut.sum()),
        "dropped_outside": int(kept.sum() - np.unique(clipped.source_face).size),
        "fragments": int(run["fragments"].pixel.size),
    }


def _pictures(scene: Scene, settings: RenderSettings, image: Any) -> dict[str, np.ndarray]:
    """The wireframe, back-face and clipped-polygon pictures (module docstring) of ``settings``."""
    camera = scene.camera
    run = _stages_run(scene, settings)
    world, eye, front, fragments = run["world"], run["eye"], run["front"], run["fragments"]
    shown = np.clip(np.asarray(image.radiance, np.float64), 0.0, None)
    shown = shown / (1.0 + shown)  # a display range for the overlays (Reinhard)
    wire = 0.35 * shown
    _lines(wire, run["screen"].xy_raster, (1.0, 1.0, 1.0))
    clipped_img = shown.copy()
    rows, cols = np.divmod(fragments.pixel, camera.width)
    mark = run["cut"][fragments.clipped]
    clipped_img[rows[mark], cols[mark]] = 0.4 * clipped_img[rows[mark], cols[mark]] + 0.6 * np.array(
        [1.0, 0.9, 0.0]
    )
    back = np.zeros_like(shown)
    back_ids = np.flatnonzero(~front)
    if back_ids.size:
        back_clipped = clip_triangles(run["clip"].p_clip, world.faces, back_ids)
        back_screen = to_raster(back_clipped.p_clip, back_clipped.source_face, back_clipped.weights, camera)
        back_fragments = rasterize(back_screen, camera.width, camera.height, threads=settings.threads)
        shade = _face_shade(world.p_world, world.faces, eye)[back_fragments.face]
        r, c = np.divmod(back_fragments.pixel, camera.width)
        back[r, c] = (0.25 + 0.75 * shade)[:, None] * np.array([1.0, 0.25, 0.2])
    return {"wireframe": wire, "back_faces": back, "clipped": clipped_img}
