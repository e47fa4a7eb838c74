"""GL objects of one frame: float render targets, array textures, buffer textures, texture units.

Every object made here is owned by a :class:`Resources` and deleted by its ``release`` at the end
of ``render_opengl`` (nothing per resolution is cached except the context's programs), so a scene
rendered again at another size (``dataclasses.replace`` of its camera) starts clean.
"""

from __future__ import annotations

import numpy as np

from .context import GL, GLUnsupported

__all__ = ["UNITS", "Resources", "Target"]

#: Texture unit of each sampler uniform (every program sets all of them; unused ones get dummies,
#: so that no two samplers of different types share a unit).
UNITS = {
    "u_shadow_maps": 0,
    "u_vertex_table": 1,
    "u_face_table": 2,
    "u_lightmap": 3,
    "u_env": 4,
    "u_env_band": 5,
    "u_source": 6,
    "u_sky": 7,
}
_ARRAY_UNITS = ("u_shadow_maps", "u_env", "u_env_band", "u_sky")
_BUFFER_UNITS = ("u_vertex_table", "u_face_table", "u_lightmap")


class Target:
    """A framebuffer object: ``colours`` RGBA32F (or one R32F) textures or array-texture layers,
    a 32-bit float depth renderbuffer. width x height pixels."""

    def __init__(self, width: int, height: int, colours: list[tuple[int, int]], owner: Resources) -> None:
        """colours: per attachment (texture, layer) (layer -1: a 2D texture)."""
        self.width, self.height = width, height
        self.fbo = int(GL.glGenFramebuffers(1))
        owner.framebuffers.append(self.fbo)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        for index, (texture, layer) in enumerate(colours):
            attachment = GL.GL_COLOR_ATTACHMENT0 + index
            if layer < 0:
                GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, attachment, GL.GL_TEXTURE_2D, texture, 0)
            else:
                GL.glFramebufferTextureLayer(GL.GL_FRAMEBUFFER, attachment, texture, 0, layer)
        depth = owner.depth_buffer(width, height)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, depth)
        status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
        if status != GL.GL_FRAMEBUFFER_COMPLETE:
            raise GLUnsupported(f"framebuffer {width}x{height} incomplete (status 0x{int(status):x})")
        self.attachments = len(colours)

    def bind(self, attachments: int = 1) -> None:
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glViewport(0, 0, self.width, self.height)
        buffers = [GL.GL_COLOR_ATTACHMENT0 + i for i in range(min(attachments, self.attachments))]
        GL.glDrawBuffers(len(buffers), buffers)


