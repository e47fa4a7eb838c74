"""Closed forms and quadratures of the reference tests: the Phong/Blinn-Phong BRDFs, their sampling
densities and albedos, and the Sidak z threshold.

Nothing here imports the code under test (``reference``): these are the independent formulas that
the BSDF and integrator tests compare Mitsuba against (tests/reference/test_reference_analytic.py checks them).
Directions are (N, 3) float64 arrays in the local shading frame (z = normal) unless said otherwise.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, stats

# --------------------------------------------------------------------------- BRDFs


def blinn_norm_approximate(n):
    """(n + 8) / (8 pi): Real-Time Rendering's Blinn-Phong normalisation."""
    return (n + 8.0) / (8.0 * math.pi)


def blinn_norm_exact(n):
    """Normalisation with specular albedo exactly 1 at normal incidence.

    At wi = z, theta_h = theta_o / 2 and, with u = cos(theta_o / 2),
    integral cos^n(theta_h) cos(theta_o) d omega
        = 8 pi integral_{1/sqrt2}^1 u^(n+1) (2u^2 - 1) du
        = 8 pi (n + 2^(-n/2)) / ((n + 2)(n + 4)),
    whose inverse is returned.
    """
    return (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (n + 2.0 ** (-0.5 * n)))


def mirror(wi):
    return wi * np.array([-1.0, -1.0, 1.0])


def lobe_probability(k_d, k_s):
    w_d, w_s = float(np.mean(k_d)), float(np.mean(k_s))
    return 0.5 if w_d + w_s <= 0 else w_s / (w_d + w_s)


def clamped_power(c, n):
    """max(c, 0)^n with the lobe restricted to c > 0 (so 0^0 = 0): the
    specular lobe lives on the hemisphere around its axis, where it is sampled."""
    return np.where(c > 0, np.clip(c, 0.0, None) ** n, 0.0)


def phong_eval(wi, wo, k_d, k_s, n):
    """Modified Phong f * cos(theta_o), shape (N, 3) (RGB)."""
    cos_a = np.sum(wo * mirror(wi), axis=-1)
    f = (
        np.asarray(k_d)[None, :] / math.pi
        + np.asarray(k_s)[None, :] * (n + 2.0) / (2.0 * math.pi) * clamped_power(cos_a, n)[:, None]
    )
    upper = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    return np.where(upper[:, None], f * wo[:, 2:3], 0.0)


def phong_pdf(wi, wo, k_d, k_s, n):
    p_s = lobe_probability(k_d, k_s)
    cos_a = np.sum(wo * mirror(wi), axis=-1)
    pdf = (1 - p_s) * wo[:, 2] / math.pi + p_s * (n + 1.0) / (2.0 * math.pi) * clamped_power(cos_a, n)
    return np.where((wi[:, 2] > 0) & (wo[:, 2] > 0), pdf, 0.0)


def half_vector(wi, wo):
    h = wi + wo
    return h / np.linalg.norm(h, axis=-1, keepdims=True)


def blinn_eval(wi, wo, k_d, k_s, n, norm=blinn_norm_approximate):
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_h = np.clip(half_vector(wi, wo)[:, 2], 0.0, None)
    cos_h = np.nan_to_num(cos_h)
    f = np.asarray(k_d)[None, :] / math.pi + np.asarray(k_s)[None, :] * norm(n) * (cos_h**n)[:, None]
    upper = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    return np.where(upper[:, None], f * wo[:, 2:3], 0.0)


def blinn_pdf(wi, wo, k_d, k_s, n):
    p_s = lobe_probability(k_d, k_s)
    upper = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = half_vector(wi, wo)
        spec = (n + 1.0) / (2.0 * math.pi) * np.clip(h[:, 2], 0, None) ** n / (4.0 * np.sum(wo * h, axis=-1))
    pdf = (1 - p_s) * wo[:, 2] / math.pi + p_s * np.nan_to_num(spec)
    return np.where(upper, pdf, 0.0)


# ------------------------------------------------------------------------- albedos


