"""Imported BSDFs as the local model's materials, each with its mapping record.

Everything is measured on Mitsuba's own loaded BSDF (``bsdf.eval`` / ``bsdf.sample``), not read
from the XML, so defaults, textures and spectra are what Mitsuba renders:

* ``diffuse`` (``SmoothDiffuse``): k_d = k_a = rho = pi f(n, n), exact. With a texture, rho is the
  mean over a grid of uv points (a checkerboard: the mean of its two colours), recorded as
  approximated with the measured size: the largest deviation from the mean, relative to it.
* ``twosided``: the wrapped BSDF's material with ``two_sided = true`` (exact as such).
* ``plastic``, ``roughplastic``, ``conductor``, ``roughconductor`` (reflection only): the
  nearest local model, a physical normalised Blinn-Phong material (``localillum_blinn``): k_d and
  k_s fitted by least squares to Mitsuba's f cos(theta_o) over a set of direction pairs, exponent
  n = 2 / alpha^2 - 2 (Walter et al.'s Beckmann/Phong correspondence) for rough ones and
  :data:`SMOOTH_EXPONENT` for delta lobes, whose albedo is taken from Mitsuba's sampled
  directional albedo instead. k_a is Mitsuba's mean directional albedo (what a constant
  environment reflects). Recorded as approximated with the measured size: the largest difference
  of directional albedo (local - Mitsuba) over :data:`ALBEDO_ANGLES`, relative to Mitsuba's.
* anything else (``dielectric`` and other transmitting or layered plugins): refused with an
  :class:`~reference.xmlimport.loader.XMLImportError` naming the plugin.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from reference.mapping import MappingRecorder
from reference.xmlimport.loader import XMLImportError, class_name, param

__all__ = ["ALBEDO_ANGLES", "FITTED_PLUGINS", "SMOOTH_EXPONENT", "material_entry"]

#: Incidence angles [deg] at which directional albedos are compared.
ALBEDO_ANGLES = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0)
#: Blinn-Phong exponent standing for a delta (smooth) specular lobe.
SMOOTH_EXPONENT = 1000.0
#: Plugins fitted to the local model (reflection only); their Mitsuba class names.
FITTED_PLUGINS = ("SmoothPlastic", "RoughPlastic", "SmoothConductor", "RoughConductor")
_SAMPLES = 1 << 15
_UV_GRID = 32


def _interaction(mi: Any, wi: np.ndarray, uv: np.ndarray) -> Any:
    import drjit as dr  # lazy: Mitsuba (and Dr.Jit) are optional

    si = dr.zeros(mi.SurfaceInteraction3f, wi.shape[0])
    si.uv = mi.Point2f(uv[:, 0], uv[:, 1])
    si.n = mi.Normal3f(0.0, 0.0, 1.0)
    si.sh_frame = mi.Frame3f(si.n)
    si.wi = mi.Vector3f(wi[:, 0], wi[:, 1], wi[:, 2])
    return si


def _colour(value: Any, count: int) -> np.ndarray:
    """(count, 3) float64 of a Mitsuba Color3f (3, N) / (3, 1) or Float (N,) result, broadcast."""
    array = np.array(value, dtype=np.float64)
    if array.ndim == 2 and array.shape[0] == 3:
        rows = array.T
    elif array.ndim == 1 and array.size == 3:
        rows = array[None]
    else:
        rows = array.reshape(-1, 1)
    return np.broadcast_to(rows, (count, 3)).copy()


def _eval(mi: Any, bsdf: Any, wi: np.ndarray, wo: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(N, 3) Mitsuba's f(wi, wo) cos(theta_o) (local frame, normal +z)."""
    si = _interaction(mi, wi, uv)
    return _colour(bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(wo[:, 0], wo[:, 1], wo[:, 2])), wi.shape[0])


def _uv_grid() -> np.ndarray:
    u = (np.arange(_UV_GRID) + 0.5) / _UV_GRID
    return np.stack(np.meshgrid(u, u, indexing="ij"), axis=-1).reshape(-1, 2)


def _unit(theta_deg: float) -> np.ndarray:
    t = math.radians(theta_deg)
    return np.array([math.sin(t), 0.0, math.cos(t)])


