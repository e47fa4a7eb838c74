"""Python emitter plugins of the reference: the Warn spot light ``localillum_warn_spot``.

Mitsuba's own ``spot`` has a linear falloff between ``beam_width`` and ``cutoff_angle``; the
empirical model's Warn spot has I(theta) = I cos^n(theta) inside the cutoff, which this plugin
provides exactly (``reference.translate`` maps a ``falloff = "warn"`` spot to it). Register it
with :func:`register_emitters` or ``reference.register_plugins`` (every project plugin).
Importing this module does not import Mitsuba.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from reference.variant import VariantNamespace, plugin_factory

__all__ = ["WARN_SPOT", "emitter_classes", "register_emitters"]

#: Plugin name of the Warn spot emitter.
WARN_SPOT = "localillum_warn_spot"


@functools.cache
def emitter_classes(variant: str) -> dict[str, type]:
    """The emitter plugin classes of ``variant`` by plugin name (built once per variant)."""
    import drjit as dr  # lazy: Mitsuba/Dr.Jit are optional and load only when a plugin is needed

    ns = VariantNamespace(variant)

    class WarnSpot(ns.Emitter):
        """Warn spot light: I(theta) = I cos^n(theta) inside the cutoff half-angle, 0 outside.

        theta is the angle to the spot axis (+z of ``to_world``, which must be rigid). A delta
        position emitter like Mitsuba's ``spot``; only the direct-lighting interface is
        implemented (``sample_direction``/``eval_direction``), which is what ``path`` and
        ``unshadowed`` use; light tracing (``sample_ray``) is not supported.
        Parameters: ``to_world``, ``intensity`` (RGB, W/sr on the axis), ``cutoff_angle``
        (degrees, half-angle, default 20), ``exponent`` (n >= 0, default 0).
        """

        def __init__(self, props):
            ns.Emitter.__init__(self, props)
            self.m_flags = ns.EmitterFlags.DeltaPosition
            to_world = props.get("to_world", ns.ScalarTransform4f())
            matrix = np.array(to_world.matrix, dtype=np.float64)
            axis = matrix[:3, 2] / np.linalg.norm(matrix[:3, 2])
            self._position = matrix[:3, 3].copy()
            self._axis = axis
            self.position = ns.Point3f(*(float(c) for c in self._position))
            self.axis = ns.Vector3f(*(float(c) for c in axis))
            value = props.get("intensity", 1.0)
            rgb = (float(value),) * 3 if isinstance(value, (int, float)) else tuple(float(c) for c in value)
            self._rgb = rgb
            self.intensity = ns.Color3f(*rgb)
            self._cutoff = float(props.get("cutoff_angle", 20.0))
            self._exponent = float(props.get("exponent", 0.0))
            if not 0.0 < self._cutoff <= 90.0 or self._exponent < 0.0:
                raise ValueError(
                    f"{WARN_SPOT}: expected 0 < cutoff_angle <= 90 and exponent >= 0, "
                    f"got {self._cutoff}, {self._exponent}"
                )
            self.cos_cutoff = ns.Float(math.cos(math.radians(self._cutoff)))
            self.exponent = ns.Float(self._exponent)

        def _falloff(self, cos_theta):
            # n = 0 gives 1 inside the cone (GL's pow(x, 0) = 1), as the rasterizer.
            inside = cos_theta >= self.cos_cutoff
            value = dr.power(dr.maximum(cos_theta, 0.0), self.exponent)
            if self._exponent == 0.0:
                value = ns.Float(1.0)
            return dr.select(inside, value, 0.0)

        def sample_direction(self, it, sample, active=True):
            ds = dr.zeros(ns.DirectionSample3f)
            to_light = self.position - it.p
            dist2 = dr.squared_norm(to_light)
            dist = dr.sqrt(dist2)
            ds.p = self.position
            ds.d = to_light / dist
            ds.dist = dist
            ds.pdf = 1.0
            ds.delta = True
            ds.time = it.time
            ds.emitter = ns.EmitterPtr(self)
            weight = self.intensity * self._falloff(-dr.dot(ds.d, self.axis)) / dist2
            return ds, dr.select(active & (dist2 > 0.0), weight, 0.0)

        def pdf_direction(self, it, ds, active=True):
            return ns.Float(0.0)

        def eval_direction(self, it, ds, active=True):
            to_light = self.position - it.p
            dist2 = dr.squared_norm(to_light)
            cos_theta = -dr.dot(to_light, self.axis) / dr.sqrt(dist2)
            return dr.select(active, self.intensity * self._falloff(cos_theta) / dist2, 0.0)

        def eval(self, si, active=True):
            return ns.Color3f(0.0)

        def sample_ray(self, time, sample1, sample2, sample3, active=True):
            raise NotImplementedError(f"{WARN_SPOT}: light tracing (sample_ray) is not supported")

        def sample_position(self, time, sample, active=True):
            raise NotImplementedError(f"{WARN_SPOT}: sample_position is not supported")

        def bbox(self):
            return ns.ScalarBoundingBox3f(ns.ScalarPoint3f(*(float(c) for c in self._position)))

        def traverse(self, callback):
            callback.put("intensity", self.intensity, ns.ParamFlags.NonDifferentiable)

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return (
                f"WarnSpot[position={self._position.tolist()}, axis={self._axis.tolist()}, "
                f"intensity={self._rgb}, cutoff_angle={self._cutoff}, exponent={self._exponent}]"
            )

    return {WARN_SPOT: WarnSpot}


def register_emitters(mi) -> None:
    """Register ``localillum_warn_spot`` for the current variant of ``mi``. Idempotent."""
    variant = mi.variant()
    if variant is None:
        raise RuntimeError("register_emitters: no Mitsuba variant is set")
    ns = VariantNamespace(variant)
    for name, cls in emitter_classes(variant).items():
        ns.register_emitter(name, plugin_factory(cls))
