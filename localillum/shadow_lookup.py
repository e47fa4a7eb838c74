"""The shadow-map lookup: the filtered visibility of a light at points, from its :class:`ShadowMap`.

A lookup compares the stored depth with the depth of the receiver's plane (the plane of the
receiving face) on the ray of each texel looked at, minus a bias of
``texel * (bias_constant + bias_slope * tan(theta))`` (texel: the world size of one texel at the
receiver, theta: angle between the face normal and the light direction, tan clamped at 10).
Percentage-closer filtering averages k x k taps one texel apart, each tap a bilinear blend of the
2 x 2 nearest depth comparisons.

Everything is deterministic (no random numbers, fixed evaluation order); the lookup gives the
same bits whatever the grouping of its points (blocks of two rows or more multiply as one
product, ``parallel.row_blocks``), and the same bits as its first vectorisation (kept as the
oracle ``tests/support/shadow_lookup_v1.py``).
"""

from __future__ import annotations

import numpy as np

from .lightview import LightView
from .parallel import PRODUCT_ROWS, row_blocks, take_rows
from .shadow_maps import ShadowMap

__all__ = ["map_visibility"]

_TAN_CAP = 10.0
#: Points per block of the lookup: the block's (N, 3) and (k + 1, N) temporaries stay in the L2
#: cache, and its (N, 3) x (3, 3) products stay on the calling thread (``parallel.PRODUCT_ROWS``).
#: 8192 rather than 4096: half the per-call overhead of NumPy, about 10 % of the lookup (measured).
_BLOCK = PRODUCT_ROWS
#: Texel comparisons per pass of :meth:`_Taps.visibility`: each pass's (k + 1, k + 1, n)
#: temporaries (float32 and float64, 0.25-0.5 MiB) stay in the L2 cache.
_PASS_TEXELS = 1 << 16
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
    reach: (N,) float64 a bound on |sx + sy| over the point's texels. guarded, clamped: whether
    some point may meet |den| <= 1e-12 resp. the clamp (else the bounds rule it out for all, and
    the pass skips that step: the same values).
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
        x, y, d, gx, gy, base = _plane_terms(view, p, n)
        texel = view.texel_size(d)
        c = np.abs(cos_theta)
        np.maximum(c, 1e-6, out=c)
        np.minimum(c, 1.0, out=c)
        tan_theta = c * c
        np.subtract(1.0, tan_theta, out=tan_theta)
        np.sqrt(tan_theta, out=tan_theta)
        tan_theta /= c
        np.minimum(tan_theta, _TAN_CAP, out=tan_theta)
        radius = kernel // 2
        cap = texel * (radius + 2.0)
        cap *= _TAN_CAP
        self.cap = cap.astype(np.float32)
        tan_theta *= bias_slope
        tan_theta += bias_constant
        tan_theta *= texel
        self.bias = tan_theta.astype(np.float32)
        tx, ty = x - 0.5, y - 0.5
        i0, j0 = np.floor(tx), np.floor(ty)
        self.fx, self.fy = tx - i0, ty - j0
        steps = np.arange(-radius, radius + 2)[:, None]  # (k + 1, 1) offsets from the lowest tap's texel
        # Where the border clamps no texel (the usual case), sx = (i0 + steps + 0.5) - x is
        # computed as steps + ((i0 + 0.5) - x): the bracket is exact (i0 >= 0 puts x >= 0.5
        # within a texel of i0 + 0.5), so it is one rounding of the same exact value.
        inside_x = not (d.size and not (i0.min() >= radius and i0.max() + radius + 1 <= view.width - 1))
        inside_y = not (d.size and not (j0.min() >= radius and j0.max() + radius + 1 <= view.height - 1))
        self.sx, self.col = _offsets(i0, x, steps, view.width, inside_x)
        self.sy, rows = _offsets(j0, y, steps, view.height, inside_y)
        self.sx *= gx.astype(np.float32)
        self.sy *= gy.astype(np.float32)
        rows *= view.width
        rows += slot * view.width * view.height
        self.row = rows
        self.d = d
        self.neg_d32 = -d.astype(np.float32)
        self.base32 = base.astype(np.float32)
        # Bounds: |slope| <= S (1 + u) for S = max |sy| + max |sx| (u: float32 rounding); then
        # |den| >= |base| - S (1 + u), less rounding, and |delta| <= |d| S / that. The offsets
        # are monotone along their axis (rounding is monotone), so their largest magnitude is
        # at the first or the last row (column).
        reach = np.maximum(np.abs(self.sy[0]), np.abs(self.sy[-1])).astype(np.float64)
        reach += np.maximum(np.abs(self.sx[0]), np.abs(self.sx[-1]))
        reach *= 1.0 + _SLACK
        self.reach = reach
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
            lit = np.greater_equal(stored, delta).view(np.uint8)
            # Weights (1 - f, 1, ..., 1, f) written as lerps: all comparisons equal give exactly 0 or 1.
            first, last = lit[:, 0].astype(np.float64), lit[:, -1].astype(np.float64)
            across = last - first
            across *= self.fx[s]
            across += first
            if side > 2:
                middle = lit[:, 1] + lit[:, 2] if side > 3 else lit[:, 1].copy()  # an exact count
                for column in range(3, side - 1):
                    middle += lit[:, column]
                across += middle  # (k + 1 rows, n)
            total = across[-1] - across[0]
            total *= self.fy[s]
            total += across[0]
            if side > 2:
                total += _row_sum(across[1:-1])
            out[s] = total / (self.kernel * self.kernel)
        return out


