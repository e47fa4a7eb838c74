"""Mitsuba 3 path-tracing references for the localillum scenes.

Importing this package (or any of its modules) does not import Mitsuba: call
``reference.variant.import_mitsuba()`` to get the ``mitsuba`` module with a working variant, then
``reference.register_plugins(mi)`` (``reference.plugins``) to register the project's plugins
(BSDFs, the Warn-spot emitter, the ``unshadowed`` integrator) for that variant.

Modules: ``variant`` (choosing a working Mitsuba variant), ``bsdfs`` / ``emitters`` /
``integrators`` (the Python plugins), ``plugins`` (registering them all), ``mapping`` (the record
of what a translation represents exactly), ``translate`` (scene -> Mitsuba scene), ``result``
(the :class:`~reference.result.Reference` image with its noise), ``cache`` (references on disk),
``render`` (rendering references and geometry AOVs).
"""

from __future__ import annotations

from reference.api import RUNGS, render
from reference.plugins import register_plugins
from reference.result import Reference

__all__ = ["RUNGS", "Reference", "register_plugins", "render"]
