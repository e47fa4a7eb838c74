"""Stability where methods fail: parameter sweeps that must stay finite, bounded and smooth.

Each sweep renders a small scene built with :func:`localillum.scene.parse_scene` over a range of
one parameter and returns a :class:`StabilitySweep`: the parameter values, the measured series,
the bound curves, the :class:`Check` results (each with the bound it used and how that bound is
derived), headline numbers, ``to_dict()`` (strict-JSON-ready) and ``plot(ax)`` (matplotlib).

Empirical side (the rasterizer, :func:`localillum.render.render`):

* :func:`shininess_sweep`: n = 1 .. 1e4 on a Phong-shaded sphere, classic and physical lobes;
* :func:`distance_sweep`: a point light 1e-3 .. 1e3 above a plane, 1/d^2 vs 1/(c1 + c2 d + c3 d^2)
  with and without the clamp min(., 1);
* :func:`grazing_light_sweep`, :func:`grazing_view_sweep`: light / camera tilted to 90 degrees;
* :func:`tessellation_sweep`: sphere tessellation 3 .. 512 against the exact image and a 1024 one;
* :func:`robustness_cases`, :func:`sliver_sweep`, :func:`far_vertex_sweep`: triangles crossing
  the near plane, the camera inside objects, degenerate, needle and huge triangles.

Reference side (Mitsuba, :func:`reference.render.render_reference`):

* :func:`noise_ladder`: variance and fireflies against spp for one scene and integrator;
* :func:`trustworthy_spp`: the smallest spp of a ladder at which a reference is trustworthy
  (definition in its docstring); :func:`noise_scenes` gives the built-in cases (diffuse and
  n = 1000 modified-Phong spheres under a point light, a point light 1 cm above a glossy plane, a
  1 cm area light over a diffuse floor with a glossy sphere, full GI).

Smoothness bounds are Lipschitz bounds of the quantity in the parameter (or its logarithm),
derived from the model's closed form, so that "no jump larger than the bound between neighbouring
values" follows from the step between them; every sweep's ``method`` gives the derivation. All
closed forms used as expected values (ray casts, lighting, pixel counts) are computed here from the
documented conventions (``docs/CONVENTIONS.md``), never by the code under test.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from comparison.artefacts import is_finite_bounded, max_relative_jump
from localillum.scene import Scene
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings

__all__ = [
    "Check",
    "StabilitySweep",
    "StabilityConfig",
    "NoiseRung",
    "Trust",
    "shininess_sweep",
    "distance_sweep",
    "grazing_light_sweep",
    "grazing_view_sweep",
    "tessellation_sweep",
    "robustness_cases",
    "sliver_sweep",
    "far_vertex_sweep",
    "empirical_sweeps",
    "EMPIRICAL_SWEEPS",
    "noise_scenes",
    "noise_ladder",
    "trustworthy_spp",
    "reference_sweeps",
    "log_step_bound",
    "lattice_count_bounds",
    "loglog_slope",
]

#: Slack for float32 output against float64 bounds: relative and absolute parts.
_REL = 1e-5


# ------------------------------------------------------------------------------------------ results


@dataclass(frozen=True)
class Check:
    """One assertion of a sweep: ``passed`` when ``measured`` satisfies ``bound`` as ``rule`` says.

    name: short label ("finite", "peak <= bound", ...). measured: the worst value found (e.g. the
    largest ratio of a step to its bound). bound: the number it was compared with. rule: how the
    bound is derived, in words.
    """

    name: str
    passed: bool
    measured: float
    bound: float
    rule: str

    def to_dict(self) -> dict:
        return {"name": self.name, "passed": bool(self.passed), "measured": float(self.measured),
                "bound": float(self.bound), "rule": self.rule}


@dataclass(frozen=True)
class StabilitySweep:
    """Result of one sweep (treat the dicts as read-only).

    name, title: identifier and chart title. parameter: axis label with unit. values: (K,) the
    parameter values (or 0..K-1 with ``labels`` for a table of cases). series: name -> (K,) measured
    floats (may hold inf/NaN when a finiteness check fails). bounds: name -> (K,) bound curves,
    drawn dashed. checks: the assertions. headline: the numbers a report quotes. method: how the
    sweep is measured and how each bound is derived. log_x, log_y: axis scales of :meth:`plot`.
    labels: case names of a categorical sweep (values are then 0..K-1 or the raw parameter, drawn
    as categories). extra: other JSON-ready data (timings, fits). hidden: series kept in the data
    but not drawn by :meth:`plot` (other units or scales).
    """

    name: str
    title: str
    parameter: str
    values: tuple[float, ...]
    series: dict
    bounds: dict
    checks: tuple[Check, ...]
    headline: dict
    method: str
    log_x: bool = True
    log_y: bool = True
    labels: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)
    hidden: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """True when every check passed."""
        return all(check.passed for check in self.checks)

    def failures(self) -> list[Check]:
        return [check for check in self.checks if not check.passed]

    def check(self, name: str) -> Check:
        """The check called ``name`` (KeyError when there is none)."""
        for item in self.checks:
            if item.name == name:
                return item
        raise KeyError(f"{self.name}: no check {name!r}; have {[c.name for c in self.checks]}")

    def to_dict(self) -> dict:
        """Plain JSON types; non-finite floats as ``"inf"``/``"-inf"``/None (``comparison.results``)."""
        from .results import to_jsonable

        return to_jsonable({
            "name": self.name, "title": self.title, "parameter": self.parameter,
            "values": list(self.values), "labels": list(self.labels),
            "series": {k: list(v) for k, v in self.series.items()},
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "checks": [c.to_dict() for c in self.checks], "passed": self.passed,
            "headline": self.headline, "method": self.method, "extra": self.extra,
        })

    def summary(self) -> str:
        """Several text lines: title, headline numbers, each check."""
        lines = [f"{self.title}: {'PASS' if self.passed else 'FAIL'}"]
        lines += [f"  {k} = {_fmt(v)}" for k, v in self.headline.items()]
        for c in self.checks:
            lines.append(f"  [{'ok' if c.passed else 'FAIL'}] {c.name}: {_fmt(c.measured)} vs {_fmt(c.bound)}")
        return "\n".join(lines)

    def plot(self, ax):
        """Draw the sweep on a matplotlib Axes: series solid, bounds dashed, failing checks noted.

        A categorical sweep (``labels``) is drawn as grouped bars. Returns ``ax``.
        """
        x = np.asarray(self.values, dtype=np.float64)
        colours = ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b2", "#937860", "#da8bc3",
                   "#8c8c8c"]
        shown = {k: v for k, v in self.series.items() if k not in self.hidden}
        if self.labels:
            x = np.arange(len(self.labels), dtype=np.float64)
            names = list(shown)
            width = 0.8 / max(1, len(names))
            for k, name in enumerate(names):
                y = np.asarray(shown[name], dtype=np.float64)
                y = np.where(np.isfinite(y), y, np.nan)
                ax.bar(x + (k - (len(names) - 1) / 2) * width, y, width, label=name,
                       color=colours[k % len(colours)])
            ax.set_xticks(x)
            ax.set_xticklabels(self.labels, rotation=30, ha="right", fontsize=6)
        else:
            for k, (name, values) in enumerate(shown.items()):
                y = np.asarray(values, dtype=np.float64)
                ax.plot(x, np.where(np.isfinite(y), y, np.nan), marker=".", markersize=3,
                        linewidth=1.0, label=name, color=colours[k % len(colours)])
            for k, (name, values) in enumerate(self.bounds.items()):
                y = np.asarray(values, dtype=np.float64)
                ax.plot(x, np.where(np.isfinite(y), y, np.nan), linestyle="--", linewidth=0.8,
                        label=name, color=colours[(k + len(shown)) % len(colours)])
            if self.log_x:
                ax.set_xscale("log")
        if self.log_y:
            ax.set_yscale("log", nonpositive="mask")
        ax.set_xlabel(self.parameter)
        failed = self.failures()
        status = "all checks pass" if not failed else "FAILED: " + ", ".join(c.name for c in failed)
        ax.set_title(f"{self.title}\n{status}", fontsize=8)
        ax.legend(fontsize=6, loc="best")
        ax.grid(True, which="both", linewidth=0.3, alpha=0.5)
        return ax


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


@dataclass(frozen=True)
class StabilityConfig:
    """Options of the sweeps (one object, no module state).

    resolution: image side in pixels of the empirical sweeps; odd, so that the camera axis goes
        through a pixel centre (peaks under the light / at the mirror point are then sampled
        exactly). tessellation: level of analytic shapes where the sweep does not vary it.
    threads: rasterizer threads (0: one per core).
    spp_ladder: samples per pixel of :func:`noise_ladder`; converged_factor: the converged image
        of a ladder has ``converged_factor`` times its top rung. reference_resolution: film side.
    seed: base seed of the references (each rung gets its own). variant: Mitsuba variant (None:
        ``reference.variant.select_variant``). target: relative standard error of a trustworthy
        reference. quantile: the share of lit pixel-channels that must meet it. firefly_k: the
        z-score of a firefly. max_firefly_fraction: the firefly share a trustworthy reference may
        have. lit_fraction: a pixel-channel is lit when its converged value is at least this
        fraction of the 90th percentile over covered pixels. max_spp: end of the trust ladder.
    """

    resolution: int = 49
    tessellation: int = 64
    threads: int = 0
    spp_ladder: tuple[int, ...] = (4, 16, 64, 256, 1024)
    converged_factor: int = 16
    reference_resolution: int = 32
    seed: int = 0
    variant: str | None = None
    target: float = 0.02
    quantile: float = 0.99
    firefly_k: float = 5.0
    max_firefly_fraction: float = 1e-3
    lit_fraction: float = 0.05
    max_spp: int = 16384

    def __post_init__(self) -> None:
        if not (isinstance(self.resolution, int) and self.resolution >= 9 and self.resolution % 2 == 1):
            raise ValueError(f"StabilityConfig.resolution: expected an odd integer >= 9, got {self.resolution!r}")
        if not (isinstance(self.tessellation, int) and self.tessellation >= 3):
            raise ValueError(f"StabilityConfig.tessellation: expected an integer >= 3, got {self.tessellation!r}")
        ladder = tuple(self.spp_ladder)
        if (len(ladder) < 2 or any((not isinstance(s, int)) or s < 2 for s in ladder)
                or list(ladder) != sorted(set(ladder))):
            raise ValueError("StabilityConfig.spp_ladder: expected >= 2 increasing integers >= 2, "
                             f"got {self.spp_ladder!r}")
        if not 0 < self.target < 1:
            raise ValueError(f"StabilityConfig.target: expected a relative error in (0, 1), got {self.target!r}")
        if not 0 < self.quantile <= 1:
            raise ValueError(f"StabilityConfig.quantile: expected a value in (0, 1], got {self.quantile!r}")
        if self.converged_factor < 2:
            raise ValueError("StabilityConfig.converged_factor: expected >= 2")

    def settings(self, **changes) -> RenderSettings:
        base = RenderSettings(shading="phong", tessellation=self.tessellation, threads=self.threads)
        return base.replace(**changes)


# ------------------------------------------------------------------------------ shared helpers


def log_step_bound(values: Sequence[float], lipschitz: float) -> np.ndarray:
    """Largest relative jump allowed between neighbouring values for a log-Lipschitz quantity.

    If |d ln q / d ln x| <= K, then between x_i and x_{i+1} (step Delta = |ln(x_{i+1}/x_i)|)
    |q_{i+1} - q_i| / max(q_i, q_{i+1}) = 1 - exp(-|ln q_{i+1} - ln q_i|) <= 1 - exp(-K Delta).
    values: (K,) > 0. Returns (K-1,) bounds.
    """
    x = np.asarray(values, dtype=np.float64)
    return 1.0 - np.exp(-lipschitz * np.abs(np.diff(np.log(x))))


def lattice_count_bounds(area: float, perimeter: float) -> tuple[float, float]:
    """Bounds on the number N of pixel centres inside a convex polygon (pixels as units).

    Each counted centre owns its unit pixel cell, which lies inside the polygon grown by
    r = sqrt(2)/2, so N <= A + P r + pi r^2 (Steiner's formula); the polygon shrunk by r is
    covered by cells whose centres are inside, so N >= A - P r. Returns (lower, upper).
    """
    r = math.sqrt(0.5)
    return max(0.0, area - perimeter * r), area + perimeter * r + math.pi * r * r


def loglog_slope(x: Sequence[float], y: Sequence[float]) -> float:
    """Least-squares slope of ln y against ln x (NaN when fewer than two positive points)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    keep = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[keep]), np.log(y[keep]), 1)[0])


