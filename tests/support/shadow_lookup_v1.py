"""The shadow-map lookup as first vectorised (commit b43b121), kept verbatim as a slow oracle.

``localillum.shadows.map_visibility`` was rewritten for speed (cube faces grouped by one stable
sort and looked up in one pass over a stacked depth array, the (k + 1)^2 comparisons in cache-sized
passes). The rewrite claims to give the same visibility bit for bit; the tests
(``tests/localillum/test_shadow_lookup.py``, ``test_shadows.py``) compare it with this copy.
Nothing here is shared with the new code beyond the :class:`~localillum.lightview.LightView`
methods it calls (``plane_depth_coefficients``, ``texel_size``, ``project``).
"""

from __future__ import annotations

import numpy as np

from localillum.lightview import LightView
from localillum.shadows import ShadowMap

_TAN_CAP = 10.0


def _lookup_v1(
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


def map_visibility_v1(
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
        return _lookup_v1(view, p, n, np.einsum("ij,ij->i", n, to_light), bias_constant, bias_slope, kernel)
    to_light = shadow_map.position - p
    distance = np.linalg.norm(to_light, axis=1)
    cos_theta = np.einsum("ij,ij->i", n, to_light) / np.where(distance > 0, distance, 1.0)
    visibility = np.ones(p.shape[0])
    if shadow_map.kind == "perspective":
        view = shadow_map.views[0]
        assert view is not None
        _, d = view.project(p)
        inside = np.flatnonzero(d > 0)
        visibility[inside] = _lookup_v1(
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
        visibility[select] = _lookup_v1(
            view, p[select], n[select], cos_theta[select], bias_constant, bias_slope, kernel
        )
    return visibility
