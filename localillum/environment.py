"""Environment mapping for mirrors (the lecture's "perfect specular" reflection kind, stage 6.5).

A material with a mirror reflectance ``k_m`` adds k_m L_env(r) to its shaded radiance, where
r = 2 (n . v) n - v is the mirror direction of the unit vector v to the eye about the per-pixel
unit normal n, and L_env is looked up in a cube environment map: six 90-degree views rendered by
this project's own rasterizer from the centre of the mirror shape. The frame renderer is an
argument (:class:`FrameRenderer`; :func:`localillum.render.render` passes itself), so this stage
does not import the renderer that calls it.

What the approximation gets wrong, on purpose (the classic limits, measured by the report's
``mirror`` measure):

* The map is seen from one point, the shape's centre: it is exact only for an environment at
  infinity. Nearby objects appear in the wrong place (parallax), the more so the closer they are.
* Mirrors are left out of every map: a mirror cannot see itself or another mirror (no recursion,
  and the maps are rendered with environment mapping off).
* The shapes left out also cast no shadows in the maps (with ``shadows`` on), and what the maps
  show is the local model's image of the scene (no interreflection unless ``indirect`` is on).
* Directions that see nothing see the scene's environment map (``[environment]``,
  ``localillum.latlong``: the map's bilinear radiance along the direction of each face pixel's
  centre, drawn into the faces, so a mirror reads it filtered twice: by the map's and by the cube
  face's bilinear lookup; exact for a constant map, blurred to the face's resolution otherwise),
  or without one the ambient intensity I_a: the reference's ambient term is a constant
  environment of radiance I_a, which is what a mirror ray that escapes sees there (the
  background colour is only composited behind camera rays; the map is seen by mirrors whether or
  not it is ``visible`` to the camera, as in the reference).

Face order and orientation (OpenGL's cube-map order, each face a :class:`~localillum.scene.Camera`
with Mitsuba's look-at, so that :func:`environment_lookup` and the face renders agree exactly):
face k looks along :data:`FACE_FORWARD` [k] with up vector :data:`FACE_UP` [k] (+x, -x, +y, -y,
+z, -z), 90-degree field of view along x, N x N pixels, row 0 at the top of each face image.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from .camera import camera_position, view_from_world
from .database import WorldGeometry, build_world
from .depth_cueing import depth_cue
from .frozen import lock_arrays
from .lightview import CUBE_FACES
from .radiosity.precompute import Baked, precompute
from .rasterizer import Fragments
from .scene import Camera, DepthCue, Scene
from .settings import RenderSettings

__all__ = [
    "FACE_FORWARD",
    "FACE_UP",
    "EnvironmentMap",
    "Frame",
    "FrameRenderer",
    "add_environment",
    "environment_lookup",
    "environment_maps",
    "environment_radiance",
    "face_camera",
    "face_scene",
    "mirror_centre",
    "mirror_shapes",
    "reflect",
    "render_environment",
]

#: (6, 3) viewing direction and (6, 3) look-at up vector of each cube face, world frame: the
#: shadow cube maps' table (``localillum.lightview.CUBE_FACES``, OpenGL's order +x, -x, +y, -y, +z, -z).
FACE_FORWARD = np.array([forward for forward, _ in CUBE_FACES])
FACE_UP = np.array([up for _, up in CUBE_FACES])


@dataclass(frozen=True, eq=False)
class EnvironmentMap:
    """A cube environment map seen from ``centre_world``.

    faces: (6, N, N, 3) float32 read-only linear RGB radiance [W m^-2 sr^-1], face k the image of
        :func:`face_camera` (centre_world, k, N) (row 0 at the top, as every image here).
    centre_world: (3,) float64 read-only, world frame, scene units.
    """

    faces: np.ndarray
    centre_world: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)
        if self.faces.ndim != 4 or self.faces.shape[0] != 6 or self.faces.shape[1] != self.faces.shape[2]:
            raise ValueError(f"EnvironmentMap: expected faces (6, N, N, 3), got {self.faces.shape}")

    @property
    def resolution(self) -> int:
        return int(self.faces.shape[1])


class Frame(Protocol):
    """What the environment stage reads of a rendered frame."""

    @property
    def radiance(self) -> np.ndarray:
        """(H, W, 3) float32 linear RGB radiance, row 0 at the top."""
        ...


class FrameRenderer(Protocol):
    """A frame renderer with :func:`localillum.render.render`'s signature (the faces of a cube
    map are frames of the same pipeline)."""

    def __call__(
        self,
        scene: Scene,
        settings: RenderSettings | None = None,
        world: WorldGeometry | None = None,
        *,
        radiosity: Baked | None = None,
    ) -> Frame: ...


def face_camera(
    centre_world: np.ndarray, face: int, resolution: int, near: float = 1e-3, far: float = 1e3
) -> Camera:
    """The camera of cube face ``face`` (0..5, :data:`FACE_FORWARD` order) at ``centre_world``."""
    centre = np.asarray(centre_world, dtype=np.float64)
    return Camera(
        centre, centre + FACE_FORWARD[face], FACE_UP[face], 90.0, "x", resolution, resolution, near, far
    )


def _face_rotations() -> np.ndarray:
    """(6, 3, 3) float64: view_from_world rotation of each face camera (rows: right, up, -forward)."""
    return np.stack([view_from_world(face_camera(np.zeros(3), k, 1))[:3, :3] for k in range(6)])


def mirror_shapes(scene: Scene) -> tuple[int, ...]:
    """Indices into ``scene.shapes`` of the shapes whose material has a non-zero ``k_m``."""
    return tuple(
        i
        for i, shape in enumerate(scene.shapes)
        if (k_m := scene.materials[shape.material].k_m) is not None and np.any(k_m > 0.0)
    )


def mirror_centre(scene: Scene, index: int, world: WorldGeometry) -> np.ndarray:
    """(3,) float64 world centre of shape ``index``: a sphere's centre, else the centre of the
    bounding box of its world vertices (``world`` built from ``scene``)."""
    shape = scene.shapes[index]
    if shape.kind == "sphere" and shape.center is not None:
        centre: np.ndarray = shape.world_from_object[:3, :3] @ shape.center + shape.world_from_object[:3, 3]
        return centre
    vertices = world.p_world[np.unique(world.faces[world.face_shape == index])]
    box_centre: np.ndarray = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    return box_centre


def face_scene(scene: Scene, exclude: Collection[int]) -> Scene:
    """The scene a cube map's faces draw (also the OpenGL peer's): ``scene`` without the shapes
    ``exclude`` (the mirrors) and without depth cueing; where a face sees nothing, its environment
    map (made visible to the faces) or, without one, the ambient intensity I_a."""
    left_out = set(exclude)
    kept = tuple(shape for i, shape in enumerate(scene.shapes) if i not in left_out)
    if scene.environment is not None:
        return replace(
            scene,
            shapes=kept,
            depth_cue=None,
            background=np.zeros(3),
            environment=replace(scene.environment, visible=True),
        )
    return replace(scene, shapes=kept, depth_cue=None, background=np.asarray(scene.ambient, np.float64))


def render_environment(
    scene: Scene,
    settings: RenderSettings,
    centre_world: np.ndarray,
    exclude: Collection[int],
    render: FrameRenderer,
) -> EnvironmentMap:
    """The six faces of the cube map at ``centre_world``: ``scene`` without the shapes ``exclude``
    (the mirrors), drawn by ``render`` (:func:`localillum.render.render`) with ``settings`` but
    environment mapping off, one sample per pixel, ``environment_resolution`` pixels per side, no
    depth cueing (the main camera's cue applies to the mirror pixel) and, where a face sees
    nothing, the environment map or the ambient intensity I_a (:func:`face_scene`). near/far
    enclose every vertex of that scene."""
    centre = np.asarray(centre_world, dtype=np.float64)
    base = face_scene(scene, exclude)
    face_settings = settings.replace(environment_maps=False, samples_per_pixel=1, aovs=False)
    world = build_world(base, face_settings)
    reach = float(np.max(np.linalg.norm(world.p_world - centre, axis=1))) if world.p_world.size else 1.0
    far = 1.01 * reach + 1e-6
    near = 1e-5 * far  # nothing outside the mirror is closer to its centre than this in practice
    n = settings.environment_resolution
    radiosity = None
    if face_settings.indirect != "none":
        radiosity = precompute(base, face_settings, world=world)  # the camera is not part of it
    faces = np.empty((6, n, n, 3), dtype=np.float32)
    for k in range(6):
        one_face = replace(base, camera=face_camera(centre, k, n, near, far))
        if radiosity is not None:
            image = render(one_face, face_settings, radiosity=radiosity)
        else:
            image = render(one_face, face_settings, world=world)
        faces[k] = image.radiance
    return EnvironmentMap(faces, centre.copy())


def environment_lookup(env: EnvironmentMap, directions_world: np.ndarray) -> np.ndarray:
    """(P, 3) float64 radiance seen along ``directions_world`` (P, 3) (any length > 0, world frame).

    The face is the one of the direction's largest absolute component (ties to the lower axis,
    x before y before z); within it the direction is projected exactly as the face camera projects
    (``camera.view_from_world``, 90-degree frustum, raster y down) and the four nearest texel
    centres are interpolated bilinearly, clamped at the face's border (no filtering across faces).
    A zero direction gets 0.
    """
    d = np.asarray(directions_world, dtype=np.float64)
    n = env.resolution
    axis = np.argmax(np.abs(d), axis=1)
    rows = np.arange(d.shape[0])
    component = d[rows, axis]
    face = 2 * axis + (component < 0.0)
    v = np.einsum("pij,pj->pi", _face_rotations()[face], d)
    depth = -v[:, 2]  # = |component| > 0 for a non-zero direction
    valid = depth > 0.0
    safe = np.where(valid, depth, 1.0)
    # The face camera's tan(fov/2), computed as the renderer computes it (not exactly 1).
    tan_x, tan_y = face_camera(np.zeros(3), 0, n).tan_half_fov
    x = (v[:, 0] / safe / tan_x + 1.0) * (n / 2.0) - 0.5  # texel-centre coordinates
    y = (1.0 - v[:, 1] / safe / tan_y) * (n / 2.0) - 0.5
    x = np.clip(x, 0.0, n - 1.0)
    y = np.clip(y, 0.0, n - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), n - 1)
    y0 = np.minimum(np.floor(y).astype(np.int64), n - 1)
    x1 = np.minimum(x0 + 1, n - 1)
    y1 = np.minimum(y0 + 1, n - 1)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]

    def texel(row: np.ndarray, column: np.ndarray) -> np.ndarray:
        values: np.ndarray = env.faces[face, row, column].astype(np.float64)
        return values

    top = texel(y0, x0) * (1.0 - fx) + texel(y0, x1) * fx
    bottom = texel(y1, x0) * (1.0 - fx) + texel(y1, x1) * fx
    out: np.ndarray = np.asarray(top * (1.0 - fy) + bottom * fy, dtype=np.float64)
    out[~valid] = 0.0
    return out


def reflect(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(P, 3) mirror direction r = 2 (n . v) n - v of unit vectors v (toward the eye) about unit n."""
    r: np.ndarray = 2.0 * np.einsum("ij,ij->i", n, v)[:, None] * n - v
    return r


