"""The empirical renderer: the lecture's polygon pipeline, one stage per line of :func:`render`."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .camera import camera_position, world_from_raster
from .clipping import ClippedTriangles, clip_triangles
from .culling import cull_mask, facing
from .database import WorldGeometry, build_world
from .display import RadianceDisplay
from .environment import EnvironmentMap, add_environment, environment_maps
from .framebuffer import FrameBuffer, box_downsample
from .frozen import lock_arrays
from .latlong import seen_behind
from .lights import expand_lights
from .projection import to_clip, to_raster
from .radiosity.patches import patch_world
from .radiosity.precompute import Baked, precompute, solution_key
from .radiosity.storage import gouraud_lookup, lightmap_lookup
from .rasterizer import Fragments, rasterize
from .scanline import scanline_weights
from .scene import LIGHTING_MODES, Camera, Scene
from .settings import RenderSettings
from .shading import ShadingContext, shade
from .shadows import Shadowing, build_shadowing, lights_reach
from .static_lighting import StaticLighting, precompute_static_lighting

__all__ = ["Image", "render"]


@dataclass(frozen=True, eq=False)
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

    Arrays are read-only. Equality (``==``) is bitwise equality of the five arrays (shape, dtype
    and bytes) and equality of the settings, scene hash and triangle count; ``timings`` is ignored.
    """

    radiance: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    face: np.ndarray
    shape_id: np.ndarray
    settings: RenderSettings
    scene_hash: str
    triangle_count: int
    timings: dict[str, float] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Image):
            return NotImplemented
        arrays = ("radiance", "depth", "normal", "face", "shape_id")
        same_arrays = all(
            mine.shape == theirs.shape and mine.dtype == theirs.dtype and mine.tobytes() == theirs.tobytes()
            for mine, theirs in ((getattr(self, a), getattr(other, a)) for a in arrays)
        )
        return (
            same_arrays
            and self.settings == other.settings
            and self.scene_hash == other.scene_hash
            and self.triangle_count == other.triangle_count
        )

    @property
    def coverage(self) -> np.ndarray:
        """(H, W) bool: pixels covered by a surface."""
        return self.face >= 0


