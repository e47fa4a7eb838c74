"""The peer's one entry point, :func:`render_opengl`: a scene drawn by Mesa from the rasterizer's arrays.

Output: an RGBA32F framebuffer object (the default OSMesa buffer clamps to [0, 1]) with colour
clamping off, read back as float32 and flipped to our row order (GL rows come bottom-up). A second
pass over the same geometry (``ftransform()``, invariant with fixed function) writes
``gl_PrimitiveID`` and the eye depth -z_eye into a second float attachment, giving the triangle id
and view depth buffers. Depth testing uses a reversed-Z float depth buffer (``glClipControl``
zero-to-one, depth 1 at near, GL_GREATER), which keeps float32 depth precision far from the camera.
"""

from __future__ import annotations

import ctypes
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from localillum.camera import clip_from_view, view_from_world
from localillum.database import WorldGeometry, build_world
from localillum.lights import expand_lights
from localillum.scene import Scene
from localillum.settings import RenderSettings

from . import fixed_function, glsl
from .buffers import bind_arrays, material_batches, unbind_arrays, vertex_data
from .context import GL, GLUnsupported, current_context, has_context

__all__ = ["PIPELINES", "GLImage", "render_opengl"]

PIPELINES = ("auto", "fixed", "glsl")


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


def render_opengl(
    scene: Scene,
    settings: RenderSettings | None = None,
    *,
    pipeline: str = "auto",
    repeats: int = 1,
    warmup: int = 0,
    world: WorldGeometry | None = None,
) -> GLImage:
    """Render ``scene`` with OpenGL (OSMesa) from the same arrays as ``localillum.render``.

    pipeline: "auto" (fixed function where ``fixed_function.fixed_function_limits`` allows, else
        GLSL), "fixed" (raise :class:`GLUnsupported` if fixed function cannot match; Mesa quirks are
        rendered as Mesa renders them) or "glsl".
    repeats, warmup: the draw is run ``warmup`` untimed then ``repeats`` timed times on the
        uploaded geometry (benchmarks); the image is that of the last draw.
    world: a prebuilt ``build_world(scene, settings)`` (it must match ``settings``).
    Raises :class:`GLUnavailable` when OSMesa cannot be loaded.
    """
    settings = settings or RenderSettings()
    if pipeline not in PIPELINES:
        raise ValueError(f"render_opengl: pipeline must be one of {', '.join(PIPELINES)}, got {pipeline!r}")
    if repeats < 1 or warmup < 0:
        raise ValueError(f"render_opengl: expected repeats >= 1 and warmup >= 0, got {repeats}, {warmup}")
    timings: dict = {}
    start = time.perf_counter()
    fresh = not has_context()
    context = current_context()
    timings["context"] = time.perf_counter() - start if fresh else 0.0

    start = time.perf_counter()
    camera = scene.camera
    width, height = camera.width, camera.height
    lights = expand_lights(scene, settings)
    world = build_world(scene, settings) if world is None else world
    limits = fixed_function.fixed_function_limits(scene, settings, lights)
    if pipeline == "fixed":
        blocking = [r for r in limits if not r.startswith("quirk:")]
        if blocking:
            raise GLUnsupported(
                "render_opengl: fixed function cannot reproduce this scene: "
                + "; ".join(blocking)
                + " (use pipeline='glsl' or 'auto')"
            )
        chosen = "fixed"
    elif pipeline == "glsl":
        chosen = "glsl"
    else:
        chosen = "glsl" if limits else "fixed"
    if chosen == "glsl" and glsl.VEC4_PER_LIGHT * len(lights) > context.max_uniform_vec4 - 32:
        raise GLUnsupported(
            f"render_opengl: {len(lights)} lights exceed the GLSL uniform budget "
            f"({context.max_uniform_vec4} vec4); lower area_light_samples"
        )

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
    GL.glLoadMatrixd(np.ascontiguousarray(clip.T))  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that

    soup = chosen == "glsl" and settings.shading == "flat"
    batches = material_batches(world)
    vertices, indices, stride = vertex_data(world, settings, batches, soup)
    buffers = bind_arrays(vertices, indices, stride) if indices.size else []

    timings["compile"] = 0.0
    materials = world.materials
    set_material: Callable[[int], None]
    if chosen == "fixed":
        fixed_function.set_fixed_state(context, scene, settings, lights, view)

        def set_material(m: int) -> None:
            fixed_function.set_material(materials, m)
    else:
        GL.glDisable(GL.GL_LIGHTING)
        GL.glDisable(GL.GL_FOG)
        compile_start = time.perf_counter()
        programs = glsl.prepare_programs(
            context, scene, settings, lights, view, materials, tuple(m for m, _, _ in batches.ranges), soup
        )
        timings["compile"] = time.perf_counter() - compile_start

        def set_material(m: int) -> None:
            glsl.set_material(programs[m], materials, m)

    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadMatrixd(np.ascontiguousarray(view.T))  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
    background = tuple(float(b) for b in scene.background)
    timings["upload"] = time.perf_counter() - start

    def draw_batches(before_draw: Callable[[int, int], None]) -> None:
        for m, first, count in batches.ranges:
            before_draw(m, first)
            if settings.culling and not materials.two_sided[m]:
                GL.glEnable(GL.GL_CULL_FACE)
            else:
                GL.glDisable(GL.GL_CULL_FACE)
            GL.glDrawElements(GL.GL_TRIANGLES, 3 * count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(12 * first))

    draws, reads = [], []
    for run in range(warmup + repeats):
        t0 = time.perf_counter()
        GL.glDrawBuffer(GL.GL_COLOR_ATTACHMENT0)
        GL.glClearColor(background[0], background[1], background[2], 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        draw_batches(lambda m, first: set_material(m))
        GL.glFinish()
        t1 = time.perf_counter()
        GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
        GL.glReadPixels(0, 0, width, height, GL.GL_RGBA, GL.GL_FLOAT, framebuffer.rgba)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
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
    aux_program = glsl.program(context, glsl.AUX_VERTEX, glsl.AUX_FRAGMENT)
    GL.glUseProgram(aux_program)
    first_location = glsl.uniform_location(aux_program, "u_first")
    GL.glDrawBuffer(GL.GL_COLOR_ATTACHMENT1)
    GL.glClearColor(-1.0, 0.0, 0.0, 0.0)
    GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
    draw_batches(lambda m, first: GL.glUniform1i(first_location, first))
    GL.glFinish()
    GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT1)
    GL.glReadPixels(0, 0, width, height, GL.GL_RGBA, GL.GL_FLOAT, framebuffer.aux)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
    aux = framebuffer.aux[::-1]
    drawn = np.rint(aux[..., 0]).astype(np.int64)
    covered = drawn >= 0
    face = np.full((height, width), -1, dtype=np.int32)
    face[covered] = batches.order[drawn[covered]]
    depth = np.where(covered, aux[..., 1], np.inf).astype(np.float32)
    GL.glUseProgram(0)
    timings["aux"] = time.perf_counter() - t0

    if buffers:
        unbind_arrays(buffers)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
    return GLImage(
        radiance=radiance, depth=depth, face=face, pipeline=chosen, timings=timings, renderer=context.renderer
    )
