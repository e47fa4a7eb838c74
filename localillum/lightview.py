"""Views of the world from a light (or any point): depth and face-id buffers, with our own rasterizer.

A :class:`LightView` is what a shadow map (``localillum.shadows``) or a radiosity hemicube face
needs: the world geometry rendered from a viewpoint into a (height, width) buffer of view depths
and of world face ids, with the matrices that map world points into that buffer. The geometry goes
through the same clipping (``clipping.clip_triangles``) and rasterization (``rasterizer.rasterize``,
top-left rule, exact integer coverage, bit-for-bit repeatable) as the camera image.

Frames follow ``docs/CONVENTIONS.md``: the view frame looks down -z (x right, y up), the depth of a
point is its view depth d = -z_view [scene units], raster x goes right and y down in texels, texel
(i, j) has its centre at (i + 0.5, j + 0.5).

Entry points (all return :class:`LightView`; ``faces`` restricts the rendered world faces):

* :func:`perspective_view` - any pinhole view (eye, forward, up, tan of the half field of view);
  a radiosity hemicube face is ``perspective_view(world, p, forward, up, 1.0, n)``.
* :func:`spot_view` - a spot light, the square frustum fitted around its cutoff cone.
* :func:`cube_views` - the six 90-degree faces of a point light's cube map (:data:`CUBE_FACES`).
* :func:`orthographic_view` / :func:`directional_view` - a directional light, fitted to the bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .clipping import clip_triangles
from .database import WorldGeometry
from .parallel import for_chunks, row_product, thread_count
from .projection import SUBPIXEL_BITS, ScreenTriangles
from .rasterizer import Coverage, Fragments, rasterize, rasterize_depth

__all__ = [
    "CUBE_FACES",
    "PROJECTIONS",
    "LightView",
    "cube_views",
    "depth_range",
    "directional_view",
    "look_at",
    "orthographic_view",
    "perspective_view",
    "render_view",
    "spot_view",
]

PROJECTIONS = ("perspective", "orthographic")

#: Cube-map faces as (forward, up) in the cube's own frame (+x, -x, +y, -y, +z, -z), OpenGL order.
CUBE_FACES: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
    ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    ((0.0, -1.0, 0.0), (0.0, 0.0, -1.0)),
    ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0)),
    ((0.0, 0.0, -1.0), (0.0, -1.0, 0.0)),
)

# Near plane of a perspective view as a fraction of its far distance: float32 NDC depth then
# still orders surfaces 1e-4 * far apart (the stored depths are float64 from the exact points).
_NEAR_FRACTION = 1e-4


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.flags.writeable = False
    return array


# The default up vector of orthographic_view (+y, world frame); read-only since it is shared.
_Y_UP = _read_only(np.array([0.0, 1.0, 0.0]))


@dataclass(frozen=True, eq=False)
class LightView:
    """The world seen from one viewpoint: a (height, width) depth and face-id buffer.

    projection: "perspective" or "orthographic".
    depth: (H, W) float64 view depth d = -z_view [scene units] of the nearest surface at each texel
        centre, +inf where no face covers the centre.
    face: (H, W) int64 index into ``world.faces`` of that surface, -1 where empty.
    view_from_world: (4, 4) float64 rigid transform. clip_from_view: (4, 4) float64 (perspective:
        w_clip = d; orthographic: w_clip = 1), depth range [near, far] -> NDC z in [0, 1].
    clip_from_world: (4, 4) float64 = clip_from_view @ view_from_world.
    raster_from_world: (3, 4) float64 M with (x, y) = (M p)[:2] / (M p)[2] the raster position
        [texels] of the homogeneous world point p = (x, y, z, 1); (M p)[2] = w_clip.
    near, far: the view's depth range [scene units].
    Invariant: where face[j, i] >= 0 the point of that face on the ray through texel centre
    (i + 0.5, j + 0.5) projects there by raster_from_world, has view depth depth[j, i] in
    [near, far], and no rendered face covers that centre at a smaller NDC depth; arrays are
    read-only.
    """

    projection: str
    depth: np.ndarray
    face: np.ndarray
    view_from_world: np.ndarray
    clip_from_view: np.ndarray
    clip_from_world: np.ndarray
    raster_from_world: np.ndarray
    near: float
    far: float

    def __post_init__(self) -> None:
        if self.projection not in PROJECTIONS:
            raise ValueError(f"LightView.projection: expected one of {PROJECTIONS}, got {self.projection!r}")
        for name in (
            "depth",
            "face",
            "view_from_world",
            "clip_from_view",
            "clip_from_world",
            "raster_from_world",
        ):
            object.__setattr__(self, name, _read_only(getattr(self, name)))

    @property
    def width(self) -> int:
        return int(self.depth.shape[1])

    @property
    def height(self) -> int:
        return int(self.depth.shape[0])

    def project(self, p_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raster positions (N, 2) float64 [texels] and view depths (N,) float64 of world points
        p_world (N, 3). Points behind a perspective eye get depth <= 0 and a meaningless xy."""
        p = np.asarray(p_world, dtype=np.float64)
        m = self.raster_from_world
        h = p @ m[:, :3].T + m[:, 3]
        w = h[:, 2]
        xy = h[:, :2] / np.where(w > 0, w, 1.0)[:, None]
        v = self.view_from_world[2]
        return xy, -(p @ v[:3] + v[3])

    def texel_rays(self, xy_raster: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rays through raster positions xy_raster (N, 2) [texels]: origins (N, 3) and
        directions (N, 3), world frame, scaled so that origin + d * direction has view depth d."""
        xy = np.asarray(xy_raster, dtype=np.float64)
        ndc_x = 2.0 * xy[:, 0] / self.width - 1.0
        ndc_y = 1.0 - 2.0 * xy[:, 1] / self.height
        sx, sy = self.clip_from_view[0, 0], self.clip_from_view[1, 1]
        rotation = self.view_from_world[:3, :3]
        eye = -rotation.T @ self.view_from_world[:3, 3]
        if self.projection == "perspective":
            d_view = np.stack([ndc_x / sx, ndc_y / sy, -np.ones_like(ndc_x)], axis=1)
            return np.broadcast_to(eye, d_view.shape), d_view @ rotation
        ox, oy = self.clip_from_view[0, 3], self.clip_from_view[1, 3]
        o_view = np.stack([(ndc_x - ox) / sx, (ndc_y - oy) / sy, np.zeros_like(ndc_x)], axis=1)
        return o_view @ rotation + eye, np.broadcast_to(-rotation[2], o_view.shape)

    def plane_depth_coefficients(
        self, p_world: np.ndarray, n_world: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Closed form of the view depth of a receiver's plane across texels (one matrix product
        per point instead of a ray per texel).

        p_world (N, 3) float64 points, n_world (N, 3) their plane normals, world frame. Returns
        (xy, d, g, base), float64: xy (N, 2) the raster positions [texels] and d (N,) the view depths
        of the points; g (N, 2) and base (N,) such that the plane's depth on the ray through the
        raster position xy + delta is
        perspective: d_plane = num / (base + g . delta) with num = n_view . p_view = base * d;
        orthographic: d_plane = d + g . delta (base = 0, the plane is linear in raster position).
        For a plane containing the eye (perspective) or the view direction (orthographic) the
        form is degenerate: ``base`` resp. the n_z guard give ``d_plane = d``-style fallbacks
        to the caller (see ``localillum.shadows``).
        """
        p = np.asarray(p_world, dtype=np.float64)
        n = np.asarray(n_world, dtype=np.float64)
        view = self.view_from_world
        p_view = p @ view[:3, :3].T + view[:3, 3]
        n_view = n @ view[:3, :3].T
        d = -p_view[:, 2]
        h = p @ self.raster_from_world[:, :3].T + self.raster_from_world[:, 3]
        xy = h[:, :2] / np.where(h[:, 2] > 0, h[:, 2], 1.0)[:, None]
        # d(ndc_x)/dx = 2 / W, d(ndc_y)/dy = -2 / H; the view ray's x, y are ndc / scale.
        gx = n_view[:, 0] * (2.0 / (self.width * self.clip_from_view[0, 0]))
        gy = n_view[:, 1] * (-2.0 / (self.height * self.clip_from_view[1, 1]))
        if self.projection == "perspective":
            # Ray through xy: t * (x_ndc / sx, y_ndc / sy, -1); at the point itself t = d.
            base = np.einsum("ij,ij->i", n_view, p_view) / np.where(d > 0, d, 1.0)
            return xy, d, np.stack([gx, gy], axis=1), base
        nz = n_view[:, 2]
        ok = np.abs(nz) > 1e-12
        scale = np.divide(1.0, nz, out=np.zeros_like(nz), where=ok)
        return xy, d, np.stack([gx * scale, gy * scale], axis=1), np.zeros_like(d)

    def texel_size(self, depth: np.ndarray) -> np.ndarray:
        """World-space width [scene units] of one texel at view depths ``depth`` (N,) float64."""
        size = 2.0 / (self.clip_from_view[0, 0] * self.width)
        d = np.asarray(depth, dtype=np.float64)
        return size * np.abs(d) if self.projection == "perspective" else np.full(d.shape, size)


def look_at(eye: np.ndarray, forward: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(4, 4) float64 view_from_world of an eye looking along ``forward`` (any length); ``up`` is
    replaced by a perpendicular axis when it is (nearly) parallel to forward."""
    f = np.asarray(forward, dtype=np.float64)
    f = f / np.linalg.norm(f)
    u = np.asarray(up, dtype=np.float64)
    if np.linalg.norm(np.cross(f, u)) < 1e-6 * np.linalg.norm(u):
        u = np.eye(3)[int(np.argmin(np.abs(f)))]
    right = np.cross(f, u)
    right /= np.linalg.norm(right)
    rotation = np.stack([right, np.cross(right, f), -f])
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = -rotation @ np.asarray(eye, dtype=np.float64)
    return matrix


def depth_range(
    world: WorldGeometry, view_from_world: np.ndarray, faces: np.ndarray | None = None
) -> tuple[float, float]:
    """(min, max) view depth [scene units] of the vertices of ``faces`` (all faces when None)."""
    ids = np.arange(world.faces.shape[0]) if faces is None else np.asarray(faces)
    if ids.size == 0:
        return 0.0, 1.0
    p = world.p_world[np.unique(world.faces[ids])]
    d = -(p @ view_from_world[2, :3] + view_from_world[2, 3])
    return float(d.min()), float(d.max())


def render_view(
    world: WorldGeometry,
    view_from_world: np.ndarray,
    clip_from_view: np.ndarray,
    projection: str,
    width: int,
    height: int,
    near: float,
    far: float,
    faces: np.ndarray | None = None,
    threads: int = 1,
) -> LightView:
    """Rasterize ``faces`` (default all; no culling: both sides occlude) into a :class:`LightView`.

    clip_from_view must map view depth near -> NDC z 0, far -> 1, with w_clip = d (perspective)
    or 1 (orthographic). threads: rasterizer threads; the result does not depend on it.
    """
    if not (isinstance(width, int) and isinstance(height, int) and width >= 1 and height >= 1):
        raise ValueError(f"render_view: expected a resolution >= 1 x 1, got {width} x {height}")
    face_ids = np.arange(world.faces.shape[0]) if faces is None else np.asarray(faces, np.int64)
    clip_from_world = clip_from_view @ view_from_world
    p_clip = row_product(world.p_world, clip_from_world[:, :3].T) + clip_from_world[:, 3]
    face_ids = _inside_side_planes(p_clip, world.faces, face_ids)
    clipped = clip_triangles(p_clip, world.faces, face_ids)
    screen = _screen(clipped.p_clip, clipped.source_face, clipped.weights, width, height)
    depth = np.full(width * height, np.inf)
    fragments: Coverage | Fragments
    if projection == "perspective":
        # w_clip = d: the rasterizer's perspective-correct 1 / sum(b_k / w_k) is the view depth,
        # which the depth-only pass gives without the barycentrics.
        fragments = rasterize_depth(screen, width, height, threads=threads)
        depth[fragments.pixel] = fragments.depth
    else:
        # View depth is affine in the world point: interpolate the corners' depths (3 values per
        # fragment instead of their 9 coordinates).
        fragments = rasterize(screen, width, height, perspective=True, threads=threads)
        d_vertex = -(world.p_world @ view_from_world[2, :3] + view_from_world[2, 3])
        depth[fragments.pixel] = np.einsum("pk,pk->p", fragments.bary, d_vertex[world.faces[fragments.face]])
    face = np.full(width * height, -1, dtype=np.int64)
    face[fragments.pixel] = fragments.face
    viewport = np.array(
        [[width / 2.0, 0.0, width / 2.0], [0.0, -height / 2.0, height / 2.0], [0.0, 0.0, 1.0]]
    )
    raster_from_world = viewport @ clip_from_world[[0, 1, 3]]
    return LightView(
        projection,
        depth.reshape(height, width),
        face.reshape(height, width),
        view_from_world,
        clip_from_view,
        clip_from_world,
        raster_from_world,
        float(near),
        float(far),
    )


def _inside_side_planes(p_clip: np.ndarray, faces: np.ndarray, face_ids: np.ndarray) -> np.ndarray:
    """The ids among ``face_ids`` of triangles not wholly outside one of the four side planes
    (-w <= x, y <= w) of the view volume: the others cannot cover a texel, and dropping them
    first spares the clipper (a cube face sees about a sixth of the scene). The test is the
    clipper's own half-space test, so nothing it would keep is dropped. Classified per vertex
    (bit p: beyond side plane p), a triangle is outside when its corners share a bit."""
    if face_ids.size == 0:
        return face_ids
    x, y, w = p_clip[:, 0], p_clip[:, 1], p_clip[:, 3]
    code = (x > w).view(np.uint8) | ((x < -w).view(np.uint8) << 1)
    code |= ((y > w).view(np.uint8) << 2) | ((y < -w).view(np.uint8) << 3)
    corners = faces[face_ids]
    shared = code[corners[:, 0]] & code[corners[:, 1]] & code[corners[:, 2]]
    kept: np.ndarray = face_ids[shared == 0]
    return kept


def _screen(
    p_clip: np.ndarray, source_face: np.ndarray, weights: np.ndarray, width: int, height: int
) -> ScreenTriangles:
    """Perspective divide and viewport of clipped triangles (as ``projection.to_raster``)."""
    inv_w = 1.0 / p_clip[..., 3]
    scale = float(1 << SUBPIXEL_BITS)
    x = (p_clip[..., 0] * inv_w * (width / 2.0) + width / 2.0) * scale
    y = (p_clip[..., 1] * inv_w * (-height / 2.0) + height / 2.0) * scale
    xy_fixed = np.stack([np.rint(x), np.rint(y)], axis=-1).astype(np.int64)
    z_ndc = np.clip(p_clip[..., 2] * inv_w, 0.0, 1.0)
    return ScreenTriangles(xy_fixed, np.stack([x, y], axis=-1) / scale, z_ndc, inv_w, source_face, weights)


def _perspective_clip(tan_half: float, near: float, far: float) -> np.ndarray:
    matrix = np.zeros((4, 4))
    matrix[0, 0] = matrix[1, 1] = 1.0 / tan_half
    matrix[2, 2] = -far / (far - near)
    matrix[2, 3] = -far * near / (far - near)
    matrix[3, 2] = -1.0
    return matrix


def perspective_view(
    world: WorldGeometry,
    eye: np.ndarray,
    forward: np.ndarray,
    up: np.ndarray,
    tan_half_fov: float,
    resolution: int,
    *,
    near: float | None = None,
    far: float | None = None,
    faces: np.ndarray | None = None,
    threads: int = 1,
) -> LightView:
    """Square pinhole view from ``eye`` (3,) along ``forward`` (3,), world frame.

    tan_half_fov: tan of the half field of view (both axes; 1.0 = a 90-degree cube/hemicube face).
    near, far: depth range [scene units]; default: fitted to the geometry (far = 1.01 x the
    deepest vertex, near = 1e-4 far; faces nearer than ``near`` are clipped and cast no shadow).
    """
    if not (math.isfinite(tan_half_fov) and tan_half_fov > 0):
        raise ValueError(f"perspective_view: expected tan_half_fov > 0, got {tan_half_fov!r}")
    view = look_at(eye, forward, up)
    if far is None:
        far = max(1.01 * depth_range(world, view, faces)[1], 1e-9)
    if near is None:
        near = _NEAR_FRACTION * far
    if not 0 < near < far:
        raise ValueError(f"perspective_view: expected 0 < near < far, got {near}, {far}")
    return render_view(
        world,
        view,
        _perspective_clip(tan_half_fov, near, far),
        "perspective",
        resolution,
        resolution,
        near,
        far,
        faces,
        threads,
    )


def orthographic_view(
    world: WorldGeometry,
    direction: np.ndarray,
    resolution: int,
    *,
    bounds_world: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    up: np.ndarray = _Y_UP,
    threads: int = 1,
) -> LightView:
    """Square orthographic view looking along ``direction`` (3,), world frame.

    The lateral extent is fitted to the points ``bounds_world`` (N, 3) float64 (e.g. the visible
    receivers; default all vertices of ``faces``) plus one texel of margin; the depth range to
    every vertex of ``faces`` (casters outside the lateral extent cannot shadow a point inside it).
    """
    ids = np.arange(world.faces.shape[0]) if faces is None else np.asarray(faces, np.int64)
    casters = world.p_world[np.unique(world.faces[ids])] if ids.size else np.zeros((1, 3))
    points = casters if bounds_world is None else np.asarray(bounds_world, dtype=np.float64)
    if points.size == 0:
        points = casters
    rotation = look_at(np.zeros(3), direction, up)[:3, :3]
    lateral = points @ rotation[:2].T
    lo, hi = lateral.min(axis=0), lateral.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = max(0.5 * float((hi - lo).max()), 1e-9) * (1.0 + 2.0 / resolution)
    along = -(np.concatenate([casters, points]) @ rotation[2])
    span = max(float(along.max() - along.min()), 1e-9)
    # The eye sits on the plane z_view = 0, 1 % of the span before the first caster.
    start = float(along.min()) - 0.01 * span
    eye = rotation.T @ np.array([centre[0], centre[1], -start])
    view = np.eye(4)
    view[:3, :3] = rotation
    view[:3, 3] = -rotation @ eye
    near, far = 0.005 * span, 1.02 * span
    clip = np.zeros((4, 4))
    clip[0, 0] = clip[1, 1] = 1.0 / half
    clip[2, 2] = -1.0 / (far - near)
    clip[2, 3] = -near / (far - near)
    clip[3, 3] = 1.0
    return render_view(world, view, clip, "orthographic", resolution, resolution, near, far, ids, threads)


def spot_view(
    world: WorldGeometry,
    position: np.ndarray,
    axis: np.ndarray,
    cutoff_degrees: float,
    resolution: int,
    *,
    margin_texels: int = 2,
    faces: np.ndarray | None = None,
    threads: int = 1,
) -> LightView:
    """A spot light's view: square frustum around its cutoff cone (half-angle < 90 degrees), with
    ``margin_texels`` texels beyond the cone on each side (room for a filter kernel)."""
    if not 0.0 < cutoff_degrees < 90.0:
        raise ValueError(
            f"spot_view: expected 0 < cutoff < 90 degrees (wider: cube_views), got {cutoff_degrees!r}"
        )
    tan_half = math.tan(math.radians(cutoff_degrees)) / (1.0 - 2.0 * margin_texels / resolution)
    return perspective_view(
        world, position, axis, _any_up(axis), tan_half, resolution, faces=faces, threads=threads
    )


def cube_views(
    world: WorldGeometry,
    position: np.ndarray,
    resolution: int,
    *,
    margin_texels: int = 2,
    rotation: np.ndarray | None = None,
    skip: tuple[int, ...] = (),
    faces: np.ndarray | None = None,
    threads: int = 1,
) -> tuple[LightView | None, ...]:
    """The six faces of a cube map at ``position`` (3,), in :data:`CUBE_FACES` order.

    Each face is a 90-degree view widened by ``margin_texels`` on each side, so that a filter
    kernel at a face's border reads real texels. rotation: (3, 3) float64 world_from_cube
    (default identity). skip: face indices not rendered (None in the result), e.g. (5,) for a
    hemicube about the cube's +z axis. All faces share one depth range.
    """
    world_from_cube = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    tan_half = 1.0 / (1.0 - 2.0 * margin_texels / resolution)
    ids = np.arange(world.faces.shape[0]) if faces is None else np.asarray(faces, np.int64)
    used = np.zeros(world.p_world.shape[0], dtype=bool)
    used[world.faces[ids]] = True  # the casters' vertices (np.unique without the sort)
    p = world.p_world[used] if ids.size else np.zeros((1, 3))
    far = max(1.01 * float(np.abs(p - np.asarray(position)).max()) * math.sqrt(3.0), 1e-9)
    rendered = [index for index in range(len(CUBE_FACES)) if index not in skip]
    views: list[LightView | None] = [None] * len(CUBE_FACES)
    # The faces are independent: with several threads each renders whole faces (its serial
    # setup, clipping and resolve included) instead of sharing the scan of one face at a time.
    # A face rendered by a worker runs single-threaded: a nested loop on the worker pool of the
    # same size would wait for workers that are all waiting (``parallel.for_chunks``).
    workers = max(1, min(thread_count(threads), len(rendered)))
    inner = threads if workers == 1 else 1

    def render(part: slice) -> None:
        for index in rendered[part]:
            forward, up = CUBE_FACES[index]
            views[index] = perspective_view(
                world,
                position,
                world_from_cube @ forward,
                world_from_cube @ up,
                tan_half,
                resolution,
                near=_NEAR_FRACTION * far,
                far=far,
                faces=ids,
                threads=inner,
            )

    for_chunks(len(rendered), render, workers, chunk=1)
    return tuple(views)


def directional_view(
    world: WorldGeometry,
    direction: np.ndarray,
    resolution: int,
    *,
    bounds_world: np.ndarray | None = None,
    faces: np.ndarray | None = None,
    threads: int = 1,
) -> LightView:
    """A directional light's orthographic view (``direction``: the way the light travels)."""
    return orthographic_view(
        world,
        direction,
        resolution,
        bounds_world=bounds_world,
        faces=faces,
        up=_any_up(direction),
        threads=threads,
    )


def _any_up(axis: np.ndarray) -> np.ndarray:
    """A world axis far from parallel to ``axis`` (3,): world y unless the axis is nearly vertical."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    return np.array([0.0, 0.0, 1.0]) if abs(a[1]) > 0.9 else np.array([0.0, 1.0, 0.0])