def _offsets(
    start: np.ndarray, at: np.ndarray, steps: np.ndarray, size: int, inside: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Per point (N,) its k + 1 texels along one axis from ``start`` + ``steps`` (k + 1, 1),
    clamped to [0, size) unless ``inside``: the float32 offsets (texel centre - ``at``)
    (k + 1, N) and the int64 texel indices (k + 1, N)."""
    if inside:
        offset = np.add(steps, (start + 0.5) - at).astype(np.float32)
        return offset, start.astype(np.int64) + steps
    texels = np.minimum(np.maximum(start + steps, 0), size - 1)  # the map's border texels repeat
    return np.subtract(texels + 0.5, at, dtype=np.float64).astype(np.float32), texels.astype(np.int64)


def _row_sum(rows: np.ndarray) -> np.ndarray:
    """(n,) sum over the m rows of (m, n) ``rows``, in the order of the first implementation
    (NumPy's sum of each point's m values: from the left below 8 terms, pairwise from 8 on)."""
    if rows.shape[0] >= 8:
        summed: np.ndarray = np.ascontiguousarray(rows.T).sum(axis=1)
        return summed
    total: np.ndarray = rows[0].copy()
    for row in rows[1:]:
        total += row
    return total


def _plane_terms(
    view: LightView, p: np.ndarray, n: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`LightView.plane_depth_coefficients` of points p (N, 3) with plane normals n (N, 3)
    as (N,) columns x, y, d, g_x, g_y, base: the same products and operations, bit for bit."""
    m = view.view_from_world
    p_view = p @ m[:3, :3].T + m[:3, 3]
    n_view = n @ m[:3, :3].T
    d = -p_view[:, 2]
    h = p @ view.raster_from_world[:, :3].T + view.raster_from_world[:, 3]
    w = np.where(h[:, 2] > 0, h[:, 2], 1.0)
    x, y = h[:, 0] / w, h[:, 1] / w
    gx = n_view[:, 0] * (2.0 / (view.width * view.clip_from_view[0, 0]))
    gy = n_view[:, 1] * (-2.0 / (view.height * view.clip_from_view[1, 1]))
    if view.projection == "perspective":
        base = np.einsum("ij,ij->i", n_view, p_view) / np.where(d > 0, d, 1.0)
        return x, y, d, gx, gy, base
    nz = n_view[:, 2]
    ok = np.abs(nz) > 1e-12
    scale = np.divide(1.0, nz, out=np.zeros_like(nz), where=ok)
    return x, y, d, gx * scale, gy * scale, np.zeros_like(d)


def _dominant_face(local: np.ndarray) -> np.ndarray:
    """(N,) int8 cube face 2 a + (x_a < 0) of points local (N, 3) (cube frame, light at the
    origin), a = the first axis of largest |x_a| (``np.argmax``'s choice on ties)."""
    size = np.abs(local)
    x_wins = (size[:, 0] >= size[:, 1]) & (size[:, 0] >= size[:, 2])
    y_wins = size[:, 1] >= size[:, 2]
    negative = (local < 0).view(np.uint8)
    face = np.where(y_wins, 2 + negative[:, 1], 4 + negative[:, 2]).astype(np.int8)
    return np.where(x_wins, negative[:, 0].astype(np.int8), face)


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
    rotation = shadow_map.cube_from_world
    # The product with the identity gives the same values (up to the sign of a zero, which
    # neither |x| nor x < 0 sees): a point light's cube needs no rotation.
    aligned = bool(np.array_equal(rotation, np.eye(3)))
    cos_theta = np.empty(count)
    face = np.empty(count, dtype=np.int8)
    depth = np.empty(count)
    for part in row_blocks(0, count, _BLOCK):
        to_light = shadow_map.position - p[part]
        square = to_light * to_light
        distance = np.sqrt((square[:, 0] + square[:, 1]) + square[:, 2])  # np.linalg.norm's sum
        cos_theta[part] = np.einsum("ij,ij->i", n[part], to_light) / np.where(distance > 0, distance, 1.0)
        if cube:
            face[part] = _dominant_face(-to_light if aligned else np.matmul(-to_light, rotation.T))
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
