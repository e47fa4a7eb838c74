"""Shadow maps: per light the depth of the casters seen from the light (the lookup that filters
them: ``localillum.shadow_lookup``).

Per light a shadow map rendered by our own rasterizer (``localillum.lightview``): directional
lights an orthographic view fitted to the visible geometry, spot lights (cutoff < 90 degrees) a
perspective view over the cone, point lights (and wider spots) a cube map, each sample of an area
light a hemicube about the light's normal (so each of the N x N samples casts its own shadow).
A cube map renders only the faces some receiver can look up (:func:`unreached_cube_faces`).

Casters are the world faces that do not emit (an area light's own rectangle never shadows its
samples). Everything is deterministic (no random numbers, fixed evaluation order).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .database import WorldGeometry
from .frozen import lock_arrays
from .lightview import LightView, cube_views, directional_view, spot_view
from .parallel import row_product
from .raycast import caster_faces
from .scene import Light

__all__ = ["ShadowMap", "build_shadow_map", "frame_about", "unreached_cube_faces"]


@dataclass(frozen=True, eq=False)
class ShadowMap:
    """The shadow map of one light.

    kind: "orthographic" (directional), "perspective" (spot) or "cube" (point, wide spot, area
    sample). views: one :class:`LightView` (or six for a cube, None for a skipped face).
    position: (3,) float64 world position of the light (None for directional).
    cube_from_world: (3, 3) float64 rotation into the cube's frame (identity unless a hemicube).
    depth: (S, H, W) float64, the depths of the S rendered views stacked (a lookup reads every
    face in one gather). slot: (len(views),) int64 index into ``depth`` of each view, -1 for None.
    Invariant: ``depth[slot[k]]`` is ``views[k].depth`` (the same memory when built by
    :meth:`of`); a cube's non-None views share position, depth range and resolution; face k of
    a cube looks along ``lightview.CUBE_FACES[k]`` in the cube frame.
    """

    kind: str
    views: tuple[LightView | None, ...]
    position: np.ndarray | None
    cube_from_world: np.ndarray
    depth: np.ndarray = field(repr=False)
    slot: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    @classmethod
    def of(
        cls,
        kind: str,
        views: tuple[LightView | None, ...],
        position: np.ndarray | None,
        cube_from_world: np.ndarray,
    ) -> ShadowMap:
        """The shadow map of rendered ``views``: their depths stacked into ``depth`` once, the
        views re-pointed at its slices (no second copy of the texels)."""
        rendered = [view for view in views if view is not None]
        if len({view.depth.shape for view in rendered}) > 1:
            raise ValueError("ShadowMap.of: expected views of one resolution")
        stack = np.stack([view.depth for view in rendered]) if rendered else np.zeros((0, 1, 1))
        slot = np.cumsum([view is not None for view in views], dtype=np.int64) - 1
        slot[[view is None for view in views]] = -1
        shared = tuple(
            None if view is None else replace(view, depth=stack[s])
            for view, s in zip(views, slot, strict=True)
        )
        return cls(kind, shared, position, cube_from_world, stack, slot)


def frame_about(normal: np.ndarray) -> np.ndarray:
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
        return ShadowMap.of("orthographic", (view,), None, np.eye(3))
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
        return ShadowMap.of("perspective", (view,), position, np.eye(3))
    if light.kind not in ("point", "spot"):
        raise ValueError(f"build_shadow_map: expected a directional, point or spot light, got {light.kind!r}")
    world_from_cube = np.eye(3) if light.normal is None else frame_about(light.normal)
    skip: tuple[int, ...] = () if light.normal is None else (5,)  # a one-sided emitter sees no -normal face
    if receiver_faces is not None:
        unused = unreached_cube_faces(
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
    return ShadowMap.of("cube", views, position, world_from_cube.T)


def unreached_cube_faces(
    world: WorldGeometry, faces: np.ndarray, position: np.ndarray, cube_from_world: np.ndarray
) -> tuple[int, ...]:
    """Cube faces (indices of ``lightview.CUBE_FACES``) into which no point of the triangles
    ``faces`` can look up: a point uses face (axis a, sign s) where s x_a >= |x_b| for both other
    axes b (cube frame, light at the origin), a cone bounded by four planes; a triangle cannot
    reach it when all three corners lie strictly outside one of those planes (conservative: a
    triangle that passes every plane test may still miss the cone, never the reverse).

    Each vertex is classified once (24 bits: inside each plane of each face, with a margin of
    1e-9 of its largest coordinate, far above the rounding of a shaded point on the triangle),
    a triangle by the OR of its corners' bits."""
    if faces.size == 0:
        return tuple(range(6))
    corners = world.faces[faces]
    used = np.zeros(world.p_world.shape[0], dtype=bool)
    used[corners] = True
    vertices = np.flatnonzero(used)
    local = row_product(world.p_world[vertices] - position, cube_from_world.T)  # (V, 3)
    slack = -1e-9 * np.maximum(np.maximum(np.abs(local[:, 0]), np.abs(local[:, 1])), np.abs(local[:, 2]))
    code = np.zeros(vertices.size, dtype=np.uint32)
    bit = 0
    for index in range(6):
        axis, sign = divmod(index, 2)
        main = -local[:, axis] if sign else local[:, axis]
        for other in (b for b in range(3) if b != axis):
            for inside in (main + local[:, other] >= slack, main - local[:, other] >= slack):
                code |= inside.astype(np.uint32) << np.uint32(bit)
                bit += 1
    remap = np.zeros(world.p_world.shape[0], dtype=np.int64)
    remap[vertices] = np.arange(vertices.size)
    corner_code = code[remap[corners]]  # (K, 3)
    reached = corner_code[:, 0] | corner_code[:, 1] | corner_code[:, 2]
    unreached = []
    for index in range(6):
        planes = np.uint32(0xF << (4 * index))
        if not np.any((reached & planes) == planes):
            unreached.append(index)
    return tuple(unreached)
