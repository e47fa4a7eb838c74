"""OpenGL peer: our scenes rendered by Mesa (OSMesa + llvmpipe) from the rasterizer's own arrays.

The classic local illumination model is what OpenGL's fixed-function pipeline implements, so GL is
both an independent check of ``localillum.render`` and its speed peer. :func:`render_opengl` draws
exactly the arrays the rasterizer draws: ``localillum.database.build_world`` (positions, vertex
normals, faces, materials), ``localillum.camera.view_from_world`` / ``clip_from_view``,
``localillum.lights.expand_lights`` and ``scene.ambient``.

Two pipelines (``pipeline=`` argument; ``"auto"`` takes fixed function wherever it can):

* ``"fixed"``: GL 1.x fixed-function lighting (GL 2.1 spec, section 2.14.1), ``glShadeModel``
  GL_FLAT / GL_SMOOTH, one GL_LIGHTi per light, linear fog for depth cueing. It matches our
  model for ``shading`` "flat" (``flat_at`` "first" or "last": ``glProvokingVertex``; GL lights the
  provoking vertex with its own normal, exactly as our flat "first"/"last") and "gouraud"
  (colours interpolated perspective-correctly, our ``interpolation = "perspective"``), with
  classic-normalised Blinn materials (GL has N.H only), shininess and spot exponents <= 128, at
  most GL_MAX_LIGHTS = 8 lights, unclamped attenuation, Warn spots, and depth cueing with
  s_front = 1, s_back = 0 (GL's linear fog). A cosine-lobe point light (an area light sample) is a
  GL spot with exponent 1 and cutoff 90 degrees, which is the same function.
  :func:`fixed_function_limits` lists what stops a scene from using it.
* ``"glsl"``: a GLSL 3.30 (compatibility) program that implements our whole illumination model
  (``localillum.illumination``): R.V and N.H, classic and physical normalisation, clamped
  attenuation, both spot falloffs, cosine lobes, any number of lights (a uniform array, up to the
  uniform budget: ~680 lights on llvmpipe), depth cueing with any s_front / s_back, two-sided
  lighting, screen-linear interpolation. Phong shading lights per fragment; Gouraud lights per
  vertex; flat lights once per face at ``flat_at`` (the centroid with the geometric face normal,
  or a corner with its vertex normal), passed as per-corner attributes of a triangle soup. The
  source is generated per light structure and material model (values stay uniforms): llvmpipe
  executes both sides of a branch, so a generic shader was 2.4x slower at 1080p.

Output: an RGBA32F framebuffer object (the default OSMesa buffer clamps to [0, 1]) with colour
clamping off, read back as float32 and flipped to our row order (GL rows come bottom-up). A second
pass over the same geometry (``ftransform()``, invariant with fixed function) writes
``gl_PrimitiveID`` and the eye depth -z_eye into a second float attachment, giving the triangle id
and view depth buffers. Depth testing uses a reversed-Z float depth buffer (``glClipControl``
zero-to-one, depth 1 at near, GL_GREATER), which keeps float32 depth precision far from the camera.

What cross-validation against ``localillum.render`` found (``tests/test_peer_opengl.py``):

* Interior pixels agree to <= 2e-5 (float32 rounding in GL; most scenes <= 2e-6) for flat,
  Gouraud and Phong, fixed function and GLSL. GL's Gouraud interpolation equals exact
  ray-plane barycentrics to 1e-6, i.e. perspective-correct: our ``interpolation="perspective"``.
* Triangle ids agree except for about one pixel per image whose centre lies within rounding of a
  shared edge (both use a top-left rule on positions snapped to 1/256 px; ours snaps float64, Mesa
  float32 positions).
* Screen-linear interpolation of triangles that cross the near plane follows two conventions:
  ours is screen-linear across the clipped polygon, with the 3D clip point's attributes at the
  new vertices; GL's ``noperspective`` is screen-linear across the whole projected triangle. The
  peer implements GL's (as a*w / w interpolated perspective-correctly, because the
  ``noperspective`` qualifier gives NaN on triangles Mesa 22.3.6 clips); elsewhere both agree.
* Mesa quirk: with shininess 0 and a point/spot light whose attenuation is not exactly 1,
  fixed function gives (n.h)^0 != 1 (up to 0.23 off for k_s I_p = 1); "auto" uses GLSL then.

``PYOPENGL_PLATFORM`` is set to ``osmesa`` before PyOpenGL is imported unless the user set it;
if PyOpenGL was already imported for another platform, OSMesa cannot be used in this process.
"""

from __future__ import annotations

import ctypes
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

try:  # PyOpenGL raises ImportError, AttributeError or its own errors when libOSMesa is missing.
    from OpenGL import GL, osmesa
    _IMPORT_ERROR: str | None = None
except Exception as _error:  # noqa: BLE001 - any failure means "no OpenGL here"
    GL = osmesa = None
    _IMPORT_ERROR = f"PyOpenGL with the OSMesa platform cannot be imported: {_error!r}"

from localillum.camera import clip_from_view, view_from_world
from localillum.database import WorldGeometry, build_world, face_normals
from localillum.lights import expand_lights
from localillum.scene import Light, Scene
from localillum.settings import RenderSettings

