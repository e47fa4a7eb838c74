"""One view on GL: its geometry, tables, shadow maps and programs, and its passes.

:class:`GLView` uploads what :class:`~peers.opengl.view_setup.ViewSetup` holds and draws:

* :meth:`GLView.shadow_passes`: every light view's depth into one layer of an R32F 2D array
  texture (``shadow_glsl``), the casters (non-emitting faces) without culling, nearest depth
  wins (GL_LESS, so equal depths keep the lower face index, drawn first, as the rasterizer's
  tie rule), view depth written as a float;
* :meth:`GLView.camera_pass`: one sample frame of the camera (the clip matrix shifted by the
  frame's sub-pixel offset, ``projection.to_raster``'s), reversed-Z float depth (depth 1 at near,
  GL_GREATER), background cleared (or, with a visible environment map, the sky pass drawn over
  every pixel first, depth untouched: ``glsl.SKY_FRAGMENT``), one draw per material batch, fixed
  function or GLSL.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from localillum.camera import camera_position, clip_from_view, view_from_world, world_from_raster
from localillum.scene import LIGHTING_MODES

from . import fixed_function, glsl
from .buffers import bind_arrays, material_batches, point_arrays, vertex_data
from .context import GL, Context, GLUnsupported
from .environment_glsl import environment_uniforms
from .illumination_glsl import VEC4_PER_LIGHT, light_uniforms
from .resources import UNITS, Resources, Target
from .shading_glsl import ProgramSpec, program_sources
from .shadow_glsl import VEC4_PER_VIEW, shadow_uniforms, view_list
from .tables import face_table, lightmap_table
from .view_setup import ViewSetup, needs_precision

__all__ = ["GLView"]


def _matrix(m: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(m, dtype=np.float64).T)


class GLView:
    """A view uploaded to GL (see the module docstring). pipeline: "fixed" or "glsl"."""

    def __init__(
        self,
        context: Context,
        setup: ViewSetup,
        resources: Resources,
        pipeline: str,
        textures: dict[str, int],
    ) -> None:
        self.context, self.setup, self.resources, self.pipeline = context, setup, resources, pipeline
        world, settings = setup.world, setup.settings
        self.batches = material_batches(world)
        self.soup = pipeline == "glsl" and (settings.shading == "flat" or setup.indirect == "lightmap")
        vertices, indices, self.stride = vertex_data(world, settings, self.batches, self.soup)
        self.buffers = bind_arrays(vertices, indices, self.stride) if indices.size else []
        resources.buffers.extend(self.buffers)
        self.textures = dict(textures)
        self.compile_seconds = 0.0
        env = setup.scene.environment
        self.sky = None
        if env is not None and env.visible:
            if "u_sky" not in self.textures:
                raise ValueError("GLView: a visible environment map needs its texture (u_sky)")
            import time

            start = time.perf_counter()
            self.sky = glsl.program(context, glsl.RESOLVE_VERTEX, glsl.SKY_FRAGMENT)
            self.compile_seconds += time.perf_counter() - start
        self.frames = setup.shadow.frames or ()
        self.views = view_list(self.frames)
        self.rendered = [v for v in self.views if v is not None]
        if self.rendered:
            self._prepare_shadows()
        if pipeline == "glsl":
            self.vertex_tables = [resources.buffer_texture(t) for t in setup.vertex_tables]
            self.textures["u_face_table"] = resources.buffer_texture(
                face_table(world, self.batches.order, setup.env_layers)
            )
            if setup.lightmap is not None:
                self.textures["u_lightmap"] = resources.buffer_texture(
                    lightmap_table(setup.lightmap, self.batches.order)
                )

    # ----------------------------------------------------------------------------------- shadows

    def _prepare_shadows(self) -> None:
        resolution = self.setup.settings.shadow_map_resolution
        self.shadow_texture = self.resources.array_texture(
            resolution, resolution, len(self.rendered), GL.GL_R32F
        )
        self.textures["u_shadow_maps"] = self.shadow_texture
        self.shadow_targets = [
            Target(resolution, resolution, [(self.shadow_texture, layer)], self.resources)
            for layer in range(len(self.rendered))
        ]
        world = self.setup.world
        casters = self.frames[0].casters
        positions = np.ascontiguousarray(world.p_world, dtype=np.float32)
        indices = np.ascontiguousarray(world.faces[casters].reshape(-1), dtype=np.uint32)
        self.caster_buffers = [int(b) for b in GL.glGenBuffers(2)]
        self.resources.buffers.extend(self.caster_buffers)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.caster_buffers[0])
        GL.glBufferData(GL.GL_ARRAY_BUFFER, positions.nbytes, positions, GL.GL_STATIC_DRAW)
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.caster_buffers[1])
        GL.glBufferData(
            GL.GL_ELEMENT_ARRAY_BUFFER,
            max(indices.nbytes, 4),
            indices if indices.size else np.zeros(1, np.uint32),
            GL.GL_STATIC_DRAW,
        )
        self.caster_count = int(indices.size)
        self.depth_program = glsl.program(self.context, glsl.DEPTH_VERTEX, glsl.DEPTH_FRAGMENT)

    def shadow_passes(self) -> None:
        """Render every light view's depth (no-op without shadow maps)."""
        if not self.rendered:
            return
        GL.glUseProgram(self.depth_program)
        GL.glDisable(GL.GL_CULL_FACE)
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glClearDepth(1.0)
        GL.glClearColor(float("inf"), 0.0, 0.0, 0.0)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, self.caster_buffers[0])
        GL.glBindBuffer(GL.GL_ELEMENT_ARRAY_BUFFER, self.caster_buffers[1])
        GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
        GL.glVertexPointer(3, GL.GL_FLOAT, 12, ctypes.c_void_p(0))
        GL.glDisableClientState(GL.GL_NORMAL_ARRAY)
        clip_location = glsl.uniform_location(self.depth_program, "u_clip_from_world")
        row_location = glsl.uniform_location(self.depth_program, "u_depth_row")
        for view, target in zip(self.rendered, self.shadow_targets, strict=True):
            target.bind()
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
            GL.glUniformMatrix4fv(
                clip_location,
                1,
                GL.GL_TRUE,
                np.ascontiguousarray(view.clip_from_world, dtype=np.float32),  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
            )
            GL.glUniform4f(row_location, *(float(-c) for c in view.view_from_world[2]))
            if self.caster_count:
                GL.glDrawElements(GL.GL_TRIANGLES, self.caster_count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(0))
        GL.glUseProgram(0)

    # ----------------------------------------------------------------------------------- programs

    def spec(self, m: int, aov: bool) -> ProgramSpec:
        setup, settings = self.setup, self.setup.settings
        materials = setup.world.materials
        has_specular = bool(np.any(materials.k_s[m]))
        code = int(materials.lighting_codes()[m])
        if setup.static is not None:
            visibility = "vertex" if setup.static.visibility is not None else "none"
        elif setup.shadow.frames is not None:
            visibility = "map"
        elif setup.shadow.vertex_visible is not None:
            visibility = "vertex"
        else:
            visibility = "none"
        flat_visibility = "mean"
        if visibility == "vertex" and setup.static is None and settings.flat_at != "centroid":
            flat_visibility = settings.flat_at
        mirror = setup.mirrors and materials.k_m is not None and bool(np.any(materials.k_m[m] > 0))
        cue = setup.scene.depth_cue
        return ProgramSpec(
            lights=setup.lights,
            local_viewer=settings.local_viewer,
            shading=settings.shading,
            screen=settings.interpolation == "screen",
            soup=self.soup,
            specular=("blinn" if materials.blinn[m] else "phong") if has_specular else None,
            physical=bool(materials.physical[m]),
            lighting=LIGHTING_MODES[code],
            terms="specular" if setup.static is not None else "all",
            visibility=visibility,
            flat_visibility=flat_visibility,
            shadow_kinds=tuple(f.kind for f in self.frames),
            views=len(self.views),
            kernel=settings.shadow_pcf,
            static=setup.static is not None,
            static_back=setup.static is not None and setup.static.back is not None,
            indirect=setup.indirect,
            lightmap_resolution=setup.lightmap_resolution,
            mirror=mirror,
            cue="none" if cue is None else ("power" if cue.power is not None else "linear"),
            two_sided=bool(materials.two_sided[m]),
            vertex_stride=setup.table_layout.stride,
            offsets=setup.table_layout.offsets,
            aov=aov,
            precise=needs_precision(settings, materials.k_s[m], materials.shininess[m]),
        )

    def programs(self, aov: bool) -> dict[int, int]:
        """{material: linked program} (compiled once per context; time in ``compile_seconds``)."""
        import time

        views = len(self.views)
        budget = VEC4_PER_LIGHT * len(self.setup.lights) + VEC4_PER_VIEW * views + 4 * len(self.frames)
        if budget > self.context.max_uniform_vec4 - 64:
            raise GLUnsupported(
                f"render_opengl: {len(self.setup.lights)} lights ({views} light views) exceed the GLSL "
                f"uniform budget ({self.context.max_uniform_vec4} vec4); lower area_light_samples"
            )
        start = time.perf_counter()
        linked = {}
        for m, _, _ in self.batches.ranges:
            linked[m] = glsl.program(self.context, *program_sources(self.spec(m, aov)))
        self.compile_seconds += time.perf_counter() - start
        return linked

    def set_uniforms(self, programs: dict[int, int], camera_view: np.ndarray) -> None:
        """Per-view uniforms of every program (lights, shadows, cue, mirrors, samplers); called
        before each of this view's camera passes, since views share programs of equal source."""
        setup = self.setup
        key = camera_view.tobytes()
        if getattr(self, "_uniform_key", None) != key:
            self._uniform_key = key
            self._light_table = light_uniforms(setup.lights, camera_view)
            self._shadow_tables = shadow_uniforms(self.frames) if self.frames else None
            self._env_tables = environment_uniforms(setup.settings.environment_resolution)
        table, shadow_tables = self._light_table, self._shadow_tables
        rotations, tans = self._env_tables
        cue = setup.scene.depth_cue
        camera = setup.camera
        for linked in set(programs.values()):
            GL.glUseProgram(linked)
            loc = lambda name, p=linked: glsl.uniform_location(p, name)  # noqa: E731
            GL.glUniform4fv(loc("u_lights"), table.shape[0], table)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
            GL.glUniform3f(loc("u_ambient"), *(float(a) for a in setup.ambient))
            for name, unit in UNITS.items():
                GL.glUniform1i(loc(name), unit)
            if shadow_tables is not None:
                views, shadow = shadow_tables
                GL.glUniform4fv(loc("u_views"), views.shape[0], views)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
                GL.glUniform4fv(loc("u_shadow"), shadow.shape[0], shadow)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
                GL.glUniform2f(
                    loc("u_bias"), setup.settings.shadow_bias_constant, setup.settings.shadow_bias_slope
                )
                GL.glUniform1i(loc("u_shadow_count"), len(self.frames))
            if cue is not None:
                planes = cue.power
                values = (
                    (planes[0], planes[1], planes[2], 0.0)
                    if planes is not None
                    else (cue.front, cue.back, cue.s_front, cue.s_back)
                )
                GL.glUniform4f(loc("u_cue_planes"), *(float(v) for v in values))
                GL.glUniform3f(loc("u_cue_colour"), *(float(c) for c in cue.colour))
            if setup.mirrors:
                GL.glUniform4fv(loc("u_env_rot"), 18, rotations)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
                GL.glUniform3f(
                    loc("u_env_info"), tans[0], tans[1], float(setup.settings.environment_resolution)
                )
                GL.glUniform3f(loc("u_eye_world"), *(float(c) for c in camera_position(camera)))
                GL.glUniform3f(loc("u_to_camera"), *(float(-c) for c in camera.forward))
        GL.glUseProgram(0)

    def _material(self, linked: int, m: int) -> None:
        materials = self.setup.world.materials
        GL.glUseProgram(linked)
        loc = lambda name: glsl.uniform_location(linked, name)  # noqa: E731
        GL.glUniform3f(loc("u_k_a"), *materials.k_a[m].astype(float))
        GL.glUniform3f(loc("u_k_d"), *materials.k_d[m].astype(float))
        GL.glUniform3f(loc("u_k_s"), *materials.k_s[m].astype(float))
        GL.glUniform1f(loc("u_shininess"), float(materials.shininess[m]))
        GL.glUniform1i(loc("u_two_sided"), int(materials.two_sided[m]))
        emission = materials.emission[m] if materials.emission is not None else np.zeros(3)
        GL.glUniform3f(loc("u_emission"), *np.asarray(emission, dtype=float))
        k_m = materials.k_m[m] if materials.k_m is not None else np.zeros(3)
        GL.glUniform3f(loc("u_k_m"), *np.asarray(k_m, dtype=float))

    # ----------------------------------------------------------------------------------- camera

    def camera_matrices(
        self, offset: tuple[float, float], width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """(view_from_world, reversed-Z clip) of the camera, shifted by the sample offset."""
        camera = self.setup.camera
        view = view_from_world(camera)
        clip = clip_from_view(camera)
        clip[2] = clip[3] - clip[2]  # reversed Z: depth 1 at near, 0 at far, same clip volume
        clip[0] += (-2.0 * offset[0] / width) * clip[3]
        clip[1] += (2.0 * offset[1] / height) * clip[3]
        return view, clip

    def camera_pass(
        self,
        target: Target,
        offset: tuple[float, float],
        frame: int,
        programs: dict[int, int] | None,
        attachments: int = 1,
    ) -> None:
        """Draw sample frame ``frame`` (index into the layout's offsets) into ``target``."""
        setup = self.setup
        view, clip = self.camera_matrices(offset, target.width, target.height)
        target.bind(attachments)
        self.context.glClipControl(GL.GL_LOWER_LEFT, GL.GL_ZERO_TO_ONE)
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthFunc(GL.GL_GREATER)
        GL.glClearDepth(0.0)
        background = tuple(float(b) for b in setup.scene.background)
        GL.glClearColor(background[0], background[1], background[2], 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        if attachments > 1:
            GL.glClearBufferfv(GL.GL_COLOR, 1, (-1.0, float("inf"), 0.0, 0.0))
        if self.sky is not None:
            self._sky_pass(target, offset, attachments)
        GL.glMatrixMode(GL.GL_PROJECTION)
        GL.glLoadMatrixd(_matrix(clip))  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
        materials = setup.world.materials
        set_material: Callable[[int, int], None]
        if programs is None:
            fixed_function.set_fixed_state(self.context, setup.scene, setup.settings, setup.lights, view)

            def set_material(m: int, first: int) -> None:
                fixed_function.set_material(materials, m)
        else:
            GL.glDisable(GL.GL_LIGHTING)
            GL.glDisable(GL.GL_FOG)
            self.set_uniforms(programs, view)
            self.resources.bind_textures(
                {
                    **self.textures,
                    "u_vertex_table": self.vertex_tables[min(frame, len(self.vertex_tables) - 1)],
                }
            )

            clip_d = np.ascontiguousarray(clip @ view, dtype=np.float64)
            view_d = np.ascontiguousarray(view, dtype=np.float64)
            for linked in set(programs.values()):
                clip_at = glsl.uniform_location(linked, "u_clip_d")
                if clip_at >= 0:  # the precise path's uniforms
                    view_at = glsl.uniform_location(linked, "u_view_d")
                    GL.glUseProgram(linked)
                    GL.glUniformMatrix4dv(clip_at, 1, GL.GL_TRUE, clip_d)  # type: ignore[arg-type]  # ndarray is a buffer
                    GL.glUniformMatrix4dv(view_at, 1, GL.GL_TRUE, view_d)  # type: ignore[arg-type]  # ndarray is a buffer
                    GL.glUniform2f(glsl.uniform_location(linked, "u_viewport"), target.width, target.height)

            def set_material(m: int, first: int) -> None:
                self._material(programs[m], m)
                GL.glUniform1i(glsl.uniform_location(programs[m], "u_first"), first)

        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadMatrixd(_matrix(view))  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
        if not self.buffers:
            return
        point_arrays(self.buffers, self.stride)
        for m, first, count in self.batches.ranges:
            set_material(m, first)
            if setup.settings.culling and not materials.two_sided[m]:
                GL.glEnable(GL.GL_CULL_FACE)
            else:
                GL.glDisable(GL.GL_CULL_FACE)
            GL.glDrawElements(GL.GL_TRIANGLES, 3 * count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(12 * first))
        GL.glUseProgram(0)

    def _sky_pass(self, target: Target, offset: tuple[float, float], attachments: int) -> None:
        """Draw the environment map seen through every pixel centre of ``target`` (attachment 0
        only: the id buffer keeps its cleared background), without touching the depth buffer."""
        env = self.setup.scene.environment
        assert env is not None
        assert self.sky is not None
        camera = replace(self.setup.camera, width=target.width, height=target.height)
        shift = np.array([[1.0, 0.0, offset[0]], [0.0, 1.0, offset[1]], [0.0, 0.0, 1.0]])
        world_from_pixel = world_from_raster(camera) @ shift  # as render._render_sample's to_world
        target.bind(1)
        GL.glDisable(GL.GL_DEPTH_TEST)
        GL.glDepthMask(GL.GL_FALSE)
        GL.glDisable(GL.GL_CULL_FACE)
        GL.glUseProgram(self.sky)
        GL.glActiveTexture(GL.GL_TEXTURE0 + UNITS["u_sky"])
        GL.glBindTexture(GL.GL_TEXTURE_2D_ARRAY, self.textures["u_sky"])
        GL.glUniform1i(glsl.uniform_location(self.sky, "u_sky"), UNITS["u_sky"])
        rows = [np.ascontiguousarray(m, dtype=np.float32) for m in (world_from_pixel, env.world_from_map.T)]
        for name, value in zip(("u_world_from_pixel", "u_map_from_world"), rows, strict=True):
            GL.glUniformMatrix3fv(glsl.uniform_location(self.sky, name), 1, GL.GL_TRUE, value)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
        height, width = env.texels.shape[:2]
        GL.glUniform4f(
            glsl.uniform_location(self.sky, "u_sky_info"), width, height, env.scale, float(target.height)
        )
        GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
        GL.glUseProgram(0)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glEnable(GL.GL_DEPTH_TEST)
        target.bind(attachments)

    def aux_pass(self, target: Target, offset: tuple[float, float]) -> None:
        """Fixed-function frames: triangle ids and eye depth into attachment 1 (``glsl.AUX_*``)."""
        view, clip = self.camera_matrices(offset, target.width, target.height)
        target.bind()
        GL.glDrawBuffers(1, [GL.GL_COLOR_ATTACHMENT1])
        GL.glClearColor(-1.0, float("inf"), 0.0, 0.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        GL.glMatrixMode(GL.GL_PROJECTION)
        GL.glLoadMatrixd(_matrix(clip))  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadMatrixd(_matrix(view))  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
        aux = glsl.program(self.context, glsl.AUX_VERTEX, glsl.AUX_FRAGMENT)
        GL.glUseProgram(aux)
        location = glsl.uniform_location(aux, "u_first")
        if self.buffers:
            point_arrays(self.buffers, self.stride)
            materials = self.setup.world.materials
            for m, first, count in self.batches.ranges:
                GL.glUniform1i(location, first)
                if self.setup.settings.culling and not materials.two_sided[m]:
                    GL.glEnable(GL.GL_CULL_FACE)
                else:
                    GL.glDisable(GL.GL_CULL_FACE)
                GL.glDrawElements(GL.GL_TRIANGLES, 3 * count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(12 * first))
        GL.glUseProgram(0)
