"""Which GL platform the peer runs on: EGL on an NVIDIA GPU where one exists, else OSMesa (llvmpipe).

PyOpenGL picks its platform once per process from ``PYOPENGL_PLATFORM``, at its first import, so
the choice is made before that import (``context`` imports this module first) and only from
what can be found without PyOpenGL:

* ``preset``: ``PYOPENGL_PLATFORM`` as the user set it (always wins);
* ``nvidia_driver``: the NVIDIA kernel driver (``/proc/driver/nvidia/version`` readable);
* ``egl_devices``: per EGL device (``EGL_EXT_device_enumeration``, ``eglQueryDevicesEXT`` through
  ctypes on ``libEGL.so.1``) its extension string (``eglQueryDeviceStringEXT(EGL_EXTENSIONS)``);
  an NVIDIA device lists ``EGL_NV_device_cuda``, Mesa's software device ``EGL_MESA_device_software``.

:func:`choose_platform` is a pure function of these :class:`Probes`; :func:`probe` gathers the
real ones (each probe that fails reads as "none found", never as an error).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from dataclasses import dataclass

__all__ = ["NVIDIA_DEVICE_EXTENSION", "Probes", "choose_platform", "egl_device_extensions", "probe"]

#: The device extension by which an NVIDIA EGL device is recognised.
NVIDIA_DEVICE_EXTENSION = "EGL_NV_device_cuda"
_EGL_EXTENSIONS = 0x3055


@dataclass(frozen=True)
class Probes:
    """What was found: see the module docstring."""

    preset: str | None
    nvidia_driver: bool
    egl_devices: tuple[str, ...]


def choose_platform(probes: Probes) -> str:
    """ "egl" when an NVIDIA driver is loaded and an EGL device is NVIDIA's, else "osmesa";
    a preset ``PYOPENGL_PLATFORM`` is kept as it is."""
    if probes.preset:
        return probes.preset
    if probes.nvidia_driver and any(NVIDIA_DEVICE_EXTENSION in device for device in probes.egl_devices):
        return "egl"
    return "osmesa"


def nvidia_device_index(devices: tuple[str, ...]) -> int | None:
    """Index of the first NVIDIA device among the EGL devices' extension strings, or None."""
    return next((i for i, device in enumerate(devices) if NVIDIA_DEVICE_EXTENSION in device), None)


def egl_device_extensions() -> tuple[str, ...]:
    """Extension string of every EGL device (empty when libEGL or the extension is missing)."""
    name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        egl = ctypes.CDLL(name)
    except OSError:
        return ()
    get_proc = egl.eglGetProcAddress
    get_proc.restype = ctypes.c_void_p
    get_proc.argtypes = [ctypes.c_char_p]
    query_devices_address = get_proc(b"eglQueryDevicesEXT")
    query_string_address = get_proc(b"eglQueryDeviceStringEXT")
    if not query_devices_address or not query_string_address:
        return ()
    query_devices = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_devices_address)
    query_string = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(query_string_address)
    devices = (ctypes.c_void_p * 16)()
    count = ctypes.c_int(0)
    if not query_devices(16, devices, ctypes.byref(count)):
        return ()
    found = []
    for i in range(count.value):
        text = query_string(devices[i], _EGL_EXTENSIONS)
        found.append(text.decode(errors="replace") if text else "")
    return tuple(found)


def probe() -> Probes:
    """The real probes of this machine and process."""
    try:
        nvidia = os.path.isfile("/proc/driver/nvidia/version") and os.access(
            "/proc/driver/nvidia/version", os.R_OK
        )
    except OSError:
        nvidia = False
    try:
        devices = egl_device_extensions()
    except Exception:  # a broken libEGL must not stop the peer: no device found
        devices = ()
    return Probes(os.environ.get("PYOPENGL_PLATFORM") or None, bool(nvidia), devices)