def _step_jumps(stack: np.ndarray, floor: float = 1e-12) -> np.ndarray:
    """(K-1,) relative jump of each step, maximised over the other axes (as max_relative_jump)."""
    v = np.asarray(stack, dtype=np.float64).reshape(len(stack), -1)
    a, b = v[:-1], v[1:]
    with np.errstate(invalid="ignore"):
        jump = np.abs(b - a) / np.maximum(np.maximum(np.abs(a), np.abs(b)), floor)
    return np.where(np.isfinite(jump), jump, np.inf).max(axis=1)


def _step_changes(stack: np.ndarray) -> np.ndarray:
    """(K-1,) largest absolute change of each step over the other axes (inf if non-finite)."""
    v = np.asarray(stack, dtype=np.float64).reshape(len(stack), -1)
    with np.errstate(invalid="ignore"):
        change = np.abs(np.diff(v, axis=0))
    return np.where(np.isfinite(change), change, np.inf).max(axis=1)


def _ratio_check(name: str, measured: np.ndarray, bound: np.ndarray, rule: str, *,
                 slack: float = 1e-6) -> Check:
    """Check measured <= bound elementwise; reports the worst measured/bound ratio against 1."""
    m = np.asarray(measured, dtype=np.float64)
    b = np.asarray(bound, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(b > 0, m / b, np.where(m > 0, np.inf, 0.0))
    ratio = np.where(np.isfinite(ratio), ratio, np.inf)
    worst = float(ratio.max()) if ratio.size else 0.0
    return Check(name, bool(worst <= 1.0 + slack), worst, 1.0, rule)


def _finite_check(stack, what: str) -> Check:
    v = np.asarray(stack, dtype=np.float64)
    bad = int(np.count_nonzero(~np.isfinite(v)))
    return Check(f"finite ({what})", bad == 0, float(bad), 0.0,
                 "count of NaN/Inf values in every rendered image; must be 0")


def _closeness_check(name: str, measured, expected, rule: str, *, rtol: float, atol: float = 0.0) -> Check:
    m = np.asarray(measured, dtype=np.float64)
    e = np.asarray(expected, dtype=np.float64)
    err = np.abs(m - e)
    tol = rtol * np.abs(e) + atol
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(tol > 0, err / tol, np.where(err > 0, np.inf, 0.0))
    ratio = np.where(np.isfinite(ratio), ratio, np.inf)
    worst = float(ratio.max()) if ratio.size else 0.0
    return Check(name, worst <= 1.0, worst, 1.0, rule + f" (|error| / (rtol {rtol:g} |expected| + atol {atol:g}))")


def _render(scene: Scene, settings: RenderSettings):
    from localillum.render import render

    start = time.perf_counter()
    image = render(scene, settings)
    seconds = time.perf_counter() - start
    return np.asarray(image.radiance, dtype=np.float64), image, seconds


@dataclass(frozen=True)
class _Pinhole:
    """The camera model of ``docs/CONVENTIONS.md``, written out here (independent of localillum.camera).

    eye: (3,) world. right, up, forward: (3,) unit world axes (Mitsuba look-at: left = up x f).
    tan_x, tan_y: half extents of the image plane at unit distance. width, height: pixels.
    """

    eye: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray
    tan_x: float
    tan_y: float
    width: int
    height: int
    near: float
    far: float

    @classmethod
    def of(cls, scene: Scene) -> "_Pinhole":
        cam = scene.camera
        f = np.asarray(cam.target, float) - np.asarray(cam.origin, float)
        f /= np.linalg.norm(f)
        left = np.cross(cam.up, f)
        left /= np.linalg.norm(left)
        up = np.cross(f, left)
        tan_x, tan_y = cam.tan_half_fov
        return cls(np.asarray(cam.origin, float), -left, up, f, tan_x, tan_y, cam.width, cam.height,
                   cam.near, cam.far)

    def rays(self, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """(H, W, 3) world ray directions through the pixel centres (+ offset pixels), unit
        view-axis component."""
        i = np.arange(self.width) + 0.5 + offset[0]
        j = np.arange(self.height) + 0.5 + offset[1]
        sx = (2.0 * i / self.width - 1.0) * self.tan_x
        sy = (1.0 - 2.0 * j / self.height) * self.tan_y
        return (self.forward + sx[None, :, None] * self.right + sy[:, None, None] * self.up)

    def project(self, p_world: np.ndarray) -> np.ndarray:
        """(N, 2) raster positions (x right, y down, pixels) of world points in front of the camera."""
        q = np.asarray(p_world, float) - self.eye
        depth = q @ self.forward
        sx = (q @ self.right) / depth / self.tan_x
        sy = (q @ self.up) / depth / self.tan_y
        return np.stack([(sx + 1.0) * self.width / 2.0, (1.0 - sy) * self.height / 2.0], axis=-1)


def _polygon_area_perimeter(xy: np.ndarray) -> tuple[float, float]:
    x, y = xy[:, 0], xy[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    perimeter = float(np.sum(np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)))
    return area, perimeter


def _camera(origin, target, size: int, *, fov: float = 40.0, up=(0.0, 1.0, 0.0), **extra) -> dict:
    return {"origin": [float(v) for v in origin], "target": [float(v) for v in target],
            "up": [float(v) for v in up], "fov": float(fov), "width": int(size), "height": int(size),
            **extra}


def _plane(material: str, half_size: float = 2.0) -> dict:
    """A rectangle in the y = 0 plane, normal +y, [-half_size, half_size]^2."""
    return {"type": "rectangle", "material": material, "name": "plane",
            "transform": [{"scale": [half_size, half_size, 1.0]},
                          {"rotate": {"axis": [1.0, 0.0, 0.0], "angle": -90.0}}]}


def _scene(name: str, raw: dict, base_dir: str | Path = ".") -> Scene:
    raw = {"name": name, **raw}
    return parse_scene(raw, source=f"<stability:{name}>", base_dir=base_dir)


def _plane_points(pinhole: _Pinhole, normal: np.ndarray, point: np.ndarray) -> np.ndarray:
    """(H, W, 3) world hit points of the pixel-centre rays with the plane (normal, point) (NaN on
    a miss or behind the camera); the exact surface point each pixel of a flat shape shows."""
    d = pinhole.rays()
    denominator = d @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((point - pinhole.eye) @ normal) / denominator
    t = np.where((t > 0) & np.isfinite(t), t, np.nan)
    return pinhole.eye + t[..., None] * d


# ----------------------------------------------------------------------- 1. shininess 1 .. 1e4


def shininess_sweep(config: StabilityConfig | None = None, *,
                    values: Sequence[float] | None = None) -> StabilitySweep:
    """Peak and mean radiance of a Phong-shaded sphere for shininess n (default 30 values, 1..1e4).

    Scene: unit sphere at the origin, camera on +z at distance 4 (odd resolution: the centre
    pixel's ray hits the sphere's pole vertex at (0, 0, 1)), a directional light travelling -z
    (l = v = n at that point, so the mirror direction is sampled exactly), I_p = 1, k_d = 0.3,
    k_s = 0.6, no ambient. Classic lobe k_s (r.v)^n, physical lobe k_s (n+2)/2 (r.v)^n (n.l).
    """
    cfg = config or StabilityConfig()
    n_values = np.asarray(values if values is not None else np.logspace(0.0, 4.0, 30), dtype=np.float64)
    if n_values.size < 2 or np.any(n_values < 1) or np.any(np.diff(n_values) <= 0):
        raise ValueError("shininess_sweep: values must be increasing and >= 1")
    k_d, k_s, i_p = 0.3, 0.6, 1.0
    settings = cfg.settings()
    images = {"classic": [], "physical": []}
    for normalization in images:
        for n in n_values:
            scene = _scene(f"shininess_{normalization}_{n:g}", {
                "camera": _camera([0, 0, 4], [0, 0, 0], cfg.resolution, fov=40.0),
                "materials": {"m": {"k_d": k_d, "k_a": 0.0, "k_s": k_s, "shininess": float(n),
                                    "normalization": normalization}},
                "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
                "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
            })
            radiance, image, _ = _render(scene, settings)
            images[normalization].append(radiance)
        coverage = image.coverage
    stacks = {k: np.stack(v) for k, v in images.items()}
    peak = {k: s.max(axis=(1, 2, 3)) for k, s in stacks.items()}
    mean = {k: s[:, coverage].mean(axis=(1, 2)) for k, s in stacks.items()}
    bound_classic = np.full(n_values.size, i_p * (k_d + k_s))
    bound_physical = i_p * (k_d + k_s * (n_values + 2.0) / 2.0)
    centre = cfg.resolution // 2
    mirror = {k: s[:, centre, centre, :].max(axis=1) for k, s in stacks.items()}
    log_step = np.abs(np.diff(np.log(n_values)))
    dn = np.diff(n_values)
    step_classic = k_s * i_p * log_step / math.e
    step_physical = k_s * i_p * (dn / 2.0 + (dn + 2.0 * log_step) / (2.0 * math.e))
    changes = {k: _step_changes(s) for k, s in stacks.items()}
    checks = (
        _finite_check(stacks["classic"], "classic"),
        _finite_check(stacks["physical"], "physical"),
        _ratio_check("classic peak <= I_p (k_d + k_s)", peak["classic"], bound_classic,
                     "n.l <= 1 and (r.v)^n <= 1 in L = I_p [k_d (n.l) + k_s (r.v)^n]"),
        _ratio_check("physical peak <= I_p (k_d + k_s (n+2)/2)", peak["physical"], bound_physical,
                     "n.l <= 1 and (r.v)^n <= 1 in L = I_p (n.l) [k_d + k_s (n+2)/2 (r.v)^n]"),
        _closeness_check("classic mirror pixel = I_p (k_d + k_s)", mirror["classic"], bound_classic,
                         "closed form at the centre pixel, where n = l = v = r", rtol=_REL),
        _closeness_check("physical mirror pixel = I_p (k_d + k_s (n+2)/2)", mirror["physical"], bound_physical,
                         "closed form at the centre pixel: the bound is attained, peak grows like (n+2)/2",
                         rtol=_REL),
        _ratio_check("classic per-pixel step <= k_s I_p dln(n)/e", changes["classic"], step_classic,
                     "|d (c^n) / d ln n| = n c^n |ln c| <= 1/e for c in [0, 1]; diffuse term does not "
                     "depend on n; integrated over the step", slack=1e-4),
        _ratio_check("physical per-pixel step <= k_s I_p [dn/2 + (dn + 2 dln n)/(2e)]", changes["physical"],
                     step_physical,
                     "d/d ln n [(n+2)/2 c^n] = (n/2) c^n + (n+2)/2 n c^n ln c, |.| <= n/2 + (n+2)/(2e); "
                     "integrated over the step", slack=1e-4),
    )
    # The highlight half-width in alpha is sqrt(2 ln 2 / n) rad (cos^n = 1/2); near the pole the
    # normal turns by 1/R_px rad per pixel and alpha = 2 x that angle.
    radius_px = (cfg.resolution / 2.0) / (math.tan(math.radians(20.0)) * math.sqrt(15.0))
    n_unresolved = math.log(2.0) * radius_px ** 2 / 2.0
    jump_classic_mean, at_c = max_relative_jump(mean["classic"])
    jump_physical_mean, at_p = max_relative_jump(mean["physical"])
    jump_classic_peak, _ = max_relative_jump(peak["classic"])
    headline = {
        "classic max relative jump of the peak": jump_classic_peak,
        "classic max relative jump of the mean": jump_classic_mean,
        "classic worst mean step at n": float(n_values[at_c]),
        "physical max relative jump of the mean": jump_physical_mean,
        "physical worst mean step at n": float(n_values[at_p]),
        "physical peak growth peak(n_max)/peak(1)": float(peak["physical"][-1] / peak["physical"][0]),
        "(n_max+2)/2 / (1+2)/2 closed form growth": float(bound_physical[-1] / bound_physical[0]),
        "classic mean(n_max)/mean(1)": float(mean["classic"][-1] / mean["classic"][0]),
        "highlight below one pixel above n": n_unresolved,
        "worst per-pixel step / bound (classic)": checks[6].measured,
        "worst per-pixel step / bound (physical)": checks[7].measured,
    }
    method = (
        f"Unit sphere, {cfg.resolution}^2 px, Phong shading at tessellation {cfg.tessellation}, "
        "directional light along the view axis (l = v), I_p = 1, k_d = 0.3, k_s = 0.6, no ambient; "
        f"{n_values.size} shininess values log-spaced. Peak = max over pixels; mean over the sphere's "
        "pixels. Bounds: classic L <= I_p (k_d + k_s); physical L <= I_p (k_d + k_s (n+2)/2), attained "
        "at the mirror pixel (checked to float32 precision), so the physical peak grows like (n+2)/2. "
        "Smoothness: per pixel, the change between neighbouring n is at most the integral over the step "
        "of |dL/d ln n|: k_s I_p / e per unit ln n (classic), k_s I_p [n/2 + (n+2)/(2e)] (physical). "
        f"Above n ~ {n_unresolved:.0f} the highlight is narrower than a pixel: the mean is then a "
        "point sample of the lobe, not its integral (aliasing, a property of centre sampling).")
    return StabilitySweep(
        "shininess", "Shininess n = 1 .. 1e4 (Phong-shaded sphere)", "shininess n",
        tuple(float(v) for v in n_values),
        {"classic peak": tuple(peak["classic"]), "classic mean": tuple(mean["classic"]),
         "physical peak": tuple(peak["physical"]), "physical mean": tuple(mean["physical"])},
        {"classic bound": tuple(bound_classic), "physical bound I_p(k_d + k_s(n+2)/2)": tuple(bound_physical)},
        checks, headline, method,
        extra={"per_pixel_step_classic": changes["classic"].tolist(),
               "per_pixel_step_physical": changes["physical"].tolist(),
               "step_bound_classic": step_classic.tolist(), "step_bound_physical": step_physical.tolist()})


# ------------------------------------------------------------------ 2. light distance 1e-3 .. 1e3

#: Attenuation models of the distance sweep: name -> (c1, c2, c3, clamp).
ATTENUATION_MODELS = {
    "physical 1/d^2": (0.0, 0.0, 1.0, False),
    "empirical 1/(c1 + c2 d + c3 d^2)": (0.25, 0.5, 0.25, False),
    "clamped min(1/(...), 1)": (0.25, 0.5, 0.25, True),
}


def _f_att(d: np.ndarray, c1: float, c2: float, c3: float, clamp: bool) -> np.ndarray:
    f = 1.0 / (c1 + c2 * d + c3 * d * d)
    return np.minimum(f, 1.0) if clamp else f


def distance_sweep(config: StabilityConfig | None = None, *,
                   values: Sequence[float] | None = None, far_from: float = 100.0) -> StabilitySweep:
    """Peak and mean radiance of a Lambert plane under a point light at height d (1e-3 .. 1e3).

    Scene: the ``scenes/attenuation.toml`` set-up (a 4 x 4 plane y = 0, k_d = 0.8, camera at
    (0, 2.6, 3.2) looking at the origin, I_p = 1, no ambient), light at (0, d, 0), for each model of
    :data:`ATTENUATION_MODELS`. The centre pixel sees the origin, the foot of the light, where
    L = k_d I_p f_att(d) is the image maximum. ``far_from``: the d from which the log-log slope of
    the 1/d^2 curves is fitted.
    """
    cfg = config or StabilityConfig()
    d_values = np.asarray(values if values is not None else np.logspace(-3.0, 3.0, 37), dtype=np.float64)
    if d_values.size < 2 or np.any(d_values <= 0) or np.any(np.diff(d_values) <= 0):
        raise ValueError("distance_sweep: values must be increasing and > 0")
    k_d, i_p, half = 0.8, 1.0, 2.0
    settings = cfg.settings(tessellation=16)
    centre = cfg.resolution // 2
    series, bounds, checks, headline, extra = {}, {}, [], {}, {}
    rho_max = half * math.sqrt(2.0)  # farthest plane point from the foot of the light
    step_bound = log_step_bound(d_values, 2.0)
    for label, (c1, c2, c3, clamp) in ATTENUATION_MODELS.items():
        stack = []
        for d in d_values:
            scene = _scene("distance", {
                "camera": _camera([0.0, 2.6, 3.2], [0, 0, 0], cfg.resolution, fov=55.0),
                "materials": {"diffuse": {"k_d": k_d, "k_a": 0.0}},
                "shapes": [_plane("diffuse", half)],
                "lights": [{"type": "point", "position": [0.0, float(d), 0.0], "intensity": i_p,
                            "attenuation": [c1, c2, c3], "clamp": clamp}],
            })
            radiance, image, _ = _render(scene, settings)
            stack.append(radiance)
        stack = np.stack(stack)
        covered = image.coverage
        peak = stack.max(axis=(1, 2, 3))
        mean = stack[:, covered].mean(axis=(1, 2))
        expected_peak = k_d * i_p * _f_att(d_values, c1, c2, c3, clamp)
        short = label.split(" ")[0]
        series[f"{short} peak"] = tuple(peak)
        series[f"{short} mean"] = tuple(mean)
        checks.append(_finite_check(stack, short))
        checks.append(_closeness_check(f"{short} peak = k_d I_p f_att(d) at the foot", stack[:, centre, centre, 0],
                                       expected_peak, "closed form at the centre pixel (n.l = 1, distance d)",
                                       rtol=_REL))
        checks.append(_ratio_check(f"{short} peak is the foot pixel", peak, stack[:, centre, centre, :].max(axis=1),
                                   "cos(theta) f_att(r) / ... is largest where r = d (directly below the light)"))
        if c1 > 0:
            top = k_d * i_p * (1.0 if clamp else 1.0 / c1)
            bounds[f"{short} bound k_d I_p {'(clamp)' if clamp else '/ c1'}"] = (top,) * d_values.size
            checks.append(_ratio_check(f"{short} peak <= k_d I_p {'(clamp)' if clamp else '/ c1'}", peak,
                                       np.full(d_values.size, top),
                                       "min(f, 1) <= 1" if clamp else "c1 + c2 d + c3 d^2 >= c1 for d >= 0"))
        checks.append(_ratio_check(f"{short} per-pixel relative step <= 1 - exp(-2 dln d)", _step_jumps(stack),
                                   step_bound,
                                   "L = k_d I_p (d/r) f_att(r), r^2 = d^2 + rho^2: d ln L / d ln d = 1 - x + s x, "
                                   "x = d^2/r^2 in (0, 1], s = d ln f_att / d ln r in [-2, 0], so |.| <= 2",
                                   slack=1e-4))
        far = d_values >= far_from
        slope_mean = loglog_slope(d_values[far], mean[far])
        slope_peak = loglog_slope(d_values[far], peak[far])
        extra[f"{short} slopes"] = {"mean": slope_mean, "peak": slope_peak}
        if c2 == 0 and c1 == 0:
            d_a = float(d_values[far].min())
            upper = -2.0 + 3.0 * rho_max ** 2 / (d_a ** 2 + rho_max ** 2)
            checks.append(Check(f"{short} peak slope = -2 for d >= {far_from:g}", abs(slope_peak + 2.0) <= 1e-4,
                                slope_peak, -2.0, "closed form k_d I_p / d^2 at the foot pixel (|slope + 2| <= 1e-4)"))
            checks.append(Check(f"{short} mean slope in [-2, {upper:.4f}] for d >= {far_from:g}",
                                -2.0 - 1e-4 <= slope_mean <= upper + 1e-4, slope_mean, upper,
                                "per pixel d ln L / d ln d = -2 + 3 rho^2 / r^2 <= -2 + 3 rho_max^2/(d^2 + rho_max^2); "
                                "a least-squares slope is a positive average of the local slopes"))
            headline["1/d^2 peak growth peak(1e-3)/peak(1)"] = float(_interp_log(d_values, peak, 1e-3)
                                                                    / _interp_log(d_values, peak, 1.0))
            headline["1/d^2 peak at d_min"] = float(peak[0])
            headline["1/d^2 fitted slope of the mean (far)"] = slope_mean
            headline["1/d^2 fitted slope of the peak (far)"] = slope_peak
        else:
            headline[f"{short} peak at d_min"] = float(peak[0])
            headline[f"{short} fitted slope of the mean (far)"] = slope_mean
        jump, at = max_relative_jump(peak)
        headline[f"{short} max relative jump of the peak"] = jump
    headline["allowed relative step 1 - exp(-2 dln d)"] = float(step_bound.max())
    method = (
        f"Plane 4 x 4 (k_d = 0.8) seen from (0, 2.6, 3.2), {cfg.resolution}^2 px, Phong "
        f"shading; point light at height d above the centre, {d_values.size} values log-spaced. "
        "Peak = max over pixels = the foot pixel (checked = k_d I_p f_att(d) to float32 precision); "
        "mean over the plane's pixels. The 1/d^2 peak grows without bound as d -> 0 but stays finite; "
        "the empirical model is bounded by k_d I_p / c1 and the clamp by k_d I_p. Smoothness: "
        "|d ln L / d ln d| <= 2 for every pixel and model, so neighbouring values differ by at most "
        "1 - exp(-2 dln d) relatively. Far from the plane the 1/d^2 curve follows d^-2: the fitted "
        "slope for d >= far_from lies in [-2, -2 + 3 rho_max^2 / (d^2 + rho_max^2)].")
    return StabilitySweep(
        "distance", "Light distance 1e-3 .. 1e3 above a plane", "light height d [m]",
        tuple(float(v) for v in d_values), series, bounds, tuple(checks), headline, method, extra=extra)


def _interp_log(x: np.ndarray, y: np.ndarray, at: float) -> float:
    """y at ``at`` by log-log interpolation (exact at a sample)."""
    return float(np.exp(np.interp(math.log(at), np.log(x), np.log(np.maximum(y, 1e-300)))))


# ----------------------------------------------------------------- 3. grazing light and view

#: |n.l| below which the sign of n.l is decided by rounding (a tie of the classic lobe's cut).
_TIE = 1e-12

#: Materials of the grazing sweeps: name -> material table (k_a = 0: no ambient).
GRAZING_MATERIALS = {
    "lambert": {"k_d": 0.8, "k_a": 0.0},
    "classic phong": {"k_d": 0.5, "k_a": 0.0, "k_s": 0.4, "shininess": 10.0, "normalization": "classic"},
    "physical phong": {"k_d": 0.5, "k_a": 0.0, "k_s": 0.4, "shininess": 10.0, "normalization": "physical"},
}


def _render_plane(scene: Scene, settings: RenderSettings):
    """Render a one-plane scene; returns (radiance, coverage, plane normal, unit view vectors at
    the exact ray-plane points of every pixel centre)."""
    radiance, image, _ = _render(scene, settings)
    pinhole = _Pinhole.of(scene)
    n_plane = _plane_normal(scene)
    p = _plane_points(pinhole, n_plane, scene.shapes[0].world_from_object[:3, 3])
    v = pinhole.eye - p
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    return radiance, image.coverage, n_plane, v


def _plane_normal(scene: Scene) -> np.ndarray:
    """(3,) unit world normal of the scene's first shape, a rectangle (normal +z in its frame).

    From the scene's transform (inverse transpose), not from the renderer: a rotation by -90
    degrees about x leaves a 6e-17 z component, which decides the sign of n.l at exactly 90 deg.
    """
    matrix = scene.shapes[0].world_from_object[:3, :3]
    n = np.linalg.inv(matrix).T @ np.array([0.0, 0.0, 1.0])
    return n / np.linalg.norm(n)


def _plane_lighting(material: dict, l: np.ndarray, v: np.ndarray, i_p: float,
                    n: np.ndarray | None = None, *, lit: bool | None = None) -> np.ndarray:
    """Closed form of the local model on a plane of normal n (default +y), directional light.

    l: (3,) unit toward the light. v: (..., 3) unit toward the viewer. Returns (...) radiance
    (grey material, grey light): I_p [k_d (n.l)^+ + specular], specular only where n.l > 0
    (``lit`` overrides that test, for the tie n.l = 0 up to rounding).
    """
    n = np.array([0.0, 1.0, 0.0]) if n is None else np.asarray(n, dtype=np.float64)
    n_dot_l = float(n[0] * l[0] + n[1] * l[1] + n[2] * l[2])
    k_d = float(material.get("k_d", 0.5))
    k_s = float(material.get("k_s", 0.0))
    lit = n_dot_l > 0.0 if lit is None else lit
    L = np.full(v.shape[:-1], i_p * k_d * max(n_dot_l, 0.0))
    if k_s > 0.0 and lit:
        r = 2.0 * n_dot_l * n - l
        r_dot_v = np.maximum(v @ r, 0.0)
        n = float(material["shininess"])
        lobe = r_dot_v ** n
        if material.get("normalization") == "physical":
            lobe = lobe * (n + 2.0) / 2.0 * n_dot_l
        L = L + i_p * k_s * lobe
    return L


def _lipschitz_theta(material: dict, i_p: float) -> float:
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


def grazing_light_sweep(config: StabilityConfig | None = None, *,
                        values: Sequence[float] | None = None) -> StabilitySweep:
    """Radiance of a plane as a directional light tilts from the normal (0 deg) past grazing (90).

    Scene: the plane of :func:`distance_sweep` seen from (0, 2.6, 3.2), a directional light of
    I_p = 1 from the far side (l = (0, cos theta, -sin theta)), one render per material of
    :data:`GRAZING_MATERIALS`. Every covered pixel is compared with the closed form at its surface
    point (the exact ray-plane hit). The angles go slightly past 90 degrees (light below the plane).
    """
    cfg = config or StabilityConfig()
    angles = np.asarray(values if values is not None else
                        [0, 10, 20, 30, 40, 50, 60, 70, 80, 85, 88, 89, 89.5, 89.9, 89.99, 90,
                         90.01, 90.1, 91, 95], dtype=np.float64)
    if angles.size < 2 or np.any(np.diff(angles) <= 0):
        raise ValueError("grazing_light_sweep: values must be increasing (degrees)")
    i_p = 1.0
    settings = cfg.settings(tessellation=8)
    series, bounds, checks, headline, extra = {}, {}, [], {}, {}
    step = np.abs(np.diff(np.radians(angles)))
    ties: list[float] = []
    for label, material in GRAZING_MATERIALS.items():
        stack, expected, split = [], [], []
        for theta in np.radians(angles):
            l = np.array([0.0, math.cos(theta), -math.sin(theta)])
            scene = _scene("grazing_light", {
                "camera": _camera([0.0, 2.6, 3.2], [0, 0, 0], cfg.resolution, fov=55.0),
                "materials": {"m": material},
                "shapes": [_plane("m")],
                "lights": [{"type": "directional", "direction": (-l).tolist(), "intensity": i_p}],
            })
            radiance, covered, n_plane, v = _render_plane(scene, settings)
            # The light direction as the scene stores it (normalised), as the model sees it.
            l_used = -scene.lights[0].direction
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
            stack.append(np.where(covered[..., None], radiance, 0.0))
            expected.append(np.where(covered, e, 0.0))
        stack, expected = np.stack(stack), np.stack(expected)
        peak = stack.max(axis=(1, 2, 3))
        mean = stack[:, covered].mean(axis=(1, 2))
        series[f"{label} peak"] = tuple(peak)
        series[f"{label} mean"] = tuple(mean)
        checks.append(_finite_check(stack, label))
        lobe_peak = ((float(material.get("shininess", 0)) + 2) / 2
                     if material.get("normalization") == "physical" else 1.0)
        scale = i_p * (float(material.get("k_d", 0)) + float(material.get("k_s", 0)) * lobe_peak)
        checks.append(_closeness_check(f"{label} = closed form per pixel", stack[..., 0], expected,
                                       "I_p [k_d (n.l)^+ + k_s lobe] at the exact ray-plane hit point",
                                       rtol=1e-4, atol=1e-6 * scale))
        lipschitz = _lipschitz_theta(material, i_p)
        changes = _step_changes(stack)
        if math.isfinite(lipschitz):
            checks.append(_ratio_check(f"{label} per-pixel step <= {lipschitz:.4g} |d theta|", changes,
                                       lipschitz * step,
                                       "Lipschitz bound of L in theta (see _lipschitz_theta); continuous",
                                       slack=1e-3))
            at_90 = np.flatnonzero(angles >= 90.0)
            checks.append(Check(f"{label} -> 0 at and past 90 deg", bool(np.all(peak[at_90] <= 1e-6 * scale)),
                                float(peak[at_90].max()) if at_90.size else 0.0, 1e-6 * scale,
                                "cos(theta) <= 6.2e-17 at 90 deg and the light is below the plane past it"))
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
                checks.append(_closeness_check(f"{label} horizon jump = k_s I_p (r.v)^n (model discontinuity)",
                                               jump, predicted,
                                               "the classic lobe has no cos(theta_i) factor: it is cut from "
                                               "k_s I_p (r.v)^n to 0 where n.l changes sign", rtol=1e-3))
            worst_split = max(split) if split else 0
            headline[f"{label} pixels on the minority side of the cut at n.l = 0"] = worst_split
            checks.append(Check(f"{label} coherent cut at n.l = 0 (exactly grazing light)", worst_split == 0,
                                float(worst_split), 0.0,
                                "at an angle where n.l = 0 up to rounding every pixel of the flat plane must take "
                                "the same side of the classic lobe's n.l > 0 cut (else rounding of the "
                                "interpolated normal scatters highlights over the plane)"))
            below = np.flatnonzero(cos_l <= -_TIE)
            checks.append(Check(f"{label} = 0 with the light below the plane",
                                bool(np.all(peak[below] == 0.0)), float(peak[below].max()) if below.size else 0.0,
                                0.0, "n.l <= 0: no diffuse and (OpenGL f_i) no specular term"))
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
        "to 0, a discontinuity of the model itself, measured against its closed form.")
    return StabilitySweep(
        "grazing_light", "Light tilted to grazing (plane)", "light angle from the normal [deg]",
        tuple(float(a) for a in angles), series, bounds, tuple(checks), headline, method,
        log_x=False, log_y=False, extra=extra)


def grazing_view_sweep(config: StabilityConfig | None = None, *,
                       values: Sequence[float] | None = None) -> StabilitySweep:
    """Radiance and coverage of a plane as the camera tilts from overhead (90 deg) to the plane (0).

    Scene: the 4 x 4 plane y = 0, camera at distance 6 from its centre at elevation e (up vector
    in the plane of motion), a directional light 30 degrees from the normal (I_p = 1). At e = 0 the
    camera lies in the plane: the plane degenerates to a line through the centre row.
    """
    cfg = config or StabilityConfig()
    elevations = np.asarray(values if values is not None else
                            [90, 75, 60, 45, 30, 20, 10, 5, 2, 1, 0.5, 0.1, 0.01, 0.0], dtype=np.float64)
    if elevations.size < 2 or np.any(np.diff(elevations) >= 0):
        raise ValueError("grazing_view_sweep: values must be decreasing (degrees)")
    i_p, radius, half = 1.0, 6.0, 2.0
    theta_l = math.radians(30.0)
    l = np.array([0.0, math.cos(theta_l), -math.sin(theta_l)])
    settings = cfg.settings(tessellation=8)
    corners = np.array([[-half, 0, -half], [half, 0, -half], [half, 0, half], [-half, 0, half]])
    series, checks, headline = {}, [], {}
    counts, lower, upper = [], [], []
    for label in ("lambert", "physical phong"):
        material = GRAZING_MATERIALS[label]
        stack, expected, covered_px = [], [], []
        for e in np.radians(elevations):
            origin = radius * np.array([0.0, math.sin(e), math.cos(e)])
            up = np.array([0.0, math.cos(e), -math.sin(e)])
            scene = _scene("grazing_view", {
                "camera": _camera(origin, [0, 0, 0], cfg.resolution, fov=55.0, up=up),
                "materials": {"m": material},
                "shapes": [_plane("m", half)],
                "lights": [{"type": "directional", "direction": (-l).tolist(), "intensity": i_p}],
            })
            radiance, covered, n_plane, v = _render_plane(scene, settings)
            ex = _plane_lighting(material, -scene.lights[0].direction, v, i_p, n_plane)
            stack.append(np.where(covered[..., None], radiance, 0.0))
            expected.append(np.where(covered, ex, 0.0))
            covered_px.append(int(covered.sum()))
            if label == "lambert":
                area, perimeter = _polygon_area_perimeter(_Pinhole.of(scene).project(corners))
                lo, hi = lattice_count_bounds(area, perimeter)
                lower.append(lo)
                upper.append(hi)
        stack, expected = np.stack(stack), np.stack(expected)
        checks.append(_finite_check(stack, label))
        checks.append(_closeness_check(f"{label} = closed form per covered pixel", stack[..., 0], expected,
                                       "Lambert: k_d I_p cos(30 deg) whatever the view; Phong: its closed form",
                                       rtol=1e-4, atol=1e-7))
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.array([s[..., 0][s[..., 0] > 0].mean() if (s[..., 0] > 0).any() else 0.0 for s in stack])
        series[f"{label} mean over covered"] = tuple(mean)
        series[f"{label} peak"] = tuple(stack.max(axis=(1, 2, 3)))
        if label == "lambert":
            counts = covered_px
    counts_a = np.asarray(counts, dtype=np.float64)
    checks.append(Check("covered pixels within the lattice bounds of the projected plane",
                        bool(np.all(counts_a >= np.asarray(lower) - 1e-9)
                             and np.all(counts_a <= np.asarray(upper) + 1e-9)),
                        float(np.max(np.maximum(np.asarray(lower) - counts_a, counts_a - np.asarray(upper)))), 0.0,
                        "A - P r <= N <= A + P r + pi r^2, r = sqrt(2)/2, A and P of the projected quad "
                        "(lattice_count_bounds); measured = worst excess (<= 0 passes)"))
    series["covered pixels"] = tuple(counts_a)
    by_elevation = dict(zip(elevations.tolist(), counts))
    headline["covered pixels at the first / 1 deg / last elevation"] = (
        f"{counts[0]} / {by_elevation.get(1.0, 'n/a')} / {counts[-1]}")
    headline["lambert radiance (closed form k_d I_p cos 30)"] = 0.8 * math.cos(theta_l)
    method = (
        f"Plane 4 x 4, camera at distance 6 from its centre at elevation e, {cfg.resolution}^2 px, Phong "
        "shading, directional light 30 degrees from the normal. The Lambert radiance is view "
        "independent: every covered pixel must equal k_d I_p cos 30 deg; the physical Phong pixels "
        "their closed form. The covered pixel count must lie within the lattice bounds of the "
        "projected quad's area and perimeter; at e = 0 the quad has no area (a line).")
    return StabilitySweep(
        "grazing_view", "Camera tilted to grazing (plane)", "camera elevation [deg]",
        tuple(float(e) for e in elevations), series, {"lattice upper bound": tuple(upper),
                                                     "lattice lower bound": tuple(lower)},
        tuple(checks), headline, method, log_x=False, log_y=True)


# --------------------------------------------------------------- 4. tessellation 3 .. 512


def _ray_sphere(pinhole: _Pinhole, center: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact first hits of the pixel-centre rays with a sphere: (hit (H, W) bool, normal (H, W, 3))."""
    d = pinhole.rays()
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    o = pinhole.eye - center
    b = d @ o
    disc = b * b - (o @ o - radius * radius)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    hit = (disc > 0) & (t > 0)
    normal = (o + t[..., None] * d) / radius
    return hit, normal


def tessellation_sweep(config: StabilityConfig | None = None, *, values: Sequence[int] | None = None,
                       fine: int = 1024, size: int | None = None) -> StabilitySweep:
    """Error of a Phong-shaded Lambert sphere against the exact image and a ``fine`` render.

    Scene: unit sphere, camera on +z at distance 4, directional light from (1, 1, 1) (terminator in
    view), k_d = 0.8, I_p = 1, no ambient. Exact image: pixel-centre rays against the true sphere,
    L = k_d I_p max(n.l, 0). Per level: RMS error over all pixels (silhouette included), mean
    absolute error over pixels both cover, the count of pixels whose coverage differs, and the
    render time. ``size``: image side (default 64).
    """
    cfg = config or StabilityConfig()
    levels = np.asarray(values if values is not None else
                        [3, 4, 5, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512], dtype=np.int64)
    if levels.size < 2 or np.any(levels < 3) or np.any(np.diff(levels) <= 0):
        raise ValueError("tessellation_sweep: values must be increasing integers >= 3")
    side = size or 64
    k_d, i_p = 0.8, 1.0
    l = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    scene = _scene("tessellation", {
        "camera": _camera([0, 0, 4], [0, 0, 0], side, fov=40.0),
        "materials": {"m": {"k_d": k_d, "k_a": 0.0}},
        "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
        "lights": [{"type": "directional", "direction": (-l).tolist(), "intensity": i_p}],
    })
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
    stack = np.stack(stack)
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
        _finite_check(stack, "all levels"),
        Check("0 <= L <= k_d I_p", bool(is_finite_bounded(stack, k_d * i_p * (1 + _REL), lower=0.0)),
              float(np.nanmax(stack)), k_d * i_p, "unit interpolated normals: 0 <= max(n.l, 0) <= 1"),
        Check("doubling the level never raises the RMS error by more than one pixel", worst_rise <= pixel_floor,
              worst_rise, pixel_floor, "max over level pairs (n_i, n_j >= 2 n_i) of rmse_j - rmse_i <= "
              "k_d I_p / sqrt(pixels), the RMS weight of one pixel wrong by the full range"),
        Check("interior error converges at order <= -1.5 (expected -2)", order_mae <= -1.5, order_mae, -1.5,
              "normal interpolation and hit-point displacement are both O(h^2), h = 2 pi / n"),
        Check("error vs exact at the finest level <= one pixel's RMS", rmse_a[-1] <= pixel_floor, float(rmse_a[-1]),
              pixel_floor, "at n = 512 the polygon is within 7.5e-5 of the sphere: only silhouette pixels "
              "whose centre lies in the gap can differ"),
    )
    headline = {f"rmse vs exact at n={int(n)}": float(e) for n, e in zip(levels, rmse_a) if n in (8, 32, 128, 512)}
    headline.update({f"mae interior at n={int(n)}": float(e) for n, e in zip(levels, mae_a) if n in (8, 32, 128, 512)})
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
        "Time: wall time of one render (not a benchmark).")
    return StabilitySweep(
        "tessellation", "Tessellation 3 .. 512 (sphere)", "tessellation level n",
        tuple(float(n) for n in levels),
        {"rmse vs exact": tuple(rmse_a), f"rmse vs n={fine}": tuple(rmse_f),
         "mae interior vs exact": tuple(mae_a)},
        {"one-pixel RMS floor": (pixel_floor,) * levels.size},
        checks, headline, method,
        extra={"coverage_mismatch_pixels": mismatch, "seconds": seconds, "triangles": triangles,
               "fine_seconds": fine_seconds, "gap_px": gap_px.tolist()})


# ------------------------------------- 5. near plane, camera inside, degenerate and huge triangles


def _write_obj(directory: Path, name: str, positions: np.ndarray, faces: np.ndarray) -> str:
    """Write an OBJ (positions only, 1-based faces) with full float64 precision; returns its name."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(positions, dtype=np.float64).tolist()]
    lines += ["f " + " ".join(str(int(i) + 1) for i in face) for face in np.asarray(faces)]
    path = directory / f"{name}.obj"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path.name


def _ray_triangles(pinhole: _Pinhole, triangles: np.ndarray, offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """(H, W) view depth of the nearest hit of the pixel-centre rays with world triangles (inf: none).

    triangles: (T, 3, 3) float64. Moller-Trumbore in float64, written here; rays have a unit
    view-axis component, so the ray parameter is the view depth. Hits outside [near, far] are
    dropped (the clip volume). offset: (dx, dy) pixels added to every pixel centre.
    """
    d = pinhole.rays(offset).reshape(-1, 3)
    best = np.full(d.shape[0], np.inf)
    for a, b, c in np.asarray(triangles, dtype=np.float64):
        e1, e2 = b - a, c - a
        pvec = np.cross(d, e2)
        det = pvec @ e1
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = pinhole.eye - a
        u = (pvec @ s) * inv
        q = np.cross(s, e1)
        v = (d @ q) * inv
        t = (q @ e2) * inv
        inside = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= pinhole.near) & (t <= pinhole.far)
        best = np.where(inside & (t < best), t, best)
    return best.reshape(pinhole.height, pinhole.width)


@dataclass(frozen=True)
class _Case:
    name: str
    scene: Scene
    settings: RenderSettings
    # (image, radiance) -> list of Checks specific to the case
    judge: Callable


#: Raster positions are snapped to 1/256 pixel: an edge moves by at most half of that.
_SNAP_PX = 1.0 / 256.0


def _expected_coverage(pinhole: _Pinhole, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(expected, ambiguous) (H, W) bool: ray-cast coverage, and the pixels whose coverage changes
    when the centre moves by 1/256 px (snapping and the fill rule's ties decide those)."""
    centre = np.isfinite(_ray_triangles(pinhole, triangles))
    ambiguous = np.zeros_like(centre)
    for offset in ((_SNAP_PX, 0.0), (-_SNAP_PX, 0.0), (0.0, _SNAP_PX), (0.0, -_SNAP_PX)):
        ambiguous |= np.isfinite(_ray_triangles(pinhole, triangles, offset)) != centre
    return centre, ambiguous


def _coverage_check(name: str, covered: np.ndarray, expected: np.ndarray, ambiguous: np.ndarray,
                    rule: str) -> Check:
    wrong = int(np.sum((covered != expected) & ~ambiguous))
    return Check(name, wrong == 0, float(wrong), 0.0,
                 rule + f"; pixels within 1/256 px of an edge ({int(ambiguous.sum())}) may go either way")


def _robustness_case_list(cfg: StabilityConfig, directory: Path) -> list[_Case]:
    size = cfg.resolution
    k_d, i_p = 0.8, 1.0
    cases = []
    settings = cfg.settings(tessellation=8)

    # Floor plane y = 0 (100 x 100) under a camera at height 0.5: its triangles pass through the
    # near plane and behind the camera.
    l_floor = np.array([0.0, 1.0, 0.5]) / math.sqrt(1.25)
    floor = _scene("near_floor", {
        "camera": _camera([0.0, 0.5, 0.0], [0.0, 0.2, -3.0], size, fov=70.0, near=0.01, far=1000.0),
        "materials": {"m": {"k_d": k_d, "k_a": 0.0}},
        "shapes": [_plane("m", 50.0)],
        "lights": [{"type": "directional", "direction": (-l_floor).tolist(), "intensity": i_p}],
    })

    def judge_floor(image, radiance, scene=floor):
        pin = _Pinhole.of(scene)
        corners = np.array([[-50, 0, -50], [50, 0, -50], [50, 0, 50], [-50, 0, 50]], dtype=float)
        tris = np.stack([corners[[0, 1, 2]], corners[[0, 2, 3]]])
        expected, ambiguous = _expected_coverage(pin, tris)
        value = k_d * i_p * float(_plane_normal(scene) @ l_floor)
        return [
            _coverage_check("coverage = ray cast", image.coverage, expected, ambiguous,
                            "pixel-centre rays against the floor within [near, far]"),
            _closeness_check("radiance = k_d I_p (n.l)", radiance[image.coverage][:, 0], value,
                             "Lambert under a directional light is constant on a plane", rtol=1e-5),
        ]
    cases.append(_Case("floor through the near plane", floor, settings, judge_floor))

    # One triangle from in front of the camera to 1e8 behind it.
    tri = np.array([[-1.0, -1.0, -5.0], [1.0, -1.0, -5.0], [0.0, 0.3, 1e8]])
    l_behind = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    obj = _write_obj(directory, "behind", tri, np.array([[0, 1, 2]]))
    behind = _scene("behind", {
        "camera": _camera([0, 0, 0], [0, 0, -1], size, fov=60.0),
        "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
        "shapes": [{"type": "mesh", "material": "m", "file": obj}],
        "lights": [{"type": "directional", "direction": (-l_behind).tolist(), "intensity": i_p}],
    }, directory)

    def judge_behind(image, radiance, scene=behind):
        expected, ambiguous = _expected_coverage(_Pinhole.of(scene), tri[None])
        n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        n /= np.linalg.norm(n)
        # Two-sided: the side facing the camera (at the origin) is lit.
        n = n if n @ (-tri[0]) > 0 else -n
        value = k_d * i_p * max(float(n @ l_behind), 0.0)
        return [_coverage_check("coverage = ray cast", image.coverage, expected, ambiguous,
                                "pixel-centre rays against the triangle, t in [near, far]"),
                _closeness_check("radiance = k_d I_p (n.l)", radiance[image.coverage][:, 0], value,
                                 "Lambert under a directional light, face normal", rtol=1e-5)]
    cases.append(_Case("triangle from z = -5 to 1e8 behind the camera", behind, settings, judge_behind))

    # A triangle entirely behind the camera: nothing drawn.
    obj = _write_obj(directory, "all_behind", np.array([[-1.0, -1, 2], [1, -1, 2], [0, 1, 2]]), np.array([[0, 1, 2]]))
    all_behind = _scene("all_behind", {
        "camera": _camera([0, 0, 0], [0, 0, -1], size, fov=60.0),
        "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
        "shapes": [{"type": "mesh", "material": "m", "file": obj}],
        "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
    }, directory)
    cases.append(_Case("triangle entirely behind the camera", all_behind, settings,
                       lambda image, radiance: [Check("nothing covered", not image.coverage.any(),
                                                      float(image.coverage.sum()), 0.0,
                                                      "all vertices have view depth < 0")]))

    # Camera at the centre of a two-sided sphere with a point light there too.
    n_sphere = 64
    inside_sphere = _scene("inside_sphere", {
        "camera": _camera([0, 0, 0], [0, 0, -1], size, fov=90.0),
        "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
        "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
        "lights": [{"type": "point", "position": [0.0, 0.0, 0.0], "intensity": i_p}],
    })

    def judge_sphere(image, radiance):
        alpha = 2.0 * math.pi / n_sphere
        low, high = k_d * i_p * math.cos(2 * alpha), k_d * i_p / math.cos(alpha) ** 2
        values = radiance[..., 0]
        return [
            Check("all pixels covered", bool(image.coverage.all()), float((~image.coverage).sum()), 0.0,
                  "every ray from the centre hits the closed sphere"),
            Check(f"L in [{low:.4f}, {high:.4f}]", bool(values.min() >= low and values.max() <= high),
                  float(max(low - values.min(), values.max() - high)), 0.0,
                  "facet points lie within angle a = 2 pi / n of a vertex: distance >= cos(a), interpolated "
                  "normal within 2a of the radial light direction; L = k_d I_p (n.l) / d^2"),
        ]
    cases.append(_Case("camera inside a sphere", inside_sphere, settings.replace(tessellation=n_sphere), judge_sphere))

    # Camera at the centre of a two-sided box [-1, 1]^3, point light at the camera.
    inside_box = _scene("inside_box", {
        "camera": _camera([0, 0, 0], [0.3, 0.2, -1], size, fov=100.0),
        "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
        "shapes": [{"type": "box", "material": "m"}],
        "lights": [{"type": "point", "position": [0.0, 0.0, 0.0], "intensity": i_p}],
    })

    def judge_box(image, radiance, scene=inside_box):
        # Exact hit with the box [-1, 1]^3 from its centre: the nearest face plane |p_axis| = 1.
        d = _Pinhole.of(scene).rays()
        p = d / np.abs(d).max(axis=-1, keepdims=True)
        distance = np.linalg.norm(p, axis=-1)
        # Face at distance 1 along its normal: cos(theta) = 1 / distance, L = k_d I_p / distance^3.
        expected = k_d * i_p / distance ** 3
        return [
            Check("all pixels covered", bool(image.coverage.all()), float((~image.coverage).sum()), 0.0,
                  "every ray from the centre hits the closed box"),
            _closeness_check("L = k_d I_p / |p|^3", radiance[..., 0], expected,
                             "Lambert, light at the centre, face planes at distance 1", rtol=1e-4),
        ]
    cases.append(_Case("camera inside a box", inside_box, settings, judge_box))

    # A unit square (two triangles) plus degenerate triangles: collinear points, repeated vertices,
    # a needle of aspect 1e6 and a triangle with a vertex at 1e8.
    square = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    extra_v = np.array([
        [-1.5, 1.2, 0.0], [0.0, 1.2, 0.0], [1.5, 1.2, 0.0],          # collinear (4, 5, 6)
        [-1.5, -1.3, 0.0], [1.5, -1.3, 0.0],                          # repeated-vertex faces (7, 8)
        [-1.5, 1.5, 0.0], [1.5, 1.5, 0.0], [0.0, 1.5 + 3e-6, 0.0],   # needle, aspect 1e6 (9, 10, 11)
        [1e8, 1e8, -1e8],                                            # far vertex (12)
        [0.0, 0.0, 1e-30],                                           # a point (13)
    ])
    positions = np.concatenate([square, extra_v])
    faces = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [7, 7, 8], [8, 8, 8], [9, 10, 11],
                      [13, 13, 13], [4, 6, 12]])
    obj = _write_obj(directory, "degenerate", positions, faces)
    degenerate = _scene("degenerate", {
        "camera": _camera([0, 0, 3], [0, 0, 0], size, fov=70.0),
        "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
        "shapes": [{"type": "mesh", "material": "m", "file": obj}],
        "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
    }, directory)

    def judge_degenerate(image, radiance, scene=degenerate):
        pin = _Pinhole.of(scene)
        tris = positions[faces]
        in_square, ambiguous = _expected_coverage(pin, tris[:2])
        others, ambiguous_others = _expected_coverage(pin, tris[2:])
        values = radiance[..., 0][in_square]
        return [
            _coverage_check("square covered exactly", image.coverage & ~others, in_square & ~others,
                            ambiguous | ambiguous_others, "pixel-centre rays against the two square triangles"),
            _closeness_check("square radiance = k_d I_p", values, k_d * i_p,
                             "Lambert facing a directional light head-on", rtol=1e-5),
        ]
    cases.append(_Case("zero-area, repeated-vertex, needle and far-vertex triangles", degenerate, settings,
                       judge_degenerate))
    return cases


def robustness_cases(config: StabilityConfig | None = None) -> StabilitySweep:
    """Cases where a rasterizer can break: near-plane crossings, the camera inside closed objects,
    degenerate triangles. Each case must render without an exception, with finite pixels, and
    match its closed form (coverage from a ray cast written here, radiance from the model)."""
    cfg = config or StabilityConfig()
    labels, coverage, peaks, checks, notes = [], [], [], [], {}
    with tempfile.TemporaryDirectory(prefix="localillum-stability-") as tmp:
        for case in _robustness_case_list(cfg, Path(tmp)):
            labels.append(case.name)
            try:
                radiance, image, _ = _render(case.scene, case.settings)
            except Exception as error:  # a crash is a finding: record it, do not hide it
                checks.append(Check(f"{case.name}: renders", False, 1.0, 0.0,
                                    f"render raised {type(error).__name__}: {error}"))
                coverage.append(float("nan"))
                peaks.append(float("nan"))
                continue
            checks.append(Check(f"{case.name}: renders", True, 0.0, 0.0, "no exception"))
            checks.append(_finite_check(radiance, case.name))
            for check in case.judge(image, radiance):
                checks.append(replace(check, name=f"{case.name}: {check.name}"))
            coverage.append(float(image.coverage.mean()))
            peaks.append(float(np.max(radiance)) if radiance.size else 0.0)
    headline = {"cases": len(labels), "failed checks": sum(not c.passed for c in checks)}
    method = (
        f"{cfg.resolution}^2 px, Phong shading. Expected coverage: pixel-centre rays against the exact "
        "triangles or quadrics (Moller-Trumbore / ray-sphere written here), within [near, far]. Radiance: "
        "the model's closed form (directional light: k_d I_p n.l; light at the camera in a box: "
        "k_d I_p / |p|^3; in a sphere: bounds from the facet geometry).")
    return StabilitySweep(
        "robustness", "Near plane, camera inside, degenerate triangles", "case",
        tuple(float(i) for i in range(len(labels))),
        {"covered fraction": tuple(coverage), "peak radiance": tuple(peaks)}, {},
        tuple(checks), headline, method, log_x=False, log_y=False, labels=tuple(labels), extra=notes)


def sliver_sweep(config: StabilityConfig | None = None, *,
                 values: Sequence[float] | None = None) -> StabilitySweep:
    """A square split so that one triangle is a needle of height eps (aspect 2/eps), eps -> 0.

    Square [-1, 1]^2 + (0.013, 0.021) offset (so no pixel centre lies on its outline) facing the
    camera; vertex m = (0, -1 + eps) on its bottom edge's normal; faces (p0, p1, m) (the needle)
    and the fan (m, p1, p2), (m, p2, p3), (m, p3, p0). At eps = 0 the needle is collinear (zero
    area) and m a repeated point of the edge. Whatever eps, the four faces tile the square: the
    covered pixels must be exactly the pixel centres inside it, and each must have the radiance
    of the lit square.
    """
    cfg = config or StabilityConfig()
    eps_values = np.asarray(values if values is not None else
                            [1.0, 0.3, 0.1, 3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 0.0], dtype=np.float64)
    k_d, i_p = 0.8, 1.0
    offset = np.array([0.013, 0.021, 0.0])
    square = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]) + offset
    covered_counts, expected_counts, peaks, lows, ambiguous_counts = [], [], [], [], []
    checks = []
    wrong_total, radiance_error, nonfinite = 0, 0.0, 0
    with tempfile.TemporaryDirectory(prefix="localillum-stability-") as tmp:
        for k, eps in enumerate(eps_values):
            m = np.array([0.0, -1.0 + eps, 0.0]) + offset
            positions = np.concatenate([square, m[None]])
            faces = np.array([[0, 1, 4], [4, 1, 2], [4, 2, 3], [4, 3, 0]])
            obj = _write_obj(Path(tmp), f"sliver{k}", positions, faces)
            scene = _scene("sliver", {
                "camera": _camera([0, 0, 3], [0, 0, 0], cfg.resolution, fov=60.0),
                "materials": {"m": {"k_d": k_d, "k_a": 0.0}},
                "shapes": [{"type": "mesh", "material": "m", "file": obj}],
                "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
            }, tmp)
            radiance, image, _ = _render(scene, cfg.settings())
            pin = _Pinhole.of(scene)
            expected, ambiguous = _expected_coverage(pin, square[[[0, 1, 2], [0, 2, 3]]])
            covered = image.coverage
            wrong_total += int(np.sum((covered != expected) & ~ambiguous))
            nonfinite += int(np.count_nonzero(~np.isfinite(radiance)))
            values_in = radiance[covered][:, 0]
            if values_in.size:
                radiance_error = max(radiance_error, float(np.abs(values_in - k_d * i_p).max()))
            covered_counts.append(int(covered.sum()))
            expected_counts.append(int(expected.sum()))
            ambiguous_counts.append(int(ambiguous.sum()))
            peaks.append(float(radiance.max()))
            lows.append(float(values_in.min()) if values_in.size else float("nan"))
    checks.append(Check("finite", nonfinite == 0, float(nonfinite), 0.0, "NaN/Inf pixels over the sweep"))
    checks.append(Check("covered = pixel centres inside the square (watertight for every eps)", wrong_total == 0,
                        float(wrong_total), 0.0, "ray cast against the square's two triangles; pixels within "
                        "1/256 px of its outline may go either way"))
    checks.append(Check("every covered pixel = k_d I_p", radiance_error <= _REL * k_d * i_p, radiance_error,
                        _REL * k_d * i_p, "Lambert facing the directional light; needle normals are exact"))
    headline = {"aspect ratio 2/eps at the smallest eps > 0": float(2.0 / eps_values[eps_values > 0].min()),
                "covered pixels (expected)": f"{covered_counts[0]} ({expected_counts[0]})",
                "worst |L - k_d I_p| on covered pixels": radiance_error}
    method = (
        f"{cfg.resolution}^2 px, Phong shading, square facing the camera split into a needle of height eps "
        "and a fan; eps from 1 to 1e-7 and 0 (collinear). Coverage must equal the ray-cast coverage of the "
        "unsplit square (watertight top-left fill rule), radiance the lit square's k_d I_p.")
    return StabilitySweep(
        "sliver", "Needle triangles: aspect ratio up to 2e7 and zero area", "needle height eps",
        tuple(float(e) for e in eps_values),
        {"covered pixels": tuple(float(c) for c in covered_counts),
         "expected pixels": tuple(float(c) for c in expected_counts),
         "min covered radiance": tuple(lows)},
        {}, tuple(checks), headline, method, log_x=False, log_y=False,
        labels=tuple(f"{e:g}" for e in eps_values), hidden=("min covered radiance",),
        extra={"ambiguous_pixels": ambiguous_counts, "peak": peaks})


