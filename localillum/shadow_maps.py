"""Shadow maps: per light the depth of the casters seen from the light, and the filtered lookup.

Per light a shadow map rendered by our own rasterizer (``localillum.lightview``): directional
lights an orthographic view fitted to the visible geometry, spot lights (cutoff < 90 degrees) a
perspective view over the cone, point lights (and wider spots) a cube map, each sample of an area
light a hemicube about the light's normal (so each of the N x N samples casts its own shadow).
A lookup compares the stored depth with the depth of the receiver's plane (the plane of the
receiving face) on the ray of each texel looked at, minus a bias of
``texel * (bias_constant + bias_slope * tan(theta))`` (texel: the world size of one texel at the
receiver, theta: angle between the face normal and the light direction, tan clamped at 10).
Percentage-closer filtering averages k x k taps one texel apart, each tap a bilinear blend of the
2 x 2 nearest depth comparisons.

Casters are the world faces that do not emit (an area light's own rectangle never shadows its
samples). Everything is deterministic (no random numbers, fixed evaluation order); the lookup
gives the same bits whatever the grouping of its points (blocks of two rows or more multiply as
one product, ``parallel.row_blocks``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .database import WorldGeometry
from .frozen import lock_arrays
from .lightview import LightView, cube_views, directional_view, spot_view
from .parallel import row_blocks, take_rows
from .raycast import caster_faces
from .scene import Light

__all__ = ["ShadowMap", "build_shadow_map", "frame_about", "map_visibility", "unreached_cube_faces"]

_TAN_CAP = 10.0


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
                inside = main + side * local[..., other] >= -slack  # (K, 3) per corner
                reach &= inside[:, 0] | inside[:, 1] | inside[:, 2]
        if not reach.any():
            unreached.append(index)
    return tuple(unreached)


#: Points per block of the lookup: the block's (N, 3) and (k + 1, N) temporaries stay in the L2
#: cache (and below the allocator's mmap threshold, so they are not page-faulted in afresh).
_BLOCK = 4096
#: Texel comparisons per pass of :meth:`_Taps.visibility`: each pass's (k + 1, k + 1, n)
#: temporaries (float32 and float64) stay in the L1/L2 cache.
_PASS_TEXELS = 1 << 15
#: Relative slack of the bounds that let a pass skip the |den| guard and the clamp: far above
#: the float32 rounding (2^-24 per operation, a few operations) that the bounds must cover.
_SLACK = 1e-5


class _Taps:
    """The per-point terms of the k x k PCF lookup of N points in one view, and their visibility.

    The k x k bilinear taps one texel apart read the same (k + 1) x (k + 1) texels (the taps
    share their fractional offsets), so each texel is compared once and the taps' bilinear weights
    add up per texel: along each axis (1 - f, 1, ..., 1, f). The receiver plane's depth at those
    texels comes from the closed form of :meth:`LightView.plane_depth_coefficients`, written as
    d + delta: the offset delta (|delta| <= cap, the clamp) is float32, its relative error ~1e-7
    is ~1e-6 texel; the stored depth minus d is taken in float64, so the knife edge of a
    comparison without bias is decided at float64 precision as with a ray per texel.

    Arrays, point-minor so that every operation runs along the points: (N,) d float64 view
    depth; neg_d32, base32, cap, bias float32 (the negated depth, the perspective denominator's
    constant, the clamp, the bias); fx, fy float64 fractional texel offsets; (k + 1, N) sx, sy
    float32 the plane slope's column and row terms; row, col int64 flat indices into the light's
    stacked depth (``ShadowMap.depth``) of the texel rows (with the view's slot) and columns.
    guarded, clamped: whether some point may meet |den| <= 1e-12 resp. the clamp (else a bound
    rules it out for all, and the pass skips that step: the same values).
    """

    def __init__(
        self,
        view: LightView,
        slot: int,
        p: np.ndarray,
        n: np.ndarray,
        cos_theta: np.ndarray,
        bias_constant: float,
        bias_slope: float,
        kernel: int,
    ) -> None:
        """Points p (N, 3) with face normals n (N, 3) and cosines cos_theta (N,) to the light,
        looked up in ``view``, slot ``slot`` of the stacked depth."""
        self.kernel, self.perspective = kernel, view.projection == "perspective"
        xy, d, g, base = view.plane_depth_coefficients(p, n)
        texel = view.texel_size(d)
        c = np.minimum(np.maximum(np.abs(cos_theta), 1e-6), 1.0)
        tan_theta = np.minimum(np.sqrt(1.0 - c * c) / c, _TAN_CAP)
        radius = kernel // 2
        self.cap = (texel * (radius + 2.0) * _TAN_CAP).astype(np.float32)
        self.bias = (texel * (bias_constant + bias_slope * tan_theta)).astype(np.float32)
        steps = np.arange(-radius, radius + 2)[:, None]  # (k + 1, 1) offsets from the lowest tap's texel
        tx, ty = xy[:, 0] - 0.5, xy[:, 1] - 0.5
        i0, j0 = np.floor(tx), np.floor(ty)
        self.fx, self.fy = tx - i0, ty - j0
        cols, rows = i0 + steps, j0 + steps  # (k + 1, N), float64 integers
        if d.size and not (i0.min() >= radius and i0.max() + radius + 1 <= view.width - 1):
            cols = np.minimum(np.maximum(cols, 0), view.width - 1)  # the map's border texels repeat
        if d.size and not (j0.min() >= radius and j0.max() + radius + 1 <= view.height - 1):
            rows = np.minimum(np.maximum(rows, 0), view.height - 1)
        self.sx = np.subtract(cols + 0.5, xy[:, 0], dtype=np.float64).astype(np.float32)  # dx
        self.sy = np.subtract(rows + 0.5, xy[:, 1], dtype=np.float64).astype(np.float32)
        g32 = g.astype(np.float32)
        self.sx *= g32[:, 0]
        self.sy *= g32[:, 1]
        self.col = cols.astype(np.int64)
        self.row = (rows * view.width + slot * view.width * view.height).astype(np.int64)
        self.d = d
        self.neg_d32 = -d.astype(np.float32)
        self.base32 = base.astype(np.float32)
        # Bounds: |slope| <= S (1 + u) for S = max |sy| + max |sx| (u: float32 rounding); then
        # |den| >= |base| - S (1 + u), less rounding, and |delta| <= |d| S / that.
        reach = np.abs(self.sy).max(axis=0, initial=0.0).astype(np.float64)
        reach += np.abs(self.sx).max(axis=0, initial=0.0)
        reach *= 1.0 + _SLACK
        if self.perspective:
            size = np.abs(self.base32.astype(np.float64))
            margin = size - reach
            # 1e-12 is the guard's threshold; the relative term covers this float64 difference.
            safe = margin > 2e-12 + 1e-9 * size
            with np.errstate(divide="ignore", invalid="ignore"):
                largest = np.abs(self.neg_d32.astype(np.float64)) * reach / margin * (1.0 + _SLACK)
            self.guarded = not safe.all()
            self.clamped = self.guarded or not (largest < self.cap).all()
        else:
            self.guarded = False
            self.clamped = not (reach < self.cap).all()

    def visibility(self, depth: np.ndarray) -> np.ndarray:
        """(N,) float64 filtered visibility, the texels read from ``depth`` (the stacked depth,
        C order)."""
        flat_depth = depth.reshape(-1)
        count, side = self.d.size, self.kernel + 1
        out = np.empty(count)
        step = max(64, _PASS_TEXELS // (side * side))
        for start in range(0, count, step):
            s = slice(start, min(count, start + step))
            slope = self.sy[:, None, s] + self.sx[None, :, s]  # (k + 1 rows, k + 1 columns, n)
            if self.perspective:
                # num / (base + slope) - d = -d slope / (base + slope); a plane through the eye keeps d.
                den = slope + self.base32[s]
                delta = np.multiply(self.neg_d32[s], slope, out=slope)
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    delta /= den  # where |den| <= 1e-12 (or NaN): replaced by 0 next
                if self.guarded:
                    delta[~(np.abs(den) > 1e-12)] = 0.0
            else:
                delta = slope
            if self.clamped:
                cap = self.cap[s]
                np.maximum(delta, -cap, out=delta)  # the clamp to [-cap, cap]
                np.minimum(delta, cap, out=delta)
            delta -= self.bias[s]
            stored = np.take(flat_depth, self.row[:, None, s] + self.col[None, :, s])
            stored -= self.d[s]
            lit = stored >= delta
            # Weights (1 - f, 1, ..., 1, f) written as lerps: all comparisons equal give exactly 0 or 1.
            first, last = lit[:, 0].astype(np.float64), lit[:, -1].astype(np.float64)
            middle = np.zeros(first.shape, np.uint8)  # an exact count: any order
            for column in range(1, side - 1):
                middle += lit[:, column]
            across = first + self.fx[s] * (last - first) + middle  # (k + 1 rows, n)
            # The rows' middle sum taken as (n, k - 1) rows: NumPy's order of summation (pairwise
            # from 8 terms on) is then that of the first implementation.
            inner = np.ascontiguousarray(across[1:-1].T).sum(axis=1)
            total = across[0] + self.fy[s] * (across[-1] - across[0]) + inner
            out[s] = total / (self.kernel * self.kernel)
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
    bilinear tap). Points outside a spot's map are lit (the spot's own falloff darkens them).

    A cube map's points are grouped by the face of their dominant axis with one stable sort (no
    mask per face) and looked up per face in cache-sized blocks; the texels of all faces are read
    from one stacked array (``ShadowMap.depth``)."""
    p = np.ascontiguousarray(p_world, dtype=np.float64)
    n = np.ascontiguousarray(n_face_world, dtype=np.float64)
    count = p.shape[0]
    visibility = np.ones(count)
    first = next((view for view in shadow_map.views if view is not None), None)
    if first is None:  # a cube none of whose faces any receiver can look up
        return visibility
    terms = (bias_constant, bias_slope, kernel)
    if shadow_map.position is None:
        to_light = np.broadcast_to(first.view_from_world[2, :3], (min(count, _BLOCK), 3))  # -forward
        for part in row_blocks(0, count, _BLOCK):
            cos_theta = np.einsum("ij,ij->i", n[part], to_light[: part.stop - part.start])
            taps = _Taps(first, 0, p[part], n[part], cos_theta, *terms)
            visibility[part] = taps.visibility(shadow_map.depth)
        return visibility
    # Per block of points (every operation acts on rows; blocks keep the temporaries in cache):
    # the cosine to the light and, for a cube, the face of the dominant axis (cube frame).
    cube = shadow_map.kind == "cube"
    cos_theta = np.empty(count)
    face = np.empty(count, dtype=np.int8)
    depth = np.empty(count)
    for part in row_blocks(0, count, _BLOCK):
        to_light = shadow_map.position - p[part]
        square = to_light * to_light
        distance = np.sqrt((square[:, 0] + square[:, 1]) + square[:, 2])  # np.linalg.norm's sum
        cos_theta[part] = np.einsum("ij,ij->i", n[part], to_light) / np.where(distance > 0, distance, 1.0)
        if cube:
            local = np.matmul(-to_light, shadow_map.cube_from_world.T)
            axis = np.argmax(np.abs(local), axis=1)
            face[part] = 2 * axis + (np.take_along_axis(local, axis[:, None], axis=1)[:, 0] < 0)
        else:
            depth[part] = first.project(p[part])[1]
    if not cube:
        groups = [(first, 0, np.flatnonzero(depth > 0))]  # points behind the spot stay lit
    else:
        order = np.argsort(face, kind="stable")  # one sort instead of a mask per face
        ends = np.cumsum(np.bincount(face, minlength=6))
        # Points of a skipped face (behind a one-sided emitter, whose lobe is 0 there) stay lit.
        groups = [
            (view, int(shadow_map.slot[k]), order[(ends[k - 1] if k else 0) : ends[k]])
            for k, view in enumerate(shadow_map.views)
            if view is not None
        ]
    for view, slot, points in groups:
        for part in row_blocks(0, points.size, _BLOCK):
            pick = points[part]
            taps = _Taps(view, slot, take_rows(p, pick), take_rows(n, pick), cos_theta[pick], *terms)
            visibility[pick] = taps.visibility(shadow_map.depth)
    return visibility