__all__ = ["GLImage", "GLUnavailable", "GLUnsupported", "PIPELINES", "render_opengl",
           "fixed_function_limits", "unavailable_reason", "gl_info", "GL_MAX_LIGHTS"]

#: GL 1.x guarantees (and Mesa provides) exactly 8 fixed-function lights.
GL_MAX_LIGHTS = 8
#: Fixed-function limit of GL_SHININESS and GL_SPOT_EXPONENT.
GL_MAX_EXPONENT = 128.0
#: vec4 uniforms per light in the GLSL program (see ``_light_uniforms``).
_VEC4_PER_LIGHT = 6


class GLUnavailable(ImportError):
    """PyOpenGL or libOSMesa cannot be loaded in this process."""


class GLUnsupported(ValueError):
    """The requested pipeline cannot reproduce this scene/settings combination."""


@dataclass(frozen=True)
class GLImage:
    """A frame rendered by OpenGL (H x W pixels, row 0 at the top, like ``localillum.Image``).

    radiance: (H, W, 3) float32 linear RGB radiance; background where empty.
    depth: (H, W) float32 view depth d = -z_eye [scene units] (interpolated eye z), +inf where
        empty.
    face: (H, W) int32 index into ``build_world(scene, settings).faces`` from
        ``gl_PrimitiveID``, -1 where empty.
    pipeline: "fixed" or "glsl", the pipeline that produced ``radiance``.
    timings: seconds: "context" (creation, 0 when cached), "compile" (GLSL, 0 when cached),
        "upload" (world build, VBOs, state), "draw" (clear + draw calls + glFinish, median over
        the timed repeats), "readback" (glReadPixels + row flip, median), "aux" (id/depth pass
        and its readback), "draw_runs" (tuple of every timed draw).
    renderer: GL_RENDERER string (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    """

    radiance: np.ndarray
    depth: np.ndarray
    face: np.ndarray
    pipeline: str
    timings: dict = field(default_factory=dict, compare=False, repr=False)
    renderer: str = ""


def unavailable_reason() -> str | None:
    """Why OpenGL cannot run here (None when PyOpenGL and libOSMesa load)."""
    if _IMPORT_ERROR is not None:
        return _IMPORT_ERROR
    if os.environ.get("PYOPENGL_PLATFORM") != "osmesa":
        return (f"PYOPENGL_PLATFORM is {os.environ.get('PYOPENGL_PLATFORM')!r}; the OpenGL peer "
                "needs 'osmesa' (set before PyOpenGL is first imported)")
    from OpenGL import platform

    # bool() of PyOpenGL's OSMesa wrappers is False even when they work: ask the library.
    if "osmesa" not in type(platform.PLATFORM).__name__.lower():
        return (f"PyOpenGL was imported for another platform ({type(platform.PLATFORM).__name__}) "
                "before peers.opengl set PYOPENGL_PLATFORM=osmesa")
    library = getattr(platform.PLATFORM, "GL", None)
    if library is None or not hasattr(library, "OSMesaCreateContextAttribs"):
        return "libOSMesa was not found (Debian: apt-get install libosmesa6)"
    return None


# --------------------------------------------------------------------------------------------
# Context and framebuffer: created once per process (a GL context is process state; creating one
# costs ~10 ms and llvmpipe's shader cache lives in it), framebuffers cached by size.
# --------------------------------------------------------------------------------------------


class _Context:
    def __init__(self) -> None:
        reason = unavailable_reason()
        if reason:
            raise GLUnavailable(reason)
        attributes = [osmesa.OSMESA_FORMAT, osmesa.OSMESA_RGBA, osmesa.OSMESA_DEPTH_BITS, 0,
                      osmesa.OSMESA_PROFILE, osmesa.OSMESA_COMPAT_PROFILE,
                      osmesa.OSMESA_CONTEXT_MAJOR_VERSION, 3,
                      osmesa.OSMESA_CONTEXT_MINOR_VERSION, 3, 0]
        self.handle = osmesa.OSMesaCreateContextAttribs(attributes, None)
        if not self.handle:
            raise GLUnavailable("OSMesaCreateContextAttribs failed (need a GL >= 3.3 "
                                "compatibility profile)")
        # The window-system buffer is never drawn to (we render into FBOs) but must exist.
        self._buffer = (GL.GLubyte * 16)()
        if not osmesa.OSMesaMakeCurrent(self.handle, self._buffer, GL.GL_UNSIGNED_BYTE, 2, 2):
            raise GLUnavailable("OSMesaMakeCurrent failed")
        # Extension entry points resolve only once a context is current.
        from OpenGL.GL.ARB.clip_control import glClipControl
        from OpenGL.GL.ARB.provoking_vertex import glProvokingVertex

        self.glClipControl = glClipControl
        self.glProvokingVertex = glProvokingVertex
        self.renderer = GL.glGetString(GL.GL_RENDERER).decode()
        self.version = GL.glGetString(GL.GL_VERSION).decode()
        self.max_uniform_vec4 = min(int(GL.glGetIntegerv(GL.GL_MAX_VERTEX_UNIFORM_COMPONENTS)),
                                    int(GL.glGetIntegerv(GL.GL_MAX_FRAGMENT_UNIFORM_COMPONENTS))) // 4
        self.framebuffers: dict[tuple[int, int], _Framebuffer] = {}
        self.programs: dict[str, int] = {}

    def make_current(self) -> None:
        osmesa.OSMesaMakeCurrent(self.handle, self._buffer, GL.GL_UNSIGNED_BYTE, 2, 2)

    def framebuffer(self, width: int, height: int) -> "_Framebuffer":
        key = (width, height)
        if key not in self.framebuffers:
            # Keep one size: a 4K float framebuffer pair holds ~270 MB.
            for old in self.framebuffers.values():
                old.delete()
            self.framebuffers = {key: _Framebuffer(width, height)}
        return self.framebuffers[key]

    def program(self, vertex: str, fragment: str) -> int:
        key = vertex + "\0" + fragment
        if key not in self.programs:
            self.programs[key] = _link(vertex, fragment)
        return self.programs[key]