def far_vertex_sweep(config: StabilityConfig | None = None, *,
                     values: Sequence[float] | None = None) -> StabilitySweep:
    """Triangles whose vertices lie at distance s from the view (s = 1 .. 1e8).

    Two scenes per s: (a) "facing": a triangle (-2s, -s), (2s, -s), (0, 2s) in the plane z = 0
    facing a camera at distance 3: for s >= 2 it covers the whole view; (b) "floor": a triangle of
    the plane y = -1 from (+-s, -1, 1) (behind the camera, through the near plane) to
    (0, -1, -2s) (beyond the far plane at 1000 for large s). Coverage must match a float64 ray
    cast and radiance the closed form.
    """
    cfg = config or StabilityConfig()
    s_values = np.asarray(values if values is not None else np.logspace(0.0, 8.0, 17), dtype=np.float64)
    k_d, i_p = 0.8, 1.0
    l = np.array([0.2, 0.9, 0.4])
    l /= np.linalg.norm(l)
    series = {"facing covered fraction": [], "floor covered fraction": [], "facing peak": [], "floor peak": []}
    wrong = {"facing": 0, "floor": 0}
    error = {"facing": 0.0, "floor": 0.0}
    nonfinite = 0
    crashes = []
    with tempfile.TemporaryDirectory(prefix="localillum-stability-") as tmp:
        for k, s in enumerate(s_values):
            for kind in ("facing", "floor"):
                if kind == "facing":
                    tri = np.array([[-2 * s, -s, 0.0], [2 * s, -s, 0.0], [0.0, 2 * s, 0.0]])
                    camera = _camera([0.1, 0.05, 3.0], [0.1, 0.05, 0.0], cfg.resolution, fov=40.0)
                    light = np.array([0.0, 0.0, 1.0])
                else:
                    tri = np.array([[-s, -1.0, 1.0], [s, -1.0, 1.0], [0.0, -1.0, -2 * s]])
                    camera = _camera([0.0, 0.0, 0.0], [0.0, -0.2, -1.0], cfg.resolution, fov=60.0)
                    light = l
                obj = _write_obj(Path(tmp), f"{kind}{k}", tri, np.array([[0, 1, 2]]))
                scene = _scene("far_vertex", {
                    "camera": camera,
                    "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
                    "shapes": [{"type": "mesh", "material": "m", "file": obj}],
                    "lights": [{"type": "directional", "direction": (-light).tolist(), "intensity": i_p}],
                }, tmp)
                try:
                    radiance, image, _ = _render(scene, cfg.settings())
                except Exception as exc:  # a crash is a finding
                    crashes.append(f"{kind} s={s:g}: {type(exc).__name__}: {exc}")
                    series[f"{kind} covered fraction"].append(float("nan"))
                    series[f"{kind} peak"].append(float("nan"))
                    continue
                pin = _Pinhole.of(scene)
                expected, ambiguous = _expected_coverage(pin, tri[None])
                covered = image.coverage
                wrong[kind] += int(np.sum((covered != expected) & ~ambiguous))
                nonfinite += int(np.count_nonzero(~np.isfinite(radiance)))
                n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
                n /= np.linalg.norm(n)
                n = n if n @ (pin.eye - tri[0]) > 0 else -n
                value = k_d * i_p * max(float(n @ light), 0.0)
                if covered.any():
                    error[kind] = max(error[kind], float(np.abs(radiance[covered][:, 0] - value).max()))
                series[f"{kind} covered fraction"].append(float(covered.mean()))
                series[f"{kind} peak"].append(float(radiance.max()))
    checks = [
        Check("renders (no exception)", not crashes, float(len(crashes)), 0.0, "; ".join(crashes) or "no exception"),
        Check("finite", nonfinite == 0, float(nonfinite), 0.0, "NaN/Inf pixels over the sweep"),
    ]
    for kind in ("facing", "floor"):
        checks.append(Check(f"{kind}: coverage = ray cast", wrong[kind] == 0, float(wrong[kind]), 0.0,
                            "float64 ray cast within [near, far]; pixels within 1/256 px of an edge may go "
                            "either way"))
        checks.append(Check(f"{kind}: radiance = k_d I_p (n.l)", error[kind] <= _REL * k_d * i_p, error[kind],
                            _REL * k_d * i_p, "Lambert under a directional light on a flat triangle"))
    headline = {"largest vertex distance": float(s_values.max()),
                "facing covered fraction at s_max": series["facing covered fraction"][-1],
                "floor covered fraction at s_max": series["floor covered fraction"][-1]}
    method = (
        f"{cfg.resolution}^2 px, Phong shading. (a) a triangle in the view plane with vertices at distance "
        "~s, covering the view for s >= 2; (b) a floor triangle from behind the camera (through the near "
        "plane) to 2 s ahead (beyond the far plane). Coverage against a float64 ray cast, radiance against "
        "k_d I_p (n.l). Clipping against near, far and the guard band keeps raster coordinates small.")
    return StabilitySweep(
        "far_vertex", "Vertices at distance 1 .. 1e8", "vertex distance s",
        tuple(float(v) for v in s_values), {k: tuple(v) for k, v in series.items()}, {}, tuple(checks),
        headline, method, log_x=True, log_y=False)


