"""The ``unshadowed`` integrator: direct light without visibility tests.

This is what a local illumination model computes: every light reaches every
surface point that faces it, nothing is occluded, nothing is interreflected.
For a camera ray's first hit x with BSDF f (``eval`` includes cos(theta_o))::

    L(x, v) = sum over delta emitters     f(v, l) cos(theta_l) W_e          (exact)
            + sum over infinite emitters  E[f cos / pdf_f * L_env(wo)]  (BSDF sampling)
            + sum over other emitters     E[f cos * L_e / pdf_e]        (emitter sampling)

with W_e the emitter's weight from ``sample_direction`` (I/d^2 for a point
light, E for a directional one).

- Delta emitters (``point``, ``spot``, ``directional``): evaluated exactly with
  the emitter's ``sample_direction`` (deterministic for delta lights: the
  returned weight is I/d^2 with the spot falloff, or the irradiance E), no
  shadow ray. No Monte Carlo noise.
- Infinite emitters (``constant``, ``envmap``): one BSDF sample per camera
  sample, the environment evaluated in the sampled direction, no shadow ray.
  On a ``diffuse`` surface the BSDF weight is exactly rho, so each sample gives
  rho * L_env for a ``constant`` environment: the ambient term k_a * I_a with
  k_a = rho, I_a = L_env, with zero variance.
- Other emitters (``area``): one emitter sample, no shadow ray (unbiased, noisy).

Light samples whose contribution is not finite (a point light exactly on the
shaded point, where I/d^2 is singular) are dropped, so the image never holds
Inf or NaN.

Camera rays that miss return 0, and emitters hit by camera rays are not added
(as ``hide_emitters=True``), because the local model never draws the light
sources or the background. Set ``hide_emitters: False`` to add, as Mitsuba's
``path`` does, the environment on misses and the emission of directly seen
area lights. The alpha channel is the hit mask (1 where the environment is
shown with ``hide_emitters: False``).

Parameters: ``hide_emitters`` (bool, default True).
"""

from __future__ import annotations

import functools

from reference.variant import VariantNamespace, plugin_factory

UNSHADOWED = "unshadowed"


@functools.cache
def integrator_classes(variant: str) -> dict[str, type]:
    """The integrator classes for ``variant`` (which must be set), by name."""
    import drjit as dr  # lazy: Mitsuba/Dr.Jit are optional and load only when a plugin is needed

    ns = VariantNamespace(variant)
    emitter_flags = ns.EmitterFlags
    # Scalar variants trace one ray per call with Python control flow: there a
    # miss has no shape, and si.bsdf() / si.emitter() must not be called on it.
    scalar = not dr.is_jit_v(ns.Float)

    class UnshadowedIntegrator(ns.SamplingIntegrator):
        """Direct light without visibility; see the module docstring."""

        def __init__(self, props):
            ns.SamplingIntegrator.__init__(self, props)
            # A typed default: Mitsuba itself refuses a non-boolean value.
            self.hide = bool(props.get("hide_emitters", True))

        def sample(self, scene, sampler, ray, medium=None, active=True):
            ctx = ns.BSDFContext()
            si = scene.ray_intersect(ray, active)
            hit = active & si.is_valid()
            result = ns.Spectrum(0.0)
            valid = hit
            if not self.hide and scene.environment() is not None:
                valid = ns.Bool(active)

            if not self.hide:
                # For a miss, si.emitter() is the environment (as in Mitsuba's path).
                seen = si.emitter(scene, active)
                if not scalar or seen is not None:
                    result += seen.eval(si, active)
            if scalar and not hit:
                return result, valid, []
            bsdf = si.bsdf(ray)

            infinite = []
            for emitter in scene.emitters():
                flags = emitter.flags()
                if flags & int(emitter_flags.Infinite) and not flags & int(emitter_flags.Delta):
                    infinite.append(emitter)
                    continue
                # Delta lights ignore the 2D sample; area lights use it.
                sample2 = ns.Point2f(0.5, 0.5) if flags & int(emitter_flags.Delta) else sampler.next_2d(hit)
                ds, weight = emitter.sample_direction(si, sample2, hit)
                f = bsdf.eval(ctx, si, si.to_local(ds.d), hit)
                contribution = f * weight
                # I/d^2 is singular for a light exactly on the surface: drop
                # such samples rather than put Inf/NaN (0 * Inf) into the image.
                ok = hit & (ds.pdf > 0.0) & dr.all(dr.isfinite(contribution))
                result += dr.select(ok, contribution, 0.0)

            if infinite:
                bs, weight = bsdf.sample(ctx, si, sampler.next_1d(hit), sampler.next_2d(hit), hit)
                si_env = dr.zeros(ns.SurfaceInteraction3f)
                si_env.wi = -si.to_world(bs.wo)
                si_env.wavelengths = si.wavelengths
                for emitter in infinite:
                    radiance = emitter.eval(si_env, hit)
                    result += dr.select(hit & (bs.pdf > 0.0), weight * radiance, 0.0)

            return result, valid, []

        def aov_names(self):
            return []

        def to_string(self):
            return f"UnshadowedIntegrator[hide_emitters={self.hide}]"

    return {UNSHADOWED: UnshadowedIntegrator}


def register_integrators(mi) -> None:
    """Register ``unshadowed`` for the current variant of ``mi``. Idempotent."""
    variant = mi.variant()
    if variant is None:
        raise RuntimeError(
            "register_integrators: no Mitsuba variant is set; use reference.variant.import_mitsuba() first"
        )
    ns = VariantNamespace(variant)
    for name, cls in integrator_classes(variant).items():
        ns.register_integrator(name, plugin_factory(cls))
