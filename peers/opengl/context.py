"""The process's GL context (EGL on an NVIDIA GPU, else OSMesa); whether OpenGL can run here at all.

PyOpenGL is optional (the ``opengl`` extra): it is imported when this module is, i.e. on
``import peers.opengl``, never by ``import peers`` or ``localillum``. PyOpenGL picks its platform
once per process at its first import, so ``PYOPENGL_PLATFORM`` is set here, ahead of the import,
unless the user set it: ``platform_choice.choose_platform`` of the real probes ("egl" where an
NVIDIA driver and an NVIDIA EGL device exist, else "osmesa"). Every other module of the package
takes ``GL`` from here, so this ordering holds whichever module is imported first.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .egl_context import EGLContext
from .platform_choice import choose_platform, probe

_PROBES = probe()
os.environ.setdefault("PYOPENGL_PLATFORM", choose_platform(_PROBES))  # before PyOpenGL is imported
PLATFORM = os.environ["PYOPENGL_PLATFORM"]

try:  # PyOpenGL raises ImportError, AttributeError or its own errors when the library is missing.
    from OpenGL import GL, platform

    osmesa: Any = None
    if PLATFORM != "egl":
        from OpenGL import osmesa
    _IMPORT_ERROR: str | None = None
except Exception as _error:
    GL = osmesa = platform = None  # type: ignore[assignment]  # callers check _IMPORT_ERROR first
    _IMPORT_ERROR = f"PyOpenGL with the {PLATFORM} platform cannot be imported: {_error!r}"

__all__ = [
    "GL",
    "PLATFORM",
    "Context",
    "Framebuffer",
    "GLUnavailable",
    "GLUnsupported",
    "current_context",
    "gl_info",
    "has_context",
    "unavailable_reason",
]


class GLUnavailable(ImportError):
    """PyOpenGL or libOSMesa cannot be loaded in this process."""


class GLUnsupported(ValueError):
    """The requested pipeline cannot reproduce this scene/settings combination."""


def unavailable_reason() -> str | None:
    """Why OpenGL cannot run here (None when PyOpenGL and libOSMesa load)."""
    if _IMPORT_ERROR is not None:
        return _IMPORT_ERROR
    if PLATFORM not in ("osmesa", "egl"):
        return (
            f"PYOPENGL_PLATFORM is {PLATFORM!r}; the OpenGL peer needs 'osmesa' or 'egl' "
            "(set before PyOpenGL is first imported)"
        )
    # bool() of PyOpenGL's OSMesa wrappers is False even when they work: ask the library.
    # (PyOpenGL >= 3.1.7 serves "egl" by its LinuxPlatform, which finds EGL contexts at run time.)
    expected = ("osmesa",) if PLATFORM == "osmesa" else ("egl", "linux")
    if not any(name in type(platform.PLATFORM).__name__.lower() for name in expected):
        return (
            f"PyOpenGL was imported for another platform ({type(platform.PLATFORM).__name__}) "
            f"before peers.opengl set PYOPENGL_PLATFORM={PLATFORM}"
        )
    if PLATFORM == "egl":
        return None
    library = getattr(platform.PLATFORM, "GL", None)
    if library is None or not hasattr(library, "OSMesaCreateContextAttribs"):
        return "libOSMesa was not found (Debian: apt-get install libosmesa6)"
    return None


# A GL context is process state: it is created once per process (creating one costs ~10 ms and
# llvmpipe's shader cache lives in it); framebuffers are cached by size.


class Context:
    """The GL context (GL >= 3.3 compatibility profile), current on this thread: OSMesa, or EGL on
    the first NVIDIA EGL device (surfaceless).

    programs: linked GLSL programs keyed by their sources (filled by ``glsl.program``).
    """

    def __init__(self) -> None:
        reason = unavailable_reason()
        if reason:
            raise GLUnavailable(reason)
        self.platform = PLATFORM
        if PLATFORM == "egl":
            self._create_egl()
        else:
            self._create_osmesa()
        # lazy: extension entry points resolve only once a context is current.
        from OpenGL.GL.ARB.clip_control import glClipControl
        from OpenGL.GL.ARB.provoking_vertex import glProvokingVertex

        self.glClipControl = glClipControl
        self.glProvokingVertex = glProvokingVertex
        self.renderer = GL.glGetString(GL.GL_RENDERER).decode()
        self.version = GL.glGetString(GL.GL_VERSION).decode()
        self.vendor = GL.glGetString(GL.GL_VENDOR).decode()
        self.max_uniform_vec4 = (
            min(
                int(GL.glGetIntegerv(GL.GL_MAX_VERTEX_UNIFORM_COMPONENTS)),
                int(GL.glGetIntegerv(GL.GL_MAX_FRAGMENT_UNIFORM_COMPONENTS)),
            )
            // 4
        )
        self.framebuffers: dict[tuple[int, int], Framebuffer] = {}
        self.programs: dict[str, int] = {}

    def _create_egl(self) -> None:
        """A surfaceless desktop-GL context on the NVIDIA EGL device (``egl_context``)."""
        try:
            self._egl = EGLContext()
        except (OSError, RuntimeError) as error:
            raise GLUnavailable(str(error)) from error
        if not self._egl.make_current():
            raise GLUnavailable("EGL: eglMakeCurrent failed")

    def _create_osmesa(self) -> None:
        attributes = [
            osmesa.OSMESA_FORMAT,
            osmesa.OSMESA_RGBA,
            osmesa.OSMESA_DEPTH_BITS,
            0,
            osmesa.OSMESA_PROFILE,
            osmesa.OSMESA_COMPAT_PROFILE,
            osmesa.OSMESA_CONTEXT_MAJOR_VERSION,
            3,
            osmesa.OSMESA_CONTEXT_MINOR_VERSION,
            3,
            0,
        ]
        self.handle = osmesa.OSMesaCreateContextAttribs(attributes, None)
        if not self.handle:
            raise GLUnavailable("OSMesaCreateContextAttribs failed (need a GL >= 3.3 compatibility profile)")
        # The window-system buffer is never drawn to (we render into FBOs) but must exist.
        self._buffer = (GL.GLubyte * 16)()
        if not osmesa.OSMesaMakeCurrent(self.handle, self._buffer, GL.GL_UNSIGNED_BYTE, 2, 2):
            raise GLUnavailable("OSMesaMakeCurrent failed")

    def make_current(self) -> None:
        if self.platform == "egl":
            self._egl.make_current()
            return
        osmesa.OSMesaMakeCurrent(self.handle, self._buffer, GL.GL_UNSIGNED_BYTE, 2, 2)

    def framebuffer(self, width: int, height: int) -> Framebuffer:
        key = (width, height)
        if key not in self.framebuffers:
            # Keep one size: a 4K float framebuffer pair holds ~270 MB.
            for old in self.framebuffers.values():
                old.delete()
            self.framebuffers = {key: Framebuffer(width, height)}
        return self.framebuffers[key]


class Framebuffer:
    """RGBA32F colour (attachment 0), RGBA32F id/depth (attachment 1), 32F depth."""

    def __init__(self, width: int, height: int) -> None:
        limit = int(GL.glGetIntegerv(GL.GL_MAX_RENDERBUFFER_SIZE))
        if width > limit or height > limit:
            raise GLUnsupported(f"image {width}x{height} exceeds GL_MAX_RENDERBUFFER_SIZE {limit}")
        self.width, self.height = width, height
        self.fbo = int(GL.glGenFramebuffers(1))
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        self.renderbuffers = [int(b) for b in GL.glGenRenderbuffers(3)]
        formats = [
            (GL.GL_RGBA32F, GL.GL_COLOR_ATTACHMENT0),
            (GL.GL_RGBA32F, GL.GL_COLOR_ATTACHMENT1),
            (GL.GL_DEPTH_COMPONENT32F, GL.GL_DEPTH_ATTACHMENT),
        ]
        for buffer, (internal, attachment) in zip(self.renderbuffers, formats, strict=True):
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


_CONTEXT: list[Context] = []  # the process's one OSMesa context (see the comment above Context)


def has_context() -> bool:
    """Whether this process has created its OSMesa context already."""
    return bool(_CONTEXT)


def current_context() -> Context:
    """The process's OSMesa context, created on first use and made current.

    Raises :class:`GLUnavailable` when OSMesa cannot be loaded.
    """
    if not _CONTEXT:
        _CONTEXT.append(Context())
    context = _CONTEXT[0]
    context.make_current()
    return context


def gl_info() -> dict[str, str]:
    """GL_RENDERER, GL_VERSION and GL_VENDOR of the process's context (created on first use) and
    the platform it runs on ("osmesa" or "egl")."""
    context = current_context()
    return {
        "renderer": context.renderer,
        "version": context.version,
        "vendor": context.vendor,
        "platform": context.platform,
    }