# ------------------------------------------------ 6. reference noise and fireflies against spp


@dataclass(frozen=True)
class NoiseRung:
    """Noise of one reference (``spp`` samples) measured against a better-converged one.

    Over the lit pixel-channels (see :func:`_lit_mask`): mean_variance, median_variance = mean and
    median of the reference's ``variance_of_mean``; mean_rse, quantile_rse = mean and
    ``config.quantile`` quantile of the relative standard error sqrt(variance_of_mean) / L_conv;
    firefly_fraction = share of
    pixel-channels with z = (L - L_conv) / sqrt(s2_conv / spp + var_conv) > k (a value more than k
    predicted standard deviations above the converged mean; s2_conv is the converged render's
    per-sample variance (:func:`_per_sample_variance`), so a firefly cannot hide in its own
    variance estimate); max_ratio = max of L / L_conv; effective_pixels = (sum v)^2 / sum v^2 of the
    variances (how many pixel-channels the mean variance really averages). trustworthy: the
    rung meets the target and the firefly limit.
    """

    spp: int
    seed: int
    seconds: float
    mean_variance: float
    median_variance: float
    mean_rse: float
    quantile_rse: float
    firefly_fraction: float
    max_ratio: float
    lit: int
    effective_pixels: float
    trustworthy: bool

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class Trust:
    """Result of :func:`trustworthy_spp`.

    spp: the smallest rung found trustworthy (None when the ladder ended first). reached: spp is
    not None. rungs: every rung measured (each against the next, 4x larger one). criteria: the
    definition, in words.
    """

    name: str
    integrator: str
    spp: int | None
    target: float
    rungs: tuple[NoiseRung, ...]
    criteria: str

    @property
    def reached(self) -> bool:
        return self.spp is not None

    def to_dict(self) -> dict:
        from .results import to_jsonable

        return to_jsonable({"name": self.name, "integrator": self.integrator, "spp": self.spp,
                            "reached": self.reached, "target": self.target,
                            "rungs": [r.to_dict() for r in self.rungs], "criteria": self.criteria})

    def plot(self, ax):
        """RSE quantile and firefly share against spp, the target dashed, the trusted spp marked."""
        spp = [r.spp for r in self.rungs]
        ax.plot(spp, [r.quantile_rse for r in self.rungs], marker="o", markersize=3, label="RSE quantile")
        ax.plot(spp, [r.mean_rse for r in self.rungs], marker=".", markersize=3, label="mean RSE")
        ax.plot(spp, [max(r.firefly_fraction, 1e-6) for r in self.rungs], marker="x", markersize=3,
                label="firefly share (floor 1e-6)")
        ax.axhline(self.target, linestyle="--", linewidth=0.8, color="k", label=f"target {self.target:g}")
        if self.spp is not None:
            ax.axvline(self.spp, linestyle=":", color="#c44e52", label=f"trustworthy at {self.spp} spp")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log", nonpositive="mask")
        ax.set_xlabel("samples per pixel")
        ax.set_title(f"{self.name} ({self.integrator}): "
                     + (f"trustworthy at {self.spp} spp" if self.spp else "not trustworthy in the ladder"), fontsize=8)
        ax.legend(fontsize=6)
        ax.grid(True, which="both", linewidth=0.3, alpha=0.5)
        return ax


