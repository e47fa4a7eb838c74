"""Raster shadows: shadow maps and the lecture's vertex-visibility shadows (per-light visibility).

The local model lights every point by every light. Shadows turn that into ``visibility`` in
[0, 1] per (point, light), which ``illumination.illuminate`` multiplies into *both* the diffuse and
the specular term of that light ("no highlights in areas which are in shadow").

* ``"map"``: per light a shadow map rendered by our own rasterizer (``localillum.lightview``):
  directional lights an orthographic view fitted to the visible geometry, spot lights (cutoff
  < 90 degrees) a perspective view over the cone, point lights (and wider spots) a cube map, each
  sample of an area light a hemicube about the light's normal (so each of the N x N samples casts
  its own shadow). A lookup compares the stored depth with the depth of the receiver's plane
  (the plane of the receiving face) on the ray of each texel looked at, minus a bias of
  ``texel * (bias_constant + bias_slope * tan(theta))`` (texel: the world size of one texel at
  the receiver, theta: angle between the face normal and the light direction, tan clamped at
  10). Percentage-closer filtering averages k x k taps one texel apart, each tap a bilinear
  blend of the 2 x 2 nearest depth comparisons.
* ``"vertex"`` (the lecture's optimisation 8): visibility decided per vertex by an exact ray cast
  between the vertex and the light against the world triangles, then interpolated with the
  barycentrics of the shaded point (Gouraud shading therefore interpolates lit colours; Phong
  shading the visibility).

Casters are the world faces that do not emit (an area light's own rectangle never shadows its
samples). Everything is deterministic (no random numbers, fixed evaluation order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry, face_normals
from .frozen import lock_arrays
from .lightview import LightView, cube_views, directional_view, spot_view
from .raycast import caster_faces, ray_visibility
from .scene import Light
from .settings import RenderSettings

__all__ = [
    "ShadowMap",
    "Shadowing",
    "build_shadow_map",
    "build_shadowing",
    "caster_faces",
    "map_visibility",
    "ray_visibility",
]

_TAN_CAP = 10.0


@dataclass(frozen=True, eq=False)
class ShadowMap:
    """The shadow map of one light.

    kind: "orthographic" (directional), "perspective" (spot) or "cube" (point, wide spot, area
    sample). views: one :class:`LightView` (or six for a cube, None for a skipped face).
    position: (3,) float64 world position of the light (None for directional).
    cube_from_world: (3, 3) float64 rotation into the cube's frame (identity unless a hemicube).
    Invariant: a cube's non-None views share position and depth range; face k of a cube looks
    along ``lightview.CUBE_FACES[k]`` in the cube frame.
    """

    kind: str
    views: tuple[LightView | None, ...]
    position: np.ndarray | None
    cube_from_world: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def _frame_about(normal: np.ndarray) -> np.ndarray:
    """(3, 3) world_from_cube whose +z column is ``normal`` (unit)."""
    z = np.asarray(normal, dtype=np.float64) / np.linalg.norm(normal)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def build_shadow_map(
    world: WorldGeometry,
    light: Light,
    resolution: int,
    *,
    receivers_world: np.ndarray | None = None,
    receiver_faces: np.ndarray | None = None,
    margin_texels: int = 2,
    threads: int = 1,
) -> ShadowMap:
    """Render the shadow map of one (expanded: no ambient, no area) light.

    receivers_world: (N, 3) float64 points to be looked up (fits a directional light's extent;
    default all geometry). receiver_faces: (K,) int world faces whose points will be looked up;
    a cube face that none of them can project into is not rendered (default: all six).
    margin_texels: texels beyond the cone / cube face (>= PCF radius + 1).
    """
    casters = caster_faces(world)
    if light.kind == "directional":
        view = directional_view(
            world,
            np.asarray(light.direction),
            resolution,
            bounds_world=receivers_world,
            faces=casters,
            threads=threads,
        )
        return ShadowMap("orthographic", (view,), None, np.eye(3))
    position = np.asarray(light.position, dtype=np.float64)
    if light.kind == "spot" and light.cutoff < 89.0:
        view = spot_view(
            world,
            position,
            np.asarray(light.direction),
            light.cutoff,
            resolution,
            margin_texels=margin_texels,
            faces=casters,
            threads=threads,
        )
        return ShadowMap("perspective", (view,), position, np.eye(3))
    if light.kind not in ("point", "spot"):
        raise ValueError(f"build_shadow_map: expected a directional, point or spot light, got {light.kind!r}")
    world_from_cube = np.eye(3) if light.normal is None else _frame_about(light.normal)
    skip: tuple[int, ...] = () if light.normal is None else (5,)  # a one-sided emitter sees no -normal face
    if receiver_faces is not None:
        unused = _unreached_cube_faces(
            world, np.asarray(receiver_faces, np.int64), position, world_from_cube.T
        )
        skip = tuple(sorted(set(skip) | set(unused)))
    views = cube_views(
        world,
        position,
        resolution,
        margin_texels=margin_texels,
        rotation=world_from_cube,
        skip=skip,
        faces=casters,
        threads=threads,
    )
    return ShadowMap("cube", views, position, world_from_cube.T)


def _unreached_cube_faces(
    world: WorldGeometry, faces: np.ndarray, position: np.ndarray, cube_from_world: np.ndarray
) -> tuple[int, ...]:
    """Cube faces (indices of ``lightview.CUBE_FACES``) into which no point of the triangles
    ``faces`` can look up: a point uses face (axis a, sign s) where s x_a >= |x_b| for both other
    axes b (cube frame, light at the origin), a cone bounded by four planes; a triangle cannot
    reach it when all three corners lie strictly outside one of those planes (conservative: a
    triangle that passes every plane test may still miss the cone, never the reverse)."""
    if faces.size == 0:
        return tuple(range(6))
    local = (world.p_world[world.faces[faces]] - position) @ cube_from_world.T  # (K, 3, 3)
    # Margin: shaded points lie on the triangles up to rounding (1e-9 of their distance).
    slack = 1e-9 * np.abs(local).max(axis=2)
    unreached = []
    for index in range(6):
        axis, sign = divmod(index, 2)
        main = (-1.0 if sign else 1.0) * local[..., axis]
        reach = np.ones(faces.size, dtype=bool)
        for other in (b for b in range(3) if b != axis):
            for side in (1.0, -1.0):
                reach &= np.any(main + side * local[..., other] >= -slack, axis=1)
        if not reach.any():
            unreached.append(index)
    return tuple(unreached)


def _lookup(
    view: LightView,
    p: np.ndarray,
    n: np.ndarray,
    cos_theta: np.ndarray,
    bias_constant: float,
    bias_slope: float,
    kernel: int,
) -> np.ndarray:
    """Filtered visibility (N,) float64 of points p (N, 3) with face normals n (N, 3) in one view.

    The k x k bilinear taps one texel apart read the same (k + 1) x (k + 1) texels (the taps
    share their fractional offsets), so each texel is compared once and the taps' bilinear weights
    add up per texel: along each axis (1 - f, 1, ..., 1, f). The receiver plane's depth at those
    texels comes from the closed form of :meth:`LightView.plane_depth_coefficients`, written as
    d + delta: the offset delta (|delta| <= cap, the clamp) is float32, its relative error ~1e-7
    is ~1e-6 texel; the stored depth minus d is taken in float64, so the knife edge of a
    comparison without bias is decided at float64 precision as with a ray per texel.
    """
    xy, d, g, base = view.plane_depth_coefficients(p, n)
    texel = view.texel_size(d)
    c = np.clip(np.abs(cos_theta), 1e-6, 1.0)
    tan_theta = np.minimum(np.sqrt(1.0 - c * c) / c, _TAN_CAP)
    bias = texel * (bias_constant + bias_slope * tan_theta)
    radius = kernel // 2
    cap = (texel * (radius + 2.0) * _TAN_CAP).astype(np.float32)[:, None, None]
    steps = np.arange(-radius, radius + 2)  # (k + 1,) texel offsets from the lowest tap's texel
    tx, ty = xy[:, 0] - 0.5, xy[:, 1] - 0.5
    i0, j0 = np.floor(tx), np.floor(ty)
    fx, fy = tx - i0, ty - j0
    cols = np.clip(i0[:, None] + steps, 0, view.width - 1)  # (N, k + 1), float64 integers
    rows = np.clip(j0[:, None] + steps, 0, view.height - 1)
    dx = (cols + 0.5 - xy[:, :1]).astype(np.float32)
    dy = (rows + 0.5 - xy[:, 1:]).astype(np.float32)
    g32 = g.astype(np.float32)
    slope = g32[:, None, 1:] * dy[:, :, None] + g32[:, None, :1] * dx[:, None, :]  # (N, k+1, k+1)
    if view.projection == "perspective":
        # num / (base + slope) - d = -d slope / (base + slope); a plane through the eye keeps d.
        den = slope + base.astype(np.float32)[:, None, None]
        ok = np.abs(den) > 1e-12
        delta = np.where(ok, -d.astype(np.float32)[:, None, None] * slope / np.where(ok, den, 1.0), 0.0)
    else:
        delta = slope
    delta = np.clip(delta, -cap, cap) - bias.astype(np.float32)[:, None, None]
    flat = rows.astype(np.int64)[:, :, None] * view.width + cols.astype(np.int64)[:, None, :]
    stored = view.depth.ravel()[flat]
    stored -= d[:, None, None]
    lit = (stored >= delta).astype(np.float64)
    # Weights (1 - f, 1, ..., 1, f) written as lerps: all comparisons equal give exactly 0 or 1.
    across = lit[:, :, 0] + fx[:, None] * (lit[:, :, -1] - lit[:, :, 0]) + lit[:, :, 1:-1].sum(axis=2)
    total = across[:, 0] + fy * (across[:, -1] - across[:, 0]) + across[:, 1:-1].sum(axis=1)
    out: np.ndarray = total / (kernel * kernel)
    return out


def map_visibility(
    shadow_map: ShadowMap,
    p_world: np.ndarray,
    n_face_world: np.ndarray,
    *,
    bias_constant: float = 1.0,
    bias_slope: float = 1.0,
    kernel: int = 3,
) -> np.ndarray:
    """(N,) float64 visibility in [0, 1] of the light at points p_world (N, 3) on faces with unit
    geometric normals n_face_world (N, 3), both world frame; kernel: PCF size k (odd, 1 = one
    bilinear tap). Points outside a spot's map are lit (the spot's own falloff darkens them)."""
    p = np.asarray(p_world, dtype=np.float64)
    n = np.asarray(n_face_world, dtype=np.float64)
    if shadow_map.position is None:
        view = shadow_map.views[0]
        assert view is not None
        to_light = np.broadcast_to(view.view_from_world[2, :3], p.shape)  # -forward
        return _lookup(view, p, n, np.einsum("ij,ij->i", n, to_light), bias_constant, bias_slope, kernel)
    to_light = shadow_map.position - p
    distance = np.linalg.norm(to_light, axis=1)
    cos_theta = np.einsum("ij,ij->i", n, to_light) / np.where(distance > 0, distance, 1.0)
    visibility = np.ones(p.shape[0])
    if shadow_map.kind == "perspective":
        view = shadow_map.views[0]
        assert view is not None
        _, d = view.project(p)
        inside = np.flatnonzero(d > 0)
        visibility[inside] = _lookup(
            view, p[inside], n[inside], cos_theta[inside], bias_constant, bias_slope, kernel
        )
        return visibility
    # Cube: each point is looked up in the face of its dominant axis (cube frame).
    local = -to_light @ shadow_map.cube_from_world.T
    axis = np.argmax(np.abs(local), axis=1)
    sign = local[np.arange(p.shape[0]), axis] < 0
    face = 2 * axis + sign
    for index, view in enumerate(shadow_map.views):
        select = np.flatnonzero(face == index)
        if view is None or select.size == 0:
            continue  # behind a one-sided emitter: its lobe is 0 there anyway
        visibility[select] = _lookup(
            view, p[select], n[select], cos_theta[select], bias_constant, bias_slope, kernel
        )
    return visibility


@dataclass(frozen=True, eq=False)
class Shadowing:
    """Per-light visibility for the shading stage (L lights, the expanded lights in order).

    mode: "map" or "vertex". maps: L :class:`ShadowMap` (map mode, else empty).
    vertex_visible: (V, L) float64 in {0, 1} per world vertex (vertex mode; 1 for vertices of
    faces that were not seen, which are never shaded), else None.
    bias_constant, bias_slope, kernel: the lookup parameters (map mode).
    """

    mode: str
    world: WorldGeometry
    maps: tuple[ShadowMap, ...]
    vertex_visible: np.ndarray | None
    bias_constant: float
    bias_slope: float
    kernel: int

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    def visibility(self, p_world: np.ndarray, face: np.ndarray) -> np.ndarray:
        """(N, L) float64 visibility in [0, 1] of each light at points p_world (N, 3) lying on
        world faces ``face`` (N,) int."""
        corners = self.world.faces[face]
        if self.mode == "vertex":
            assert self.vertex_visible is not None
            bary = _barycentrics(self.world.p_world[corners], p_world)
            interpolated: np.ndarray = np.einsum("pk,pkl->pl", bary, self.vertex_visible[corners])
            return interpolated
        n_face, _ = face_normals(self.world.p_world, corners)
        out = np.empty((p_world.shape[0], len(self.maps)))
        for index, shadow_map in enumerate(self.maps):
            out[:, index] = map_visibility(
                shadow_map,
                p_world,
                n_face,
                bias_constant=self.bias_constant,
                bias_slope=self.bias_slope,
                kernel=self.kernel,
            )
        return out


def _barycentrics(tri: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(N, 3) barycentrics of points p (N, 3) projected into triangles tri (N, 3, 3), clipped to
    [0, 1] and renormalised (a degenerate triangle gives its first vertex)."""
    e1, e2, s = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], p - tri[:, 0]
    d11, d12, d22 = (np.einsum("ij,ij->i", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    s1, s2 = np.einsum("ij,ij->i", s, e1), np.einsum("ij,ij->i", s, e2)
    det = d11 * d22 - d12 * d12
    ok = det > 1e-300 * np.maximum(d11 * d22, 1e-300)
    safe = np.where(ok, det, 1.0)
    v = np.where(ok, (d22 * s1 - d12 * s2) / safe, 0.0)
    w = np.where(ok, (d11 * s2 - d12 * s1) / safe, 0.0)
    bary: np.ndarray = np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, 1.0)
    normalised: np.ndarray = bary / bary.sum(axis=1, keepdims=True)
    return normalised


def build_shadowing(
    world: WorldGeometry, lights: tuple[Light, ...], settings: RenderSettings, visible_faces: np.ndarray
) -> Shadowing | None:
    """The shadows of ``settings.shadows`` for the expanded lights, or None for "none".

    visible_faces: (K,) int ids of the world faces seen by the camera (fits directional maps and
    limits the vertex ray casts to the vertices that will be shaded).
    """
    if settings.shadows == "none":
        return None
    faces = np.asarray(visible_faces, dtype=np.int64)
    vertices = np.unique(world.faces[faces]) if faces.size else np.zeros(0, np.int64)
    if settings.shadows == "vertex":
        table = np.ones((world.p_world.shape[0], len(lights)))
        for index, light in enumerate(lights):
            table[vertices, index] = ray_visibility(
                world, light, world.p_world[vertices], skip_vertex=vertices
            )
        return Shadowing("vertex", world, (), table, 0.0, 0.0, 1)
    receivers = world.p_world[vertices] if vertices.size else None
    margin = settings.shadow_pcf // 2 + 2
    maps = tuple(
        build_shadow_map(
            world,
            light,
            settings.shadow_map_resolution,
            receivers_world=receivers,
            receiver_faces=faces,
            margin_texels=margin,
            threads=settings.threads,
        )
        for light in lights
    )
    return Shadowing(
        "map",
        world,
        maps,
        None,
        settings.shadow_bias_constant,
        settings.shadow_bias_slope,
        settings.shadow_pcf,
    )