class _Framebuffer:
    """RGBA32F colour (attachment 0), RGBA32F id/depth (attachment 1), 32F depth."""

    def __init__(self, width: int, height: int) -> None:
        limit = int(GL.glGetIntegerv(GL.GL_MAX_RENDERBUFFER_SIZE))
        if width > limit or height > limit:
            raise GLUnsupported(f"image {width}x{height} exceeds GL_MAX_RENDERBUFFER_SIZE {limit}")
        self.width, self.height = width, height
        self.fbo = int(GL.glGenFramebuffers(1))
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        self.renderbuffers = [int(b) for b in GL.glGenRenderbuffers(3)]
        formats = [(GL.GL_RGBA32F, GL.GL_COLOR_ATTACHMENT0), (GL.GL_RGBA32F, GL.GL_COLOR_ATTACHMENT1),
                   (GL.GL_DEPTH_COMPONENT32F, GL.GL_DEPTH_ATTACHMENT)]
        for buffer, (internal, attachment) in zip(self.renderbuffers, formats):
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, buffer)
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, internal, width, height)
            GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, attachment, GL.GL_RENDERBUFFER, buffer)
        status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
        if status != GL.GL_FRAMEBUFFER_COMPLETE:
            raise GLUnavailable(f"float framebuffer incomplete (status 0x{int(status):x})")
        self.rgba = np.empty((height, width, 4), dtype=np.float32)
        self.aux = np.empty((height, width, 4), dtype=np.float32)

    def delete(self) -> None:
        GL.glDeleteFramebuffers(1, [self.fbo])
        GL.glDeleteRenderbuffers(3, self.renderbuffers)


_CONTEXT: list[_Context] = []  # the process's one OSMesa context (see the section comment)


def _context() -> _Context:
    if not _CONTEXT:
        _CONTEXT.append(_Context())
    context = _CONTEXT[0]
    context.make_current()
    return context


def gl_info() -> dict[str, str]:
    """Renderer and version strings of the OSMesa context (creates it on first use)."""
    context = _context()
    return {"renderer": context.renderer, "version": context.version}


def _text(log) -> str:
    return log.decode(errors="replace") if isinstance(log, bytes) else str(log)


def _compile(kind: int, source: str) -> int:
    shader = GL.glCreateShader(kind)
    GL.glShaderSource(shader, source)
    GL.glCompileShader(shader)
    if not GL.glGetShaderiv(shader, GL.GL_COMPILE_STATUS):
        raise RuntimeError(f"GLSL compile error: {_text(GL.glGetShaderInfoLog(shader))}")
    return shader


def _link(vertex: str, fragment: str) -> int:
    program = GL.glCreateProgram()
    shaders = [_compile(GL.GL_VERTEX_SHADER, vertex), _compile(GL.GL_FRAGMENT_SHADER, fragment)]
    for shader in shaders:
        GL.glAttachShader(program, shader)
    GL.glBindAttribLocation(program, 6, "a_lit_p")
    GL.glLinkProgram(program)
    if not GL.glGetProgramiv(program, GL.GL_LINK_STATUS):
        raise RuntimeError(f"GLSL link error: {_text(GL.glGetProgramInfoLog(program))}")
    for shader in shaders:
        GL.glDeleteShader(shader)
    return int(program)


# --------------------------------------------------------------------------------------------
# What fixed function can express
# --------------------------------------------------------------------------------------------


def fixed_function_limits(scene: Scene, settings: RenderSettings,
                          lights: tuple[Light, ...] | None = None) -> tuple[str, ...]:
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
        reasons.append("settings.flat_at = 'centroid': GL flat shading lights the provoking "
                       "vertex (use 'first' or 'last')")
    if settings.shading == "gouraud" and settings.interpolation == "screen":
        reasons.append("settings.interpolation = 'screen': GL interpolates colours "
                       "perspective-correctly")
    if len(lights) > GL_MAX_LIGHTS:
        reasons.append(f"{len(lights)} lights (after expanding area lights) > GL_MAX_LIGHTS = "
                       f"{GL_MAX_LIGHTS}")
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
            reasons.append(f"{where}.shininess {material.shininess} > GL's maximum "
                           f"{GL_MAX_EXPONENT:g}")
        if material.shininess == 0.0 and any(l.kind != "directional" for l in lights):
            reasons.append(f"quirk: {where}.shininess = 0 with a point/spot light: Mesa gives "
                           "(n.l)^(n.l) instead of 1")
    cue = scene.depth_cue
    if cue is not None and (cue.s_front != 1.0 or cue.s_back != 0.0):
        reasons.append(f"depth_cue.s_front/s_back = {cue.s_front}/{cue.s_back}: GL linear fog "
                       "is 1 at the front and 0 at the back")
    return tuple(reasons)


