"""One entry point that registers every localillum Mitsuba plugin for a variant."""

from __future__ import annotations

from reference.bsdfs import register_bsdfs
from reference.emitters import register_emitters
from reference.integrators import register_integrators

__all__ = ["register_plugins"]


def register_plugins(mi) -> None:
    """Register every localillum Mitsuba plugin for ``mi``'s current variant.

    Idempotent. Registers the BSDFs ``localillum_phong`` and ``localillum_blinn``
    (``reference.bsdfs``), the emitter ``localillum_warn_spot`` (``reference.emitters``) and the
    integrator ``unshadowed`` (``reference.integrators``).
    """
    register_bsdfs(mi)
    register_emitters(mi)
    register_integrators(mi)
