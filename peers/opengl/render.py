"""The peer's one entry point, :func:`render_opengl`: a scene drawn by GL from the rasterizer's arrays.

A frame is a sequence of GL passes over float framebuffers (the default OSMesa buffer clamps to
[0, 1]; colour clamping is off): the light-view depth passes of the shadow maps, the camera
passes of each mirror's six environment-map faces (with their own shadow passes; a scene's
environment map drawn behind them by the sky pass), then the camera pass of every sub-pixel
sample frame (the sky pass first where the environment is visible) and, with supersampling, the box filter that adds each frame
into the image. A separate *AOV* pass (not timed) draws the same frames again with programs that
also write the drawn triangle, the view depth and the validation band (``validation``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from localillum.camera import view_from_world
from localillum.database import WorldGeometry
from localillum.radiosity.precompute import Baked
from localillum.scene import Scene
from localillum.settings import RenderSettings
from localillum.static_lighting import StaticLighting

from . import fixed_function, glsl
from .buffers import unbind_arrays
from .context import GL, GLUnsupported, current_context, has_context
from .environment_pass import environment_views
from .gl_view import GLView
from .resources import UNITS, Resources, Target
from .support import unsupported_reason
from .view_setup import ViewSetup, prepare_view, resolve_world

__all__ = ["PIPELINES", "GLImage", "render_opengl"]

PIPELINES = ("auto", "fixed", "glsl")


@dataclass(frozen=True)
class GLImage:
    """A frame rendered by OpenGL (H x W pixels, row 0 at the top, like ``localillum.Image``).

    radiance: (H, W, 3) float32 linear RGB radiance; background where empty.
    depth: (H, W) float32 view depth d = -z_eye [scene units] (interpolated eye z), +inf where
        empty (with supersampling: of the sample ``localillum.render`` keeps, n // 2, n // 2).
    face: (H, W) int32 index into the drawn world's faces (``build_world``, the radiosity patch
        mesh for ``indirect = "vertex"``), -1 where empty.
    band: (H, W) bool pixels the validation gate leaves out besides id changes: within one texel
        of a shadow edge in a shadow map (``shadow_glsl``), mirror pixels that read an
        environment texel next to an id change or shadow edge of the map's own render, and
        triangles cut by the near plane under screen-linear interpolation (two conventions).
    pipeline: "fixed" or "glsl", the pipeline that produced ``radiance``.
    timings: seconds (CPU clock, ``glFinish`` before each clock stops):
        "frame": median over the timed runs of one whole frame for dynamic lights: every shadow
        depth pass, every environment-map face (its shadow passes and camera pass), every camera
        pass of the sample frames and their box filter. Not inside: context creation, shader
        compilation, upload, readback, the AOV pass, the NumPy precomputation.
        "frame_static": median of the same frame without the passes static lights over static
        geometry need only once (shadow maps, environment maps): the camera passes and box filter.
        "light_passes": median of those once-only passes alone (shadow and environment passes).
        "frame_runs", "frame_static_runs", "light_passes_runs": the runs behind each median;
        "draw", "draw_runs": "frame", "frame_runs" (earlier name).
        "readback": median glReadPixels of the radiance + row flip; "readback_runs".
        "context" (creation, 0 when cached), "compile" (GLSL, 0 when cached), "upload" (world
        arrays, tables, textures, state), "precompute" (the NumPy-side inputs: world, visible
        faces, light-view matrices, vertex visibility; ``inputs``), "aux" (the AOV pass and its
        readback).
    renderer: GL_RENDERER string (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    """

    radiance: np.ndarray
    depth: np.ndarray
    face: np.ndarray
    pipeline: str
    timings: dict = field(default_factory=dict, compare=False, repr=False)
    renderer: str = ""
    band: np.ndarray | None = field(default=None, compare=False, repr=False)


def _needs_glsl(setup: ViewSetup, env: list[ViewSetup]) -> str | None:
    if env:
        return "mirrors (environment maps)"
    if setup.shadow.frames is not None or setup.shadow.vertex_visible is not None:
        return f"shadows = {setup.settings.shadows!r}"
    if setup.static is not None:
        return "precomputed static lighting"
    if setup.indirect != "none":
        return f"indirect = {setup.indirect!r}"
    return None


def render_opengl(
    scene: Scene,
    settings: RenderSettings | None = None,
    *,
    pipeline: str = "auto",
    repeats: int = 1,
    warmup: int = 0,
    world: WorldGeometry | None = None,
    static: StaticLighting | None = None,
    radiosity: Baked | None = None,
) -> GLImage:
    """Render ``scene`` with OpenGL from the same arrays as ``localillum.render`` (same arguments).

    pipeline: "auto" (fixed function where ``fixed_function.fixed_function_limits`` allows and no
        shadow, mirror, static or radiosity input is drawn, else GLSL), "fixed" (raise
        :class:`GLUnsupported` if fixed function cannot match; Mesa quirks are rendered as Mesa
        renders them) or "glsl".
    repeats, warmup: the whole frame is run ``warmup`` untimed then ``repeats`` timed times on
        the uploaded data (benchmarks); the image is that of the last run.
    world, static, radiosity: as ``localillum.render`` (static: precomputed static lighting, its
        world is drawn; radiosity: the solution for ``settings.indirect``, computed when None).
    Raises :class:`GLUnsupported` (reason: :func:`~peers.opengl.unsupported_reason`) and
    :class:`GLUnavailable` when no GL context can be made.
    """
    settings = settings or RenderSettings()
    if pipeline not in PIPELINES:
        raise ValueError(f"render_opengl: pipeline must be one of {', '.join(PIPELINES)}, got {pipeline!r}")
    if repeats < 1 or warmup < 0:
        raise ValueError(f"render_opengl: expected repeats >= 1 and warmup >= 0, got {repeats}, {warmup}")
    reason = unsupported_reason(scene, settings)
    if reason is not None:
        raise GLUnsupported(f"render_opengl: {reason}")
    timings: dict = {}
    start = time.perf_counter()
    fresh = not has_context()
    context = current_context()
    timings["context"] = time.perf_counter() - start if fresh else 0.0

    start = time.perf_counter()
    drawn_world, baked = resolve_world(scene, settings, world, static, radiosity)
    env, env_layers = environment_views(scene, settings, drawn_world)
    main = prepare_view(scene, settings, scene.camera, drawn_world, static, baked, env_layers)
    timings["precompute"] = time.perf_counter() - start

    needs = _needs_glsl(main, env)
    limits = fixed_function.fixed_function_limits(scene, settings, main.lights)
    if pipeline == "fixed":
        blocking = [r for r in limits if not r.startswith("quirk:")] + ([needs] if needs else [])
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
        chosen = "glsl" if (limits or needs) else "fixed"

    camera = scene.camera
    width, height = camera.width, camera.height
    layout = main.frames
    resources = Resources()
    try:
        start = time.perf_counter()
        for target in (GL.GL_CLAMP_VERTEX_COLOR, GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_CLAMP_READ_COLOR):
            GL.glClampColor(target, GL.GL_FALSE)
        for flag in (GL.GL_BLEND, GL.GL_DITHER, GL.GL_MULTISAMPLE):
            GL.glDisable(flag)
        GL.glDepthRange(0.0, 1.0)
        GL.glFrontFace(GL.GL_CCW)
        GL.glCullFace(GL.GL_BACK)
        context.glClipControl(GL.GL_LOWER_LEFT, GL.GL_ZERO_TO_ONE)
        n_env = settings.environment_resolution
        sky: dict[str, int] = {}
        if scene.environment is not None:  # the sky pass's map (gl_view): rows as in the file
            texels = scene.environment.texels
            rgba = np.concatenate([texels, np.ones((*texels.shape[:2], 1), np.float32)], axis=2)
            sky["u_sky"] = resources.array_texture(
                texels.shape[1], texels.shape[0], 1, GL.GL_RGBA32F, rgba[None]
            )
        textures: dict[str, int] = dict(sky)
        env_views: list[GLView] = []
        env_targets: list[Target] = []
        if env:
            env_texture = resources.array_texture(n_env, n_env, len(env), GL.GL_RGBA32F)
            textures["u_env"] = env_texture
            aux_texture = resources.array_texture(n_env, n_env, len(env), GL.GL_RGBA32F)
            for layer, setup in enumerate(env):
                env_views.append(GLView(context, setup, resources, "glsl", dict(sky)))
                env_targets.append(
                    Target(n_env, n_env, [(env_texture, layer), (aux_texture, layer)], resources)
                )
        view = GLView(context, main, resources, chosen, textures)
        image_colour = resources.texture_2d(width, height)
        image_aux = resources.texture_2d(width, height)
        image = Target(width, height, [(image_colour, -1), (image_aux, -1)], resources)
        frame_target = None
        if layout.n > 1:
            kw, kh = width * layout.k, height * layout.k
            frame_colour = resources.texture_2d(kw, kh)
            frame_target = Target(kw, kh, [(frame_colour, -1), (resources.texture_2d(kw, kh), -1)], resources)
        timings["upload"] = time.perf_counter() - start
        env_programs = [v.programs(aov=False) for v in env_views]
        programs = view.programs(aov=False) if chosen == "glsl" else None
        resolve = glsl.program(context, glsl.RESOLVE_VERTEX, glsl.RESOLVE_FRAGMENT)
        timings["compile"] = view.compile_seconds + sum(v.compile_seconds for v in env_views)

        def light_passes() -> None:
            for v, target, p in zip(env_views, env_targets, env_programs, strict=True):
                v.shadow_passes()
                v.camera_pass(target, (0.0, 0.0), 0, p)
            view.shadow_passes()

        def camera_passes() -> None:
            if frame_target is None:
                view.camera_pass(image, (0.0, 0.0), 0, programs)
                return
            for index, offset in enumerate(layout.offsets):
                view.camera_pass(frame_target, offset, index, programs)
                _resolve(
                    resolve, image, frame_colour, layout.k, 1.0 / (layout.n * layout.n), clear=index == 0
                )

        runs: dict[str, list[float]] = {"frame": [], "frame_static": [], "light_passes": [], "readback": []}
        radiance = np.zeros((height, width, 3), np.float32)
        rgba = np.empty((height, width, 4), dtype=np.float32)
        for run in range(warmup + repeats):
            t0 = time.perf_counter()
            light_passes()
            GL.glFinish()
            t1 = time.perf_counter()
            camera_passes()
            GL.glFinish()
            t2 = time.perf_counter()
            image.bind()
            GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0)
            GL.glReadPixels(0, 0, width, height, GL.GL_RGBA, GL.GL_FLOAT, rgba)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
            radiance = np.ascontiguousarray(rgba[::-1, :, :3])
            t3 = time.perf_counter()
            if run >= warmup:
                runs["frame"].append(t2 - t0)
                runs["frame_static"].append(t2 - t1)
                runs["light_passes"].append(t1 - t0)
                runs["readback"].append(t3 - t2)
        for key, values in runs.items():
            timings[key] = float(np.median(values))
            timings[f"{key}_runs"] = tuple(values)
        timings["draw"], timings["draw_runs"] = timings["frame"], timings["frame_runs"]

        start = time.perf_counter()
        if env_views:
            _environment_band(env_views, env_targets, resources, textures, n_env)
            view.textures.update(textures)
        face, depth, band = _aov(view, chosen, layout, width, height, frame_target, image)
        if settings.interpolation == "screen":
            band |= _near_clipped(main, face)
        timings["aux"] = time.perf_counter() - start
    finally:
        unbind_arrays([])
        resources.release()
    return GLImage(
        radiance=radiance,
        depth=depth,
        face=face,
        pipeline=chosen,
        timings=timings,
        renderer=context.renderer,
        band=band,
    )


def _resolve(program: int, image: Target, source: int, k: int, scale: float, clear: bool) -> None:
    """Add the box-filtered k-times frame in texture ``source`` (times ``scale``) into ``image``."""
    image.bind()
    if clear:
        GL.glClearColor(0.0, 0.0, 0.0, 0.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT)
    GL.glDisable(GL.GL_DEPTH_TEST)
    GL.glDisable(GL.GL_CULL_FACE)
    GL.glEnable(GL.GL_BLEND)
    GL.glBlendFunc(GL.GL_ONE, GL.GL_ONE)
    GL.glUseProgram(program)
    GL.glActiveTexture(GL.GL_TEXTURE0 + UNITS["u_source"])
    GL.glBindTexture(GL.GL_TEXTURE_2D, source)
    GL.glUniform1i(glsl.uniform_location(program, "u_source"), UNITS["u_source"])
    GL.glUniform1i(glsl.uniform_location(program, "u_k"), k)
    GL.glUniform1f(glsl.uniform_location(program, "u_scale"), scale)
    GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
    GL.glDisable(GL.GL_BLEND)
    GL.glUseProgram(0)
    GL.glActiveTexture(GL.GL_TEXTURE0)


def _read_aux(target: Target) -> np.ndarray:
    """(H, W, 4) float32 attachment 1 of ``target``, row 0 at the top."""
    target.bind(2)
    aux = np.empty((target.height, target.width, 4), dtype=np.float32)
    GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT1)
    GL.glReadPixels(0, 0, target.width, target.height, GL.GL_RGBA, GL.GL_FLOAT, aux)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
    return aux[::-1]


def _aov(
    view: GLView, chosen: str, layout, width: int, height: int, frame_target: Target | None, image: Target
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face (H, W) int32 world face or -1, depth (H, W) float32, band (H, W) bool) of the
    frame's sample ``localillum.render`` keeps; band: any sample of the pixel in the band."""
    programs = view.programs(aov=True) if chosen == "glsl" else None
    target = frame_target if frame_target is not None else image
    k = layout.k
    band = np.zeros((height, width), dtype=bool)
    face = np.full((height, width), -1, dtype=np.int32)
    depth = np.full((height, width), np.inf, dtype=np.float32)
    for index, offset in enumerate(layout.offsets):
        if programs is None:
            view.aux_pass(target, offset)
        else:
            view.camera_pass(target, offset, index, programs, attachments=2)
        aux = _read_aux(target)
        if programs is not None:
            band |= (aux[..., 2] > 0).reshape(height, k, width, k).any(axis=(1, 3))
        if index == layout.centre:
            c = k // 2
            drawn = np.rint(aux[c::k, c::k, 0]).astype(np.int64)
            covered = drawn >= 0
            face[covered] = view.batches.order[drawn[covered]]
            depth = np.where(covered, aux[c::k, c::k, 1], np.inf).astype(np.float32)
    return face, depth, band


def _environment_band(
    views: list[GLView], targets: list[Target], resources: Resources, textures: dict[str, int], n: int
) -> None:
    """Render each environment face's AOV and upload the per-texel band flags (``u_env_band``):
    a texel next to a face-id change (3 x 3), inside its render's shadow-edge band, or (screen-linear
    interpolation) on a triangle the face camera's near plane cuts."""
    flags = np.zeros((len(views), n, n), dtype=np.float32)
    for layer, (v, target) in enumerate(zip(views, targets, strict=True)):
        programs = v.programs(aov=True)
        v.shadow_passes()
        v.camera_pass(target, (0.0, 0.0), 0, programs, attachments=2)
        aux = _read_aux(target)
        ids = np.rint(aux[..., 0]).astype(np.int64)
        padded = np.pad(ids, 1, mode="edge")
        change = np.zeros((n, n), dtype=bool)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                change |= padded[dy : dy + n, dx : dx + n] != ids
        flagged = change | (aux[..., 2] > 0)
        if v.setup.settings.interpolation == "screen":
            world_face = np.where(ids >= 0, v.batches.order[np.maximum(ids, 0)], -1)
            flagged |= _near_clipped(v.setup, world_face)
        flags[layer] = flagged.astype(np.float32)
        programs = v.programs(aov=False)  # restore the timed programs' colour (same image)
        v.camera_pass(target, (0.0, 0.0), 0, programs)
    textures["u_env_band"] = resources.array_texture(n, n, len(views), GL.GL_R32F, flags[:, ::-1, :])


def _near_clipped(setup: ViewSetup, face: np.ndarray) -> np.ndarray:
    """(H, W) bool pixels of faces with a vertex nearer than the near plane."""
    world = setup.world
    view = view_from_world(setup.camera)
    d = -(world.p_world @ view[2, :3] + view[2, 3])
    crossing = (d[world.faces] < setup.camera.near).any(axis=1)
    return (face >= 0) & crossing[np.maximum(face, 0)]
