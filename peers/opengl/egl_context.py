"""A headless desktop-GL context through EGL on one EGL device (``EGL_EXT_platform_device``), by ctypes.

Used when ``PYOPENGL_PLATFORM`` is "egl" (``platform_choice``): PyOpenGL's Linux platform finds
the EGL context current and routes GL calls to it. The device is the first NVIDIA device
(``EGL_NV_device_cuda``) or, when none is NVIDIA (a user who set ``PYOPENGL_PLATFORM=egl`` by
hand), the first device; ``gl_info()["renderer"]`` names what actually ran. The context is
surfaceless (``EGL_NO_SURFACE``; the peer renders into framebuffer objects only).
"""

from __future__ import annotations

import ctypes
import ctypes.util

from .platform_choice import egl_device_extensions, nvidia_device_index

__all__ = ["EGLContext"]

_EGL_NONE = 0x3038
_EGL_PLATFORM_DEVICE_EXT = 0x313F
_EGL_OPENGL_API = 0x30A2
_EGL_RENDERABLE_TYPE = 0x3040
_EGL_OPENGL_BIT = 0x0008
_EGL_SURFACE_TYPE = 0x3033
_EGL_PBUFFER_BIT = 0x0001
_EGL_CONTEXT_MAJOR_VERSION = 0x3098
_EGL_CONTEXT_MINOR_VERSION = 0x30FB
_EGL_CONTEXT_OPENGL_PROFILE_MASK = 0x30FD
_EGL_CONTEXT_OPENGL_COMPATIBILITY_PROFILE_BIT = 0x0002


class EGLContext:
    """An EGL display on one device and a GL 3.3 compatibility context on it (not yet current).

    Raises RuntimeError naming the step that failed.
    """

    def __init__(self) -> None:
        egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
        self._egl = egl
        get_proc = egl.eglGetProcAddress
        get_proc.restype = ctypes.c_void_p
        get_proc.argtypes = [ctypes.c_char_p]

        def extension(name: bytes, restype: object, *argtypes: object) -> ctypes._CFuncPtr:  # type: ignore[name-defined]
            address = get_proc(name)
            if not address:
                raise RuntimeError(f"EGL: {name.decode()} is not available")
            return ctypes.CFUNCTYPE(restype, *argtypes)(address)  # type: ignore[arg-type]

        query_devices = extension(
            b"eglQueryDevicesEXT",
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.POINTER(ctypes.c_void_p),
            ctypes.POINTER(ctypes.c_int),
        )
        platform_display = extension(
            b"eglGetPlatformDisplayEXT", ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p, ctypes.c_void_p
        )
        devices = (ctypes.c_void_p * 16)()
        count = ctypes.c_int(0)
        if not query_devices(16, devices, ctypes.byref(count)) or count.value == 0:
            raise RuntimeError("EGL: no EGL device found (eglQueryDevicesEXT)")
        extensions = egl_device_extensions()
        index = nvidia_device_index(extensions)
        self.device_index = 0 if index is None else index
        self.device_extensions = extensions[self.device_index] if self.device_index < len(extensions) else ""
        display = platform_display(_EGL_PLATFORM_DEVICE_EXT, devices[self.device_index], None)
        if not display:
            raise RuntimeError("EGL: eglGetPlatformDisplayEXT failed")
        for name, restype, argtypes in (
            (
                "eglInitialize",
                ctypes.c_uint,
                [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)],
            ),
            ("eglBindAPI", ctypes.c_uint, [ctypes.c_uint]),
            (
                "eglChooseConfig",
                ctypes.c_uint,
                [
                    ctypes.c_void_p,
                    ctypes.POINTER(ctypes.c_int),
                    ctypes.POINTER(ctypes.c_void_p),
                    ctypes.c_int,
                    ctypes.POINTER(ctypes.c_int),
                ],
            ),
            (
                "eglCreateContext",
                ctypes.c_void_p,
                [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)],
            ),
            (
                "eglMakeCurrent",
                ctypes.c_uint,
                [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p],
            ),
        ):
            function = getattr(egl, name)
            function.restype = restype
            function.argtypes = argtypes
        major, minor = ctypes.c_int(0), ctypes.c_int(0)
        if not egl.eglInitialize(display, ctypes.byref(major), ctypes.byref(minor)):
            raise RuntimeError("EGL: eglInitialize failed")
        if not egl.eglBindAPI(_EGL_OPENGL_API):
            raise RuntimeError("EGL: eglBindAPI(EGL_OPENGL_API) failed (no desktop GL on this device)")
        config = ctypes.c_void_p()
        found = ctypes.c_int(0)
        wanted = (ctypes.c_int * 5)(
            _EGL_RENDERABLE_TYPE, _EGL_OPENGL_BIT, _EGL_SURFACE_TYPE, _EGL_PBUFFER_BIT, _EGL_NONE
        )
        if (
            not egl.eglChooseConfig(display, wanted, ctypes.byref(config), 1, ctypes.byref(found))
            or not found.value
        ):
            raise RuntimeError("EGL: no desktop-GL config (eglChooseConfig)")
        attributes = (ctypes.c_int * 7)(
            _EGL_CONTEXT_MAJOR_VERSION,
            3,
            _EGL_CONTEXT_MINOR_VERSION,
            3,
            _EGL_CONTEXT_OPENGL_PROFILE_MASK,
            _EGL_CONTEXT_OPENGL_COMPATIBILITY_PROFILE_BIT,
            _EGL_NONE,
        )
        handle = egl.eglCreateContext(display, config, None, attributes)
        if not handle:
            raise RuntimeError("EGL: eglCreateContext failed (need a GL >= 3.3 compatibility profile)")
        self.display, self.handle = display, handle

    def make_current(self) -> bool:
        """Make the context current on this thread without a surface."""
        return bool(self._egl.eglMakeCurrent(self.display, None, None, self.handle))
