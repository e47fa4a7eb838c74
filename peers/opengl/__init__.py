"""OpenGL peer: our scenes rendered by Mesa (OSMesa + llvmpipe) from the rasterizer's own arrays.

The classic local illumination model is what OpenGL's fixed-function pipeline implements, so GL is
both an independent check of ``localillum.render`` and its speed peer. :func:`render_opengl` draws
exactly the arrays the rasterizer draws: ``localillum.database.build_world`` (positions, vertex
normals, faces, materials), ``localillum.camera.view_from_world`` / ``clip_from_view``,
``localillum.lights.expand_lights`` and ``scene.ambient``.

Modules, in the order a frame uses them:

* ``context``: the process's OSMesa context and float framebuffers, :func:`unavailable_reason`,
  :func:`gl_info`, the errors. It sets ``PYOPENGL_PLATFORM=osmesa`` before PyOpenGL is imported
  (unless the user set it); if PyOpenGL was already imported for another platform, OSMesa cannot
  be used in this process.
* ``buffers``: the world's vertices and faces as GL buffers, batched by material.
* ``fixed_function``: pipeline ``"fixed"``, GL 1.x lights, materials and fog;
  :func:`fixed_function_limits` lists what stops a scene from using it.
* ``glsl``: pipeline ``"glsl"``, our whole illumination model as generated GLSL 3.30.
* ``render``: :func:`render_opengl` and its result :class:`GLImage`. ``pipeline="auto"`` takes
  fixed function wherever it can.

What cross-validation against ``localillum.render`` found (``tests/peers/test_peer_opengl.py``):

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
