"""The empirical renderer: the lecture's polygon pipeline, one stage per line of :func:`render`."""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .camera import camera_position, world_from_raster
from .clipping import clip_triangles
from .culling import cull_mask, facing
from .database import WorldGeometry, build_world
from .display import RadianceDisplay
from .illumination import depth_cue
from .lights import expand_lights
from .parallel import CHUNK, for_chunks
from .projection import to_clip, to_raster
from .rasterizer import Fragments, rasterize
from .scene import Scene
from .settings import RenderSettings
from .shading import ShadingContext, shade

__all__ = ["Image", "render"]


@dataclass(frozen=True)
class Image(RadianceDisplay):
    """A rendered frame and its geometry buffers (H x W pixels, row 0 at the top).

    radiance: (H, W, 3) float32 linear RGB radiance [W m^-2 sr^-1]; background where empty.
    depth: (H, W) float32 view depth d = -z_view [scene units], +inf where empty.
    normal: (H, W, 3) float32 unit world-frame shading normal, 0 where empty (and everywhere when
        ``settings.aovs`` is off for flat/Gouraud shading).
    triangle: (H, W) int32 index into ``world.faces``, -1 where empty.
    shape: (H, W) int32 index into ``scene.shapes``, -1 where empty.
    timings: seconds per pipeline stage (not part of the image; excluded from equality).
    """

    radiance: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    triangle: np.ndarray
    shape: np.ndarray
    settings: RenderSettings
    scene_hash: str
    triangle_count: int
    timings: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def coverage(self) -> np.ndarray:
        """(H, W) bool: pixels covered by a surface."""
        return self.triangle >= 0


class _Clock:
    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = now - self._last
        self._last = now


def render(scene: Scene, settings: RenderSettings | None = None,
           world: WorldGeometry | None = None) -> Image:
    """Render ``scene`` with the empirical pipeline.

    world: pass a prebuilt :func:`~localillum.database.build_world` result to skip stage 1 (it
    must have been built with the same tessellation/normal settings).
    """
    settings = settings or RenderSettings()
    camera = scene.camera
    clock = _Clock()
    eye = camera_position(camera)
    # 1. extract polygons from the scene database, transform to world coordinates
    world = world if world is not None else build_world(scene, settings)
    clock.lap("database")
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
    # 6.3 shading (flat, Gouraud, Phong) with the illumination model
    forward = camera.forward
    context = ShadingContext(world, expand_lights(scene, settings), scene.ambient, eye, -forward,
                             front, settings, world_from_raster(camera), camera.width)
    shaded = shade(fragments, context)
    L = shaded.L
    emission = world.materials.emission
    if emission is not None:
        L = L + emission[world.face_material[fragments.face]] * front[fragments.face][:, None]
    clock.lap("shading")
    # 6.4 depth cueing (atmospheric perspective)
    if scene.depth_cue is not None:
        L = depth_cue(L, fragments.depth, scene.depth_cue)
    image = _assemble(scene, settings, world, fragments, shaded.pixel, L, shaded.n_world)
    clock.lap("output")
    return Image(**image, settings=settings, scene_hash=scene.content_hash(),
                 triangle_count=world.triangle_count, timings=clock.timings)


def _assemble(scene, settings, world, fragments: Fragments, pixel, L, n_world) -> dict:
    """Scatter the covered pixels' values into the dense output buffers (chunked, threaded)."""
    height, width = fragments.height, fragments.width
    count = height * width
    radiance = np.empty((count, 3), dtype=np.float32)
    radiance[:] = scene.background.astype(np.float32)
    normal = np.zeros((count, 3), dtype=np.float32)
    depth = np.full(count, np.inf, dtype=np.float32)
    shape = np.full(count, -1, dtype=np.int32)
    triangle = np.full(count, -1, dtype=np.int32)
    bad = np.zeros(1 + pixel.size // CHUNK, dtype=np.int64)

    def scatter(part: slice) -> None:
        where = pixel[part]
        values = L[part].astype(np.float32)  # overflow to float32 inf is caught below too
        finite = np.isfinite(values).all(axis=1)
        if not finite.all():
            bad[part.start // CHUNK] = int((~finite).sum())
            values[~finite] = 0.0
        radiance[where] = values
        if n_world is not None:
            normal[where] = n_world[part]
        depth[where] = fragments.depth[part]
        faces = fragments.face[part]
        shape[where] = world.face_shape[faces]
        triangle[where] = faces

    for_chunks(pixel.size, scatter, settings.threads)
    if bad.sum():
        # Only non-finite scene input that slipped past validation can get here (or a radiance
        # beyond float32): say so; the pixels were set to 0, never NaN/Inf.
        warnings.warn(f"render: {int(bad.sum())} pixels had non-finite radiance and were set to 0",
                      RuntimeWarning, stacklevel=3)
    return {
        "radiance": radiance.reshape(height, width, 3),
        "depth": depth.reshape(height, width),
        "normal": normal.reshape(height, width, 3),
        "triangle": triangle.reshape(height, width),
        "shape": shape.reshape(height, width),
    }