def environment_radiance(
    fragments: Fragments,
    world: WorldGeometry,
    front_facing: np.ndarray,
    maps: dict[int, EnvironmentMap],
    eye_world: np.ndarray,
    to_camera_world: np.ndarray,
    local_viewer: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The mirror term of the fragments: (indices (S,) int64 into the fragments, k_m L_env(r)
    (S, 3) float64 radiance) for every fragment of a shape that has a map in ``maps`` (shape index
    -> its map).

    n: the unit normal interpolated per pixel from the world vertex normals with the fragment's
    barycentrics (whatever the shading mode: flat and Gouraud shading have no per-pixel normal,
    and a mirror needs one), flipped on the back of a two-sided material. v: unit vector from the
    interpolated surface point to ``eye_world`` (local viewer) or the constant ``to_camera_world``
    (non-local viewer). A fragment whose interpolated normal has no length reflects nothing
    (it is left out), so no NaN can arise.
    """
    empty = (np.zeros(0, np.int64), np.zeros((0, 3)))
    if not maps or world.materials.k_m is None or fragments.face.size == 0:
        return empty
    shape = world.face_shape[fragments.face]
    selected = np.flatnonzero(np.isin(shape, np.fromiter(maps, dtype=np.int64)))
    if selected.size == 0:
        return empty
    faces = fragments.face[selected]
    corners = world.faces[faces]  # (S, 3) vertex indices
    bary = fragments.bary[selected]
    normal = np.einsum("sk,skj->sj", bary, world.n_world[corners])
    flip = ~front_facing[faces] & world.materials.two_sided[world.face_material[faces]]
    normal[flip] = -normal[flip]
    length = np.linalg.norm(normal, axis=1)
    good = length > 1e-12
    selected, faces, corners, bary = selected[good], faces[good], corners[good], bary[good]
    normal = normal[good] / length[good, None]
    if local_viewer:
        p_world = np.einsum("sk,skj->sj", bary, world.p_world[corners])
        to_eye = np.asarray(eye_world, np.float64) - p_world
        distance = np.linalg.norm(to_eye, axis=1)
        keep = distance > 0.0
        selected, faces, normal = selected[keep], faces[keep], normal[keep]
        v = to_eye[keep] / distance[keep, None]
    else:
        v = np.broadcast_to(np.asarray(to_camera_world, np.float64), normal.shape)
    r = reflect(v, normal)
    term = np.zeros((selected.size, 3))
    owner = world.face_shape[faces]
    for index, env in maps.items():  # maps in insertion order: a fixed order, deterministic
        mine = owner == index
        if mine.any():
            term[mine] = environment_lookup(env, r[mine])
    term *= world.materials.k_m[world.face_material[faces]]
    return selected, term


def environment_maps(
    scene: Scene, settings: RenderSettings, world: WorldGeometry, render: FrameRenderer
) -> dict[int, EnvironmentMap]:
    """One cube map per mirror shape (shape index -> map), each centred at the shape's centre and
    drawn by ``render`` without any mirror shape; empty when environment mapping is off or
    nothing mirrors."""
    if not settings.environment_maps:
        return {}
    mirrors = mirror_shapes(scene)
    return {
        index: render_environment(scene, settings, mirror_centre(scene, index, world), mirrors, render)
        for index in mirrors
    }


def add_environment(
    radiance: np.ndarray,
    fragments: Fragments,
    world: WorldGeometry,
    front: np.ndarray,
    maps: dict[int, EnvironmentMap],
    camera: Camera,
    settings: RenderSettings,
    cue: DepthCue | None,
) -> None:
    """Stage 6.5: add k_m L_env(r) to the mirror pixels of ``radiance`` ((H W, 3) float32 flat
    frame-buffer radiance, in place).

    The term is added after shading, so the depth cue already applied to the shaded radiance
    is applied to it too: depth cueing is affine, s0 (I + T) + (1 - s0) I_b = I' + s0 T."""
    selected, term = environment_radiance(
        fragments, world, front, maps, camera_position(camera), -camera.forward, settings.local_viewer
    )
    if selected.size == 0:
        return
    if cue is not None:
        term = depth_cue(term, fragments.depth[selected], replace(cue, colour=np.zeros(3)))
    pixels = fragments.pixel[selected]
    total = radiance[pixels].astype(np.float64) + term
    values = total.astype(np.float32)
    values[~np.isfinite(values).all(axis=1)] = 0.0  # only a radiance beyond float32 gets here
    radiance[pixels] = values