# --------------------------------------------------------------------------------------------
# GLSL: our illumination model (``localillum.illumination``) in eye space
# --------------------------------------------------------------------------------------------

def _illuminate_source(lights: tuple[Light, ...], local_viewer: bool, specular: str | None,
                       physical: bool) -> str:
    """GLSL ``vec3 illuminate(vec3 p, vec3 n)``: our model, eye space, specialised at compile time.

    The light kinds, flags and the material's specular model are compiled in (llvmpipe runs
    both sides of every branch on a SIMD vector of pixels, so a generic shader pays for every
    feature of every light); all values stay uniforms (``u_lights``, see ``_light_uniforms``).
    specular: None (k_s = 0), "phong" (R.V) or "blinn" (N.H).
    """
    lines = [f"uniform vec4 u_lights[{_VEC4_PER_LIGHT * max(len(lights), 1)}];",
             "uniform vec3 u_ambient, u_k_a, u_k_d, u_k_s;",
             "uniform float u_shininess;",
             "// L = k_a I_a + sum f_att spot lobe I_p [k_d (n.l)^+ + specular]",
             "vec3 illuminate(vec3 p, vec3 n) {",
             "    vec3 v = " + ("normalize(-p);" if local_viewer else "vec3(0.0, 0.0, 1.0);"),
             "    vec3 L = u_k_a * u_ambient;",
             "    vec3 l; float w; float nl;"]
    if specular == "phong":
        lobe_base = "max(2.0 * nl * dot(n, v) - dot(l, v), 0.0)"
        factor = "(u_shininess + 2.0) / 2.0 * nl"
    else:
        lobe_base = "(length(l + v) < 1e-12 ? 0.0 : max(dot(n, l + v) / length(l + v), 0.0))"
        factor = "(u_shininess + 8.0) / 8.0 * nl"
    reflected = "u_k_d * nl"
    if specular is not None:
        lobe = f"(u_shininess == 0.0 ? 1.0 : pow({lobe_base}, u_shininess))"
        reflected += f" + u_k_s * ({lobe}{' * ' + factor if physical else ''})"
    for i, light in enumerate(lights):
        k = _VEC4_PER_LIGHT * i
        lines.append(f"    // light {i}: {light.kind}")
        if light.kind == "directional":
            lines += [f"    l = u_lights[{k}].xyz;", "    w = 1.0;"]
        else:
            lines += [f"    {{ vec3 to_light = u_lights[{k}].xyz - p;",
                      "      float d = length(to_light);",
                      "      l = d < 1e-12 ? vec3(0.0) : to_light / d;",
                      f"      w = 1.0 / max(dot(u_lights[{k + 2}].xyz, vec3(1.0, d, d * d)), 1e-30);"]
            if light.clamp:
                lines.append("      w = min(w, 1.0);")
            if light.kind == "spot" and light.cutoff < 180.0:
                lines.append(f"      float cos_theta = dot(-l, u_lights[{k + 3}].xyz);")
                if light.falloff == "warn":
                    power = (f" * pow(max(cos_theta, 0.0), u_lights[{k + 3}].w)"
                             if light.exponent != 0.0 else "")
                    lines.append(f"      w = cos_theta < u_lights[{k + 4}].x ? 0.0 : w{power};")
                else:
                    lines += [f"      vec4 cone = u_lights[{k + 4}];",
                              "      w *= cos_theta <= cone.x ? 0.0 : cos_theta >= cone.w ? 1.0 :",
                              "           clamp((cone.y - acos(clamp(cos_theta, -1.0, 1.0)))"
                              " / (cone.y - cone.z), 0.0, 1.0);"]
            if light.normal is not None:
                lines.append(f"      w *= max(dot(u_lights[{k + 5}].xyz, -l), 0.0);")
            lines.append("    }")
        lines += ["    nl = dot(n, l);",
                  f"    if (nl > 0.0) L += u_lights[{k + 1}].rgb * (w * ({reflected}));"]
    lines += ["    return L;", "}", ""]
    return "\n".join(lines)


_DEPTH_CUE = """
uniform bool u_cue;
uniform vec4 u_cue_planes;   // front, back, s_front, s_back
uniform vec3 u_cue_colour;
vec3 depth_cue(vec3 L, float depth) {
    if (!u_cue) return L;
    float t = clamp((depth - u_cue_planes.x) / (u_cue_planes.y - u_cue_planes.x), 0.0, 1.0);
    float s0 = u_cue_planes.z + (u_cue_planes.w - u_cue_planes.z) * t;
    return s0 * L + (1.0 - s0) * u_cue_colour;
}
"""

_HEADER = "#version 330 compatibility\n"

# Screen-linear interpolation (settings.interpolation = "screen"): GL interpolates a * w and w
# perspective-correctly; their ratio is linear in window space, also across clipped edges (GL's
# 'noperspective' semantics). The 'noperspective' qualifier itself yields NaN on triangles that
# Mesa's draw module clips (seen with llvmpipe 22.3.6), hence the ratio.
_SCREEN = """
#define SCREEN_LINEAR @SCREEN@
"""

