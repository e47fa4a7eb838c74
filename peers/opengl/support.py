"""What GL cannot draw exactly as ``localillum.render`` does: :func:`unsupported_reason`.

A cheap predicate (no GL context, no rendering): callers skip a configuration before they pay
for anything. ``render_opengl`` raises :class:`~peers.opengl.GLUnsupported` with the same text.
"""

from __future__ import annotations

from localillum.environment import mirror_shapes
from localillum.scene import LIGHTING_MODES, Scene
from localillum.settings import RenderSettings

__all__ = ["unsupported_reason"]


def unsupported_reason(scene: Scene, settings: RenderSettings) -> str | None:
    """Why GL cannot render ``scene`` with ``settings`` exactly as the NumPy raster, or None."""
    if settings.interpolation == "scanline":
        return (
            "settings.interpolation = 'scanline': the lecture's scan-line mode interpolates whole quads "
            "edge-then-span over their four corners; GL rasterizes triangles and interpolates "
            "their three corners only"
        )
    baked = [name for name, m in scene.materials.items() if m.lighting == LIGHTING_MODES[2]]
    if baked:
        return (
            f"materials {', '.join(baked)}: lighting = 'baked' (optimisation 1) bakes vertex colours "
            "inside the NumPy frame; pass precomputed static lighting (static=) instead"
        )
    if settings.one_sided_lighting:
        return "settings.one_sided_lighting: not implemented on GL (optimisation 6 changes the image)"
    two_sided = [name for name, m in scene.materials.items() if m.two_sided]
    if settings.shadows == "map" and settings.shading == "gouraud" and two_sided:
        return (
            f"shadows = 'map' with Gouraud and two-sided materials ({', '.join(two_sided)}): the back "
            "corners' shadow lookups use each face's own plane, which a shared GL vertex cannot carry"
        )
    if settings.environment_maps and mirror_shapes(scene) and settings.indirect != "none":
        return (
            "mirrors with radiosity: the environment maps need the radiosity of the scene without "
            "its mirrors (a second solution)"
        )
    cue = scene.depth_cue
    if cue is not None and cue.power is None and not cue.back > cue.front:
        return f"depth_cue: back ({cue.back}) must exceed front ({cue.front})"
    if any(light.kind == "spot" and light.falloff not in ("warn", "linear") for light in scene.lights):
        return "a spot light's falloff is neither 'warn' nor 'linear'"
    return None