def phong_specular_albedo(n: float, theta_i: float) -> float:
    """Albedo of (n + 2)/(2 pi) cos^n(alpha) cos(theta_o) over the upper hemisphere.

    Around the mirror direction r = (-sin t, 0, cos t) write wo = mu r +
    sqrt(1 - mu^2)(cos phi a + sin phi b) with a = (cos t, 0, sin t); then
    cos(theta_o) = mu cos t + sqrt(1 - mu^2) sin t cos phi and the phi integral
    of max(A + B cos phi, 0) is 2 pi A if A >= B, else
    2 (A phi0 + B sin phi0) with phi0 = arccos(-A / B). The remaining mu
    integral is done by adaptive quadrature in s = mu^(n + 1) (which absorbs
    the mu^n peak), split at the kink mu = sin t.
    """
    c, s_t = math.cos(theta_i), math.sin(theta_i)

    def phi_integral(mu):
        a, b = mu * c, math.sqrt(max(0.0, 1.0 - mu * mu)) * s_t
        if a >= b:
            return 2.0 * math.pi * a
        phi0 = math.acos(-a / b)
        return 2.0 * (a * phi0 + b * math.sin(phi0))

    def integrand(s):
        return phi_integral(s ** (1.0 / (n + 1.0)))

    kink = s_t ** (n + 1.0)
    pieces = [(0.0, kink), (kink, 1.0)] if 0.0 < kink < 1.0 else [(0.0, 1.0)]
    total = sum(
        integrate.quad(integrand, lo, hi, epsabs=1e-12, epsrel=1e-10, limit=400)[0] for lo, hi in pieces
    )
    return (n + 2.0) / (2.0 * math.pi) * total / (n + 1.0)


def _gauss_legendre(edges, order):
    """Composite Gauss-Legendre nodes and weights on the panels ``edges``."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.asarray(edges, float)
    half = 0.5 * np.diff(edges)
    nodes = (edges[:-1, None] + half[:, None] * (x[None, :] + 1.0)).ravel()
    weights = (half[:, None] * w[None, :]).ravel()
    return nodes, weights


def grid_specular_albedo(lobe: str, n: float, theta_i: float, order: int = 16) -> float:
    """Specular albedo by 2D composite Gauss-Legendre quadrature.

    ``lobe`` 'phong': (n + 2)/(2 pi) cos^n(alpha), in lobe coordinates
    (mu = cos(alpha), phi) around r; 'blinn': cos^n(theta_h) without
    normalisation, in half-vector coordinates (mu = cos(theta_h), phi), with
    d omega_o = 4 (wi.h) d omega_h. The mu panels are graded geometrically
    towards mu = 1, where the cos^n peak and the sqrt(1 - mu^2) endpoint
    singularity sit; phi over [0, pi] twice by symmetry. Checked against the
    1D form and the closed form by the tests below.
    """
    wi = np.array([math.sin(theta_i), 0.0, math.cos(theta_i)])
    edges = np.unique(np.concatenate([np.linspace(0.0, 1.0, 65), 1.0 - np.geomspace(1e-9, 1.0, 80)]))
    mu, wmu = _gauss_legendre(edges, order)
    phi, wphi = _gauss_legendre(np.linspace(0.0, math.pi, 129), order)
    mu = mu[:, None]
    sin_mu = np.sqrt(np.clip(1.0 - mu * mu, 0.0, None))
    cos_p, sin_p = np.cos(phi)[None, :], np.sin(phi)[None, :]
    if lobe == "phong":
        r = mirror(wi[None, :])[0]
        a = np.array([math.cos(theta_i), 0.0, math.sin(theta_i)])
        cos_o = mu * r[2] + sin_mu * cos_p * a[2]
        g = mu**n * np.clip(cos_o, 0.0, None) * (n + 2.0) / (2.0 * math.pi)
    elif lobe == "blinn":
        h = np.stack([sin_mu * cos_p, sin_mu * sin_p, mu * np.ones_like(cos_p)], axis=-1)
        wi_h = h @ wi
        cos_o = 2.0 * wi_h * h[..., 2] - wi[2]
        g = mu**n * np.where(wi_h > 0, 4.0 * wi_h * np.clip(cos_o, 0.0, None), 0.0)
    else:
        raise ValueError(lobe)
    return float(2.0 * (wmu @ g @ wphi))


def sidak_z(count: int, alpha: float = 0.01) -> float:
    """Two-sided z threshold for ``count`` tests at family-wise level ``alpha``."""
    per_test = 1.0 - (1.0 - alpha) ** (1.0 / count)
    return float(stats.norm.isf(per_test / 2.0))