_PHONG_VERTEX = _HEADER + _SCREEN + """
out vec3 v_p;
out vec3 v_n;
out float v_w;
out float v_depth;
void main() {
    vec4 p_eye = gl_ModelViewMatrix * gl_Vertex;
    gl_Position = ftransform();
    float k = SCREEN_LINEAR == 1 ? gl_Position.w : 1.0;
    v_p = k * p_eye.xyz;
    v_n = k * (gl_NormalMatrix * gl_Normal);
    v_w = k;
    v_depth = -p_eye.z;
}
"""

_PHONG_FRAGMENT = _HEADER + _SCREEN + "@ILLUMINATE@" + _DEPTH_CUE + """
uniform bool u_two_sided;
in vec3 v_p;
in vec3 v_n;
in float v_w;
in float v_depth;
void main() {
    vec3 p = v_p, n = v_n;
#if SCREEN_LINEAR == 1
    p /= v_w;
    n /= v_w;
#endif
    float length_n = length(n);
    n = length_n > 0.0 ? n / length_n : vec3(0.0);
    if (u_two_sided && !gl_FrontFacing) n = -n;
    gl_FragColor = vec4(depth_cue(illuminate(p, n), v_depth), 1.0);
}
"""

# Gouraud: lit per vertex (both sides for two-sided materials), colours interpolated.
# Flat: the same, with the lit point and normal of the face as per-corner attributes and 'flat'.
_VERTEX_LIT_VERTEX = _HEADER + _SCREEN + "@ILLUMINATE@" + """
uniform bool u_two_sided;
uniform bool u_lit_at_attribute;
in vec3 a_lit_p;
@INTERP@ out vec3 v_front;
@INTERP@ out vec3 v_back;
out float v_w;
out float v_depth;
void main() {
    vec4 p_eye = gl_ModelViewMatrix * gl_Vertex;
    vec3 p_lit = u_lit_at_attribute ? (gl_ModelViewMatrix * vec4(a_lit_p, 1.0)).xyz : p_eye.xyz;
    vec3 n = gl_NormalMatrix * gl_Normal;
    gl_Position = ftransform();
    float k = SCREEN_LINEAR == 1 ? gl_Position.w : 1.0;
    v_front = k * illuminate(p_lit, n);
    v_back = u_two_sided ? k * illuminate(p_lit, -n) : v_front;
    v_w = k;
    v_depth = -p_eye.z;
}
"""

_VERTEX_LIT_FRAGMENT = _HEADER + _SCREEN + _DEPTH_CUE + """
@INTERP@ in vec3 v_front;
@INTERP@ in vec3 v_back;
in float v_w;
in float v_depth;
void main() {
    vec3 L = gl_FrontFacing ? v_front : v_back;
#if SCREEN_LINEAR == 1
    L /= v_w;
#endif
    gl_FragColor = vec4(depth_cue(L, v_depth), 1.0);
}
"""

# Geometry buffers: triangle id (gl_PrimitiveID restarts at 0 per draw call) and eye depth.
_AUX_VERTEX = _HEADER + """
out float v_depth;
void main() {
    v_depth = -(gl_ModelViewMatrix * gl_Vertex).z;
    gl_Position = ftransform();
}
"""

_AUX_FRAGMENT = _HEADER + """
uniform int u_first;
in float v_depth;
void main() {
    gl_FragColor = vec4(float(gl_PrimitiveID + u_first), v_depth, 0.0, 1.0);
}
"""


def _glsl_sources(settings: RenderSettings, lights: tuple[Light, ...], specular: str | None,
                  physical: bool) -> tuple[str, str]:
    """(vertex, fragment) GLSL sources for one material model (see ``_illuminate_source``)."""
    flat = settings.shading == "flat"
    values = {"interp": "flat" if flat else "smooth",
              "screen": int(settings.interpolation == "screen" and not flat),
              "illuminate": _illuminate_source(lights, settings.local_viewer, specular, physical)}

    def fill(template: str) -> str:
        for key, value in values.items():
            template = template.replace(f"@{key.upper()}@", str(value))
        return template

    if settings.shading == "phong":
        return fill(_PHONG_VERTEX), fill(_PHONG_FRAGMENT)
    return fill(_VERTEX_LIT_VERTEX), fill(_VERTEX_LIT_FRAGMENT)


def _light_uniforms(lights: tuple[Light, ...], view: np.ndarray) -> np.ndarray:
    """(6 * max(1, N), 4) float32 packed eye-space light table of the GLSL program."""
    rotation = view[:3, :3]
    table = np.zeros((_VEC4_PER_LIGHT * max(len(lights), 1), 4))
    for i, light in enumerate(lights):
        row = table[_VEC4_PER_LIGHT * i:_VEC4_PER_LIGHT * (i + 1)]
        row[1, :3] = light.intensity
        if light.kind == "directional":
            direction = np.asarray(light.direction, dtype=np.float64)
            row[0, :3] = rotation @ (-direction / np.linalg.norm(direction))
            continue
        row[0, :3] = view[:3, :3] @ light.position + view[:3, 3]
        row[0, 3] = 1.0
        row[1, 3] = 1.0 if light.clamp else 0.0
        row[2, :3] = light.attenuation
        if light.kind == "spot" and light.cutoff < 180.0:
            axis = np.asarray(light.direction, dtype=np.float64)
            row[2, 3] = 1.0 if light.falloff == "warn" else 2.0
            row[3, :3] = rotation @ (axis / np.linalg.norm(axis))
            row[3, 3] = light.exponent
            row[4] = (math.cos(math.radians(light.cutoff)), math.radians(light.cutoff),
                      math.radians(light.beam_width), math.cos(math.radians(light.beam_width)))
        if light.normal is not None:
            normal = np.asarray(light.normal, dtype=np.float64)
            row[5, :3] = rotation @ normal
            row[5, 3] = 1.0
    return table.astype(np.float32)


