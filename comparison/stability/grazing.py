"""Grazing sweeps: a directional light, then the camera, tilted to 90 degrees over a plane.

Every covered pixel is compared with the local model's closed form at its exact surface point.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from localillum.scene import Scene

from .bounds import _closeness_check, _finite_check, _ratio_check, _step_changes, lattice_count_bounds
from .builders import _camera, _plane, _render_plane, _scene
from .options import StabilityConfig
from .pinhole import _Pinhole, _polygon_area_perimeter
from .results import Check, StabilitySweep

#: |n.l| below which the sign of n.l is decided by rounding (a tie of the classic lobe's cut).
_TIE = 1e-12

#: Materials of the grazing sweeps: name -> material table (k_a = 0: no ambient).
GRAZING_MATERIALS: dict[str, dict[str, Any]] = {
    "lambert": {"k_d": 0.8, "k_a": 0.0},
    "classic phong": {"k_d": 0.5, "k_a": 0.0, "k_s": 0.4, "shininess": 10.0, "normalization": "classic"},
    "physical phong": {"k_d": 0.5, "k_a": 0.0, "k_s": 0.4, "shininess": 10.0, "normalization": "physical"},
}


def _plane_lighting(
    material: Mapping[str, Any],
    l: np.ndarray,
    v: np.ndarray,
    i_p: float,
    n: np.ndarray | None = None,
    *,
    lit: bool | None = None,
) -> np.ndarray:
    """Closed form of the local model on a plane of normal n (default +y), directional light.

    l: (3,) unit toward the light. v: (..., 3) unit toward the viewer. Returns (...) radiance
    (grey material, grey light): I_p [k_d (n.l)^+ + specular], specular only where n.l > 0
    (``lit`` overrides that test, for the tie n.l = 0 up to rounding).
    """
    normal = np.array([0.0, 1.0, 0.0]) if n is None else np.asarray(n, dtype=np.float64)
    n_dot_l = float(normal[0] * l[0] + normal[1] * l[1] + normal[2] * l[2])
    k_d = float(material.get("k_d", 0.5))
    k_s = float(material.get("k_s", 0.0))
    lit = n_dot_l > 0.0 if lit is None else lit
    L = np.full(v.shape[:-1], i_p * k_d * max(n_dot_l, 0.0))
    if k_s > 0.0 and lit:
        r = 2.0 * n_dot_l * normal - l
        r_dot_v = np.maximum(v @ r, 0.0)
        shininess = float(material["shininess"])
        lobe = r_dot_v**shininess
        if material.get("normalization") == "physical":
            lobe = lobe * (shininess + 2.0) / 2.0 * n_dot_l
        L = L + i_p * k_s * lobe
    return L


def _toward_light(scene: Scene) -> np.ndarray:
    """(3,) unit vector toward the scene's first light, a directional one (as the scene stores it)."""
    direction = scene.lights[0].direction
    assert direction is not None
    return -direction


def _lipschitz_theta(material: Mapping[str, Any], i_p: float) -> float:
    """Bound on |dL/d theta| [per radian] of a pixel as the light's angle theta changes.

    L = I_p [k_d cos(theta) + k_s g(theta)]; r is the mirror image of l, so it turns as fast as l
    and |d(r.v)/d theta| <= 1. Physical g = (n+2)/2 c^n cos(theta): |g'| <= (n+2)/2 (1 + n).
    The classic lobe has no cos(theta) factor and is cut off where n.l changes sign: it is not
    continuous at the horizon (returns inf).
    """
    k_d = float(material.get("k_d", 0.5))
    k_s = float(material.get("k_s", 0.0))
    if k_s == 0.0:
        return i_p * k_d
    n = float(material["shininess"])
    if material.get("normalization") == "physical":
        return i_p * (k_d + k_s * (n + 2.0) / 2.0 * (1.0 + n))
    return math.inf