class _Clock:
    """Seconds per stage; a stage run several times (once per sub-pixel sample) adds up."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._last = time.perf_counter()

    def lap(self, name: str) -> float:
        now = time.perf_counter()
        elapsed = now - self._last
        self.timings[name] = self.timings.get(name, 0.0) + elapsed
        self._last = now
        return elapsed


@dataclass(frozen=True)
class _Clipped:
    """Stages 2-4, which do not depend on the sub-pixel sample position: the clipped triangles,
    the (F,) bool front-facing mask and the shadowing built for them."""

    clipped: ClippedTriangles
    front: np.ndarray
    shadowing: Shadowing | None


def render(
    scene: Scene,
    settings: RenderSettings | None = None,
    world: WorldGeometry | None = None,
    static: StaticLighting | None = None,
    radiosity: Baked | None = None,
) -> Image:
    """Render ``scene`` with the empirical pipeline.

    world: pass a prebuilt :func:`~localillum.database.build_world` result to skip stage 1 (it
    must have been built with the same tessellation/normal settings).
    static: precomputed static lighting (the lecture's optimisation 8,
    :func:`~localillum.static_lighting.precompute_static_lighting` of this scene and settings; the
    camera may differ): its world is used (stage 1 is skipped), ambient + diffuse come from its
    vertex colours and only the view-dependent specular term is evaluated per frame; its vertex
    visibility replaces the per-frame shadow pass. None: full lighting per frame.
    radiosity: with ``settings.indirect`` != "none", the precomputed solution to display
    (``localillum.radiosity.precompute.load_or_precompute`` caches it by content); computed here,
    uncached, when None. Its world replaces ``world``: "vertex" draws the patch mesh (then
    ``Image.face`` indexes the patch faces). A solution made for another scene or other solver
    settings is refused (its key must be ``solution_key(scene, settings)``).
    Shadows (``settings.shadows``) are built only where a lit term can change: with radiosity
    the lights add only the specular term, so where every material seen has k_s = 0 the frame
    has no shadow pass (:func:`~localillum.shadows.lights_reach`; the image is the same bits).
    With ``settings.samples_per_pixel`` = n^2 > 1, the n x n stratified samples
    (i + (a + 1/2) / n, j + (b + 1/2) / n) are drawn as m x m frames of (k H, k W) pixels, n = m k:
    frame (a_m, b_m) is the k-fold camera shifted by ((a_m + 1/2) / m - 1/2, ...) of its pixels
    (``projection.to_raster``'s offset), so its pixel centres are the samples a = k_index m + a_m.
    :func:`~localillum.framebuffer.box_downsample` box-filters each frame; the radiance is the mean
    over frames, summed in float64 in a fixed order; depth, normal and ids are those of sample
    (n // 2, n // 2), the pixel centre itself for odd n. k is the largest divisor of n whose frame
    holds at most max(H W, 2^22) samples (``_samples_per_frame_side``): small images are one
    frame (per-frame overhead paid once), large ones stay within a 1-spp-sized frame's memory.
    """
    settings = settings or RenderSettings()
    clock = _Clock()
    # 1. extract polygons from the scene database, transform to world coordinates
    world, radiosity = _precomputed_world(scene, settings, world, static, radiosity)
    world = world if world is not None else build_world(scene, settings)
    clock.lap("database")
    camera = scene.camera
    n = settings.samples_per_side
    k = _samples_per_frame_side(n, camera.width * camera.height)
    m = n // k
    prepared = _clip(scene, camera, settings, world, m * m, clock, static_shadows=static is not None)
    maps = environment_maps(scene, settings, world, render)  # the faces are frames of this pipeline
    if maps:
        clock.lap("environment")
    if n == 1:
        arrays = _render_sample(
            scene, camera, settings, world, prepared, (0.0, 0.0), clock, static, radiosity, maps
        )
    else:
        frame_camera = dataclasses.replace(camera, width=camera.width * k, height=camera.height * k)
        total = np.zeros((camera.height, camera.width, 3))
        centre = (n // 2) % m  # sample n // 2 = in-frame k // 2 (box_downsample's) of frame centre
        for b in range(m):
            for a in range(m):
                offset = ((a + 0.5) / m - 0.5, (b + 0.5) / m - 0.5)  # in frame pixels; 0 if m = 1
                sample = _render_sample(
                    scene, frame_camera, settings, world, prepared, offset, clock, static, radiosity, maps
                )
                reduced = box_downsample(sample, k)
                total += reduced["radiance"]
                if a == centre and b == centre:
                    arrays = reduced
                clock.lap("downsample")
        if m > 1:
            total /= m * m
            arrays["radiance"] = total.astype(np.float32)
    return Image(
        **arrays,
        settings=settings,
        scene_hash=scene.content_hash(),
        triangle_count=world.triangle_count,
        timings=clock.timings,
    )


def _precomputed_world(
    scene: Scene,
    settings: RenderSettings,
    world: WorldGeometry | None,
    static: StaticLighting | None,
    radiosity: Baked | None,
) -> tuple[WorldGeometry | None, Baked | None]:
    """The world of a precomputed lighting (static vertex colours or radiosity), checked against
    the scene and settings, and the radiosity solution to display (computed when not given)."""
    if static is not None:
        static.check(scene, settings)
        if world is not None and world is not static.world:
            raise ValueError("render: pass either world or static (which carries its world), not both")
        world = static.world
    if settings.indirect == "none":
        return world, None
    if static is not None:
        raise ValueError(
            "render: static lighting and radiosity both replace the diffuse term; pass one of them"
        )
    if radiosity is None:
        radiosity = precompute(scene, settings, world=world)
    elif radiosity.key != solution_key(scene, settings):
        raise ValueError(
            "render: the radiosity solution was computed for another scene or other "
            "solver settings (localillum.radiosity.precompute.SOLUTION_SETTINGS)"
        )
    if settings.indirect == "lightmap":
        return radiosity.world, radiosity
    return patch_world(radiosity.patches, radiosity.world), radiosity


def _radiosity_terms(
    world: WorldGeometry, fragments: Fragments, front: np.ndarray, settings: RenderSettings, radiosity: Baked
) -> tuple[WorldGeometry, np.ndarray]:
    """The world with k_d = k_a = 0 and the (P, 3) stored radiosity of each fragment.

    Radiosity holds the diffuse light (direct, shadowed, and interreflected): the local model keeps
    only its view-dependent specular term, with the same shadowing as the local model (a shadowed
    light gives no highlight), and no ambient light."""
    if settings.indirect == "vertex":
        lookup = gouraud_lookup(radiosity.vertex, fragments.face, fragments.bary)
    else:
        lookup = lightmap_lookup(radiosity.lightmap, fragments.face, fragments.bary)
    indirect = lookup * front[fragments.face][:, None]  # one-sided patches: front only
    materials = replace(
        world.materials, k_d=np.zeros_like(world.materials.k_d), k_a=np.zeros_like(world.materials.k_a)
    )
    return replace(world, materials=materials), indirect


#: Samples a supersampled frame may hold (unless the 1-spp frame is larger): about 0.5 GiB of
#: fragments and buffers; above it the samples are split over several frames.
_FRAME_SAMPLES = 1 << 22


def _samples_per_frame_side(n: int, pixels: int) -> int:
    """k: the largest divisor of n with k^2 pixels <= max(pixels, _FRAME_SAMPLES)."""
    limit = max(pixels, _FRAME_SAMPLES)
    return max(k for k in range(1, n + 1) if n % k == 0 and k * k * pixels <= limit) if n > 1 else 1


def _clip(
    scene: Scene,
    camera: Camera,
    settings: RenderSettings,
    world: WorldGeometry,
    frames: int,
    clock: _Clock,
    static_shadows: bool = False,
) -> _Clipped:
    """Stages 2-4, once per image; with several sample frames also the shadowing."""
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
    shadowing = None
    if frames > 1 and settings.shadows != "none" and not static_shadows:
        # One shadowing for all samples, fitted to every face that survived clipping (a superset
        # of the faces any sample sees), instead of n^2 shadow-map renders; none where no lit
        # term can change (radiosity replaces the lights' diffuse term: only k_s counts).
        faces = _used(clipped.source_face, world.faces.shape[0])
        if lights_reach(world, faces, diffuse=settings.indirect == "none"):
            shadowing = build_shadowing(world, expand_lights(scene, settings), settings, faces)
            clock.lap("shadows")
    return _Clipped(clipped, front, shadowing)


def _used(ids: np.ndarray, size: int) -> np.ndarray:
    """The sorted distinct values of ``ids`` (in range(size)): a mask, O(len(ids) + size)."""
    seen = np.zeros(size, dtype=bool)
    seen[ids] = True
    return np.flatnonzero(seen)


def _render_sample(
    scene: Scene,
    camera: Camera,
    settings: RenderSettings,
    world: WorldGeometry,
    prepared: _Clipped,
    offset: tuple[float, float],
    clock: _Clock,
    static: StaticLighting | None = None,
    radiosity: Baked | None = None,
    maps: dict[int, EnvironmentMap] | None = None,
) -> dict[str, np.ndarray]:
    """Stages 5-6 for one sample position: the dense (H, W, ...) buffers."""
    clipped, front = prepared.clipped, prepared.front
    # 5. perspective projection and viewport
    screen = to_raster(clipped.p_clip, clipped.source_face, clipped.weights, camera, offset)
    clock.lap("projection")
    # 6.1-6.2 rasterize with a z-buffer
    fragments = rasterize(
        screen,
        camera.width,
        camera.height,
        perspective=settings.interpolation == "perspective",
        max_fragments=settings.max_fragments,
        threads=settings.threads,
    )
    clock.lap("rasterization")
    # 6.2b the lecture's scan-line interpolation of quads kept whole (edge-then-span)
    quads = scanline_weights(fragments, world, camera) if settings.interpolation == "scanline" else None
    if quads is not None:
        clock.lap("scanline")
    ambient = scene.ambient
    indirect = None
    if radiosity is not None:
        world, indirect = _radiosity_terms(world, fragments, front, settings, radiosity)
        ambient = np.zeros(3)
    target = FrameBuffer.allocate(
        fragments, world, front, scene.background, scene.depth_cue, indirect=indirect
    )
    clock.lap("output")
    # 6.3a shadows: per-light visibility (shadow maps or vertex ray casts), when asked for;
    # static lighting stored its vertex visibility once
    lights = expand_lights(scene, settings)
    shadowing = prepared.shadowing
    if shadowing is None and settings.shadows != "none" and static is None:
        # Static lighting stored its vertex visibility. No pass where no lit term can change
        # (radiosity's world has k_d = 0: with k_s = 0 too, the lights add exact zeros).
        seen = _used(fragments.face, world.faces.shape[0])
        if lights_reach(world, seen):
            shadowing = build_shadowing(world, lights, settings, seen)  # fitted to the faces seen
            clock.lap("shadows")
    # 6.3b the lecture's optimisation 1: colours of "baked" materials computed at their vertices
    bake = static
    codes = world.materials.lighting_codes()
    if bake is None and np.any(codes == LIGHTING_MODES.index("baked")):
        visible = _used(fragments.face, world.faces.shape[0])
        baked_faces = visible[codes[world.face_material[visible]] == LIGHTING_MODES.index("baked")]
        # Shadow maps are view-bound: baked colours take the vertex visibility instead.
        bake_settings = settings if settings.shadows != "map" else settings.replace(shadows="vertex")
        bake = precompute_static_lighting(scene, bake_settings, world, np.unique(world.faces[baked_faces]))
        clock.lap("bake")
    # 6.3 shading (flat, Gouraud, Phong) with the illumination model, fused with emission,
    # 6.4 depth cueing and the scatter into the frame buffer
    to_world = world_from_raster(camera)
    if offset != (0.0, 0.0):  # the shaders' pixel centre (x + 1/2, y + 1/2) is the sample's
        to_world = to_world @ np.array([[1.0, 0.0, offset[0]], [0.0, 1.0, offset[1]], [0.0, 0.0, 1.0]])
    context = ShadingContext(
        world,
        lights,
        ambient,
        camera_position(camera),
        -camera.forward,
        front,
        settings,
        to_world,
        camera.width,
        shadowing,
        static=static,
        bake=bake,
        quads=quads,
    )
    shade(fragments, context, target)
    clock.lap("shading")
    # 6.5 environment mapping: mirrors add k_m L_env(r) from their cube maps (localillum.environment)
    if maps:
        add_environment(target.radiance, fragments, world, front, maps, camera, settings, scene.depth_cue)
        clock.lap("environment")
    # 6.6 a visible environment map behind everything, along each empty pixel's ray (localillum.latlong)
    env = scene.environment
    if env is not None and env.visible:
        empty = np.flatnonzero(target.face < 0)
        if empty.size:
            seen = seen_behind(env.texels, env.scale, env.world_from_map, to_world, camera.width, empty)
            target.radiance[empty] = seen.astype(np.float32)
        clock.lap("background")
    return target.arrays()