def _uniform(program: int, name: str):
    return GL.glGetUniformLocation(program, name)


# --------------------------------------------------------------------------------------------
# Fixed-function state
# --------------------------------------------------------------------------------------------


def _fixed_lights(lights: tuple[Light, ...], view: np.ndarray) -> None:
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


def _fixed_fog(scene: Scene) -> None:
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
    from OpenGL.GL.NV.fog_distance import GL_EYE_PLANE_ABSOLUTE_NV, GL_FOG_DISTANCE_MODE_NV

    GL.glFogi(GL_FOG_DISTANCE_MODE_NV, GL_EYE_PLANE_ABSOLUTE_NV)
    GL.glHint(GL.GL_FOG_HINT, GL.GL_NICEST)


def _fixed_material(materials, m: int) -> None:
    face = GL.GL_FRONT_AND_BACK
    GL.glMaterialfv(face, GL.GL_AMBIENT, (*materials.k_a[m].astype(float), 1.0))
    GL.glMaterialfv(face, GL.GL_DIFFUSE, (*materials.k_d[m].astype(float), 1.0))
    GL.glMaterialfv(face, GL.GL_SPECULAR, (*materials.k_s[m].astype(float), 1.0))
    GL.glMaterialfv(face, GL.GL_EMISSION, (0.0, 0.0, 0.0, 1.0))
    shininess = float(materials.shininess[m]) if np.any(materials.k_s[m]) else 0.0
    GL.glMaterialf(face, GL.GL_SHININESS, min(shininess, GL_MAX_EXPONENT))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(bool(materials.two_sided[m])))


# --------------------------------------------------------------------------------------------
# Geometry upload
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Batches:
    """Faces sorted by material; per material a contiguous range of the index buffer.

    order: (F,) int64 world face index of each drawn triangle. ranges: (material, first, count).
    """

    order: np.ndarray
    ranges: tuple[tuple[int, int, int], ...]


def _batches(world: WorldGeometry) -> _Batches:
    order = np.argsort(world.face_material, kind="stable")
    materials = world.face_material[order]
    ranges = []
    for m in np.unique(materials):
        where = np.flatnonzero(materials == m)
        ranges.append((int(m), int(where[0]), int(where.size)))
    return _Batches(order, tuple(ranges))


def _vertex_data(world: WorldGeometry, settings: RenderSettings, batches: _Batches,
                 soup: bool) -> tuple[np.ndarray, np.ndarray, int]:
    """Interleaved float32 vertices (position, normal[, lit point]) and uint32 indices.

    soup: a triangle soup (3 vertices per drawn face) carrying the point and normal at which a
    flat-shaded face is lit (``settings.flat_at``), for the GLSL flat path.
    """
    faces = world.faces[batches.order]
    if not soup:
        vertices = np.concatenate([world.p_world, world.n_world], axis=1)
        return np.ascontiguousarray(vertices, dtype=np.float32), \
            np.ascontiguousarray(faces.reshape(-1), dtype=np.uint32), 6
    corners = world.p_world[faces]  # (F, 3, 3)
    if settings.flat_at == "centroid":
        lit_p = corners.mean(axis=1)
        lit_n, _ = face_normals(world.p_world, faces)
    else:
        vertex = faces[:, 0 if settings.flat_at == "first" else 2]
        lit_p, lit_n = world.p_world[vertex], world.n_world[vertex]
    count = faces.shape[0]
    vertices = np.empty((count, 3, 9))
    vertices[:, :, 0:3] = corners
    vertices[:, :, 3:6] = lit_n[:, None, :]
    vertices[:, :, 6:9] = lit_p[:, None, :]
    return np.ascontiguousarray(vertices.reshape(-1, 9), dtype=np.float32), \
        np.arange(3 * count, dtype=np.uint32), 9


def _bind_arrays(vertices: np.ndarray, indices: np.ndarray, stride_floats: int) -> list[int]:
    buffers = [int(b) for b in GL.glGenBuffers(2)]
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffers[0])
    GL.glBufferData(GL.GL_ARRAY_BUFFER, vertices.nbytes, vertices, GL.GL_STATIC_DRAW)
    GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, buffers[1])
    GL.glBufferData(GL.GL_ELEMENT_ARRAY_BUFFER, indices.nbytes, indices, GL.GL_STATIC_DRAW)
    stride = 4 * stride_floats
    GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
    GL.glVertexPointer(3, GL.GL_FLOAT, stride, ctypes.c_void_p(0))
    GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
    GL.glNormalPointer(GL.GL_FLOAT, stride, ctypes.c_void_p(12))
    if stride_floats > 6:
        GL.glEnableVertexAttribArray(6)
        GL.glVertexAttribPointer(6, 3, GL.GL_FLOAT, GL.GL_FALSE, stride, ctypes.c_void_p(24))
    else:
        GL.glDisableVertexAttribArray(6)
    return buffers


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------