def noise_scenes(config: StabilityConfig | None = None) -> dict[str, tuple[Scene, str]]:
    """The built-in cases of the reference noise study: name -> (scene, integrator).

    All at ``config.reference_resolution`` square, no ambient, background 0:
    ``diffuse_point``: Lambert sphere (k_d = 0.5) under a point light, direct; ``phong1000_point``:
    the same sphere in modified Phong n = 1000 (k_d = 0.2, k_s = 0.6, physical), direct;
    ``glossy_near_point``: a point light 1 cm above a glossy plane (modified Phong n = 100), direct;
    ``small_area_gi``: a 1 cm x 1 cm area light above a diffuse floor with an n = 1000 sphere on
    it, full GI (light reaches the floor through the glossy sphere: diffuse-glossy-light paths).
    """
    cfg = config or StabilityConfig()
    size = cfg.reference_resolution
    sphere_camera = {"origin": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "fov": 40.0,
                     "width": size, "height": size}
    point = {"type": "point", "position": [2.0, 2.0, 4.0], "intensity": 8.0}
    cases = {
        "diffuse_point": (_scene("noise_diffuse_point", {
            "camera": sphere_camera, "materials": {"m": {"k_d": 0.5, "k_a": 0.0}},
            "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}], "lights": [point]}), "direct"),
        "phong1000_point": (_scene("noise_phong1000_point", {
            "camera": sphere_camera,
            "materials": {"m": {"k_d": 0.2, "k_a": 0.0, "k_s": 0.6, "shininess": 1000.0,
                                "normalization": "physical"}},
            "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}], "lights": [point]}), "direct"),
        "glossy_near_point": (_scene("noise_glossy_near_point", {
            "camera": {"origin": [0.0, 1.2, 1.6], "target": [0.0, 0.0, 0.0], "fov": 40.0,
                       "width": size, "height": size},
            "materials": {"m": {"k_d": 0.3, "k_a": 0.0, "k_s": 0.5, "shininess": 100.0,
                                "normalization": "physical"}},
            "shapes": [_plane("m", 1.0)],
            "lights": [{"type": "point", "position": [0.0, 0.01, 0.0], "intensity": 1e-3}]}), "direct"),
        "small_area_gi": (_scene("noise_small_area_gi", {
            "camera": {"origin": [0.0, 1.5, 3.5], "target": [0.0, 0.4, 0.0], "fov": 45.0,
                       "width": size, "height": size},
            "materials": {"floor": {"k_d": 0.5, "k_a": 0.0},
                          "glossy": {"k_d": 0.1, "k_a": 0.0, "k_s": 0.8, "shininess": 1000.0,
                                     "normalization": "physical"}},
            "shapes": [_plane("floor", 2.0),
                       {"type": "sphere", "material": "glossy", "center": [0.0, 0.5, 0.0], "radius": 0.5}],
            "lights": [{"type": "area", "radiance": 2e4,
                        "transform": [{"scale": [0.005, 0.005, 1.0]},
                                      {"rotate": {"axis": [1.0, 0.0, 0.0], "angle": 90.0}},
                                      {"translate": [0.8, 1.6, 0.4]}]}]}), "gi"),
    }
    return cases


def _lit_mask(converged, lit_fraction: float) -> np.ndarray:
    """(H, W, 3) bool: pixel-channels fully covered (all samples hit, 1 px erosion: no silhouette
    pixel) whose converged value is >= lit_fraction x the 90th percentile over covered ones."""
    import scipy.ndimage

    covered = np.asarray(converged.coverage) >= 1.0 - 1e-6
    covered = scipy.ndimage.binary_erosion(covered, iterations=1, border_value=0)
    L = np.asarray(converged.radiance, dtype=np.float64)
    if not covered.any():
        return np.zeros(L.shape, dtype=bool)
    floor = lit_fraction * float(np.percentile(L[covered], 90.0))
    return covered[..., None] & (L >= max(floor, 1e-30))


def _per_sample_variance(converged) -> np.ndarray:
    """(H, W, 3) per-sample variance of the converged render: max(own, 3 x 3 median).

    The own estimate has K - 1 = 15 degrees of freedom and falls below half the truth in about
    one pixel in 700; the 3 x 3 median pools 9 pixels where the variance is smooth, and the max
    keeps the pixel's own value where it is genuinely higher (a highlight one pixel wide).
    """
    import scipy.ndimage

    own = np.asarray(converged.variance_of_mean, dtype=np.float64) * converged.spp
    pooled = scipy.ndimage.median_filter(own, size=(3, 3, 1), mode="nearest")
    return np.maximum(own, pooled)


def _measure(reference, converged, cfg: StabilityConfig) -> NoiseRung:
    lit = _lit_mask(converged, cfg.lit_fraction)
    var = np.asarray(reference.variance_of_mean, dtype=np.float64)[lit]
    L = np.asarray(reference.radiance, dtype=np.float64)[lit]
    Lc = np.asarray(converged.radiance, dtype=np.float64)[lit]
    var_c = np.asarray(converged.variance_of_mean, dtype=np.float64)[lit]
    if var.size == 0:
        raise ValueError(f"noise measure: no lit pixel in {converged.scene_hash[:8]} (lit_fraction {cfg.lit_fraction})")
    rse = np.sqrt(var) / Lc
    predicted = _per_sample_variance(converged)[lit] / reference.spp + var_c
    z = (L - Lc) / np.sqrt(np.maximum(predicted, 1e-300))
    fireflies = float(np.mean(z > cfg.firefly_k))
    quantile = float(np.quantile(rse, cfg.quantile))
    effective = float(var.sum() ** 2 / max(np.sum(var * var), 1e-300))
    trust = bool(quantile <= cfg.target and fireflies <= cfg.max_firefly_fraction)
    return NoiseRung(int(reference.spp), int(reference.seed), float(reference.seconds), float(var.mean()),
                     float(np.median(var)), float(rse.mean()), quantile, fireflies, float(np.max(L / Lc)),
                     int(var.size), effective, trust)


def _reference(scene: Scene, integrator: str, spp: int, seed: int, cfg: StabilityConfig):
    from reference.render import render_reference

    return render_reference(scene, integrator, int(spp), int(seed), variant=cfg.variant, progress=False)


def _criteria(cfg: StabilityConfig) -> str:
    return (f"the {cfg.quantile:g} quantile of the relative standard error sqrt(variance_of_mean) / L_conv over "
            f"lit pixel-channels <= {cfg.target:g}, and at most {cfg.max_firefly_fraction:g} of them fireflies "
            f"(z > {cfg.firefly_k:g} above the converged mean, z with the converged render's per-sample "
            f"variance); lit: fully covered, not on the silhouette, >= {cfg.lit_fraction:g} x the 90th "
            "percentile of the covered values")


def trustworthy_spp(scene: Scene, integrator: str, target: float | None = None, *,
                    config: StabilityConfig | None = None, start_spp: int | None = None,
                    max_spp: int | None = None, name: str | None = None) -> Trust:
    """The smallest spp of the ladder start_spp * 4^k at which the reference is trustworthy.

    Definition (also in ``Trust.criteria``): a reference of N spp is trustworthy when, against an
    independent reference of 4N spp (another seed), the ``config.quantile`` quantile of its
    relative standard error over lit pixel-channels is <= ``target`` (default ``config.target``,
    2 %) and no more than ``config.max_firefly_fraction`` of them are fireflies (more than
    ``config.firefly_k`` standard deviations above the 4N mean). Each 4N render is reused as the
    next rung. Returns a :class:`Trust` (spp None when max_spp is reached first).
    """
    cfg = config or StabilityConfig()
    if target is not None:
        cfg = replace(cfg, target=float(target))
    spp = int(start_spp or cfg.spp_ladder[0])
    top = int(max_spp or cfg.max_spp)
    if spp < 2 or top < 4 * spp:
        raise ValueError(f"trustworthy_spp: need 2 <= start_spp and max_spp >= 4 start_spp, got {spp}, {top}")
    rungs = []
    seed = cfg.seed * 64
    current = _reference(scene, integrator, spp, seed, cfg)
    while 4 * spp <= top:
        seed += 1
        better = _reference(scene, integrator, 4 * spp, seed, cfg)
        rung = _measure(current, better, cfg)
        rungs.append(rung)
        if rung.trustworthy:
            return Trust(name or scene.name, integrator, spp, cfg.target, tuple(rungs), _criteria(cfg))
        current, spp = better, 4 * spp
    return Trust(name or scene.name, integrator, None, cfg.target, tuple(rungs), _criteria(cfg))


def noise_ladder(scene: Scene, integrator: str, config: StabilityConfig | None = None, *,
                 name: str | None = None, slope_tolerance: float | None = None) -> StabilitySweep:
    """Variance and fireflies of references at ``config.spp_ladder`` against a converged one.

    Each rung has its own seed; the converged reference has ``converged_factor`` x the top rung
    and another seed. Checks: all references finite (``render_reference`` raises otherwise), and
    the log-log slope of the mean variance against spp within ``slope_tolerance`` of -1 (the
    variance of a mean of N independent samples is sigma^2 / N). Default tolerance: 4 standard
    errors of the fitted slope from the chi-square noise of the variance estimates (K - 1 degrees
    of freedom over ``effective_pixels`` pixel-channels per rung), plus 0.05 for the bias of the
    few-batch low rungs; heavy-tailed (firefly) estimators can still miss it: that is measured.
    """
    from reference.render import batch_plan

    cfg = config or StabilityConfig()
    label = name or scene.name
    ladder = [int(s) for s in cfg.spp_ladder]
    converged = _reference(scene, integrator, ladder[-1] * cfg.converged_factor, cfg.seed * 64 + 63, cfg)
    rungs = [_measure(_reference(scene, integrator, spp, cfg.seed * 64 + 32 + k, cfg), converged, cfg)
             for k, spp in enumerate(ladder)]
    spp = np.array(ladder, dtype=np.float64)
    variance = np.array([r.mean_variance for r in rungs])
    median_variance = np.array([r.median_variance for r in rungs])
    slope = loglog_slope(spp, variance)
    median_slope = loglog_slope(spp, median_variance)
    # Standard error of ln(mean variance) per rung: sqrt(2 / (K - 1)) / sqrt(effective pixels).
    dof = np.array([len(batch_plan(s)) - 1 for s in ladder], dtype=np.float64)
    sigma = np.sqrt(2.0 / dof) / np.sqrt(np.array([max(r.effective_pixels, 1.0) for r in rungs]))
    x = np.log(spp)
    weights = (x - x.mean()) / np.sum((x - x.mean()) ** 2)
    slope_se = float(np.sqrt(np.sum(weights ** 2 * sigma ** 2)))
    tolerance = slope_tolerance if slope_tolerance is not None else 4.0 * slope_se + 0.05
    trusted = next((r.spp for r in rungs if r.trustworthy), None)
    checks = (
        Check("references finite", True, 0.0, 0.0, "render_reference raises on non-finite Mitsuba output"),
        Check("variance ~ 1/spp (log-log slope)", abs(slope + 1.0) <= tolerance, slope, -1.0,
              f"|slope + 1| <= {tolerance:.3f} (4 x the slope's standard error {slope_se:.3f} from the "
              "variance estimates' chi-square noise, + 0.05)"),
    )
    headline = {"variance slope": slope, "slope tolerance": tolerance, "median variance slope": median_slope,
                "trustworthy spp in the ladder (vs the converged reference)": trusted if trusted else "not reached",
                "firefly share at the lowest rung": rungs[0].firefly_fraction,
                "max L / L_conv at the lowest rung": rungs[0].max_ratio,
                "quantile RSE at the top rung": rungs[-1].quantile_rse,
                "seconds at the top rung": rungs[-1].seconds}
    method = (f"{label}: {integrator} references at {ladder} spp, {scene.camera.width}x{scene.camera.height} px, "
              f"each against a converged one of {converged.spp} spp (seed {converged.seed}). Trustworthy: "
              + _criteria(cfg) + ".")
    ideal = variance[0] * spp[0] / spp
    return StabilitySweep(
        f"noise_{label}", f"Reference noise against spp: {label} ({integrator})", "samples per pixel",
        tuple(float(s) for s in spp),
        {"mean variance": tuple(variance), "median variance": tuple(median_variance),
         "mean RSE": tuple(r.mean_rse for r in rungs),
         f"RSE q{cfg.quantile:g}": tuple(r.quantile_rse for r in rungs),
         "firefly share": tuple(r.firefly_fraction for r in rungs),
         "max L / L_conv": tuple(r.max_ratio for r in rungs)},
        {"1/spp from the first rung": tuple(ideal), "RSE target": (cfg.target,) * len(ladder)},
        checks, headline, method,
        extra={"rungs": [r.to_dict() for r in rungs], "converged_spp": int(converged.spp),
               "converged_seconds": float(converged.seconds), "variant": converged.variant},
        hidden=("median variance", "max L / L_conv"))


# ------------------------------------------------------------------------------- collections

#: The empirical sweeps by name (each takes a StabilityConfig).
EMPIRICAL_SWEEPS = {
    "shininess": shininess_sweep,
    "distance": distance_sweep,
    "grazing_light": grazing_light_sweep,
    "grazing_view": grazing_view_sweep,
    "tessellation": tessellation_sweep,
    "robustness": robustness_cases,
    "sliver": sliver_sweep,
    "far_vertex": far_vertex_sweep,
}


def empirical_sweeps(config: StabilityConfig | None = None,
                     names: Sequence[str] | None = None) -> dict[str, StabilitySweep]:
    """Run the empirical sweeps (all of :data:`EMPIRICAL_SWEEPS`, or ``names``): name -> result."""
    cfg = config or StabilityConfig()
    chosen = list(names) if names is not None else list(EMPIRICAL_SWEEPS)
    unknown = [n for n in chosen if n not in EMPIRICAL_SWEEPS]
    if unknown:
        raise ValueError(f"empirical_sweeps: unknown sweep {unknown[0]!r}; expected one of "
                         f"{', '.join(EMPIRICAL_SWEEPS)}")
    return {name: EMPIRICAL_SWEEPS[name](cfg) for name in chosen}


def reference_sweeps(config: StabilityConfig | None = None, names: Sequence[str] | None = None, *,
                     trust: bool = True) -> dict[str, dict]:
    """Noise ladder (and, with ``trust``, the trustworthy spp) of each case of :func:`noise_scenes`.

    Returns name -> {"ladder": StabilitySweep, "trust": Trust or None}.
    """
    cfg = config or StabilityConfig()
    cases = noise_scenes(cfg)
    chosen = list(names) if names is not None else list(cases)
    unknown = [n for n in chosen if n not in cases]
    if unknown:
        raise ValueError(f"reference_sweeps: unknown case {unknown[0]!r}; expected one of {', '.join(cases)}")
    results = {}
    for name in chosen:
        scene, integrator = cases[name]
        results[name] = {
            "ladder": noise_ladder(scene, integrator, cfg, name=name),
            "trust": trustworthy_spp(scene, integrator, config=cfg, name=name) if trust else None,
        }
    return results
