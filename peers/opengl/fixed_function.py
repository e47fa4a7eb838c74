"""Fixed-function pipeline: our model as GL 1.x lighting state (GL 2.1 spec, section 2.14.1).

``glShadeModel`` GL_FLAT / GL_SMOOTH, one GL_LIGHTi per light, linear fog for depth cueing. It
matches our model for ``shading`` "flat" (``flat_at`` "first" or "last": ``glProvokingVertex``; GL
lights the provoking vertex with its own normal, exactly as our flat "first"/"last") and "gouraud"
(colours interpolated perspective-correctly, our ``interpolation = "perspective"``), with
classic-normalised Blinn materials (GL has N.H only), shininess and spot exponents <= 128, at most
GL_MAX_LIGHTS = 8 lights, unclamped attenuation, Warn spots, and depth cueing with s_front = 1,
s_back = 0 (GL's linear fog). A cosine-lobe point light (an area light sample) is a GL spot with
exponent 1 and cutoff 90 degrees, which is the same function. :func:`fixed_function_limits` lists
what stops a scene from using it.
"""

from __future__ import annotations

import numpy as np

from localillum.database import MaterialTable
from localillum.lights import expand_lights
from localillum.scene import Light, Scene
from localillum.settings import RenderSettings

from .context import GL, Context

__all__ = [
    "GL_MAX_EXPONENT",
    "GL_MAX_LIGHTS",
    "fixed_function_limits",
    "set_fixed_state",
    "set_fog",
    "set_lights",
    "set_material",
]

#: GL 1.x guarantees (and Mesa provides) exactly 8 fixed-function lights.
GL_MAX_LIGHTS = 8
#: Fixed-function limit of GL_SHININESS and GL_SPOT_EXPONENT.
GL_MAX_EXPONENT = 128.0


def fixed_function_limits(
    scene: Scene, settings: RenderSettings, lights: tuple[Light, ...] | None = None
) -> tuple[str, ...]:
    """Reasons why GL fixed function cannot reproduce our model for this scene (empty if it can).

    Each reason names the scene key or setting and what fixed function lacks. Mesa's
    shininess-0 quirk ((n.l)^(n.l) instead of 1 with attenuated or spot lights) is listed too,
    as "quirk:", so that "auto" avoids it; ``pipeline="fixed"`` still renders it.
    """
    lights = expand_lights(scene, settings) if lights is None else lights
    reasons = []
    if settings.shading == "phong":
        reasons.append("settings.shading = 'phong': per-pixel lighting needs GLSL")
    if settings.shading == "flat" and settings.flat_at == "centroid":
        reasons.append(
            "settings.flat_at = 'centroid': GL flat shading lights the provoking "
            "vertex (use 'first' or 'last')"
        )
    if settings.shading == "gouraud" and settings.interpolation == "screen":
        reasons.append("settings.interpolation = 'screen': GL interpolates colours perspective-correctly")
    if len(lights) > GL_MAX_LIGHTS:
        reasons.append(
            f"{len(lights)} lights (after expanding area lights) > GL_MAX_LIGHTS = {GL_MAX_LIGHTS}"
        )
    for index, light in enumerate(lights):
        where = f"light {index} ({light.kind})"
        if light.kind in ("point", "spot") and light.clamp:
            reasons.append(f"{where}: clamp = true: GL attenuation is not clamped to 1")
        if light.kind == "spot" and light.falloff == "linear":
            reasons.append(f"{where}: falloff = 'linear' (Mitsuba's) has no GL equivalent")
        if light.kind == "spot" and light.exponent > GL_MAX_EXPONENT:
            reasons.append(f"{where}: exponent {light.exponent} > GL's maximum {GL_MAX_EXPONENT:g}")
        if light.kind == "spot" and light.normal is not None:
            reasons.append(f"{where}: a spot with an emission lobe needs two GL spot factors")
    for name, material in scene.materials.items():
        if not np.any(material.k_s):
            continue
        where = f"materials.{name}"
        if material.specular != "blinn":
            reasons.append(f"{where}.specular = 'phong': GL fixed function has N.H (blinn) only")
        if material.normalization != "classic":
            reasons.append(f"{where}.normalization = 'physical': GL has the classic lobe only")
        if material.shininess > GL_MAX_EXPONENT:
            reasons.append(f"{where}.shininess {material.shininess} > GL's maximum {GL_MAX_EXPONENT:g}")
        if material.shininess == 0.0 and any(l.kind != "directional" for l in lights):
            reasons.append(
                f"quirk: {where}.shininess = 0 with a point/spot light: Mesa gives (n.l)^(n.l) instead of 1"
            )
    two_sided = [name for name, m in scene.materials.items() if m.two_sided]
    if any(light.kind == "area" for light in scene.lights) and (not settings.culling or two_sided):
        reasons.append(
            "area-light emitters with culling off or two-sided materials: GL_EMISSION lights back "
            "faces too, the emitter emits from its front only"
        )
    cue = scene.depth_cue
    if cue is not None and (cue.s_front != 1.0 or cue.s_back != 0.0):
        reasons.append(
            f"depth_cue.s_front/s_back = {cue.s_front}/{cue.s_back}: GL linear fog "
            "is 1 at the front and 0 at the back"
        )
    return tuple(reasons)