def _albedo(mi: Any, bsdf: Any, theta_deg: float) -> np.ndarray:
    """(3,) Mitsuba's directional albedo at incidence theta (sampled, fixed seed; delta lobes too)."""
    rng = np.random.default_rng(12345)
    wi = np.tile(_unit(theta_deg), (_SAMPLES, 1))
    uv = rng.random((_SAMPLES, 2))
    si = _interaction(mi, wi, uv)
    s1 = rng.random(_SAMPLES)
    s2 = rng.random((_SAMPLES, 2))
    _, weight = bsdf.sample(mi.BSDFContext(), si, mi.Float(s1), mi.Point2f(s2[:, 0], s2[:, 1]))
    return _colour(weight, _SAMPLES).mean(axis=0)


def _hemisphere(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint grid of the hemisphere: directions (count*2count, 3) and solid angles."""
    theta = (np.arange(count) + 0.5) * (0.5 * math.pi / count)
    phi = (np.arange(2 * count) + 0.5) * (math.pi / count)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    return d, (np.sin(t) * (0.5 * math.pi / count) * (math.pi / count)).reshape(-1)


def _blinn(wi: np.ndarray, wo: np.ndarray, n: float) -> np.ndarray:
    """The local lobe (n+8)/(8 pi) cos^n(theta_h) cos(theta_o) (``localillum.radiometry``)."""
    h = wi + wo
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    return (n + 8.0) / (8.0 * math.pi) * np.clip(h[..., 2], 0.0, None) ** n * np.clip(wo[..., 2], 0.0, None)


def _lobe_albedo(theta_deg: float, n: float) -> float:
    wo, d_omega = _hemisphere(512)
    return float(np.sum(_blinn(_unit(theta_deg)[None], wo, n) * d_omega))


def _inner_class(bsdf: Any) -> str:
    match = re.search(r"brdf\[0\]\s*=\s*([A-Za-z]+)\[", str(bsdf))
    return match.group(1) if match else "?"


def _diffuse(mi: Any, bsdf: Any, name: str, record: MappingRecorder, plugin: str) -> dict[str, Any]:
    uv = _uv_grid()
    normal = np.tile([0.0, 0.0, 1.0], (uv.shape[0], 1))
    rho = math.pi * _eval(mi, bsdf, normal, normal, uv)
    mean = rho.mean(axis=0)
    deviation = float(np.max(np.abs(rho - mean)) / max(float(np.max(mean)), 1e-12))
    entry = {"k_d": [float(c) for c in mean], "k_a": [float(c) for c in mean], "normalization": "physical"}
    if deviation <= 1e-6:
        record.add(f"materials.{name}", "exact", f"{plugin}: diffuse, rho = k_d = k_a = {_fmt(mean)}")
    else:
        record.add(
            f"materials.{name}",
            "approximated",
            f"{plugin}: textured diffuse reflectance "
            f"replaced by its mean over a {_UV_GRID}x{_UV_GRID} uv grid, k_d = {_fmt(mean)}; "
            f"measured size: the texture deviates from it by up to {100 * deviation:.1f} % "
            "(of the mean)",
        )
    return entry


def _fitted(
    mi: Any, bsdf: Any, name: str, record: MappingRecorder, plugin: str, prefix: str
) -> dict[str, Any]:
    smooth = plugin.split("(")[-1].startswith("Smooth")
    a = None if smooth else _roughness(mi, bsdf, prefix)
    if not smooth and a is None:
        raise ValueError(f"{plugin}: no roughness parameter found")  # pragma: no cover
    n = SMOOTH_EXPONENT if a is None else max(1.0, 2.0 / (a * a) - 2.0)
    # Least squares on f cos over direction pairs: columns cos/pi (Lambert) and the lobe.
    rng = np.random.default_rng(7)
    count = 4096
    wi = _sample_hemisphere(rng, count)
    wo = _sample_hemisphere(rng, count)
    uv = np.full((count, 2), 0.5)
    target = _eval(mi, bsdf, wi, wo, uv)
    lambert = wo[:, 2] / math.pi
    lobe = np.zeros(count) if smooth else _blinn(wi, wo, n)
    albedo_mi = np.array([_albedo(mi, bsdf, t) for t in ALBEDO_ANGLES])  # (A, 3)
    lobe_albedo = np.array([_lobe_albedo(t, n) for t in ALBEDO_ANGLES])  # (A,)
    k_d, k_s = np.zeros(3), np.zeros(3)
    for c in range(3):
        if smooth:
            k_d[c] = max(0.0, float(np.dot(lambert, target[:, c]) / np.dot(lambert, lambert)))
            # The delta lobe: what Mitsuba's sampled albedo has beyond the fitted diffuse part
            # (least squares over the incidence angles).
            excess = albedo_mi[:, c] - k_d[c]
            k_s[c] = max(0.0, float(np.dot(lobe_albedo, excess) / np.dot(lobe_albedo, lobe_albedo)))
        else:
            design = np.stack([lambert, lobe], axis=1)
            solution, *_ = np.linalg.lstsq(design, target[:, c], rcond=None)
            k_d[c], k_s[c] = np.clip(solution, 0.0, None)
    total = k_d + k_s
    if np.any(total > 1.0):
        scale = np.where(total > 1.0, 1.0 / np.maximum(total, 1e-300), 1.0)
        k_d, k_s = k_d * scale, k_s * scale
    albedo_local = k_d[None] + k_s[None] * lobe_albedo[:, None]
    size = float(np.max(np.abs(albedo_local - albedo_mi)) / max(float(np.max(albedo_mi)), 1e-12))
    k_a = np.clip(albedo_mi.mean(axis=0), 0.0, 1.0)
    lobe_text = (
        f"a near-mirror lobe n = {n:g} for its delta lobe"
        if smooth
        else f"n = 2/alpha^2 - 2 = {n:.4g} (alpha {a:g})"
    )
    record.add(
        f"materials.{name}",
        "approximated",
        f"{plugin} -> physical normalised Blinn-Phong "
        f"k_d = {_fmt(k_d)}, k_s = {_fmt(k_s)}, {lobe_text}, k_a = mean albedo {_fmt(k_a)} "
        f"(fitted to Mitsuba's f cos over {count} direction pairs and its sampled albedo); "
        f"measured size: directional albedo differs by up to {100 * size:.1f} % over "
        f"{', '.join(f'{t:g}' for t in ALBEDO_ANGLES)} deg; lobe shape and Fresnel not matched",
    )
    return {
        "k_d": [float(c) for c in k_d],
        "k_a": [float(c) for c in k_a],
        "k_s": [float(c) for c in k_s],
        "shininess": float(n),
        "specular": "blinn",
        "normalization": "physical",
    }


def _roughness(mi: Any, bsdf: Any, prefix: str) -> float | None:
    """Beckmann/GGX alpha of a rough BSDF (the mean of alpha_u and alpha_v if anisotropic)."""
    values = []
    for key in ("alpha", "alpha.value", "alpha_u", "alpha_u.value", "alpha_v", "alpha_v.value"):
        value = param(mi, bsdf, prefix + key)
        if value is not None:
            values.append(float(np.array(value, dtype=np.float64).reshape(-1)[0]))
    return float(np.mean(values)) if values else None


def _sample_hemisphere(rng: np.random.Generator, count: int) -> np.ndarray:
    u = rng.random((count, 2))
    z = u[:, 0]
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = 2.0 * math.pi * u[:, 1]
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def material_entry(
    mi: Any, bsdf: Any, name: str, source: str, element: str, record: MappingRecorder
) -> dict[str, Any]:
    """The scene-table entry ``[materials.<name>]`` of a loaded BSDF; records its mapping."""
    plugin = class_name(bsdf)
    two_sided = plugin == "TwoSided"
    inner = _inner_class(bsdf) if two_sided else plugin
    label = f"twosided({inner})" if two_sided else plugin
    if inner == "SmoothDiffuse":
        entry = _diffuse(mi, bsdf, name, record, label)
    elif inner in FITTED_PLUGINS:
        entry = _fitted(mi, bsdf, name, record, label, "brdf_0." if two_sided else "")
    else:
        why = (
            "it transmits light (the local model reflects only)"
            if "Dielectric" in inner
            else f"supported: diffuse, twosided, {', '.join(FITTED_PLUGINS)} (Mitsuba classes)"
        )
        raise XMLImportError(
            source,
            element,
            f"unsupported BSDF plugin {inner!r} (Mitsuba class; bsdf id {bsdf.id()!r}): {why}",
        )
    entry["two_sided"] = two_sided
    return entry


def _fmt(values: np.ndarray) -> str:
    array = np.asarray(values, dtype=np.float64)
    if np.all(array == array[0]):
        return f"{float(array[0]):.6g}"
    return "(" + ", ".join(f"{float(c):.6g}" for c in array) + ")"