class Resources:
    """The GL objects of one ``render_opengl`` call."""

    def __init__(self) -> None:
        self.textures: list[int] = []
        self.buffers: list[int] = []
        self.framebuffers: list[int] = []
        self.renderbuffers: list[int] = []
        self._depth: dict[tuple[int, int], int] = {}
        limit = int(GL.glGetIntegerv(GL.GL_MAX_TEXTURE_SIZE))
        self.max_size = limit
        self.dummies: dict[str, int] = {}
        array = self.array_texture(1, 1, 1, GL.GL_R32F)
        table = self.buffer_texture(np.zeros((1, 4), np.float32))
        for name in _ARRAY_UNITS:
            self.dummies[name] = array
        for name in _BUFFER_UNITS:
            self.dummies[name] = table

    def depth_buffer(self, width: int, height: int) -> int:
        key = (width, height)
        if key not in self._depth:
            buffer = int(GL.glGenRenderbuffers(1))
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, buffer)
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT32F, width, height)
            self.renderbuffers.append(buffer)
            self._depth[key] = buffer
        return self._depth[key]

    def texture_2d(self, width: int, height: int) -> int:
        """An RGBA32F 2D texture (nearest filtering)."""
        if max(width, height) > self.max_size:
            raise GLUnsupported(
                f"render_opengl: {width}x{height} exceeds GL_MAX_TEXTURE_SIZE {self.max_size}"
            )
        texture = int(GL.glGenTextures(1))
        self.textures.append(texture)
        GL.glBindTexture(GL.GL_TEXTURE_2D, texture)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA32F, width, height, 0, GL.GL_RGBA, GL.GL_FLOAT, None)
        for pname in (GL.GL_TEXTURE_MIN_FILTER, GL.GL_TEXTURE_MAG_FILTER):
            GL.glTexParameteri(GL.GL_TEXTURE_2D, pname, GL.GL_NEAREST)
        return texture

    def array_texture(
        self, width: int, height: int, layers: int, internal: int, data: np.ndarray | None = None
    ) -> int:
        """A 2D array texture (R32F or RGBA32F), nearest filtering; data: (layers, H, W[, 4])
        float32, GL row order (row 0 at the bottom), or None."""
        if max(width, height) > self.max_size:
            raise GLUnsupported(
                f"render_opengl: {width}x{height} exceeds GL_MAX_TEXTURE_SIZE {self.max_size}"
            )
        texture = int(GL.glGenTextures(1))
        self.textures.append(texture)
        GL.glBindTexture(GL.GL_TEXTURE_2D_ARRAY, texture)
        fmt = GL.GL_RED if internal == GL.GL_R32F else GL.GL_RGBA
        pixels = None if data is None else np.ascontiguousarray(data, dtype=np.float32)
        GL.glTexImage3D(
            GL.GL_TEXTURE_2D_ARRAY,
            0,
            internal,
            width,
            height,
            layers,
            0,
            fmt,
            GL.GL_FLOAT,
            pixels,  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
        )
        for pname in (GL.GL_TEXTURE_MIN_FILTER, GL.GL_TEXTURE_MAG_FILTER):
            GL.glTexParameteri(GL.GL_TEXTURE_2D_ARRAY, pname, GL.GL_NEAREST)
        return texture

    def buffer_texture(self, data: np.ndarray) -> int:
        """A ``samplerBuffer`` texture of (N, 4) float32 rows (RGBA32F texels)."""
        table = np.ascontiguousarray(data, dtype=np.float32).reshape(-1, 4)
        if table.shape[0] == 0:
            table = np.zeros((1, 4), np.float32)
        limit = int(GL.glGetIntegerv(GL.GL_MAX_TEXTURE_BUFFER_SIZE))
        if table.shape[0] > limit:
            raise GLUnsupported(
                f"render_opengl: a table of {table.shape[0]} texels exceeds GL_MAX_TEXTURE_BUFFER_SIZE {limit}"
            )
        buffer = int(GL.glGenBuffers(1))
        self.buffers.append(buffer)
        GL.glBindBuffer(GL.GL_TEXTURE_BUFFER, buffer)
        GL.glBufferData(GL.GL_TEXTURE_BUFFER, table.nbytes, table, GL.GL_STATIC_DRAW)
        texture = int(GL.glGenTextures(1))
        self.textures.append(texture)
        GL.glBindTexture(GL.GL_TEXTURE_BUFFER, texture)
        GL.glTexBuffer(GL.GL_TEXTURE_BUFFER, GL.GL_RGBA32F, buffer)
        GL.glBindBuffer(GL.GL_TEXTURE_BUFFER, 0)
        return texture

    def bind_textures(self, textures: dict[str, int]) -> None:
        """Bind ``textures`` (sampler name -> texture) to their units, dummies elsewhere."""
        for name, unit in UNITS.items():
            if name == "u_source":
                continue
            texture = textures.get(name, self.dummies[name])
            GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
            target = GL.GL_TEXTURE_2D_ARRAY if name in _ARRAY_UNITS else GL.GL_TEXTURE_BUFFER
            GL.glBindTexture(target, texture)
        GL.glActiveTexture(GL.GL_TEXTURE0)

    def release(self) -> None:
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        if self.framebuffers:
            GL.glDeleteFramebuffers(len(self.framebuffers), self.framebuffers)
        if self.renderbuffers:
            GL.glDeleteRenderbuffers(len(self.renderbuffers), self.renderbuffers)
        if self.textures:
            GL.glDeleteTextures(self.textures)
        if self.buffers:
            GL.glDeleteBuffers(len(self.buffers), self.buffers)
        self.textures, self.buffers, self.framebuffers, self.renderbuffers = [], [], [], []
        self._depth = {}