def set_fixed_state(
    context: Context, scene: Scene, settings: RenderSettings, lights: tuple[Light, ...], view: np.ndarray
) -> None:
    """Fixed-function lighting, shading and fog state for one frame (no program bound).

    view: (4, 4) float64 view_from_world; lights are specified in eye space with it.
    """
    GL.glUseProgram(0)
    set_lights(lights, view)
    GL.glEnable(GL.GL_LIGHTING)
    GL.glDisable(GL.GL_NORMALIZE)  # unit normals and a rigid modelview stay unit
    ambient = (*(float(a) for a in scene.ambient), 1.0)
    GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, ambient)
    GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(settings.local_viewer))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL, GL.GL_SINGLE_COLOR)
    GL.glDisable(GL.GL_COLOR_MATERIAL)
    GL.glShadeModel(GL.GL_FLAT if settings.shading == "flat" else GL.GL_SMOOTH)
    context.glProvokingVertex(
        GL.GL_FIRST_VERTEX_CONVENTION if settings.flat_at == "first" else GL.GL_LAST_VERTEX_CONVENTION
    )
    set_fog(scene)


def set_lights(lights: tuple[Light, ...], view: np.ndarray) -> None:
    """GL_LIGHTi from our lights, specified with an identity modelview (eye-space values)."""
    rotation = view[:3, :3]
    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadIdentity()
    for i in range(GL_MAX_LIGHTS):
        GL.glDisable(GL.GL_LIGHT0 + i)
    for i, light in enumerate(lights):
        gl_light = GL.GL_LIGHT0 + i
        GL.glEnable(gl_light)
        colour = (*(float(c) for c in light.intensity), 1.0)
        GL.glLightfv(gl_light, GL.GL_AMBIENT, (0.0, 0.0, 0.0, 1.0))
        GL.glLightfv(gl_light, GL.GL_DIFFUSE, colour)
        GL.glLightfv(gl_light, GL.GL_SPECULAR, colour)
        spot_cutoff, spot_exponent, spot_axis = 180.0, 0.0, (0.0, 0.0, -1.0)
        if light.kind == "directional":
            direction = np.asarray(light.direction, dtype=np.float64)
            toward = rotation @ (-direction / np.linalg.norm(direction))
            GL.glLightfv(gl_light, GL.GL_POSITION, (*toward, 0.0))
            c1, c2, c3 = 1.0, 0.0, 0.0
        else:
            position = rotation @ light.position + view[:3, 3]
            GL.glLightfv(gl_light, GL.GL_POSITION, (*position, 1.0))
            c1, c2, c3 = light.attenuation
            if light.kind == "spot" and light.cutoff < 180.0:
                spot_cutoff, spot_exponent = light.cutoff, light.exponent
                spot_axis = tuple(rotation @ light.direction)
            elif light.normal is not None:
                # Cosine lobe max(0, n_e . (-l)) = Warn spot, exponent 1, cutoff 90 degrees.
                spot_cutoff, spot_exponent = 90.0, 1.0
                spot_axis = tuple(rotation @ light.normal)
        GL.glLightf(gl_light, GL.GL_CONSTANT_ATTENUATION, float(c1))
        GL.glLightf(gl_light, GL.GL_LINEAR_ATTENUATION, float(c2))
        GL.glLightf(gl_light, GL.GL_QUADRATIC_ATTENUATION, float(c3))
        GL.glLightfv(gl_light, GL.GL_SPOT_DIRECTION, tuple(float(a) for a in spot_axis))
        GL.glLightf(gl_light, GL.GL_SPOT_EXPONENT, float(spot_exponent))
        GL.glLightf(gl_light, GL.GL_SPOT_CUTOFF, float(spot_cutoff))


def set_fog(scene: Scene) -> None:
    """GL linear fog for ``scene.depth_cue`` (s_front = 1, s_back = 0), or fog off."""
    cue = scene.depth_cue
    if cue is None:
        GL.glDisable(GL.GL_FOG)
        return
    GL.glEnable(GL.GL_FOG)
    GL.glFogi(GL.GL_FOG_MODE, GL.GL_LINEAR)
    GL.glFogf(GL.GL_FOG_START, float(cue.front))
    GL.glFogf(GL.GL_FOG_END, float(cue.back))
    GL.glFogfv(GL.GL_FOG_COLOR, (*(float(c) for c in cue.colour), 1.0))
    # Fog coordinate = |z_eye| = our view depth (NV_fog_distance's default, set explicitly).
    GL.glFogi(GL.GL_FOG_COORDINATE_SOURCE, GL.GL_FRAGMENT_DEPTH)
    # lazy: PyOpenGL is optional (see ``context``) and this module must import without it.
    from OpenGL.GL.NV.fog_distance import GL_EYE_PLANE_ABSOLUTE_NV, GL_FOG_DISTANCE_MODE_NV

    GL.glFogi(GL_FOG_DISTANCE_MODE_NV, GL_EYE_PLANE_ABSOLUTE_NV)
    GL.glHint(GL.GL_FOG_HINT, GL.GL_NICEST)


def set_material(materials: MaterialTable, m: int) -> None:
    """GL material ``m`` on both faces; two-sided lighting as the material asks."""
    face = GL.GL_FRONT_AND_BACK
    GL.glMaterialfv(face, GL.GL_AMBIENT, (*materials.k_a[m].astype(float), 1.0))
    GL.glMaterialfv(face, GL.GL_DIFFUSE, (*materials.k_d[m].astype(float), 1.0))
    GL.glMaterialfv(face, GL.GL_SPECULAR, (*materials.k_s[m].astype(float), 1.0))
    emission = materials.emission[m] if materials.emission is not None else np.zeros(3)
    GL.glMaterialfv(face, GL.GL_EMISSION, (*np.asarray(emission, dtype=float), 1.0))
    shininess = float(materials.shininess[m]) if np.any(materials.k_s[m]) else 0.0
    GL.glMaterialf(face, GL.GL_SHININESS, min(shininess, GL_MAX_EXPONENT))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(bool(materials.two_sided[m])))