def grazing_light_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None
) -> StabilitySweep:
    """Radiance of a plane as a directional light tilts from the normal (0 deg) past grazing (90).

    Scene: the plane of :func:`distance_sweep` seen from (0, 2.6, 3.2), a directional light of
    I_p = 1 from the far side (l = (0, cos theta, -sin theta)), one render per material of
    :data:`GRAZING_MATERIALS`. Every covered pixel is compared with the closed form at its surface
    point (the exact ray-plane hit). The angles go slightly past 90 degrees (light below the plane).
    """
    cfg = config or StabilityConfig()
    angles = np.asarray(
        values
        if values is not None
        else [0, 10, 20, 30, 40, 50, 60, 70, 80, 85, 88, 89, 89.5, 89.9, 89.99, 90, 90.01, 90.1, 91, 95],
        dtype=np.float64,
    )
    if angles.size < 2 or np.any(np.diff(angles) <= 0):
        raise ValueError("grazing_light_sweep: values must be increasing (degrees)")
    i_p = 1.0
    settings = cfg.settings(tessellation=8)
    series: dict[str, tuple[float, ...]] = {}
    bounds: dict[str, tuple[float, ...]] = {}
    checks: list[Check] = []
    headline: dict[str, object] = {}
    extra: dict[str, object] = {}
    step = np.abs(np.diff(np.radians(angles)))
    ties: list[float] = []
    for label, material in GRAZING_MATERIALS.items():
        frames: list[np.ndarray] = []
        expected_frames: list[np.ndarray] = []
        split: list[int] = []
        for theta in np.radians(angles):
            l = np.array([0.0, math.cos(theta), -math.sin(theta)])
            scene = _scene(
                "grazing_light",
                {
                    "camera": _camera([0.0, 2.6, 3.2], [0, 0, 0], cfg.resolution, fov=55.0),
                    "materials": {"m": material},
                    "shapes": [_plane("m")],
                    "lights": [{"type": "directional", "direction": (-l).tolist(), "intensity": i_p}],
                },
            )
            radiance, covered, n_plane, v = _render_plane(scene, settings)
            # The light direction as the scene stores it (normalised), as the model sees it.
            l_used = _toward_light(scene)
            e = _plane_lighting(material, l_used, v, i_p, n_plane)
            if abs(float(n_plane @ l_used)) < _TIE:
                # n.l = 0 up to rounding: per pixel, the cut of the classic lobe may fall either
                # way; accept the nearer branch here and count the split in the coherence check.
                lit = _plane_lighting(material, l_used, v, i_p, n_plane, lit=True)
                unlit = _plane_lighting(material, l_used, v, i_p, n_plane, lit=False)
                near_lit = np.abs(lit - radiance[..., 0]) < np.abs(unlit - radiance[..., 0])
                e = np.where(near_lit, lit, unlit)
                differs = covered & (np.abs(lit - unlit) > 1e-6)
                split.append(int(min(np.sum(near_lit & differs), np.sum(~near_lit & differs))))
                ties.append(float(math.degrees(theta)))
            frames.append(np.where(covered[..., None], radiance, 0.0))
            expected_frames.append(np.where(covered, e, 0.0))
        stack, expected = np.stack(frames), np.stack(expected_frames)
        peak = stack.max(axis=(1, 2, 3))
        mean = stack[:, covered].mean(axis=(1, 2))
        series[f"{label} peak"] = tuple(peak)
        series[f"{label} mean"] = tuple(mean)
        checks.append(_finite_check(stack, label))
        lobe_peak = (
            (float(material.get("shininess", 0)) + 2) / 2
            if material.get("normalization") == "physical"
            else 1.0
        )
        scale = i_p * (float(material.get("k_d", 0)) + float(material.get("k_s", 0)) * lobe_peak)
        checks.append(
            _closeness_check(
                f"{label} = closed form per pixel",
                stack[..., 0],
                expected,
                "I_p [k_d (n.l)^+ + k_s lobe] at the exact ray-plane hit point",
                rtol=1e-4,
                atol=1e-6 * scale,
            )
        )
        lipschitz = _lipschitz_theta(material, i_p)
        changes = _step_changes(stack)
        if math.isfinite(lipschitz):
            checks.append(
                _ratio_check(
                    f"{label} per-pixel step <= {lipschitz:.4g} |d theta|",
                    changes,
                    lipschitz * step,
                    "Lipschitz bound of L in theta (see _lipschitz_theta); continuous",
                    slack=1e-3,
                )
            )
            at_90 = np.flatnonzero(angles >= 90.0)
            checks.append(
                Check(
                    f"{label} -> 0 at and past 90 deg",
                    bool(np.all(peak[at_90] <= 1e-6 * scale)),
                    float(peak[at_90].max()) if at_90.size else 0.0,
                    1e-6 * scale,
                    "cos(theta) <= 6.2e-17 at 90 deg and the light is below the plane past it",
                )
            )
        else:
            # The classic lobe is cut where n.l changes sign: measure the jump against its closed form,
            # from the last clearly lit angle to the first clearly unlit one.
            cos_l = np.cos(np.radians(angles))
            lit = np.flatnonzero(cos_l > _TIE)
            unlit = np.flatnonzero(cos_l < -_TIE)
            if lit.size and unlit.size:
                i, j = int(lit[-1]), int(unlit[0])
                jump = float(np.abs(stack[j] - stack[i]).max())
                predicted = float(np.abs(expected[j] - expected[i]).max())
                headline[f"{label} jump at the horizon ({angles[i]:g} -> {angles[j]:g} deg)"] = jump
                checks.append(
                    _closeness_check(
                        f"{label} horizon jump = k_s I_p (r.v)^n (model discontinuity)",
                        jump,
                        predicted,
                        "the classic lobe has no cos(theta_i) factor: it is cut from "
                        "k_s I_p (r.v)^n to 0 where n.l changes sign",
                        rtol=1e-3,
                    )
                )
            worst_split = max(split) if split else 0
            headline[f"{label} pixels on the minority side of the cut at n.l = 0"] = worst_split
            checks.append(
                Check(
                    f"{label} coherent cut at n.l = 0 (exactly grazing light)",
                    worst_split == 0,
                    float(worst_split),
                    0.0,
                    "at an angle where n.l = 0 up to rounding every pixel of the flat plane must take "
                    "the same side of the classic lobe's n.l > 0 cut (else rounding of the "
                    "interpolated normal scatters highlights over the plane)",
                )
            )
            below = np.flatnonzero(cos_l <= -_TIE)
            checks.append(
                Check(
                    f"{label} = 0 with the light below the plane",
                    bool(np.all(peak[below] == 0.0)),
                    float(peak[below].max()) if below.size else 0.0,
                    0.0,
                    "n.l <= 0: no diffuse and (OpenGL f_i) no specular term",
                )
            )
        headline[f"{label} worst per-pixel step (radiance)"] = float(changes.max())
        headline[f"{label} peak at 89.99 deg"] = float(np.interp(89.99, angles, peak))
    extra["angles where n.l = 0 up to rounding (either side of the cut accepted)"] = sorted(set(ties))
    method = (
        f"Plane 4 x 4 seen from (0, 2.6, 3.2), {cfg.resolution}^2 px, Phong shading; a directional light "
        "(I_p = 1) tilted from the normal to past the horizon, on the side away from the camera. "
        "Every covered pixel is compared with the closed form of the model at its surface point. "
        "Continuity: Lambert |dL/d theta| <= k_d I_p; physical Phong |dL/d theta| <= I_p [k_d + k_s "
        "(n+2)/2 (n+1)] (r mirrors l, so it turns as fast as l); both reach 0 at 90 degrees. The "
        "classic lobe k_s (r.v)^n has no cos(theta_i) factor: at the horizon it drops from k_s I_p (r.v)^n "
        "to 0, a discontinuity of the model itself, measured against its closed form."
    )
    return StabilitySweep(
        "grazing_light",
        "Light tilted to grazing (plane)",
        "light angle from the normal [deg]",
        tuple(float(a) for a in angles),
        series,
        bounds,
        tuple(checks),
        headline,
        method,
        log_x=False,
        log_y=False,
        extra=extra,
    )


