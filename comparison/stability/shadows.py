"""Shadow-map stability: acne and peter-panning against the depth bias, aliasing against the map
resolution, and grazing lights (``localillum.shadows``, ``shadows = "map"``).

The scene: a box (0.8 x 0.6 x 0.8, rotated 30 degrees about y) standing on the floor y = 0 under a
directional light. Its exact shadow on the floor is the convex hull of its footprint and of its top
corners projected along the light onto y = 0 (a convex caster touching the receiver): computed
here from that construction (SciPy's ConvexHull), never by the code under test. The shadow map is
looked up at a regular grid of floor points (normal +y) by :func:`localillum.shadows.map_visibility`.

Measures (fractions of the grid points at least ``band`` map texels, projected onto the floor,
from the exact shadow outline, where the answer is not decided by the outline's sampling):
acne = lit points (outside the hull) with visibility < 1; leak (peter-panning) = umbra points
(inside the hull) with visibility > 0 (floor points under the box, never seen, are
left out); aliasing error = mean |visibility - exact| over all points.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import ConvexHull

from localillum.database import build_world
from localillum.lights import expand_lights
from localillum.scenefile import parse_scene
from localillum.shadows import build_shadow_map, map_visibility

from .bounds import loglog_slope
from .options import StabilityConfig
from .results import Check, StabilitySweep

__all__ = ["shadow_bias_sweep", "shadow_grazing_sweep", "shadow_resolution_sweep"]

_BOX_HALF = np.array([0.4, 0.3, 0.4])
_BOX_ANGLE = math.radians(30.0)
_EXTENT = 2.5  # floor points in [-2.5, 2.5]^2


def _direction(elevation_degrees: float) -> np.ndarray:
    """Unit direction the light travels, from azimuth 35 degrees at ``elevation`` above the floor."""
    e, a = math.radians(elevation_degrees), math.radians(35.0)
    return -np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])


def _box_corners() -> np.ndarray:
    """(8, 3) world corners of the box standing on y = 0."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    local = signs * _BOX_HALF + np.array([0.0, _BOX_HALF[1], 0.0])
    c, s = math.cos(_BOX_ANGLE), math.sin(_BOX_ANGLE)
    rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return local @ rotation.T


class _Exact:
    """The exact shadow polygon on y = 0 and the distance of floor points (x, z) to its outline."""

    def __init__(self, direction: np.ndarray | None) -> None:
        corners = _box_corners()
        if direction is None:  # the box's footprint (its bottom corners)
            projected = corners[corners[:, 1] < 1e-12]
        else:
            projected = corners - (corners[:, 1] / direction[1])[:, None] * direction
        points = projected[:, [0, 2]]
        hull = ConvexHull(points)
        self.polygon = points[hull.vertices]  # counter-clockwise
        self.equations = hull.equations

    def inside(self, xz: np.ndarray) -> np.ndarray:
        return np.all(xz @ self.equations[:, :2].T + self.equations[:, 2] <= 0.0, axis=1)

    def distance(self, xz: np.ndarray) -> np.ndarray:
        a = self.polygon
        b = np.roll(self.polygon, -1, axis=0)
        ab = b - a
        t = np.clip(np.einsum("pkc,kc->pk", xz[:, None] - a, ab) / np.einsum("kc,kc->k", ab, ab), 0.0, 1.0)
        closest = a + t[..., None] * ab
        return np.linalg.norm(xz[:, None] - closest, axis=2).min(axis=1)


def _scene(direction: np.ndarray):
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 5.0, 4.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 45,
                "width": 16,
                "height": 16,
            },
            "materials": {"m": {"k_d": 0.8}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"scale": [3.0, 3.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                },
                {
                    "type": "box",
                    "material": "m",
                    "transform": [
                        {"scale": _BOX_HALF.tolist()},
                        {"rotate": {"axis": [0, 1, 0], "angle": 30}},
                        {"translate": [0.0, float(_BOX_HALF[1]), 0.0]},
                    ],
                },
            ],
            "lights": [{"type": "directional", "direction": direction.tolist(), "intensity": 1.0}],
        }
    )


