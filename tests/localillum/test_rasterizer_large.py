"""Rasterizer on triangles whose bounding boxes are hundreds of pixels wide and tall.

The rasterizer groups triangles by the block size their bounding box is rounded up to (width and
height codes packed into one integer); the hand-drawn grids of ``test_rasterizer.py`` are at most
a few dozen pixels, where a wrong packing still yields blocks that cover the box. Here the
expected coverage comes from exact integer edge functions (1/256-pixel units) evaluated at every
pixel centre, independently of the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from localillum.projection import ScreenTriangles
from localillum.rasterizer import rasterize

WIDTH, HEIGHT = 300, 390


def _screen(tris_fixed: np.ndarray) -> ScreenTriangles:
    count = tris_fixed.shape[0]
    return ScreenTriangles(
        tris_fixed,
        tris_fixed / 256.0,
        np.full((count, 3), 0.5),
        np.ones((count, 3)),
        np.arange(count),
        np.broadcast_to(np.eye(3), (count, 3, 3)),
    )


def _inside(tri_fixed: np.ndarray) -> np.ndarray:
    """(HEIGHT, WIDTH) bool: pixel centres strictly inside the triangle (none may lie on an edge)."""
    j, i = np.mgrid[0:HEIGHT, 0:WIDTH]
    x, y = 256 * i + 128, 256 * j + 128
    signs = []
    for k in range(3):
        (xa, ya), (xb, yb) = tri_fixed[k], tri_fixed[(k + 1) % 3]
        signs.append((xb - xa) * (y - ya) - (yb - ya) * (x - xa))
    edge = np.stack(signs)
    assert np.all(edge != 0), "the test triangle must not pass through a pixel centre"
    return np.all(edge > 0, axis=0) | np.all(edge < 0, axis=0)


@pytest.mark.parametrize("threads", [1, 3])
def test_large_triangles_cover_exactly_the_centres_inside(threads: int) -> None:
    # Two triangles with boxes of about 300 x 390 and 200 x 250 pixels, vertices on the 1/256 grid
    # but off the pixel-centre lattice.
    tris = np.array(
        [
            [[64, 64], [300 * 256 - 32, 96], [80, 390 * 256 - 16]],
            [[299 * 256, 389 * 256], [100 * 256 + 3, 389 * 256 + 7], [299 * 256 + 5, 140 * 256 + 1]],
        ],
        dtype=np.int64,
    )
    fragments = rasterize(_screen(tris), WIDTH, HEIGHT, threads=threads)
    first, second = _inside(tris[0]), _inside(tris[1])
    assert not np.any(first & second)
    expected = np.where(first, 0, np.where(second, 1, -1))
    assert first.sum() > 50_000 and second.sum() > 20_000
    np.testing.assert_array_equal(fragments.pix_to_face, expected)
