"""Imported BSDFs as the local model's materials, each with its mapping record.

Everything is measured on Mitsuba's own loaded BSDF (``bsdf.eval`` / ``bsdf.sample``), not read
from the XML, so defaults, textures and spectra are what Mitsuba renders:

* ``diffuse`` (``SmoothDiffuse``): k_d = k_a = rho = pi f(n, n), exact. With a texture, rho is the
  mean over a grid of uv points (a checkerboard: the mean of its two colours), recorded as
  approximated with the measured size: the largest deviation from the mean, relative to it.
* ``twosided``: the wrapped BSDF's material with ``two_sided = true`` (exact as such).
* ``plastic``, ``roughplastic``, ``conductor``, ``roughconductor`` (reflection only): the
  nearest local model, a physical normalised Blinn-Phong material (``localillum_blinn``), fitted
  to Mitsuba's measured lobes: each component's directional albedo is sampled from Mitsuba's own
  BSDF (``BSDFContext.component``) at :data:`FIT_ANGLES`; k_d is the diffuse component's mean
  albedo, k_s the weighted least-squares factor of the local lobe's albedo (:func:`lobe_albedo`,
  resolved for any exponent) against the specular component's (weights sin cos: projected solid
  angle), so the lobe's energy is Mitsuba's whatever its width (a 0.005-alpha plastic's Fresnel
  reflectance of ~0.11, not k_s = 1). Exponent n = 2 / alpha^2 - 2 (Walter et al.'s
  Beckmann/Phong correspondence) for rough lobes and :data:`SMOOTH_EXPONENT` for delta lobes. k_a
  is Mitsuba's mean directional albedo (what a constant environment reflects). Recorded as
  approximated with the largest directional-albedo difference over :data:`ALBEDO_ANGLES`; the
  caller measures the image size of the stand-in (``reference.xmlimport.standins``).
* anything else (``dielectric`` and other transmitting or layered plugins):
  :class:`~reference.xmlimport.loader.Unsupported` (the shapes using it are dropped or refused).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from reference.mapping import MappingRecorder
from reference.xmlimport.loader import Unsupported, class_name, param

__all__ = [
    "ALBEDO_ANGLES",
    "FITTED_PLUGINS",
    "FIT_ANGLES",
    "SMOOTH_EXPONENT",
    "lobe_albedo",
    "material_entry",
]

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


def _albedo(mi: Any, bsdf: Any, theta_deg: float, component: int | None = None) -> np.ndarray:
    """(3,) Mitsuba's directional albedo at incidence theta (sampled, fixed seed; delta lobes too),
    of one ``component`` of the BSDF only when given (``BSDFContext.component``)."""
    rng = np.random.default_rng(12345)
    wi = np.tile(_unit(theta_deg), (_SAMPLES, 1))
    uv = rng.random((_SAMPLES, 2))
    si = _interaction(mi, wi, uv)
    s1 = rng.random(_SAMPLES)
    s2 = rng.random((_SAMPLES, 2))
    context = mi.BSDFContext()
    if component is not None:
        context.component = component
    _, weight = bsdf.sample(context, si, mi.Float(s1), mi.Point2f(s2[:, 0], s2[:, 1]))
    return _colour(weight, _SAMPLES).mean(axis=0)


def lobe_albedo(theta_deg: float, n: float, cells: int = 384) -> float:
    """Directional albedo of the local lobe (n+8)/(8 pi) cos^n(theta_h) at incidence theta,
    integrated over the half vector h (d omega_o = 4 (wi . h) d omega_h) on a midpoint grid that
    covers the lobe (theta_h up to where cos^n falls below 1e-12), so that any n is resolved."""
    wi = _unit(theta_deg)
    top = math.pi / 2 if n <= 0 else min(math.pi / 2, math.acos(math.exp(math.log(1e-12) / n)))
    theta = (np.arange(cells) + 0.5) * (top / cells)
    phi = (np.arange(2 * cells) + 0.5) * (math.pi / cells)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    h = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    d_omega = np.sin(t) * (top / cells) * (math.pi / cells)
    cos_ih = h @ wi
    wo_z = 2.0 * cos_ih * h[..., 2] - wi[2]
    lobe = (n + 8.0) / (8.0 * math.pi) * np.cos(t) ** n
    value = lobe * np.clip(wo_z, 0.0, None) * 4.0 * np.clip(cos_ih, 0.0, None)
    return float(np.sum(value * d_omega))


#: Incidence angles [deg] of the fit (midpoints of 12 bands of 7.5 deg) and their weights
#: sin(theta) cos(theta): the share of the projected solid angle each band stands for.
FIT_ANGLES = tuple((k + 0.5) * 7.5 for k in range(12))
_FIT_WEIGHTS = np.array([math.sin(math.radians(t)) * math.cos(math.radians(t)) for t in FIT_ANGLES])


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
            f"the texture deviates from it by up to {100 * deviation:.1f} % "
            "(of the mean)",
        )
    return entry


def _components(mi: Any, bsdf: Any) -> tuple[list[int], list[int]]:
    """(diffuse, specular) component indices of a loaded BSDF, by their flags."""
    diffuse: list[int] = []
    specular: list[int] = []
    for index in range(bsdf.component_count()):
        flags = bsdf.flags(index)
        (diffuse if mi.has_flag(flags, mi.BSDFFlags.DiffuseReflection) else specular).append(index)
    return diffuse, specular


def _fitted(
    mi: Any, bsdf: Any, name: str, record: MappingRecorder, plugin: str, prefix: str
) -> dict[str, Any]:
    smooth = plugin.split("(")[-1].startswith("Smooth")
    a = None if smooth else _roughness(mi, bsdf, prefix)
    if not smooth and a is None:
        raise ValueError(f"{plugin}: no roughness parameter found")  # pragma: no cover
    n = SMOOTH_EXPONENT if a is None else max(1.0, 2.0 / (a * a) - 2.0)
    inner = bsdf  # a twosided BSDF samples its front BSDF for wi on the front (wi.z > 0)
    diffuse, specular = _components(mi, inner)
    # Mitsuba's measured lobes, component by component (sampled directional albedos): the
    # diffuse part becomes k_d, the specular lobe's energy k_s (weighted least squares over the
    # incidence angles of the local lobe's own albedo), whatever the lobe's width.
    albedo_d = np.array([sum((_albedo(mi, inner, t, c) for c in diffuse), np.zeros(3)) for t in FIT_ANGLES])
    albedo_s = np.array([sum((_albedo(mi, inner, t, c) for c in specular), np.zeros(3)) for t in FIT_ANGLES])
    lobe = np.array([lobe_albedo(t, n) for t in FIT_ANGLES])
    w = _FIT_WEIGHTS
    k_d = np.clip((w @ albedo_d) / w.sum(), 0.0, 1.0)
    k_s = np.clip((w * lobe) @ albedo_s / float(np.sum(w * lobe * lobe)), 0.0, None)
    total = k_d + k_s
    if np.any(total > 1.0):
        scale = np.where(total > 1.0, 1.0 / np.maximum(total, 1e-300), 1.0)
        k_d, k_s = k_d * scale, k_s * scale
    albedo_mi = np.array([_albedo(mi, bsdf, t) for t in ALBEDO_ANGLES])  # (A, 3)
    lobe_at = np.array([lobe_albedo(t, n) for t in ALBEDO_ANGLES])
    albedo_local = k_d[None] + k_s[None] * lobe_at[:, None]
    size = float(np.max(np.abs(albedo_local - albedo_mi)) / max(float(np.max(albedo_mi)), 1e-12))
    k_a = np.clip(albedo_mi.mean(axis=0), 0.0, 1.0)
    lobe_text = (
        f"a near-mirror lobe n = {n:g} for its delta lobe"
        if smooth
        else f"n = 2/alpha^2 - 2 = {n:.4g} (alpha {a:g}, the Beckmann/Phong correspondence)"
    )
    record.add(
        f"materials.{name}",
        "approximated",
        f"{plugin} -> physical normalised Blinn-Phong "
        f"k_d = {_fmt(k_d)} (its diffuse component's mean albedo), k_s = {_fmt(k_s)} (its "
        f"specular component's albedo {_fmt(albedo_s[0])} at {FIT_ANGLES[0]:g} deg .. "
        f"{_fmt(albedo_s[-1])} at {FIT_ANGLES[-1]:g} deg, fitted with the local lobe's), "
        f"{lobe_text}, k_a = mean albedo {_fmt(k_a)}; directional albedo differs by up to "
        f"{100 * size:.1f} % over {', '.join(f'{t:g}' for t in ALBEDO_ANGLES)} deg; "
        "lobe shape and Fresnel not matched",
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


def material_entry(mi: Any, bsdf: Any, name: str, record: MappingRecorder) -> dict[str, Any]:
    """The scene-table entry ``[materials.<name>]`` of a loaded BSDF; records its mapping.
    Raises :class:`~reference.xmlimport.loader.Unsupported` for a BSDF without a local counterpart."""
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
        raise Unsupported(
            f"BSDF plugin {inner!r} (Mitsuba class; bsdf id {bsdf.id()!r}) has no local counterpart: {why}"
        )
    entry["two_sided"] = two_sided
    return entry


def _fmt(values: np.ndarray) -> str:
    array = np.asarray(values, dtype=np.float64)
    if np.all(array == array[0]):
        return f"{float(array[0]):.6g}"
    return "(" + ", ".join(f"{float(c):.6g}" for c in array) + ")"
