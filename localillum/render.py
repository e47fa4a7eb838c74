"""The empirical renderer: the lecture's polygon pipeline, one stage per line of :func:`render`."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .camera import camera_position, world_from_raster
from .clipping import clip_triangles
from .culling import cull_mask, facing
from .database import WorldGeometry, build_world
from .display import RadianceDisplay
from .framebuffer import FrameBuffer, box_downsample
from .lights import expand_lights
from .projection import to_clip, to_raster
from .radiosity.patches import patch_world
from .scanline import scanline_weights
from .radiosity.precompute import Baked, precompute, solution_key
from .radiosity.storage import gouraud_lookup, lightmap_lookup
from .rasterizer import rasterize
from .scene import Camera, Scene
from .settings import RenderSettings
from .shading import ShadingContext, shade
from .shadows import build_shadowing

__all__ = ["Image", "render"]


@dataclass(frozen=True)
class Image(RadianceDisplay):
    """A rendered frame and its geometry buffers (H x W pixels, row 0 at the top).

    radiance: (H, W, 3) float32 linear RGB radiance [W m^-2 sr^-1]; background where empty.
    depth: (H, W) float32 view depth d = -z_view [scene units], +inf where empty.
    normal: (H, W, 3) float32 unit world-frame shading normal, 0 where empty (and everywhere when
        ``settings.aovs`` is off for flat/Gouraud shading).
    face: (H, W) int32 index into ``world.faces`` (the world face seen), -1 where empty.
    shape_id: (H, W) int32 surface id: index into ``scene.shapes``, or ``len(scene.shapes) + k``
        for the k-th area light's emitter; -1 where empty.
    timings: seconds per pipeline stage (not part of the image; excluded from equality).
    """

    radiance: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    face: np.ndarray
    shape_id: np.ndarray
    settings: RenderSettings
    scene_hash: str
    triangle_count: int
    timings: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def coverage(self) -> np.ndarray:
        """(H, W) bool: pixels covered by a surface."""
        return self.face >= 0


class _Clock:
    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, name: str) -> float:
        now = time.perf_counter()
        self.timings[name] = elapsed = now - self._last
        self._last = now
        return elapsed


def render(scene: Scene, settings: RenderSettings | None = None,
           world: WorldGeometry | None = None, radiosity: Baked | None = None) -> Image:
    """Render ``scene`` with the empirical pipeline.

    world: pass a prebuilt :func:`~localillum.database.build_world` result to skip stage 1 (it
    must have been built with the same tessellation/normal settings).
    With ``settings.samples_per_pixel`` = n^2 > 1 the pipeline runs on the n x n stratified
    sample grid of each pixel (the pixel centres of an (n H, n W) frame of the same camera) and
    :func:`~localillum.framebuffer.box_downsample` box-filters the radiance and keeps the sample
    nearest the centre for depth, normal and ids.
    radiosity: with ``settings.indirect`` != "none", the precomputed solution to display
    (``localillum.radiosity.precompute.load_or_precompute`` caches it by content); computed here,
    uncached, when None. Its world replaces ``world``: "vertex" draws the patch mesh (then
    ``Image.face`` indexes the patch faces). A solution made for another scene or other solver
    settings is refused (its key must be ``solution_key(scene, settings)``).
    """
    settings = settings or RenderSettings()
    clock = _Clock()
    # 1. extract polygons from the scene database, transform to world coordinates
    if settings.indirect != "none":
        if radiosity is None:
            radiosity = precompute(scene, settings, world=world)
        elif radiosity.key != solution_key(scene, settings):
            raise ValueError("render: the radiosity solution was computed for another scene or other "
                             "solver settings (localillum.radiosity.precompute.SOLUTION_SETTINGS)")
        world = radiosity.world if settings.indirect == "lightmap" else patch_world(radiosity.patches,
                                                                                     radiosity.world)
    world = world if world is not None else build_world(scene, settings)
    clock.lap("database")
    n = settings.samples_per_side
    camera = scene.camera
    if n > 1:
        camera = dataclasses.replace(camera, width=camera.width * n, height=camera.height * n)
    arrays = _render_frame(scene, camera, settings, world, clock, radiosity)
    if n > 1:
        arrays = box_downsample(arrays, n)
        clock.lap("downsample")
    return Image(**arrays, settings=settings, scene_hash=scene.content_hash(),
                 triangle_count=world.triangle_count, timings=clock.timings)


def _render_frame(scene: Scene, camera: Camera, settings: RenderSettings, world: WorldGeometry,
                  clock: _Clock, radiosity: Baked | None = None) -> dict[str, np.ndarray]:
    """Stages 2-6 for one camera (one sample per pixel): the dense (H, W, ...) buffers."""
    eye = camera_position(camera)
    # 2. transform to VRC (view) and clip coordinates
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite vertices are dropped in 4.
        vertices = to_clip(world.p_world, camera)
        clock.lap("transform")
        # 3. backface culling
        front = facing(world.p_world, world.faces, eye)
    keep = cull_mask(front, world.materials.two_sided[world.face_material], settings.culling)
    clock.lap("culling")
    # 4. clip against the view volume in homogeneous coordinates
    clipped = clip_triangles(vertices.p_clip, world.faces, np.flatnonzero(keep))
    clock.lap("clipping")
    # 5. perspective projection and viewport
    screen = to_raster(clipped.p_clip, clipped.source_face, clipped.weights, camera)
    clock.lap("projection")
    # 6.1-6.2 rasterize with a z-buffer
    fragments = rasterize(screen, camera.width, camera.height,
                          perspective=settings.interpolation == "perspective",
                          max_fragments=settings.max_fragments, threads=settings.threads)
    clock.lap("rasterization")
    # 6.2b the lecture's scan-line interpolation of quads kept whole (edge-then-span)
    quads = scanline_weights(fragments, world, camera) if settings.interpolation == "scanline" else None
    if quads is not None:
        clock.lap("scanline")
    ambient = scene.ambient
    indirect = None
    if radiosity is not None:
        # Radiosity holds the diffuse light (direct, shadowed, and interreflected): the local
        # model keeps only its view-dependent specular term (k_d = k_a = 0, no ambient light),
        # with the same shadowing as the local model (a shadowed light gives no highlight).
        lookup = gouraud_lookup(radiosity.vertex, fragments.face, fragments.bary) \
            if settings.indirect == "vertex" else lightmap_lookup(radiosity.lightmap, fragments.face,
                                                                   fragments.bary)
        indirect = lookup * front[fragments.face][:, None]  # one-sided patches: front only
        materials = replace(world.materials, k_d=np.zeros_like(world.materials.k_d),
                            k_a=np.zeros_like(world.materials.k_a))
        world, ambient = replace(world, materials=materials), np.zeros(3)
    target = FrameBuffer.allocate(fragments, world, front, scene.background, scene.depth_cue,
                                  indirect=indirect)
    clock.lap("output")
    # 6.3a shadows: per-light visibility (shadow maps or vertex ray casts), when asked for
    lights = expand_lights(scene, settings)
    shadowing = build_shadowing(world, lights, settings, np.unique(fragments.face))
    clock.lap("shadows")
    # 6.3 shading (flat, Gouraud, Phong) with the illumination model, fused with emission,
    # 6.4 depth cueing and the scatter into the frame buffer
    context = ShadingContext(world, lights, ambient, eye, -camera.forward, front, settings,
                             world_from_raster(camera), camera.width, shadowing, quads)
    shade(fragments, context, target)
    clock.lap("shading")
    return target.arrays()