def _measure(
    direction: np.ndarray,
    resolution: int,
    bias: tuple[float, float],
    kernel: int,
    grid: int,
    band_texels: float,
) -> dict:
    """Visibility on the floor grid against the exact shadow (module docstring)."""
    scene = _scene(direction)
    settings = StabilityConfig().settings(tessellation=8)
    world = build_world(scene, settings)
    g = np.linspace(-_EXTENT, _EXTENT, grid)
    x, z = np.meshgrid(g, g)
    xz = np.stack([x.ravel(), z.ravel()], axis=1)
    p = np.stack([xz[:, 0], np.zeros(xz.shape[0]), xz[:, 1]], axis=1)
    receivers = np.concatenate([p, _box_corners()])
    shadow_map = build_shadow_map(
        world, expand_lights(scene, settings)[0], resolution, receivers_world=receivers
    )
    n = np.tile([0.0, 1.0, 0.0], (p.shape[0], 1))
    visible = map_visibility(shadow_map, p, n, bias_constant=bias[0], bias_slope=bias[1], kernel=kernel)
    exact = _Exact(direction)
    inside = exact.inside(xz)
    # One map texel [scene units] (the orthographic map's extent over its resolution), stretched on
    # the floor by 1 / sin(elevation) along the light's azimuth: the band uses the stretched size.
    view = shadow_map.views[0]
    assert view is not None
    texel = 2.0 / (view.clip_from_view[0, 0] * view.width) / max(abs(direction[1]), 1e-3)
    # Floor points under the box (its footprint, grown by the band) are never seen: left out.
    footprint = _Exact(None)
    hidden = footprint.inside(xz) | (footprint.distance(xz) <= band_texels * texel)
    far = (exact.distance(xz) > band_texels * texel) & ~hidden
    lit_ok = ~inside & far
    umbra_ok = inside & far
    return {
        "acne": _share(visible[lit_ok] < 1.0),
        "leak": _share(visible[umbra_ok] > 0.0),
        "error": float(np.mean(np.abs(visible - (~inside).astype(float)))),
        "finite": int(np.count_nonzero(~np.isfinite(visible))),
        "lit": int(lit_ok.sum()),
        "umbra": int(umbra_ok.sum()),
        "texel": float(texel),
    }


def _share(flags: np.ndarray) -> float:
    """Fraction of True in ``flags``; 0 for none (a coarse map's band can swallow a small umbra)."""
    return float(flags.mean()) if flags.size else 0.0


def shadow_bias_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None
) -> StabilitySweep:
    """Acne and peter-panning against the bias b (constant = slope = b texels), light at 35 degrees."""
    _ = config or StabilityConfig()
    default_biases = [0.0, 0.01, 0.1, 0.5, 1.0, 2.0, 8.0, 32.0, 128.0]
    biases = np.asarray(values if values is not None else default_biases)
    direction = _direction(35.0)
    rows = [_measure(direction, 512, (float(b), float(b)), 3, 301, 3.0) for b in biases]
    acne = np.array([r["acne"] for r in rows])
    leak = np.array([r["leak"] for r in rows])
    default = _measure(direction, 512, (1.0, 1.0), 3, 301, 3.0)
    checks = [
        Check(
            "finite",
            sum(r["finite"] for r in rows) == 0,
            float(sum(r["finite"] for r in rows)),
            0.0,
            "NaN/Inf visibilities over the sweep",
        ),
        Check(
            "no acne and no leak at the default bias (1, 1)",
            default["acne"] == 0 and default["leak"] == 0,
            default["acne"] + default["leak"],
            0.0,
            "fractions of lit / umbra points misjudged, 3 texels from the exact outline",
        ),
        Check(
            "acne never grows with the bias",
            bool(np.all(np.diff(acne) <= 0)),
            float(np.max(np.diff(acne), initial=0.0)),
            0.0,
            "a larger bias only turns depth comparisons to lit, so visibility is monotone in the bias",
        ),
        Check(
            "leak never shrinks with the bias",
            bool(np.all(np.diff(leak) >= 0)),
            float(-np.min(np.diff(leak), initial=0.0)),
            0.0,
            "same monotonicity, umbra side",
        ),
    ]
    if biases[0] == 0.0:
        checks.append(
            Check(
                "without bias the floor shadows itself (the sweep sees acne)",
                acne[0] > 0.01,
                float(acne[0]),
                0.01,
                "float64 rounding of the stored and the receiver depth: "
                "about half the comparisons fail at zero bias",
            )
        )
    no_leak = biases[leak == 0]
    headline = {
        "acne at bias 0": float(acne[0]),
        "largest bias without peter-panning": float(no_leak.max()) if no_leak.size else None,
        "leak at the largest bias": float(leak[-1]),
    }
    method = (
        "Box standing on a floor, directional light at 35 degrees elevation, 512^2 map, 3x3 PCF; "
        "bias constant = slope = b texels; acne / leak as in comparison.stability.shadows."
    )
    return StabilitySweep(
        "shadow_bias",
        "Shadow acne and peter-panning against the depth bias",
        "bias b [texels]",
        tuple(float(b) for b in biases),
        {"acne (lit points darkened)": tuple(acne), "leak (umbra points lit)": tuple(leak)},
        {},
        tuple(checks),
        headline,
        method,
        log_x=False,
        log_y=False,
        labels=tuple(f"{b:g}" for b in biases),
    )


