"""Rasterization with edge functions, the top-left fill rule and a z-buffer (stage 6.1-6.2).

Positions are snapped to 1/256 pixel (``projection.SUBPIXEL_BITS``) and the edge functions are
evaluated in exact int64 arithmetic at pixel centres (i + 0.5, j + 0.5). A pixel centre that lies
exactly on an edge belongs to the triangle for which that edge is a *top* edge (horizontal, the
triangle below it; raster y points down) or a *left* edge (the triangle to its right). Two
triangles sharing an edge have exactly opposite integer edge functions, so every pixel centre on
a shared edge is covered by exactly one of them: meshes are watertight, with no double hits.

Visibility: each covered pixel candidate gets the 64-bit key (float32 bits of z_ndc << 32 | triangle
index); the per-pixel minimum key (``np.minimum.at``) is the nearest triangle, ties broken by the
lower triangle index. The result does not depend on processing order: bit-for-bit repeatable.

Vectorisation: triangles are grouped by the rounded-up size of their pixel bounding box; each
group is processed as one (triangles, rows, columns) block, in chunks of at most
``settings.max_fragments`` candidates. This per-group loop is the only loop of the pipeline.
The per-triangle setup (edge values at the block origin, steps, depth plane) is computed once
for all triangles in block order, so a block is a slice; a candidate's coverage is three
broadcast comparisons of small row and column tables, never a summed block.

Two entry points: :func:`rasterize` (the camera: :class:`Fragments` with barycentrics) and
:func:`rasterize_depth` (a light view: :class:`Coverage`, the same visible surface and view
depth without the weights). Both give the same pixels, faces and depths bit for bit.

Precision, per step: coverage is exact int64 (edge functions of 1/256-pixel fixed-point
positions; products reach 2^41 at 4K, beyond int32 and beyond float32's 24-bit mantissa). Depth
for visibility is evaluated in float64 and compared as float32 bits (the key's 32 high bits):
evaluating it in float32 would move near-coplanar ties (intersection lines, the golden images'
and the OpenGL test's pixels) from one triangle to another. Barycentrics and view depth are
float64: near-clipped triangles have 1/w varying by orders of magnitude, so a float32 q-plane
would put the oracle test's 1e-6 agreement at risk (kept float64; float32 here was not tried).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frozen import lock_arrays
from .parallel import for_chunks, take_rows, thread_count
from .projection import SUBPIXEL_BITS, ScreenTriangles

__all__ = ["Coverage", "EdgeSetup", "Fragments", "rasterize", "rasterize_depth", "setup_edges"]

_ONE = 1 << SUBPIXEL_BITS
_HALF = _ONE // 2
_EMPTY = np.uint64(np.iinfo(np.uint64).max)
#: Columns of vertex k + 1 and k + 2 for k = 0, 1, 2 (np.roll of a length-3 axis, without its copies).
_NEXT, _AFTER = [1, 2, 0], [2, 0, 1]
_LOW32 = np.uint64(0xFFFFFFFF)
#: Candidates scanned per block: the block's masks and covered-candidate arrays stay in the L2
#: cache (a few MiB) instead of streaming through memory.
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
    xa, ya = x[:, _NEXT], y[:, _NEXT]  # vertex k + 1
    xb, yb = x[:, _AFTER], y[:, _AFTER]  # vertex k + 2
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


def rasterize(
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
    planes = _attribute_planes(screen)
    pixel, tri = _nearest(screen, planes, width, height, max_fragments, threads)
    weights = np.empty((pixel.size, 3))
    depth = np.empty(pixel.size)

    # Component-major copies (coefficient, k, T): gathering rows of a (T,) array is about 3x
    # faster than gathering (3, 3) blocks of a (T, 3, 3) one, and faster than one gather of
    # 72-byte rows (take_rows) followed by strided arithmetic (measured).
    q_soa = np.ascontiguousarray(planes.q.transpose(1, 2, 0))
    lam_soa = None if perspective else np.ascontiguousarray(planes.lam.transpose(1, 2, 0))
    any_clipped = bool(planes.clipped.any())

    def resolve(part: slice) -> None:
        t = tri[part]
        px, py = _centres(pixel[part], width)
        q_at = _evaluate(q_soa, t, px, py)
        total = q_at[0] + q_at[1]
        total += q_at[2]
        np.divide(1.0, total, out=depth[part])
        w = weights[part]
        if lam_soa is None:
            np.divide(q_at, total, out=w.T)
        else:
            w.T[...] = _evaluate(lam_soa, t, px, py)
        # Only triangles cut by the clipper need their weights mapped back to the source face.
        if any_clipped:
            clipped = planes.clipped[t]
            if np.any(clipped):
                w[clipped] = np.einsum("pk,pkj->pj", w[clipped], screen.weights[t[clipped]])

    for_chunks(pixel.size, resolve, threads)

    return Fragments(width, height, pixel, screen.source_face[tri], tri, depth, weights)


@dataclass(frozen=True, eq=False)
class Coverage:
    """The nearest surface at every covered pixel centre, without interpolation weights: what a
    depth-only view (a shadow map's light view) needs. The same P entries as :class:`Fragments`
    of the same triangles, bit for bit (pixel, face, clipped, perspective-correct depth).

    pixel, face, clipped: (P,) int64; depth: (P,) float64 1 / sum_k(q_k) at the pixel centre, the
    view depth d = w_clip of a perspective view [scene units].
    """

    width: int
    height: int
    pixel: np.ndarray
    face: np.ndarray
    clipped: np.ndarray
    depth: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def rasterize_depth(
    screen: ScreenTriangles, width: int, height: int, *, max_fragments: int = 1 << 20, threads: int = 1
) -> Coverage:
    """:func:`rasterize` (perspective) without the barycentrics: visibility and depth only."""
    planes = _attribute_planes(screen)
    pixel, tri = _nearest(screen, planes, width, height, max_fragments, threads)
    depth = np.empty(pixel.size)
    q_soa = np.ascontiguousarray(planes.q.transpose(1, 2, 0))

    def resolve(part: slice) -> None:
        q_at = _evaluate(q_soa, tri[part], *_centres(pixel[part], width))
        total = q_at[0] + q_at[1]
        total += q_at[2]
        np.divide(1.0, total, out=depth[part])

    for_chunks(pixel.size, resolve, threads)
    return Coverage(width, height, pixel, screen.source_face[tri], tri, depth)


def _centres(pixel: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Raster x, y (float64) of the centres of flat pixel indices ``pixel``."""
    row = pixel // width
    return (pixel - row * width) + 0.5, row + 0.5


def _evaluate(soa: np.ndarray, t: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """(3, C) plane values of triangles t at (px, py): (1 term + x term) + y term."""
    values = np.take(soa[2], t, axis=1)
    values += np.take(soa[0], t, axis=1) * px
    values += np.take(soa[1], t, axis=1) * py
    return values


@dataclass(frozen=True, eq=False)
class _Scan:
    """The scan setup of the T rasterized triangles, in block order (triangles of one block
    size are consecutive), so that a block is a slice.

    ids: (T,) uint64 triangle index (the key's low bits). e_origin: (3, T) int64 E_k + bias at
    the block's first candidate (i0 + 1/2, j0 + 1/2); step_x, step_y: (3, T) int64 its change
    per pixel in x and y. box_w, box_h: (T,) int64 pixel box. base: (T,) int64 flat pixel index
    of the first candidate. z0, zx, zy: (T,) float64 z_ndc at the first candidate and per pixel.
    """

    ids: np.ndarray
    e_origin: np.ndarray
    step_x: np.ndarray
    step_y: np.ndarray
    box_w: np.ndarray
    box_h: np.ndarray
    base: np.ndarray
    z0: np.ndarray
    zx: np.ndarray
    zy: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def _nearest(
    screen: ScreenTriangles, planes: _Planes, width: int, height: int, max_fragments: int, threads: int
) -> tuple[np.ndarray, np.ndarray]:
    """The covered pixels (P,) int64, ascending, and the nearest triangle at each (P,) int64."""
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

    blocks = []  # (start, stop, block width, block height) into the sorted triangles, fixed order
    group_code = _block_index(box_w[triangle_ids]) * 64 + _block_index(box_h[triangle_ids])
    order = np.argsort(group_code, kind="stable")
    ids, codes = triangle_ids[order], group_code[order]
    if ids.size:
        starts = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]])
        ends = np.r_[starts[1:], codes.size]
        for start, end in zip(starts, ends, strict=True):
            gw = int(_BLOCK_SIZES[codes[start] // 64])
            gh = int(_BLOCK_SIZES[codes[start] % 64])
            per_chunk = max(1, min(max_fragments, _SCAN_CANDIDATES) // (gw * gh))
            for chunk_start in range(start, end, per_chunk):
                blocks.append((int(chunk_start), int(min(end, chunk_start + per_chunk)), gw, gh))
    scan = _scan_setup(
        ids, edges, i_min[ids], j_min[ids], box_w[ids], box_h[ids], take_rows(planes.z, ids), width
    )

    # Each worker min-merges its share of the blocks into its own key buffer; the minimum over
    # buffers is order independent, so the thread count cannot change the result.
    workers = max(1, min(thread_count(threads), len(blocks)))
    zkeys = [np.full(width * height, _EMPTY, dtype=np.uint64) for _ in range(workers)]

    def work(worker: int) -> None:
        for start, stop, gw, gh in blocks[worker::workers]:
            _scan_block(scan, start, stop, gw, gh, width, zkeys[worker])

    for_chunks(workers, lambda part: work(part.start), workers, chunk=1)
    zkey = zkeys[0]
    for other in zkeys[1:]:
        np.minimum(zkey, other, out=zkey)
    pixel = np.flatnonzero(zkey != _EMPTY)
    return pixel, (zkey[pixel] & _LOW32).astype(np.int64)


def _scan_setup(
    ids: np.ndarray,
    edges: EdgeSetup,
    i0: np.ndarray,
    j0: np.ndarray,
    box_w: np.ndarray,
    box_h: np.ndarray,
    z_plane: np.ndarray,
    width: int,
) -> _Scan:
    """The :class:`_Scan` of triangles ``ids`` (in block order) with pixel boxes from (i0, j0)."""
    a, b = take_rows(edges.a, ids), take_rows(edges.b, ids)
    e_origin = a * (i0 * _ONE + _HALF)[:, None] + b * (j0 * _ONE + _HALF)[:, None] + take_rows(edges.c, ids)
    e_origin += take_rows(edges.bias, ids)
    z0 = z_plane[:, 0] * (i0 + 0.5) + z_plane[:, 1] * (j0 + 0.5) + z_plane[:, 2]
    return _Scan(
        ids.astype(np.uint64),
        np.ascontiguousarray(e_origin.T),
        np.ascontiguousarray((a * _ONE).T),
        np.ascontiguousarray((b * _ONE).T),
        box_w,
        box_h,
        j0 * width + i0,
        z0,
        np.ascontiguousarray(z_plane[:, 0]),
        np.ascontiguousarray(z_plane[:, 1]),
    )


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
    xa, ya = x[:, _NEXT], y[:, _NEXT]
    xb, yb = x[:, _AFTER], y[:, _AFTER]
    alpha, beta = -(yb - ya), xb - xa
    gamma = -(alpha * xa + beta * ya)
    area = alpha[:, 0] * x[:, 0] + beta[:, 0] * y[:, 0] + gamma[:, 0]
    safe = np.where(area != 0, area, 1.0)[:, None]
    lam = np.empty((x.shape[0], 3, 3))  # (T, coef, k)
    for coefficient, term in enumerate((alpha, beta, gamma)):
        np.divide(term, safe, out=lam[:, coefficient])
    q = lam * screen.inv_w[:, None, :]
    z = np.einsum("tck,tk->tc", lam, screen.z_ndc)
    clipped = np.any(screen.weights != np.eye(3), axis=(1, 2))
    return _Planes(lam, q, z, clipped)


#: Row and column terms of candidates outside a triangle's pixel box (edge 0 only): beyond any
#: edge value (|E| < 2^42 at 4K), so the comparison fails whatever the other term.
_FAR = 1 << 62


def _scan_block(scan: _Scan, start: int, stop: int, gw: int, gh: int, width: int, zkey: np.ndarray) -> None:
    """Coverage and depth of the n x gh x gw candidates of triangles scan[start:stop] (n =
    stop - start), min-merged into zkey.

    E_k at candidate (dx, dy) of a block is row_k(dy) + col_k(dx), with row_k = E_k(origin) +
    B_k ONE dy and col_k = A_k ONE dx: two small (gh, n) and (gw, n) tables per edge, and the
    test E_k >= 0 is the broadcast comparison col_k(dx) >= -row_k(dy), exact in int64, written
    straight into the candidate mask (the sum itself is never stored). Candidates outside the
    triangle's pixel box get column term -_FAR or negated row term _FAR on edge 0, so they fail.
    The mask is laid out (gh, gw, n), the triangles innermost, when there are at least gw of
    them (NumPy's inner loops then run along n, not along a short row), else (n, gh, gw); the
    minimum over candidates does not depend on their order.
    """
    part = slice(start, stop)
    n = stop - start
    dx = np.arange(gw, dtype=np.int64)
    dy = np.arange(gh, dtype=np.int64)
    across = n >= gw  # triangles innermost
    shape_y, shape_x = (
        ((slice(None), None, part), (slice(None), None, part))
        if across
        else ((slice(None), part, None), (slice(None), part, None))
    )
    steps_y = dy[None, :, None] if across else dy[None, None, :]
    steps_x = dx[None, :, None] if across else dx[None, None, :]
    neg_row = scan.step_y[shape_y] * steps_y  # (3, gh, n) or (3, n, gh), exact int64
    neg_row += scan.e_origin[shape_y]
    np.negative(neg_row, out=neg_row)
    col = scan.step_x[shape_x] * steps_x  # (3, gw, n) or (3, n, gw)
    if across:
        neg_row[0][dy[:, None] >= scan.box_h[None, part]] = _FAR
        col[0][dx[:, None] >= scan.box_w[None, part]] = -_FAR
        pairs = [(col[k][None, :, :], neg_row[k][:, None, :]) for k in range(3)]  # (gh, gw, n)
    else:
        neg_row[0][dy[None, :] >= scan.box_h[part, None]] = _FAR
        col[0][dx[None, :] >= scan.box_w[part, None]] = -_FAR
        pairs = [(col[k][:, None, :], neg_row[k][:, :, None]) for k in range(3)]  # (n, gh, gw)
    inside = np.greater_equal(*pairs[0])
    test = np.empty_like(inside)
    for k in (1, 2):
        np.greater_equal(*pairs[k], out=test)
        inside &= test
    # Depth and pixel index only at covered candidates (a third to a half of the block):
    # z = (z0 + z_y dy) + z_x dx, the same operations in the same order as on the whole block.
    # np.nonzero of the 3-d mask, from its flat indices (a 3-d nonzero is ~10x slower here);
    # integer division by a constant is fast in NumPy, % is not.
    flat = np.flatnonzero(inside)
    if flat.size == 0:
        return
    if across:
        cx = flat // n
        t = flat - cx * n
    else:
        t = flat // (gh * gw)
        cx = flat - t * (gh * gw)
    cy = cx // gw
    cx -= cy * gw
    z = np.take(scan.z0[part], t)
    z += np.take(scan.zy[part], t) * cy
    z += np.take(scan.zx[part], t) * cx
    np.clip(z, 0.0, 1.0, out=z)
    key = z.astype(np.float32).view(np.uint32).astype(np.uint64)
    key <<= np.uint64(32)
    key |= np.take(scan.ids[part], t)
    pixel = np.take(scan.base[part], t)
    pixel += cy * width
    pixel += cx
    np.minimum.at(zkey, pixel, key)
