"""Tessellation sweep: sphere levels 3 .. 512 against the exact image and a 1024 render."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from comparison.artefacts import is_finite_bounded

from .bounds import _REL, _finite_check, loglog_slope
from .builders import _camera, _render, _scene
from .options import StabilityConfig
from .pinhole import _Pinhole, _ray_sphere
from .results import Check, StabilitySweep


def tessellation_sweep(
    config: StabilityConfig | None = None,
    *,
    values: Sequence[int] | None = None,
    fine: int = 1024,
    size: int | None = None,
) -> StabilitySweep:
    """Error of a Phong-shaded Lambert sphere against the exact image and a ``fine`` render.

    Scene: unit sphere, camera on +z at distance 4, directional light from (1, 1, 1) (terminator in
    view), k_d = 0.8, I_p = 1, no ambient. Exact image: pixel-centre rays against the true sphere,
    L = k_d I_p max(n.l, 0). Per level: RMS error over all pixels (silhouette included), mean
    absolute error over pixels both cover, the count of pixels whose coverage differs, and the
    render time. ``size``: image side (default 64).
    """
    cfg = config or StabilityConfig()
    levels = np.asarray(
        values
        if values is not None
        else [3, 4, 5, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512],
        dtype=np.int64,
    )
    if levels.size < 2 or np.any(levels < 3) or np.any(np.diff(levels) <= 0):
        raise ValueError("tessellation_sweep: values must be increasing integers >= 3")
    side = size or 64
    k_d, i_p = 0.8, 1.0
    l = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    scene = _scene(
        "tessellation",
        {
            "camera": _camera([0, 0, 4], [0, 0, 0], side, fov=40.0),
            "materials": {"m": {"k_d": k_d, "k_a": 0.0}},
            "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
            "lights": [{"type": "directional", "direction": (-l).tolist(), "intensity": i_p}],
        },
    )
    hit, normal = _ray_sphere(_Pinhole.of(scene), np.zeros(3), 1.0)
    exact = np.where(hit, k_d * i_p * np.maximum(normal @ l, 0.0), 0.0)
    reference, fine_image, fine_seconds = _render(scene, cfg.settings(tessellation=int(fine)))
    fine_l = np.where(fine_image.coverage, reference[..., 0], 0.0)
    stack, rmse, rmse_fine, mae, mismatch, seconds, triangles = [], [], [], [], [], [], []
    for level in levels:
        radiance, image, elapsed = _render(scene, cfg.settings(tessellation=int(level)))
        covered = image.coverage
        L = np.where(covered, radiance[..., 0], 0.0)
        stack.append(radiance)
        both = covered & hit
        rmse.append(float(np.sqrt(np.mean((L - exact) ** 2))))
        rmse_fine.append(float(np.sqrt(np.mean((L - fine_l) ** 2))))
        mae.append(float(np.abs(L - exact)[both].mean()) if both.any() else float("nan"))
        mismatch.append(int(np.sum(covered != hit)))
        seconds.append(elapsed)
        triangles.append(image.triangle_count)
    stacked = np.stack(stack)
    rmse_a, rmse_f, mae_a = np.array(rmse), np.array(rmse_fine), np.array(mae)
    # One pixel entirely wrong (by up to k_d I_p) moves the RMS over N pixels by k_d I_p / sqrt(N).
    pixel_floor = k_d * i_p / math.sqrt(side * side)
    worst_rise = -math.inf
    for j in range(levels.size):
        for i in range(j):
            if levels[j] >= 2 * levels[i]:
                worst_rise = max(worst_rise, rmse_a[j] - rmse_a[i])
    # Convergence order over the levels where the inscribed polygon's gap exceeds a pixel:
    # max radial gap 1 - cos(2 pi / n) of the unit sphere, in pixels of the silhouette.
    radius_px = (side / 2.0) / (math.tan(math.radians(20.0)) * math.sqrt(15.0))
    gap_px = radius_px * (1.0 - np.cos(2.0 * np.pi / levels))
    resolved = (levels >= 8) & (gap_px >= 1.0)
    order_mae = loglog_slope(levels[levels >= 8], mae_a[levels >= 8])
    order_rmse = loglog_slope(levels[resolved], rmse_a[resolved]) if resolved.sum() >= 2 else float("nan")
    checks = (
        _finite_check(stacked, "all levels"),
        Check(
            "0 <= L <= k_d I_p",
            bool(is_finite_bounded(stacked, k_d * i_p * (1 + _REL), lower=0.0)),
            float(np.nanmax(stacked)),
            k_d * i_p,
            "unit interpolated normals: 0 <= max(n.l, 0) <= 1",
        ),
        Check(
            "doubling the level never raises the RMS error by more than one pixel",
            worst_rise <= pixel_floor,
            worst_rise,
            pixel_floor,
            "max over level pairs (n_i, n_j >= 2 n_i) of rmse_j - rmse_i <= "
            "k_d I_p / sqrt(pixels), the RMS weight of one pixel wrong by the full range",
        ),
        Check(
            "interior error converges at order <= -1.5 (expected -2)",
            order_mae <= -1.5,
            order_mae,
            -1.5,
            "normal interpolation and hit-point displacement are both O(h^2), h = 2 pi / n",
        ),
        Check(
            "error vs exact at the finest level <= one pixel's RMS",
            rmse_a[-1] <= pixel_floor,
            float(rmse_a[-1]),
            pixel_floor,
            "at n = 512 the polygon is within 7.5e-5 of the sphere: only silhouette pixels "
            "whose centre lies in the gap can differ",
        ),
    )
    headline = {
        f"rmse vs exact at n={int(n)}": float(e)
        for n, e in zip(levels, rmse_a, strict=True)
        if n in (8, 32, 128, 512)
    }
    headline.update(
        {
            f"mae interior at n={int(n)}": float(e)
            for n, e in zip(levels, mae_a, strict=True)
            if n in (8, 32, 128, 512)
        }
    )
    headline["fitted order of the interior error"] = order_mae
    headline["fitted order of the rms error (gap >= 1 px)"] = order_rmse
    headline["ms per frame at n=512"] = 1e3 * float(seconds[-1]) if levels[-1] == 512 else float("nan")
    headline[f"ms per frame at n={fine} (fine)"] = 1e3 * fine_seconds
    method = (
        f"Unit sphere, {side}^2 px, Phong shading, analytic vertex normals, Lambert (k_d = 0.8) under a "
        "directional light from (1, 1, 1). Exact image: pixel-centre rays against the true sphere (computed "
        f"here). Fine: the same render at tessellation {fine}. RMS over all pixels (background 0, so the "
        "silhouette counts); interior MAE over pixels covered by both; coverage mismatch count. "
        "Monotone-ish: doubling the level may not raise the RMS error by more than one pixel's weight. "
        "Time: wall time of one render (not a benchmark)."
    )
    return StabilitySweep(
        "tessellation",
        "Tessellation 3 .. 512 (sphere)",
        "tessellation level n",
        tuple(float(n) for n in levels),
        {
            "rmse vs exact": tuple(rmse_a),
            f"rmse vs n={fine}": tuple(rmse_f),
            "mae interior vs exact": tuple(mae_a),
        },
        {"one-pixel RMS floor": (pixel_floor,) * levels.size},
        checks,
        headline,
        method,
        extra={
            "coverage_mismatch_pixels": mismatch,
            "seconds": seconds,
            "triangles": triangles,
            "fine_seconds": fine_seconds,
            "gap_px": gap_px.tolist(),
        },
    )
