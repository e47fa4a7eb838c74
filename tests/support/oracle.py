"""A deliberately slow, obvious per-pixel rasterizer: the test oracle for localillum.rasterizer.

For every pixel centre and every triangle it evaluates the edge functions in Python integers
(exact) on the same 1/256-pixel snapped positions, applies the top-left rule written out case by
case, and keeps the nearest triangle (ties: lower index). No vectorisation, no shared code with
the rasterizer beyond the input format.
"""

from __future__ import annotations

import numpy as np

ONE = 256
HALF = 128


def _edge(xa, ya, xb, yb, px, py):
    # > 0 when p is to the left of a->b in a y-up frame; the sign convention does not matter
    # because the caller orients every triangle consistently below.
    return (xb - xa) * (py - ya) - (yb - ya) * (px - xa)


def _is_top_left(xa, ya, xb, yb, interior_positive_sign):
    """Top-left rule in raster space (y down) for the edge a->b of a triangle.

    The edge is "top" when horizontal with the triangle below it, "left" when the triangle lies
    to its right. Decided from the geometry of the edge and the side on which the interior is.
    """
    # A point a small step below the edge's midpoint (y down means larger y is below).
    mx2, my2 = xa + xb, ya + yb  # twice the midpoint (stay in integers)
    if ya == yb:
        below = _edge(2 * xa, 2 * ya, 2 * xb, 2 * yb, mx2, my2 + 1) * interior_positive_sign > 0
        return below  # horizontal edge: top edge iff the interior is below it
    right = _edge(2 * xa, 2 * ya, 2 * xb, 2 * yb, mx2 + 1, my2) * interior_positive_sign > 0
    return right  # non-horizontal: left edge iff the interior is to its right


def rasterize_oracle(xy_fixed, z_ndc, inv_w, width, height, perspective=True):
    """Returns (pix_to_triangle (H, W) int, zbuf (H, W) float view depth, bary (H, W, 3)) with
    bary w.r.t. the screen triangle's own vertices (perspective-correct if asked)."""
    T = xy_fixed.shape[0]
    ids = np.full((height, width), -1, dtype=np.int64)
    depth_key = np.full((height, width), np.inf)
    zbuf = np.full((height, width), np.inf)
    bary = np.zeros((height, width, 3))
    for t in range(T):
        (x0, y0), (x1, y1), (x2, y2) = [tuple(int(c) for c in v) for v in xy_fixed[t]]
        area = _edge(x0, y0, x1, y1, x2, y2)
        if area == 0:
            continue
        s = 1 if area > 0 else -1
        edges = [((x1, y1), (x2, y2)), ((x2, y2), (x0, y0)), ((x0, y0), (x1, y1))]  # opposite v0, v1, v2
        top_left = [_is_top_left(a[0], a[1], b[0], b[1], s) for a, b in edges]
        for j in range(height):
            for i in range(width):
                px, py = i * ONE + HALF, j * ONE + HALF
                w = [_edge(a[0], a[1], b[0], b[1], px, py) * s for a, b in edges]
                if not all(wk > 0 or (wk == 0 and tl) for wk, tl in zip(w, top_left, strict=True)):
                    continue
                lam = [wk / abs(area) for wk in w]
                z = sum(l * float(zk) for l, zk in zip(lam, z_ndc[t], strict=True))
                z32 = float(np.float32(min(max(z, 0.0), 1.0)))
                if z32 < depth_key[j, i]:  # strict: the lower index wins ties
                    depth_key[j, i] = z32
                    ids[j, i] = t
                    q = sum(l * float(iw) for l, iw in zip(lam, inv_w[t], strict=True))
                    zbuf[j, i] = 1.0 / q
                    if perspective:
                        bary[j, i] = [l * float(iw) / q for l, iw in zip(lam, inv_w[t], strict=True)]
                    else:
                        bary[j, i] = lam
    return ids, zbuf, bary


def segment_visibility_oracle(world, origin, target):
    """(N,) bool: no world triangle crosses the segment origin[k] -> target (N, 3), target (3,) or (N, 3), in its
    open interval (1e-6, 1 - 1e-6): a plane hit, then three edge-side tests, one point at a time
    (independent of localillum.raycast's triple products)."""
    tri = world.p_world[world.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    visible = np.ones(origin.shape[0], dtype=bool)
    for k in range(origin.shape[0]):
        o = origin[k]
        d = (target if np.ndim(target) == 1 else target[k]) - o
        denominator = n @ d
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("fc,fc->f", n, tri[:, 0] - o) / denominator
        hit_p = o + t[:, None] * d
        sides = [
            np.einsum("fc,fc->f", np.cross(tri[:, (e + 1) % 3] - tri[:, e], hit_p - tri[:, e]), n)
            for e in range(3)
        ]
        inside = (sides[0] >= 0) & (sides[1] >= 0) & (sides[2] >= 0)
        visible[k] = not np.any(inside & (t > 1e-6) & (t < 1 - 1e-6) & (np.abs(denominator) > 1e-12))
    return visible
