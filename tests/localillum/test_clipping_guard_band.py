"""The guard band of ``clipping.clip_triangles``: |x|, |y| <= GUARD_BAND * w, cut exactly.

The guard band changes no pixel of an ordinary scene (its edges lie 16 w outside the viewport), so
the image tests cannot see it; these tests check the clipped polygon itself against closed forms.
A right triangle in clip space with w = 2 and z = w / 2 (between near and far), legs of 64 along
the axis through one guard plane and 2 across it: the plane x = 16 w = 32 cuts off the corner
triangle (32, -1), (64, -1), (32, 0) of area 16, leaving 48 of the 64 in the plane of (x, y).
"""

from __future__ import annotations

import numpy as np
import pytest

from localillum.clipping import CLIP_PLANES, GUARD_BAND, clip_triangles

W = 2.0
BAND = GUARD_BAND * W  # 32
TRIANGLE_XY = np.array([[0.0, -1.0], [64.0, -1.0], [0.0, 1.0]])

# How the configuration is turned so that it crosses each of the four guard planes.
SIDES = {
    "x <= G w": lambda xy: xy,
    "x >= -G w": lambda xy: xy * [-1.0, 1.0],
    "y <= G w": lambda xy: xy[:, ::-1],
    "y >= -G w": lambda xy: -xy[:, ::-1],
}


def _area(xy: np.ndarray) -> float:
    """Total |area| of (T, 3, 2) triangles."""
    a, b, c = xy[:, 0], xy[:, 1], xy[:, 2]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    return float(np.abs(cross).sum() / 2.0)


@pytest.mark.parametrize("side", SIDES)
def test_guard_band_cuts_a_far_reaching_triangle_exactly(side: str) -> None:
    xy = SIDES[side](TRIANGLE_XY)
    p_clip = np.column_stack([xy, np.full(3, W / 2.0), np.full(3, W)])
    clipped = clip_triangles(p_clip, np.array([[0, 1, 2]]), np.array([0]))
    assert _area(clipped.p_clip[..., :2]) == pytest.approx(48.0, rel=1e-12)
    extent = np.abs(clipped.p_clip[..., :2]).max()
    assert extent == pytest.approx(BAND, rel=1e-14)  # the cut lies on the guard plane itself
    distances = np.einsum("tvc,pc->tvp", clipped.p_clip, CLIP_PLANES)
    assert distances.min() >= -1e-12 * BAND
    # Every output vertex is the barycentric combination of the source vertices it claims.
    np.testing.assert_allclose(
        np.einsum("tvk,kc->tvc", clipped.weights, p_clip), clipped.p_clip, rtol=0, atol=1e-12 * BAND
    )
    assert (clipped.source_face == 0).all()


def test_triangle_inside_the_guard_band_but_outside_the_viewport_is_kept_whole() -> None:
    # x in [20, 30] (x / w in [10, 15]): far off screen, yet inside the band |x| <= 32: kept whole.
    xy = np.array([[20.0, 0.0], [30.0, 0.0], [20.0, 5.0]])
    p_clip = np.column_stack([xy, np.full(3, W / 2.0), np.full(3, W)])
    clipped = clip_triangles(p_clip, np.array([[0, 1, 2]]), np.array([0]))
    assert clipped.p_clip.shape == (1, 3, 4)
    np.testing.assert_array_equal(clipped.p_clip[0], p_clip)
    np.testing.assert_array_equal(clipped.weights[0], np.eye(3))
