"""OpenGL peer: our scenes rendered by GL (Mesa llvmpipe via OSMesa, or an NVIDIA GPU via EGL) from
the rasterizer's own arrays: the raster engine whose frame times are the report's speed axis.

:func:`render_opengl` draws exactly what ``localillum.render`` draws, from the same arrays:
``build_world`` (or the precomputed static lighting's / radiosity's world), the camera matrices,
``expand_lights``, the light-view matrices (``localillum.shadow_frames``), the vertex visibility,
static lighting and radiosity tables, and it renders every raster configuration of the report's
sweep: flat / Gouraud / Phong, local and non-local viewer, every attenuation law and fog mode,
area-light samples, screen-linear interpolation, ``samples_per_pixel`` (the renderer's shifted
k-times frames and box filter), shadow maps (depth rendered by GL, ``shadows.py``'s comparison
rule and k x k bilinear PCF in GLSL), vertex shadows, static lighting, radiosity at vertices and in
light maps, and mirrors (cube environment maps rendered by GL). What it cannot draw exactly
(the scan-line mode, baked materials, ...) is refused: :func:`unsupported_reason` says why without
a GL context, and ``render_opengl`` raises :class:`GLUnsupported` with the same reason.
``validation.agreement`` is the gate that decides whether a GL image may stand for the NumPy one.

Modules, in the order a frame uses them:

* ``platform_choice``, ``context``, ``egl_context``: the process's GL context (EGL on the NVIDIA
  EGL device where an NVIDIA driver is loaded, else OSMesa; ``PYOPENGL_PLATFORM`` is set before
  PyOpenGL is imported unless the user set it), :func:`unavailable_reason`, :func:`gl_info`.
* ``support``: :func:`unsupported_reason`.
* ``inputs``, ``view_setup``, ``environment_pass``: the NumPy-side inputs of each view (the sample
  layout, the faces the camera sees, shadow inputs, per-vertex tables; the mirrors' face views).
* ``buffers``, ``tables``, ``resources``: vertex buffers (batched by material), buffer textures,
  float render targets.
* ``fixed_function``: pipeline ``"fixed"``, GL 1.x lights, materials and fog;
  :func:`fixed_function_limits` lists what stops a scene from using it.
* ``illumination_glsl``, ``shadow_glsl``, ``environment_glsl``, ``shading_glsl``, ``glsl``: pipeline
  ``"glsl"``, generated GLSL 3.30: the illumination model, the shadow-map lookup, the mirror term,
  the camera-pass programs, the compiler and the fixed depth / id / box-filter programs.
* ``gl_view``: one view on GL (its shadow passes and camera passes); ``render``: :func:`render_opengl`
  and :class:`GLImage` (``timings`` documents what each number holds).
* ``validation``, ``families``: the gate and the sweep's configuration families.

What cross-validation against ``localillum.render`` found (``tests/peers/``,
``benchmarks/bench_gl_agreement.py``):

* Pixels that see the same face agree to <= 3.2e-5 (float32 rounding in GL) for every family on
  every built-in scene at 64 and 128 px, shadows and mirrors included. GL's own attribute
  interpolation is off by ~1e-6 in the barycentrics (Mesa interpolates from its snapped vertex
  positions; the NumPy rasterizer from the unsnapped ones): harmless except where a Phong exponent
  amplifies it (``physical_highlights``' n = 1000 sphere: 3.5e-4 of radiance per 1e-6), so
  exponents above 100 take a double-precision path (``shading_glsl``).
* Triangle ids agree except for about one pixel per image whose centre lies within rounding of a
  shared edge (both use a top-left rule on positions snapped to 1/256 px; ours snaps float64, Mesa
  float32 positions).
* Shadow maps: GL's light-view depth and lookups reproduce the NumPy visibility wherever the
  footprint is not within a texel of a shadow edge; there a float32 / float64 difference in the
  light-view rasterization can move an edge by a texel (the gate's band).
* Screen-linear interpolation of triangles that cross the near plane follows two conventions:
  ours is screen-linear across the clipped polygon, with the 3D clip point's attributes at the
  new vertices; GL's ``noperspective`` is screen-linear across the whole projected triangle. The
  peer implements GL's (as a*w / w interpolated perspective-correctly, because the
  ``noperspective`` qualifier gives NaN on triangles Mesa 22.3.6 clips); elsewhere both agree.
* Mesa quirk: with shininess 0 and a point/spot light whose attenuation is not exactly 1,
  fixed function gives (n.h)^0 != 1 (up to 0.23 off for k_s I_p = 1); "auto" uses GLSL then.
"""

from __future__ import annotations

# ``context`` comes first: it sets PYOPENGL_PLATFORM before anything imports PyOpenGL.
from .context import GLUnavailable, GLUnsupported, gl_info, unavailable_reason
from .fixed_function import GL_MAX_LIGHTS, fixed_function_limits
from .render import PIPELINES, GLImage, render_opengl
from .support import unsupported_reason

__all__ = [
    "GL_MAX_LIGHTS",
    "PIPELINES",
    "GLImage",
    "GLUnavailable",
    "GLUnsupported",
    "fixed_function_limits",
    "gl_info",
    "render_opengl",
    "unavailable_reason",
    "unsupported_reason",
]
