"""The rasterizer as it was before the scan and resolve were restructured (issue 20 item 5, second
round), kept verbatim below this docstring as a slow oracle (commit 89bf1ce).

``localillum.rasterizer`` was rewritten for speed: per-triangle setup once in group order, the edge
tests as broadcast comparisons of the row and column tables (no summed block), depth-only
resolution for light views. The rewrite claims the same fragments bit for bit (pixel, face,
clipped, depth, bary); ``tests/localillum/test_rasterizer_speed.py`` compares it with this copy.
Its original module docstring follows as a comment.
"""

# Rasterization with edge functions, the top-left fill rule and a z-buffer (stage 6.1-6.2).
#
# Positions are snapped to 1/256 pixel (``projection.SUBPIXEL_BITS``) and the edge functions are
# evaluated in exact int64 arithmetic at pixel centres (i + 0.5, j + 0.5). A pixel centre that lies
# exactly on an edge belongs to the triangle for which that edge is a *top* edge (horizontal, the
# triangle below it; raster y points down) or a *left* edge (the triangle to its right). Two
# triangles sharing an edge have exactly opposite integer edge functions, so every pixel centre on
# a shared edge is covered by exactly one of them: meshes are watertight, with no double hits.
#
# Visibility: each covered pixel candidate gets the 64-bit key (float32 bits of z_ndc << 32 | triangle
# index); the per-pixel minimum key (``np.minimum.at``) is the nearest triangle, ties broken by the
# lower triangle index. The result does not depend on processing order: bit-for-bit repeatable.
#
# Vectorisation: triangles are grouped by the rounded-up size of their pixel bounding box; each
# group is processed as one (triangles, rows, columns) block, in chunks of at most
# ``settings.max_fragments`` candidates. This per-group loop is the only loop of the pipeline.
#
# Precision, per step: coverage is exact int64 (edge functions of 1/256-pixel fixed-point
# positions; products reach 2^41 at 4K, beyond int32 and beyond float32's 24-bit mantissa). Depth
# for visibility is evaluated in float64 and compared as float32 bits (the key's 32 high bits):
# evaluating it in float32 would move near-coplanar ties (intersection lines, the golden images'
# and the OpenGL test's pixels) from one triangle to another. Barycentrics and view depth are
# float64: near-clipped triangles have 1/w varying by orders of magnitude, so a float32 q-plane
# would put the oracle test's 1e-6 agreement at risk (kept float64; float32 here was not tried).
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from localillum.frozen import lock_arrays
from localillum.parallel import for_chunks, thread_count
from localillum.projection import SUBPIXEL_BITS, ScreenTriangles

__all__ = ["rasterize_v1"]

_ONE = 1 << SUBPIXEL_BITS
_HALF = _ONE // 2
_EMPTY = np.uint64(np.iinfo(np.uint64).max)
_LOW32 = np.uint64(0xFFFFFFFF)
#: int32 edge sums are used when |E| < 2^30 over the block; -2^30 marks candidates outside the box.
_OUTSIDE = 1 << 30
#: Candidates scanned per block: the block's int32 sums, masks and covered-candidate arrays stay
#: in the L2 cache (a few MiB) instead of streaming through memory.
_SCAN_CANDIDATES = 1 << 16


@dataclass(frozen=True, eq=False)
class Fragments:
    """The visible surface at every covered pixel centre of a (height, width) image.

    Stored compactly, one entry per covered pixel (P of them), in row-major pixel order:

    pixel: (P,) int64 flat pixel index j * width + i, ascending.
    face: (P,) int64 index into ``world.faces`` of the world face seen at the pixel centre.
    clipped: (P,) int64 index into the ``ScreenTriangles`` (the clipped triangle) seen there;
        ``screen.source_face[clipped] == face``.
    depth: (P,) float64 view depth d = -z_view [scene units] at the pixel centre.
    bary: (P, 3) float64 barycentric weights of the pixel centre with respect to the three world
        vertices of ``face`` (perspective-correct, or screen-linear when asked for).
    Invariant: bary sums to 1 (up to rounding) and bary >= -eps, eps from the 1/256-pixel
    snapping of coverage. The dense (H, W) views ``pix_to_face`` (-1 where empty), ``zbuf``
    (float32, +inf where empty) and ``bary_image`` (0 where empty) are derived on demand.
    """

    width: int
    height: int
    pixel: np.ndarray
    face: np.ndarray
    clipped: np.ndarray
    depth: np.ndarray
    bary: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    def _dense(self, values: np.ndarray, fill: float, dtype: type[np.generic]) -> np.ndarray:
        out = np.full((self.width * self.height, *values.shape[1:]), fill, dtype=dtype)
        out[self.pixel] = values
        return out.reshape(self.height, self.width, *values.shape[1:])

    @property
    def pix_to_face(self) -> np.ndarray:
        return self._dense(self.face, -1, np.int64)

    @property
    def pix_to_clipped(self) -> np.ndarray:
        return self._dense(self.clipped, -1, np.int64)

    @property
    def zbuf(self) -> np.ndarray:
        return self._dense(self.depth, np.inf, np.float32)

    @property
    def bary_image(self) -> np.ndarray:
        return self._dense(self.bary, 0.0, np.float64)