def grazing_view_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None
) -> StabilitySweep:
    """Radiance and coverage of a plane as the camera tilts from overhead (90 deg) to the plane (0).

    Scene: the 4 x 4 plane y = 0, camera at distance 6 from its centre at elevation e (up vector
    in the plane of motion), a directional light 30 degrees from the normal (I_p = 1). At e = 0 the
    camera lies in the plane: the plane degenerates to a line through the centre row.
    """
    cfg = config or StabilityConfig()
    elevations = np.asarray(
        values if values is not None else [90, 75, 60, 45, 30, 20, 10, 5, 2, 1, 0.5, 0.1, 0.01, 0.0],
        dtype=np.float64,
    )
    if elevations.size < 2 or np.any(np.diff(elevations) >= 0):
        raise ValueError("grazing_view_sweep: values must be decreasing (degrees)")
    i_p, radius, half = 1.0, 6.0, 2.0
    theta_l = math.radians(30.0)
    l = np.array([0.0, math.cos(theta_l), -math.sin(theta_l)])
    settings = cfg.settings(tessellation=8)
    corners = np.array([[-half, 0, -half], [half, 0, -half], [half, 0, half], [-half, 0, half]])
    series: dict[str, tuple[float, ...]] = {}
    checks: list[Check] = []
    headline: dict[str, object] = {}
    counts: list[int] = []
    lower: list[float] = []
    upper: list[float] = []
    for label in ("lambert", "physical phong"):
        material = GRAZING_MATERIALS[label]
        frames, expected_frames = [], []
        covered_px: list[int] = []
        for e in np.radians(elevations):
            origin = radius * np.array([0.0, math.sin(e), math.cos(e)])
            up = np.array([0.0, math.cos(e), -math.sin(e)])
            scene = _scene(
                "grazing_view",
                {
                    "camera": _camera(origin, [0, 0, 0], cfg.resolution, fov=55.0, up=up),
                    "materials": {"m": material},
                    "shapes": [_plane("m", half)],
                    "lights": [{"type": "directional", "direction": (-l).tolist(), "intensity": i_p}],
                },
            )
            radiance, covered, n_plane, v = _render_plane(scene, settings)
            ex = _plane_lighting(material, _toward_light(scene), v, i_p, n_plane)
            frames.append(np.where(covered[..., None], radiance, 0.0))
            expected_frames.append(np.where(covered, ex, 0.0))
            covered_px.append(int(covered.sum()))
            if label == "lambert":
                area, perimeter = _polygon_area_perimeter(_Pinhole.of(scene).project(corners))
                lo, hi = lattice_count_bounds(area, perimeter)
                lower.append(lo)
                upper.append(hi)
        stack, expected = np.stack(frames), np.stack(expected_frames)
        checks.append(_finite_check(stack, label))
        checks.append(
            _closeness_check(
                f"{label} = closed form per covered pixel",
                stack[..., 0],
                expected,
                "Lambert: k_d I_p cos(30 deg) whatever the view; Phong: its closed form",
                rtol=1e-4,
                atol=1e-7,
            )
        )
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.array(
                [s[..., 0][s[..., 0] > 0].mean() if (s[..., 0] > 0).any() else 0.0 for s in stack]
            )
        series[f"{label} mean over covered"] = tuple(mean)
        series[f"{label} peak"] = tuple(stack.max(axis=(1, 2, 3)))
        if label == "lambert":
            counts = covered_px
    counts_a = np.asarray(counts, dtype=np.float64)
    checks.append(
        Check(
            "covered pixels within the lattice bounds of the projected plane",
            bool(
                np.all(counts_a >= np.asarray(lower) - 1e-9) and np.all(counts_a <= np.asarray(upper) + 1e-9)
            ),
            float(np.max(np.maximum(np.asarray(lower) - counts_a, counts_a - np.asarray(upper)))),
            0.0,
            "A - P r <= N <= A + P r + pi r^2, r = sqrt(2)/2, A and P of the projected quad "
            "(lattice_count_bounds); measured = worst excess (<= 0 passes)",
        )
    )
    series["covered pixels"] = tuple(counts_a)
    by_elevation = dict(zip(elevations.tolist(), counts, strict=True))
    headline["covered pixels at the first / 1 deg / last elevation"] = (
        f"{counts[0]} / {by_elevation.get(1.0, 'n/a')} / {counts[-1]}"
    )
    headline["lambert radiance (closed form k_d I_p cos 30)"] = 0.8 * math.cos(theta_l)
    method = (
        f"Plane 4 x 4, camera at distance 6 from its centre at elevation e, {cfg.resolution}^2 px, Phong "
        "shading, directional light 30 degrees from the normal. The Lambert radiance is view "
        "independent: every covered pixel must equal k_d I_p cos 30 deg; the physical Phong pixels "
        "their closed form. The covered pixel count must lie within the lattice bounds of the "
        "projected quad's area and perimeter; at e = 0 the quad has no area (a line)."
    )
    return StabilitySweep(
        "grazing_view",
        "Camera tilted to grazing (plane)",
        "camera elevation [deg]",
        tuple(float(e) for e in elevations),
        series,
        {"lattice upper bound": tuple(upper), "lattice lower bound": tuple(lower)},
        tuple(checks),
        headline,
        method,
        log_x=False,
        log_y=True,
    )