PIPELINES = ("auto", "fixed", "glsl")


def render_opengl(scene: Scene, settings: RenderSettings | None = None, *,
                  pipeline: str = "auto", repeats: int = 1, warmup: int = 0,
                  world: WorldGeometry | None = None) -> GLImage:
    """Render ``scene`` with OpenGL (OSMesa) from the same arrays as ``localillum.render``.

    pipeline: "auto" (fixed function where :func:`fixed_function_limits` allows, else GLSL),
        "fixed" (raise :class:`GLUnsupported` if fixed function cannot match; Mesa quirks are
        rendered as Mesa renders them) or "glsl".
    repeats, warmup: the draw is run ``warmup`` untimed then ``repeats`` timed times on the
        uploaded geometry (benchmarks); the image is that of the last draw.
    world: a prebuilt ``build_world(scene, settings)`` (it must match ``settings``).
    Raises :class:`GLUnavailable` when OSMesa cannot be loaded.
    """
    settings = settings or RenderSettings()
    if pipeline not in PIPELINES:
        raise ValueError(f"render_opengl: pipeline must be one of {', '.join(PIPELINES)}, "
                         f"got {pipeline!r}")
    if repeats < 1 or warmup < 0:
        raise ValueError(f"render_opengl: expected repeats >= 1 and warmup >= 0, got {repeats}, "
                         f"{warmup}")
    timings: dict = {}
    start = time.perf_counter()
    fresh = not _CONTEXT
    context = _context()
    timings["context"] = time.perf_counter() - start if fresh else 0.0

    start = time.perf_counter()
    camera = scene.camera
    width, height = camera.width, camera.height
    lights = expand_lights(scene, settings)
    world = build_world(scene, settings) if world is None else world
    limits = fixed_function_limits(scene, settings, lights)
    if pipeline == "fixed":
        blocking = [r for r in limits if not r.startswith("quirk:")]
        if blocking:
            raise GLUnsupported("render_opengl: fixed function cannot reproduce this scene: "
                                + "; ".join(blocking) + " (use pipeline='glsl' or 'auto')")
        chosen = "fixed"
    elif pipeline == "glsl":
        chosen = "glsl"
    else:
        chosen = "glsl" if limits else "fixed"
    if chosen == "glsl" and _VEC4_PER_LIGHT * len(lights) > context.max_uniform_vec4 - 32:
        raise GLUnsupported(f"render_opengl: {len(lights)} lights exceed the GLSL uniform budget "
                            f"({context.max_uniform_vec4} vec4); lower area_light_samples")

    framebuffer = context.framebuffer(width, height)
    view = view_from_world(camera)
    # Reversed Z: depth 1 at near, 0 at far (z' = w - z of our [0, 1] convention), compared
    # with GL_GREATER; clip volume unchanged (0 <= z' <= w).
    clip = clip_from_view(camera)
    clip[2] = clip[3] - clip[2]
    context.glClipControl(GL.GL_LOWER_LEFT, GL.GL_ZERO_TO_ONE)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, framebuffer.fbo)
    GL.glViewport(0, 0, width, height)
    for target in (GL.GL_CLAMP_VERTEX_COLOR, GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_CLAMP_READ_COLOR):
        GL.glClampColor(target, GL.GL_FALSE)
    GL.glEnable(GL.GL_DEPTH_TEST)
    GL.glDepthFunc(GL.GL_GREATER)
    GL.glDepthRange(0.0, 1.0)
    GL.glClearDepth(0.0)
    GL.glDisable(GL.GL_BLEND)
    GL.glDisable(GL.GL_DITHER)
    GL.glDisable(GL.GL_MULTISAMPLE)
    GL.glFrontFace(GL.GL_CCW)
    GL.glCullFace(GL.GL_BACK)
    GL.glMatrixMode(GL.GL_PROJECTION)
    GL.glLoadMatrixd(np.ascontiguousarray(clip.T))

    soup = chosen == "glsl" and settings.shading == "flat"
    batches = _batches(world)
    vertices, indices, stride = _vertex_data(world, settings, batches, soup)
    buffers = _bind_arrays(vertices, indices, stride) if indices.size else []

    timings["compile"] = 0.0
    materials = world.materials
    if chosen == "fixed":
        GL.glUseProgram(0)
        _fixed_lights(lights, view)
        GL.glEnable(GL.GL_LIGHTING)
        GL.glDisable(GL.GL_NORMALIZE)  # unit normals and a rigid modelview stay unit
        ambient = (*(float(a) for a in scene.ambient), 1.0)
        GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, ambient)
        GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(settings.local_viewer))
        GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL, GL.GL_SINGLE_COLOR)
        GL.glDisable(GL.GL_COLOR_MATERIAL)
        GL.glShadeModel(GL.GL_FLAT if settings.shading == "flat" else GL.GL_SMOOTH)
        context.glProvokingVertex(GL.GL_FIRST_VERTEX_CONVENTION if settings.flat_at == "first"
                                  else GL.GL_LAST_VERTEX_CONVENTION)
        _fixed_fog(scene)

        def set_material(m: int) -> None:
            _fixed_material(materials, m)
    else:
        GL.glDisable(GL.GL_LIGHTING)
        GL.glDisable(GL.GL_FOG)
        table = _light_uniforms(lights, view)
        cue = scene.depth_cue
        programs: dict[int, int] = {}
        compile_start = time.perf_counter()
        for m, _, _ in batches.ranges:
            has_specular = bool(np.any(materials.k_s[m]))
            specular = ("blinn" if materials.blinn[m] else "phong") if has_specular else None
            program = context.program(*_glsl_sources(settings, lights, specular,
                                                     bool(materials.physical[m])))
            programs[m] = program
            GL.glUseProgram(program)
            GL.glUniform4fv(_uniform(program, "u_lights"), table.shape[0], table)
            GL.glUniform3f(_uniform(program, "u_ambient"), *(float(a) for a in scene.ambient))
            GL.glUniform1i(_uniform(program, "u_lit_at_attribute"), int(soup))
            GL.glUniform1i(_uniform(program, "u_cue"), int(cue is not None))
            if cue is not None:
                GL.glUniform4f(_uniform(program, "u_cue_planes"), cue.front, cue.back,
                               cue.s_front, cue.s_back)
                GL.glUniform3f(_uniform(program, "u_cue_colour"), *(float(c) for c in cue.colour))
        timings["compile"] = time.perf_counter() - compile_start

        def set_material(m: int) -> None:
            # Materials with the same model share one program: set their values per draw.
            program = programs[m]
            GL.glUseProgram(program)
            GL.glUniform3f(_uniform(program, "u_k_a"), *materials.k_a[m].astype(float))
            GL.glUniform3f(_uniform(program, "u_k_d"), *materials.k_d[m].astype(float))
            GL.glUniform3f(_uniform(program, "u_k_s"), *materials.k_s[m].astype(float))
            GL.glUniform1f(_uniform(program, "u_shininess"), float(materials.shininess[m]))
            GL.glUniform1i(_uniform(program, "u_two_sided"), int(materials.two_sided[m]))

    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadMatrixd(np.ascontiguousarray(view.T))
    background = tuple(float(b) for b in scene.background)
    timings["upload"] = time.perf_counter() - start

    def draw_batches(before_draw) -> None:
        for m, first, count in batches.ranges:
            before_draw(m, first)
            if settings.culling and not materials.two_sided[m]:
                GL.glEnable(GL.GL_CULL_FACE)
            else:
                GL.glDisable(GL.GL_CULL_FACE)
            GL.glDrawElements(GL.GL_TRIANGLES, 3 * count, GL.GL_UNSIGNED_INT,
                              ctypes.c_void_p(12 * first))

    draws, reads = [], []
    for run in range(warmup + repeats):
        t0 = time.perf_counter()
        GL.glDrawBuffer(GL.GL_COLOR_ATTACHMENT0)
        GL.glClearColor(*background, 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        draw_batches(lambda m, first: set_material(m))
        GL.glFinish()
        t1 = time.perf_counter()
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
        GL.glReadPixels(0, 0, width, height, GL.GL_RGBA, GL.GL_FLOAT, framebuffer.rgba)
        radiance = np.ascontiguousarray(framebuffer.rgba[::-1, :, :3])
        t2 = time.perf_counter()
        if run >= warmup:
            draws.append(t1 - t0)
            reads.append(t2 - t1)
    timings["draw"] = float(np.median(draws))
    timings["readback"] = float(np.median(reads))
    timings["draw_runs"] = tuple(draws)

    # Geometry pass: triangle ids and eye depth, same vertices and transform (ftransform).
    t0 = time.perf_counter()
    aux_program = context.program(_AUX_VERTEX, _AUX_FRAGMENT)
    GL.glUseProgram(aux_program)
    first_location = _uniform(aux_program, "u_first")
    GL.glDrawBuffer(GL.GL_COLOR_ATTACHMENT1)
    GL.glClearColor(-1.0, 0.0, 0.0, 0.0)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
    draw_batches(lambda m, first: GL.glUniform1i(first_location, first))
    GL.glFinish()
    GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT1)
    GL.glReadPixels(0, 0, width, height, GL.GL_RGBA, GL.GL_FLOAT, framebuffer.aux)
    aux = framebuffer.aux[::-1]
    drawn = np.rint(aux[..., 0]).astype(np.int64)
    covered = drawn >= 0
    face = np.full((height, width), -1, dtype=np.int32)
    face[covered] = batches.order[drawn[covered]]
    depth = np.where(covered, aux[..., 1], np.inf).astype(np.float32)
    GL.glUseProgram(0)
    timings["aux"] = time.perf_counter() - t0

    if buffers:
        GL.glDisableClientState(GL.GL_VERTEX_ARRAY)
        GL.glDisableClientState(GL.GL_NORMAL_ARRAY)
        GL.glDisableVertexAttribArray(6)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, 0)
        GL.glDeleteBuffers(len(buffers), buffers)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
    return GLImage(radiance=radiance, depth=depth, face=face, pipeline=chosen,
                   timings=timings, renderer=context.renderer)
