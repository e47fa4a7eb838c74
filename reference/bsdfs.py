"""Physical Phong-type BSDFs as Mitsuba 3 Python plugins.

Two reflection-only, one-sided BSDFs (zero when wi or wo is below the
horizon of the shading frame; wrap them in Mitsuba's ``twosided`` for
two-sided surfaces), registered under these names:

``localillum_phong``
    Modified Phong of Lafortune & Willems (1994), as Mitsuba 0.6's ``phong``::

        f(wi, wo) = k_d / pi + k_s * (n + 2) / (2 pi) * cos^n(alpha)

    alpha is the angle between wo and r = mirror of wi about the shading
    normal, cos(alpha) clamped to >= 0. The (n + 2) / (2 pi) normalisation
    makes the specular albedo exactly k_s at normal incidence (it is
    (n + 2) / (2 pi) * integral of cos^n(alpha) cos(theta_o) d omega = 1 there)
    and less than k_s elsewhere, so k_d + k_s <= 1 conserves energy.

``localillum_blinn``
    Normalised Blinn-Phong::

        f(wi, wo) = k_d / pi + k_s * (n + 8) / (8 pi) * cos^n(theta_h)

    theta_h is the angle between the half vector h = normalize(wi + wo) and
    the normal. The normalisation is chosen by the string parameter
    ``normalization`` (registry :data:`BLINN_NORMALIZATIONS`):

    - ``"approximate"`` (default): (n + 8) / (8 pi), the common approximation
      (Akenine-Moeller, Haines & Hoffman, Real-Time Rendering, 3rd ed., 7.6).
      It is exact for n = 0 only: the specular albedo at normal incidence is
      (n + 8)(2^(-n/2) + n) / ((n + 2)(n + 4)) * k_s, up to 1.075 k_s near
      n = 8..10, so k_d + k_s = 1 does NOT conserve energy exactly.
    - ``"exact"``: (n + 2)(n + 4) / (8 pi (2^(-n/2) + n)), which makes the
      specular albedo exactly k_s at normal incidence (the integral of
      cos^n(theta_h) cos(theta_o) over the hemisphere, with theta_h =
      theta_o / 2 there) and less at other angles.

    At grazing incidence both fall to about k_s cos^2(theta_i) for large n
    (no Fresnel or shadowing term, as in the empirical model).

Parameters (``mi.load_dict`` keys): ``k_d`` and ``k_s`` (RGB: a float, a
3-sequence or an ``{'type': 'rgb', 'value': ...}`` dict; unitless
reflectances; defaults 0.5 and 0.2 as Mitsuba 0.6's ``phong``),
``exponent`` (float n >= 0, default 30) and, for ``localillum_blinn`` only,
``normalization`` (see above).

Sampling: the lobe is chosen with probability proportional to the lobe
weights, P(specular) = mean(k_s) / (mean(k_d) + mean(k_s)); the diffuse lobe
is sampled cosine-weighted, the specular one with the density
(n + 1) / (2 pi) cos^n around the mirror direction r (Phong) or, for Blinn,
around the normal for h, then wo = reflect(wi, h), with the Jacobian
d omega_h / d omega_o = 1 / (4 wo.h). Directions that land below the horizon
are discarded (weight 0), so ``pdf`` is the mixture density restricted to the
upper hemisphere. ``eval`` returns f * cos(theta_o), ``sample`` returns the
weight f * cos(theta_o) / pdf with pdf the full mixture density.

The plugin classes depend on the Mitsuba variant, so they are built per
variant by :func:`bsdf_classes`; :func:`register_bsdfs` registers them.
"""

from __future__ import annotations

import functools
import math

from reference.variant import VariantNamespace, plugin_factory

PHONG = "localillum_phong"
BLINN = "localillum_blinn"

# Written here again on purpose, not from localillum.radiometry: the BSDFs are an independent check.
#: Blinn-Phong specular normalisations: n (a Dr.Jit or Python float) -> factor.
BLINN_NORMALIZATIONS = {
    "approximate": lambda n: (n + 8.0) / (8.0 * math.pi),
    "exact": lambda n: (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (2.0 ** (-0.5 * n) + n)),
}

_DEFAULT_K_D = 0.5
_DEFAULT_K_S = 0.2
_DEFAULT_EXPONENT = 30.0


def _parse_rgb(props, plugin: str, key: str, default: float) -> tuple[float, float, float]:
    if key not in props:
        return (default, default, default)
    value = props[key]
    rgb: tuple[float, ...]
    if isinstance(value, (int, float)):
        rgb = (float(value),) * 3
    else:
        try:
            rgb = tuple(float(c) for c in value)
        except TypeError:
            raise ValueError(
                f"{plugin}: parameter '{key}' must be an RGB colour (a float, a "
                f"3-sequence or an 'rgb' dict), got {type(value).__name__}"
            ) from None
        if len(rgb) != 3:
            raise ValueError(f"{plugin}: parameter '{key}' must have 3 components, got {len(rgb)}")
    if not all(math.isfinite(c) and c >= 0.0 for c in rgb):
        raise ValueError(f"{plugin}: parameter '{key}' must be finite and >= 0, got {rgb}")
    return (rgb[0], rgb[1], rgb[2])