@dataclass(frozen=True, eq=False)
class EdgeSetup:
    """Integer edge equations E_k(P) = A_k X + B_k Y + C_k of T triangles (k = edge opposite
    vertex k), oriented so that the interior is E > 0, plus the fill-rule bias (0 on top/left
    edges, -1 elsewhere, so ``E + bias >= 0`` is the coverage test).

    a, b, c, bias: (T, 3) int64. area2: (T,) int64 twice the |area| in fixed-point units (> 0).
    keep: (T,) bool, False for zero-area triangles (they cover no pixel).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    bias: np.ndarray
    area2: np.ndarray
    keep: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def setup_edges(xy_fixed: np.ndarray) -> EdgeSetup:
    """Edge equations of triangles given by (T, 3, 2) int64 fixed-point raster positions."""
    x, y = xy_fixed[..., 0], xy_fixed[..., 1]
    xa, ya = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)  # vertex k + 1
    xb, yb = np.roll(x, -2, axis=1), np.roll(y, -2, axis=1)  # vertex k + 2
    a = -(yb - ya)
    b = xb - xa
    area = a[:, 0] * x[:, 0] + b[:, 0] * y[:, 0] - (a[:, 0] * xa[:, 0] + b[:, 0] * ya[:, 0])
    sign = np.sign(area)
    a = a * sign[:, None]
    b = b * sign[:, None]
    c = -(a * xa + b * ya)
    top_left = (a > 0) | ((a == 0) & (b > 0))
    bias = np.where(top_left, 0, -1).astype(np.int64)
    return EdgeSetup(a, b, c, bias, np.abs(area), area != 0)


#: Block sizes (pixels per side) a bounding box is rounded up to: 2^k and 3 * 2^k, so a block
#: wastes less than 1.5x per axis on candidates outside the box (powers of two alone: 2x).
_BLOCK_SIZES = np.unique(np.concatenate([2 ** np.arange(16), 3 * 2 ** np.arange(15)])).astype(np.int64)


def _block_index(values: np.ndarray) -> np.ndarray:
    """Index into _BLOCK_SIZES of the smallest block size >= each value (values >= 1)."""
    return np.searchsorted(_BLOCK_SIZES, values)


def rasterize_v1(
    screen: ScreenTriangles,
    width: int,
    height: int,
    *,
    perspective: bool = True,
    max_fragments: int = 1 << 20,
    threads: int = 1,
) -> Fragments:
    """Rasterize screen triangles into an (height, width) z-buffered :class:`Fragments`.

    perspective: interpolate barycentrics perspective-correctly (divide by w); False gives the
    screen-linear interpolation of the classic scan-line shader. threads: worker threads (0: one
    per core); the result does not depend on it.
    """
    edges = setup_edges(screen.xy_fixed)
    x, y = screen.xy_fixed[..., 0], screen.xy_fixed[..., 1]
    # Corner extremes per triangle (elementwise over the three corners: NumPy reduces a
    # length-3 axis slowly). Pixel-centre bounding boxes: i + 0.5 >= x_min  <=>
    # i >= ceil((X_min - HALF) / ONE).
    x_lo, x_hi = (f(f(x[:, 0], x[:, 1]), x[:, 2]) for f in (np.minimum, np.maximum))
    y_lo, y_hi = (f(f(y[:, 0], y[:, 1]), y[:, 2]) for f in (np.minimum, np.maximum))
    i_min = np.maximum(-((-(x_lo - _HALF)) // _ONE), 0)
    i_max = np.minimum((x_hi - _HALF) // _ONE, width - 1)
    j_min = np.maximum(-((-(y_lo - _HALF)) // _ONE), 0)
    j_max = np.minimum((y_hi - _HALF) // _ONE, height - 1)
    box_w = i_max - i_min + 1
    box_h = j_max - j_min + 1
    alive = edges.keep & (box_w > 0) & (box_h > 0)
    triangle_ids = np.flatnonzero(alive)

    planes = _attribute_planes(screen)
    blocks = []  # (triangle ids, block width, block height), in a fixed order
    if triangle_ids.size:
        group_code = _block_index(box_w[triangle_ids]) * 64 + _block_index(box_h[triangle_ids])
        order = np.argsort(group_code, kind="stable")
        sorted_ids, sorted_codes = triangle_ids[order], group_code[order]
        starts = np.flatnonzero(np.r_[True, sorted_codes[1:] != sorted_codes[:-1]])
        ends = np.r_[starts[1:], sorted_codes.size]
        for start, end in zip(starts, ends, strict=True):
            gw = int(_BLOCK_SIZES[sorted_codes[start] // 64])
            gh = int(_BLOCK_SIZES[sorted_codes[start] % 64])
            per_chunk = max(1, min(max_fragments, _SCAN_CANDIDATES) // (gw * gh))
            for chunk_start in range(start, end, per_chunk):
                blocks.append((sorted_ids[chunk_start : min(end, chunk_start + per_chunk)], gw, gh))

    # Each worker min-merges its share of the blocks into its own key buffer; the minimum over
    # buffers is order independent, so the thread count cannot change the result.
    workers = max(1, min(thread_count(threads), len(blocks)))
    zkeys = [np.full(width * height, _EMPTY, dtype=np.uint64) for _ in range(workers)]

    def scan(worker: int) -> None:
        for ids, gw, gh in blocks[worker::workers]:
            _scan_block(ids, gw, gh, edges, i_min, j_min, box_w, box_h, planes.z, width, zkeys[worker])

    for_chunks(workers, lambda part: scan(part.start), workers, chunk=1)
    zkey = zkeys[0]
    for other in zkeys[1:]:
        np.minimum(zkey, other, out=zkey)

    pixel = np.flatnonzero(zkey != _EMPTY)
    tri = (zkey[pixel] & _LOW32).astype(np.int64)
    weights = np.empty((pixel.size, 3))
    depth = np.empty(pixel.size)

    # Component-major copies (coefficient, k, T): gathering rows of a (T,) array is about 3x
    # faster than gathering (3, 3) blocks of a (T, 3, 3) one, and faster than one gather of
    # 72-byte rows (take_rows) followed by strided arithmetic (measured).
    q_soa = np.ascontiguousarray(planes.q.transpose(1, 2, 0))
    lam_soa = None if perspective else np.ascontiguousarray(planes.lam.transpose(1, 2, 0))
    any_clipped = bool(planes.clipped.any())

    def evaluate(soa: np.ndarray, t: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """(3, C) plane values, (1 term + x term) + y term."""
        values = np.take(soa[2], t, axis=1)
        values += np.take(soa[0], t, axis=1) * px
        values += np.take(soa[1], t, axis=1) * py
        return values

    def resolve(part: slice) -> None:
        t = tri[part]
        row = pixel[part] // width
        px = (pixel[part] - row * width) + 0.5
        py = row + 0.5
        q_at = evaluate(q_soa, t, px, py)
        total = q_at[0] + q_at[1]
        total += q_at[2]
        np.divide(1.0, total, out=depth[part])
        w = (np.divide(q_at, total, out=q_at) if lam_soa is None else evaluate(lam_soa, t, px, py)).T
        # Only triangles cut by the clipper need their weights mapped back to the source face.
        if any_clipped:
            clipped = planes.clipped[t]
            if np.any(clipped):
                w = np.ascontiguousarray(w)
                w[clipped] = np.einsum("pk,pkj->pj", w[clipped], screen.weights[t[clipped]])
        weights[part] = w

    for_chunks(pixel.size, resolve, threads)

    return Fragments(width, height, pixel, screen.source_face[tri], tri, depth, weights)


@dataclass(frozen=True, eq=False)
class _Planes:
    """Per-triangle affine functions of the raster position (x, y) in pixels.

    lam: (T, 3, 3): lam[t, 0] * x + lam[t, 1] * y + lam[t, 2] = the screen barycentrics (3,).
    q: (T, 3, 3): the same for q_k = lam_k / w_k (perspective-correct weights are q / sum(q),
    and the view depth is 1 / sum(q)). z: (T, 3): z_ndc = z[t, 0] x + z[t, 1] y + z[t, 2].
    clipped: (T,) bool, the triangle's weights are not the identity.
    They come from the unsnapped float positions, so attributes do not inherit the coverage
    snapping error (a near-clipped triangle with 1/w varying by orders of magnitude would
    amplify it); a weight can then be negative by about the snapping error, 1/512 pixel.
    """

    lam: np.ndarray
    q: np.ndarray
    z: np.ndarray
    clipped: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def _attribute_planes(screen: ScreenTriangles) -> _Planes:
    x, y = screen.xy_raster[..., 0], screen.xy_raster[..., 1]
    xa, ya = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)
    xb, yb = np.roll(x, -2, axis=1), np.roll(y, -2, axis=1)
    alpha, beta = -(yb - ya), xb - xa
    gamma = -(alpha * xa + beta * ya)
    area = alpha[:, 0] * x[:, 0] + beta[:, 0] * y[:, 0] + gamma[:, 0]
    safe = np.where(area != 0, area, 1.0)[:, None]
    lam = np.stack([alpha / safe, beta / safe, gamma / safe], axis=1)  # (T, coef, k)
    q = lam * screen.inv_w[:, None, :]
    z = np.einsum("tck,tk->tc", lam, screen.z_ndc)
    clipped = np.any(screen.weights != np.eye(3), axis=(1, 2))
    return _Planes(lam, q, z, clipped)


def _scan_block(
    ids: np.ndarray,
    gw: int,
    gh: int,
    edges: EdgeSetup,
    i_min: np.ndarray,
    j_min: np.ndarray,
    box_w: np.ndarray,
    box_h: np.ndarray,
    z_plane: np.ndarray,
    width: int,
    zkey: np.ndarray,
) -> None:
    """Coverage and depth of the (len(ids), gh, gw) candidate block; min-merge into zkey.

    E_k at candidate (dx, dy) of a block is row_k(dy) + col_k(dx), with row_k = E_k(origin) +
    B_k ONE dy and col_k = A_k ONE dx: two small (n, gh) and (n, gw) tables and one broadcast
    add per edge into a reused buffer. The sum is exact in int32 when the block's bound on |E|
    is below 2^30 (triangles up to about 60 x 60 pixels; checked per block, int64 otherwise):
    half the memory traffic of int64 with the same integers. Candidates outside the triangle's
    pixel box get a row/column term on edge 0 below minus the bound of the other term (-2^30 in
    int32), so they fail the test without a separate mask pass.
    """
    n = ids.size
    dx = np.arange(gw, dtype=np.int64)
    dy = np.arange(gh, dtype=np.int64)
    i0, j0 = i_min[ids], j_min[ids]
    a, b = edges.a[ids], edges.b[ids]
    e_origin = a * (i0 * _ONE + _HALF)[:, None] + b * (j0 * _ONE + _HALF)[:, None] + edges.c[ids]
    e_origin += edges.bias[ids]  # (n, 3)
    step_x, step_y = a * _ONE, b * _ONE
    bound = np.abs(e_origin) + np.abs(step_x) * (gw - 1) + np.abs(step_y) * (gh - 1)
    largest = int(bound.max())
    dtype = np.int32 if largest < _OUTSIDE else np.int64
    outside = _OUTSIDE if largest < _OUTSIDE else largest + 1  # row or column term alone <= bound
    buffer = np.empty((n, gh, gw), dtype=dtype)
    test = np.empty((n, gh, gw), dtype=bool)
    inside = np.empty((n, gh, gw), dtype=bool)
    for k in range(3):
        row = e_origin[:, k, None] + step_y[:, k, None] * dy  # (n, gh) int64, exact
        col = step_x[:, k, None] * dx  # (n, gw)
        if k == 0:
            row[dy[None, :] >= box_h[ids][:, None]] = -outside
            col[dx[None, :] >= box_w[ids][:, None]] = -outside
        np.add(row.astype(dtype)[:, :, None], col.astype(dtype)[:, None, :], out=buffer)
        if k == 0:
            np.greater_equal(buffer, 0, out=inside)
        else:
            np.greater_equal(buffer, 0, out=test)
            inside &= test
    # Depth and pixel index only at covered candidates (a third to a half of the block):
    # z = (z0 + z_y dy) + z_x dx, the same operations in the same order as on the whole block.
    # np.nonzero of the 3-d mask, from its flat indices (a 3-d nonzero is ~10x slower here).
    flat = np.flatnonzero(inside)
    t = flat // (gh * gw)
    cy = flat - t * (gh * gw)
    cx = cy % gw
    cy //= gw
    plane = z_plane[ids]
    z0 = plane[:, 0] * (i0 + 0.5) + plane[:, 1] * (j0 + 0.5) + plane[:, 2]
    z = z0[t] + plane[t, 1] * cy
    z += plane[t, 0] * cx
    np.clip(z, 0.0, 1.0, out=z)
    key = z.astype(np.float32).view(np.uint32).astype(np.uint64)
    key <<= np.uint64(32)
    key |= ids[t].astype(np.uint64)
    pixel = (j0 * width + i0)[t]
    pixel += cy * width
    pixel += cx
    np.minimum.at(zkey, pixel, key)
