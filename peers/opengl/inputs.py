"""The NumPy-side inputs of a GL frame: what ``localillum.render`` decides before it shades.

GL draws the same arrays as the rasterizer, so wherever ``localillum.render`` makes a decision
from its own data, the peer takes the decision from the same code instead of inventing another:

* the sub-pixel sample layout of ``samples_per_pixel`` (``frame_layout``): n x n samples drawn
  as m x m frames of k-times size, shifted by ((a + 1/2) / m - 1/2) frame pixels;
* the faces the camera sees (``camera_faces``): the z-buffered NumPy rasterization of the same
  frame (``localillum.rasterizer``), to which ``shadows.build_shadowing`` fits a directional
  light's map and from which it skips unreached cube faces, and whose vertices get vertex
  visibility; with several frames the faces that survive clipping, as ``render._clip``;
* the shadow-map matrices (``localillum.shadow_frames``) and the vertex visibility table
  (``localillum.shadows.build_shadowing``, vertex mode, the same call ``render`` makes);
* Gouraud's owner face per vertex (the face whose normal a vertex's shadow-map lookup uses).

None of this is timed as part of a GL frame (it is ``timings["precompute"]``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from localillum.camera import camera_position
from localillum.clipping import ClippedTriangles, clip_triangles
from localillum.culling import cull_mask, facing
from localillum.database import WorldGeometry
from localillum.projection import to_clip, to_raster
from localillum.rasterizer import rasterize
from localillum.scene import Camera, Light
from localillum.settings import RenderSettings
from localillum.shadow_frames import ShadowFrames, shadowing_frames
from localillum.shadows import build_shadowing

__all__ = [
    "FRAME_SAMPLES",
    "FrameLayout",
    "ShadowInputs",
    "camera_faces",
    "clip_world",
    "frame_layout",
    "gouraud_owners",
    "shadow_inputs",
]

#: ``localillum.render._FRAME_SAMPLES``: samples a supersampled frame may hold (unless the 1-spp
#: frame is larger). Equal to the renderer's (``tests/peers/test_gl_inputs.py``).
FRAME_SAMPLES = 1 << 22


@dataclass(frozen=True)
class FrameLayout:
    """n x n samples per pixel as m x m frames of (k H, k W) pixels (n = m k), in the renderer's
    order (b outer, a inner); offsets in frame pixels; centre: the frame index whose sample
    (k // 2, k // 2) of each k x k block is the sample ids and depth are taken from."""

    n: int
    k: int
    m: int
    offsets: tuple[tuple[float, float], ...]
    centre: int


def frame_layout(settings: RenderSettings, width: int, height: int) -> FrameLayout:
    """The sample frames of ``localillum.render`` for an image of width x height pixels."""
    n = settings.samples_per_side
    pixels = width * height
    limit = max(pixels, FRAME_SAMPLES)
    k = max(k for k in range(1, n + 1) if n % k == 0 and k * k * pixels <= limit) if n > 1 else 1
    m = n // k
    offsets = tuple(((a + 0.5) / m - 0.5, (b + 0.5) / m - 0.5) for b in range(m) for a in range(m))
    centre = (n // 2) % m
    return FrameLayout(n, k, m, offsets, centre * m + centre)


def clip_world(
    camera: Camera, settings: RenderSettings, world: WorldGeometry
) -> tuple[ClippedTriangles, np.ndarray]:
    """Stages 2-4 of ``localillum.render``: the clipped triangles and the (F,) front-facing mask."""
    eye = camera_position(camera)
    with np.errstate(invalid="ignore", over="ignore"):
        vertices = to_clip(world.p_world, camera)
        front = facing(world.p_world, world.faces, eye)
    keep = cull_mask(front, world.materials.two_sided[world.face_material], settings.culling)
    return clip_triangles(vertices.p_clip, world.faces, np.flatnonzero(keep)), front


def _used(ids: np.ndarray, size: int) -> np.ndarray:
    seen = np.zeros(size, dtype=bool)
    seen[ids] = True
    return np.flatnonzero(seen)


def camera_faces(
    camera: Camera,
    settings: RenderSettings,
    world: WorldGeometry,
    clipped: ClippedTriangles,
    offset: tuple[float, float],
    frame_camera: Camera,
) -> np.ndarray:
    """(K,) int64 sorted world faces the NumPy rasterizer sees in one sample frame."""
    screen = to_raster(clipped.p_clip, clipped.source_face, clipped.weights, frame_camera, offset)
    fragments = rasterize(
        screen,
        frame_camera.width,
        frame_camera.height,
        perspective=settings.interpolation == "perspective",
        max_fragments=settings.max_fragments,
        threads=settings.threads,
    )
    return _used(fragments.face, world.faces.shape[0])


def gouraud_owners(world: WorldGeometry, faces: np.ndarray) -> np.ndarray:
    """(V,) int64 the world face each vertex is lit as by ``shading.shade_gouraud`` when the
    faces ``faces`` (sorted) are seen: the same scatter (a later face overwrites an earlier one);
    -1 for vertices of no seen face."""
    owner = np.full(world.p_world.shape[0], -1, dtype=np.int64)
    corners = world.faces[faces]
    vertices, inverse = np.unique(corners.reshape(-1), return_inverse=True)
    scattered = np.zeros(vertices.shape[0], dtype=np.int64)
    scattered[inverse] = np.repeat(faces, 3)
    owner[vertices] = scattered
    return owner


@dataclass(frozen=True, eq=False)
class ShadowInputs:
    """What a GL frame's shadows need from NumPy (``settings.shadows``).

    frames: per light its shadow-map views (map mode), else None. vertex_visible: (V, L) float64
    vertex visibility (vertex mode), else None. owners: per sample frame the (V,) owner faces of
    Gouraud's vertex lookups (map mode with Gouraud), else None. faces: per sample frame the
    faces the camera sees.
    """

    frames: tuple[ShadowFrames, ...] | None
    vertex_visible: np.ndarray | None
    owners: tuple[np.ndarray, ...] | None
    faces: tuple[np.ndarray, ...]


def shadow_inputs(
    camera: Camera,
    settings: RenderSettings,
    world: WorldGeometry,
    lights: tuple[Light, ...],
    layout: FrameLayout,
    stored_visibility: bool,
) -> ShadowInputs:
    """The shadow inputs ``localillum.render`` builds for this camera (no shadow pass when
    ``settings.shadows`` is "none" or static lighting stored its vertex visibility)."""
    if settings.shadows == "none" or stored_visibility:
        return ShadowInputs(None, None, None, ())
    clipped, _ = clip_world(camera, settings, world)
    frame_camera = dataclasses.replace(camera, width=camera.width * layout.k, height=camera.height * layout.k)
    need_frames = layout.m == 1 or (settings.shadows == "map" and settings.shading == "gouraud")
    per_frame = (
        tuple(
            camera_faces(camera, settings, world, clipped, offset, frame_camera) for offset in layout.offsets
        )
        if need_frames
        else ()
    )
    receivers = per_frame[0] if layout.m == 1 else _used(clipped.source_face, world.faces.shape[0])
    if settings.shadows == "vertex":
        shadowing = build_shadowing(world, lights, settings, receivers)
        assert shadowing is not None
        assert shadowing.vertex_visible is not None
        return ShadowInputs(None, np.asarray(shadowing.vertex_visible), None, per_frame)
    frames = shadowing_frames(world, lights, settings, receivers)
    owners = None
    if settings.shading == "gouraud":
        owners = tuple(gouraud_owners(world, faces) for faces in per_frame)
    return ShadowInputs(frames, None, owners, per_frame)