def _parse_exponent(props, plugin: str) -> float:
    if "exponent" not in props:
        return _DEFAULT_EXPONENT
    value = props["exponent"]
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
        raise ValueError(f"{plugin}: parameter 'exponent' must be a finite float >= 0, got {value!r}")
    return float(value)


def _specular_probability(k_d: tuple[float, ...], k_s: tuple[float, ...]) -> float:
    w_d = sum(k_d) / 3.0
    w_s = sum(k_s) / 3.0
    return 0.5 if w_d + w_s <= 0.0 else w_s / (w_d + w_s)


@functools.cache
def bsdf_classes(variant: str) -> dict[str, type]:
    """The plugin classes for ``variant``, keyed by registered name.

    The variant must be set already (``mi.set_variant``); the classes bind the
    types of that variant, so they keep working if another variant is set
    later in the same process.
    """
    import drjit as dr  # lazy: Mitsuba/Dr.Jit are optional and load only when a plugin is needed

    ns = VariantNamespace(variant)
    flags = ns.BSDFFlags
    inv_pi = 1.0 / math.pi
    inv_two_pi = 0.5 / math.pi

    class TwoLobeBSDF(ns.BSDF):
        """Diffuse lobe plus one cos^n specular lobe (subclasses give the lobe)."""

        plugin_name = "two_lobe"

        def __init__(self, props):
            ns.BSDF.__init__(self, props)
            self._rgb_k_d = _parse_rgb(props, self.plugin_name, "k_d", _DEFAULT_K_D)
            self._rgb_k_s = _parse_rgb(props, self.plugin_name, "k_s", _DEFAULT_K_S)
            self.k_d = ns.Color3f(*self._rgb_k_d)
            self.k_s = ns.Color3f(*self._rgb_k_s)
            self._n = _parse_exponent(props, self.plugin_name)
            self.exponent = ns.Float(self._n)
            self.p_specular = ns.Float(_specular_probability(self._rgb_k_d, self._rgb_k_s))
            diffuse = flags.DiffuseReflection | flags.FrontSide
            glossy = flags.GlossyReflection | flags.FrontSide
            self.m_components = [diffuse, glossy]
            self.m_flags = diffuse | glossy

        # -- the specular lobe, per subclass -------------------------------------
        def _lobe_sample(self, wi, sample2):
            """wo (local frame) drawn from the specular sampling density."""
            raise NotImplementedError

        def _lobe_value_pdf(self, wi, wo):
            """(f_s / k_s, sampling pdf of wo) for wi, wo in the upper hemisphere."""
            raise NotImplementedError

        # -- shared -----------------------------------------------------------------
        def _selection(self, ctx):
            has_d = ctx.is_enabled(flags.DiffuseReflection, 0)
            has_s = ctx.is_enabled(flags.GlossyReflection, 1)
            p_s = self.p_specular if has_d and has_s else ns.Float(1.0 if has_s else 0.0)
            return has_d, has_s, p_s

        def _eval_pdf(self, ctx, si, wo, active):
            has_d, has_s, p_s = self._selection(ctx)
            cos_i = ns.Frame3f.cos_theta(si.wi)
            cos_o = ns.Frame3f.cos_theta(wo)
            active = active & (cos_i > 0.0) & (cos_o > 0.0)
            f = ns.Color3f(0.0)
            pdf = ns.Float(0.0)
            if has_d:
                f += self.k_d * inv_pi
                pdf += (1.0 - p_s) * cos_o * inv_pi
            if has_s:
                lobe_f, lobe_pdf = self._lobe_value_pdf(si.wi, wo)
                f += self.k_s * lobe_f
                pdf += p_s * lobe_pdf
            value = dr.select(active, f * cos_o, 0.0)
            return value, dr.select(active, pdf, 0.0)

        def eval(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[0]

        def pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)[1]

        def eval_pdf(self, ctx, si, wo, active=True):
            return self._eval_pdf(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            has_d, has_s, p_s = self._selection(ctx)
            bs = dr.zeros(ns.BSDFSample3f)
            if not (has_d or has_s):
                return bs, ns.Color3f(0.0)
            choose_s = sample1 < p_s
            wo_d = ns.warp.square_to_cosine_hemisphere(sample2)
            wo_s = self._lobe_sample(si.wi, sample2)
            bs.wo = dr.select(choose_s, wo_s, wo_d)
            bs.eta = 1.0
            bs.sampled_component = dr.select(choose_s, ns.UInt32(1), ns.UInt32(0))
            bs.sampled_type = dr.select(
                choose_s, ns.UInt32(int(flags.GlossyReflection)), ns.UInt32(int(flags.DiffuseReflection))
            )
            value, pdf = self._eval_pdf(ctx, si, bs.wo, active)
            bs.pdf = pdf
            ok = active & (pdf > 0.0)
            weight = dr.select(ok, value / dr.select(ok, pdf, 1.0), 0.0)
            return bs, weight

        def traverse(self, callback):
            callback.put("k_d", self.k_d, ns.ParamFlags.Differentiable)
            callback.put("k_s", self.k_s, ns.ParamFlags.Differentiable)
            callback.put("exponent", self.exponent, ns.ParamFlags.NonDifferentiable)

        def parameters_changed(self, keys):
            w_d = (self.k_d.x + self.k_d.y + self.k_d.z) / 3.0
            w_s = (self.k_s.x + self.k_s.y + self.k_s.z) / 3.0
            total = w_d + w_s
            self.p_specular = dr.select(total > 0.0, w_s / dr.select(total > 0.0, total, 1.0), 0.5)

        def to_string(self):
            return f"{type(self).__name__}[k_d={self._rgb_k_d}, k_s={self._rgb_k_s}, exponent={self._n}]"

    def _power_lobe_local(sample2, n):
        """Direction with density (n + 1) / (2 pi) cos^n(theta) about +z."""
        cos_t = dr.power(sample2.x, 1.0 / (n + 1.0))
        sin_t = dr.safe_sqrt(1.0 - cos_t * cos_t)
        sin_p, cos_p = dr.sincos(2.0 * math.pi * sample2.y)
        return ns.Vector3f(sin_t * cos_p, sin_t * sin_p, cos_t)

    class ModifiedPhongBSDF(TwoLobeBSDF):
        """Modified Phong (Lafortune & Willems 1994); see the module docstring."""

        plugin_name = PHONG

        def _lobe_sample(self, wi, sample2):
            r = ns.reflect(wi)
            return ns.Frame3f(r).to_world(_power_lobe_local(sample2, self.exponent))

        def _lobe_value_pdf(self, wi, wo):
            n = self.exponent
            cos_a = dr.maximum(dr.dot(wo, ns.reflect(wi)), 0.0)
            cos_n = dr.select(cos_a > 0.0, dr.power(cos_a, n), 0.0)
            return (n + 2.0) * inv_two_pi * cos_n, (n + 1.0) * inv_two_pi * cos_n

    class BlinnPhongBSDF(TwoLobeBSDF):
        """Normalised Blinn-Phong (``normalization`` picks the factor); see the
        module docstring."""

        plugin_name = BLINN

        def __init__(self, props):
            TwoLobeBSDF.__init__(self, props)
            normalization = props.get("normalization", "approximate")
            if normalization not in BLINN_NORMALIZATIONS:
                raise ValueError(
                    f"{BLINN}: parameter 'normalization' must be one of "
                    f"{sorted(BLINN_NORMALIZATIONS)}, got {normalization!r}"
                )
            self.normalization = normalization
            self._norm = BLINN_NORMALIZATIONS[normalization]

        def to_string(self):
            return TwoLobeBSDF.to_string(self)[:-1] + f", normalization={self.normalization}]"

        def _lobe_sample(self, wi, sample2):
            h = _power_lobe_local(sample2, self.exponent)
            return ns.reflect(wi, h)

        def _lobe_value_pdf(self, wi, wo):
            n = self.exponent
            h = dr.normalize(wi + wo)
            cos_h = dr.maximum(ns.Frame3f.cos_theta(h), 0.0)
            cos_n = dr.select(cos_h > 0.0, dr.power(cos_h, n), 0.0)
            wo_dot_h = dr.dot(wo, h)
            pdf_h = (n + 1.0) * inv_two_pi * cos_n
            safe_wo_dot_h = dr.select(wo_dot_h > 0.0, wo_dot_h, 1.0)
            pdf = dr.select(wo_dot_h > 0.0, pdf_h / (4.0 * safe_wo_dot_h), 0.0)
            return self._norm(n) * cos_n, pdf

    return {PHONG: ModifiedPhongBSDF, BLINN: BlinnPhongBSDF}


def register_bsdfs(mi) -> None:
    """Register ``localillum_phong`` and ``localillum_blinn`` for the current
    variant of ``mi``. Idempotent (re-registering replaces the same factory)."""
    variant = mi.variant()
    if variant is None:
        raise RuntimeError(
            "register_bsdfs: no Mitsuba variant is set; use reference.variant.import_mitsuba() first"
        )
    ns = VariantNamespace(variant)
    for name, cls in bsdf_classes(variant).items():
        ns.register_bsdf(name, plugin_factory(cls))