def shadow_resolution_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[int] | None = None
) -> StabilitySweep:
    """Aliasing against the map resolution (PCF 1): the misjudged area shrinks like one texel."""
    _ = config or StabilityConfig()
    resolutions = [int(r) for r in (values if values is not None else [64, 128, 256, 512, 1024])]
    direction = _direction(50.0)
    rows = [_measure(direction, r, (1.0, 1.0), 1, 401, 2.0) for r in resolutions]
    error = np.array([r["error"] for r in rows])
    misjudged = np.array([r["acne"] + r["leak"] for r in rows])
    slope = loglog_slope(resolutions, error)
    checks = [
        Check(
            "finite",
            sum(r["finite"] for r in rows) == 0,
            float(sum(r["finite"] for r in rows)),
            0.0,
            "NaN/Inf visibilities over the sweep",
        ),
        Check(
            "every misjudged point lies within 2 projected texels of the exact outline",
            bool(np.all(misjudged == 0)),
            float(misjudged.max()),
            0.0,
            "one bilinear tap reads the 2 x 2 texels around the point: beyond 1.5 texels from the "
            "outline all four agree with the exact answer",
        ),
        Check(
            "aliasing error falls like one texel (log-log slope <= -0.7)",
            slope <= -0.7,
            slope,
            -0.7,
            "the misjudged band is O(1) texels wide along a fixed outline: error ~ 1 / resolution",
        ),
    ]
    headline = {"mean |visibility - exact| at the finest map": float(error[-1]), "log-log slope": slope}
    method = (
        "Box on a floor, directional light at 50 degrees, PCF 1, bias (1, 1); mean |V - exact| "
        "over a 401^2 floor grid, and misjudged points farther than 2 projected texels from the "
        "outline."
    )
    return StabilitySweep(
        "shadow_resolution",
        "Shadow-map aliasing against the map resolution",
        "map resolution [texels]",
        tuple(float(r) for r in resolutions),
        {"mean |V - exact|": tuple(error)},
        {},
        tuple(checks),
        headline,
        method,
        log_x=True,
        log_y=True,
    )


def shadow_grazing_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None
) -> StabilitySweep:
    """The light sinks towards the floor (elevation 60 .. 3 degrees): acne and leaks at the default bias."""
    _ = config or StabilityConfig()
    elevations = np.asarray(values if values is not None else [60.0, 30.0, 15.0, 10.0, 6.0, 3.0])
    rows = [_measure(_direction(float(e)), 1024, (1.0, 1.0), 3, 301, 3.0) for e in elevations]
    acne = np.array([r["acne"] for r in rows])
    leak = np.array([r["leak"] for r in rows])
    moderate = elevations >= 10.0
    checks = [
        Check(
            "finite",
            sum(r["finite"] for r in rows) == 0,
            float(sum(r["finite"] for r in rows)),
            0.0,
            "NaN/Inf visibilities over the sweep",
        ),
        Check(
            "no acne and no leak down to 10 degrees elevation (80 degrees incidence)",
            bool(np.all(acne[moderate] == 0) and np.all(leak[moderate] == 0)),
            float(np.max(acne[moderate] + leak[moderate], initial=0.0)),
            0.0,
            "the slope-scaled bias grows with tan(theta) up to its cap of 10 (84 degrees)",
        ),
    ]
    headline = {
        f"acne at {elevations[-1]:g} degrees": float(acne[-1]),
        f"leak at {elevations[-1]:g} degrees": float(leak[-1]),
    }
    method = (
        "Box on a floor, directional light sinking from 60 to 3 degrees elevation, 1024^2 map, "
        "3x3 PCF, "
        "default bias; acne / leak 3 projected texels from the exact outline (the shadow grows long)."
    )
    return StabilitySweep(
        "shadow_grazing",
        "Shadow maps under grazing light",
        "light elevation [degrees]",
        tuple(float(e) for e in elevations),
        {"acne": tuple(acne), "leak": tuple(leak)},
        {},
        tuple(checks),
        headline,
        method,
        log_x=False,
        log_y=False,
        labels=tuple(f"{e:g}" for e in elevations),
    )
