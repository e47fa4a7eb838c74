"""Rasterizer: hand-drawn coverage grids, the top-left rule, watertightness, and the per-pixel
oracle (tests/support/oracle.py) on random small triangle sets."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from support.oracle import rasterize_oracle

from localillum.projection import ScreenTriangles
from localillum.rasterizer import rasterize


def screen(tris_px, z=None, inv_w=None):
    """ScreenTriangles from (T, 3, 2) positions in pixels (snapped to 1/256)."""
    tris = np.asarray(tris_px, dtype=np.float64)
    T = tris.shape[0]
    xy = np.rint(tris * 256).astype(np.int64)
    tris = xy / 256.0  # exactly representable: the oracle's barycentrics then agree
    z = np.full((T, 3), 0.5) if z is None else np.asarray(z, dtype=np.float64)
    inv_w = np.ones((T, 3)) if inv_w is None else np.asarray(inv_w, dtype=np.float64)
    return ScreenTriangles(xy, tris, z, inv_w, np.arange(T), np.broadcast_to(np.eye(3), (T, 3, 3)))


def grid(text):
    """Parse a hand-drawn grid: '.' empty, digits = triangle id."""
    rows = [r.strip() for r in text.strip().splitlines()]
    return np.array([[-1 if c == "." else int(c) for c in row] for row in rows])


def test_hand_drawn_right_triangle():
    # Vertices at pixel corners (0,0), (6,0), (0,6): centres (i+.5, j+.5) with i + j + 1 < 6 are
    # strictly inside; those with i + j + 1 == 6 lie exactly on the hypotenuse, which is a
    # right-hand (not left) edge of this triangle: excluded.
    f = rasterize(screen([[[0, 0], [6, 0], [0, 6]]]), 8, 8)
    expected = grid("""
        00000...
        0000....
        000.....
        00......
        0.......
        ........
        ........
        ........""")
    np.testing.assert_array_equal(f.pix_to_face, expected)


def test_top_left_rule_on_shared_diagonal_and_borders():
    # A 4x4 square split along its diagonal; the square's edges pass exactly through pixel
    # centres (x = 0.5 and x = 4.5, y = 0.5 and y = 4.5), and so does the diagonal.
    a, b, c, d = [0.5, 0.5], [4.5, 0.5], [4.5, 4.5], [0.5, 4.5]
    f = rasterize(screen([[a, b, c], [a, c, d]]), 6, 6)
    # Left column (x = 0.5) and top row (y = 0.5) are left/top edges: included. Right column
    # (x = 4.5) and bottom row (y = 4.5) are excluded. Triangle 0 (upper right) lies to the right
    # of the diagonal, so the diagonal is a left edge of 0: its centres go to 0, not to 1.
    expected = grid("""
        0000..
        1000..
        1100..
        1110..
        ......
        ......""")
    np.testing.assert_array_equal(f.pix_to_face, expected)


def test_each_centre_covered_exactly_once_by_a_fan():
    rng = np.random.default_rng(3)
    centre = np.array([7.5, 8.5])  # exactly on pixel centres: the hardest case
    angles = np.sort(rng.uniform(0, 2 * np.pi, 29))
    ring = centre + 30 * np.stack([np.cos(angles), np.sin(angles)], 1)
    ring = np.round(ring * 2) / 2  # many vertices on pixel-centre lines
    tris = np.stack([np.broadcast_to(centre, ring.shape), ring, np.roll(ring, -1, 0)], 1)
    s = screen(tris)
    f = rasterize(s, 16, 16)
    ids, _, _ = rasterize_oracle(s.xy_fixed, s.z_ndc, s.inv_w, 16, 16)
    assert np.all(f.pix_to_face >= 0), "a hole in a closed fan"
    np.testing.assert_array_equal(f.pix_to_face, ids)


def test_winding_does_not_matter_and_degenerate_is_empty():
    cw = rasterize(screen([[[1, 1], [1, 7], [7, 1]]]), 8, 8).pix_to_face
    ccw = rasterize(screen([[[1, 1], [7, 1], [1, 7]]]), 8, 8).pix_to_face
    np.testing.assert_array_equal(cw, ccw)
    flat = rasterize(screen([[[1, 1], [4, 4], [7, 7]]]), 8, 8)
    assert np.all(flat.pix_to_face == -1) and np.all(np.isinf(flat.zbuf))


def test_zbuffer_nearest_wins_and_ties_go_to_lower_index():
    tri = [[0, 0], [8, 0], [0, 8]]
    f = rasterize(screen([tri, tri], z=[[0.6] * 3, [0.4] * 3]), 8, 8)
    assert set(np.unique(f.pix_to_face)) == {-1, 1}
    f = rasterize(screen([tri, tri], z=[[0.5] * 3, [0.5] * 3]), 8, 8)
    assert set(np.unique(f.pix_to_face)) == {-1, 0}


def test_perspective_correct_barycentrics_of_known_plane():
    # One triangle whose vertices are at view depths 1, 1, 4: the perspective-correct weight
    # must equal the oracle's; the screen-linear one must not (the artefact).
    s = screen([[[0, 0], [16, 0], [0, 16]]], inv_w=[[1.0, 1.0, 0.25]])
    fp = rasterize(s, 16, 16, perspective=True)
    fs = rasterize(s, 16, 16, perspective=False)
    _, zb, bary = rasterize_oracle(s.xy_fixed, s.z_ndc, s.inv_w, 16, 16, perspective=True)
    covered = fp.pix_to_face >= 0
    np.testing.assert_allclose(fp.bary_image[covered], bary[covered], atol=1e-12)
    np.testing.assert_allclose(fp.zbuf[covered], zb[covered], rtol=1e-6)
    assert np.max(np.abs(fs.bary_image[covered] - fp.bary_image[covered])) > 0.1
    np.testing.assert_allclose(fp.bary_image[covered].sum(-1), 1.0, atol=1e-12)


def test_bigger_than_chunk_and_many_groups_match_oracle():
    rng = np.random.default_rng(11)
    tris = rng.uniform(-4, 28, size=(40, 3, 2))
    tris[:5] = rng.uniform(0, 24, size=(5, 3, 2)) * 0.1 + 10  # tiny ones
    z = rng.uniform(0, 1, size=(40, 3))
    s = screen(tris, z=z)
    f = rasterize(s, 24, 20, max_fragments=1024)
    ids, _, _ = rasterize_oracle(s.xy_fixed, s.z_ndc, s.inv_w, 24, 20)
    np.testing.assert_array_equal(f.pix_to_face, ids)


@settings(max_examples=25, deadline=None)
@given(st.integers(min_value=0, max_value=2**31 - 1), st.integers(min_value=1, max_value=12))
def test_matches_oracle_on_random_scenes(seed, count):
    rng = np.random.default_rng(seed)
    tris = rng.uniform(-3, 15, size=(count, 3, 2))
    # Put some vertices exactly on pixel centres and edges to exercise the fill rule.
    snap = rng.uniform(size=tris.shape) < 0.4
    tris[snap] = np.floor(tris[snap]) + 0.5
    z = rng.uniform(0, 1, size=(count, 3))
    inv_w = rng.uniform(0.2, 2.0, size=(count, 3))
    s = screen(tris, z=z, inv_w=inv_w)
    f = rasterize(s, 12, 10)
    ids, zb, bary = rasterize_oracle(s.xy_fixed, s.z_ndc, s.inv_w, 12, 10)
    np.testing.assert_array_equal(f.pix_to_face, ids)
    covered = ids >= 0
    np.testing.assert_allclose(f.zbuf[covered], zb[covered], rtol=1e-6)
    np.testing.assert_allclose(f.bary_image[covered], bary[covered], atol=1e-9)


def test_bit_for_bit_repeatable():
    rng = np.random.default_rng(5)
    s = screen(rng.uniform(-2, 34, size=(200, 3, 2)), z=rng.uniform(0, 1, (200, 3)))
    a = rasterize(s, 32, 32, threads=1)
    for other in (
        rasterize(s, 32, 32, max_fragments=2048, threads=1),
        rasterize(s, 32, 32, max_fragments=2048, threads=2),
        rasterize(s, 32, 32, threads=3),
    ):
        for name in ("pix_to_face", "zbuf", "bary_image"):
            assert getattr(a, name).tobytes() == getattr(other, name).tobytes()


def test_large_triangles_past_the_int32_edge_range_match_oracle():
    # Triangles hundreds of pixels across, partly off the image: their edge functions exceed the
    # rasterizer's int32 fast path (|E| >= 2^30), and the candidates beyond the image-clipped pixel
    # box must be rejected by the int64 path too (a wrong sentinel wrote past the buffer).
    rng = np.random.default_rng(21)
    tris = rng.uniform(-300, 340, size=(6, 3, 2))
    tris[0] = [[-200.5, -150.0], [330.0, 12.25], [4.0, 290.0]]
    z = rng.uniform(0, 1, size=(6, 3))
    s = screen(tris, z=z)
    f = rasterize(s, 40, 36)
    ids, zb, _ = rasterize_oracle(s.xy_fixed, s.z_ndc, s.inv_w, 40, 36)
    np.testing.assert_array_equal(f.pix_to_face, ids)
    covered = ids >= 0
    np.testing.assert_allclose(f.zbuf[covered], zb[covered], rtol=1e-6)
