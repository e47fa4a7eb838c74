"""Choice of the Mitsuba 3 variant: CUDA if a GPU works, else LLVM, else scalar.

Why the probing is done in a subprocess: with Debian 12's default LLVM 15,
Dr.Jit's LLVM backend does not raise an exception but aborts the whole
process (``LLVM ERROR: Cannot select: f32 = fminimum``, SIGABRT) at the first
kernel it compiles. The only safe way to know whether a JIT variant works is to
render a tiny scene in a child process and look at its exit status. The CUDA
backend is probed the same way.

The LLVM backend needs libLLVM >= 16. :func:`find_libllvm` looks for the newest
such library on the system (Debian: ``apt-get install libllvm19``) and
``DRJIT_LIBLLVM_PATH`` is pointed at it, both in the probe and in the calling
process, before ``drjit`` is first imported (Dr.Jit loads libLLVM at import
time). A ``DRJIT_LIBLLVM_PATH`` already set by the user is respected, never
overwritten. If the caller imported ``drjit`` too early and got an LLVM < 16,
the LLVM variant is refused in that process rather than allowed to abort it.

Environment:

``LOCALILLUM_MI_VARIANT``
    Force a variant (e.g. ``scalar_rgb``). It is still probed; if it does not
    work, :class:`VariantError` is raised instead of silently using another.
``DRJIT_LIBLLVM_PATH``
    Path of the libLLVM shared library Dr.Jit loads.

Probe results and :func:`mitsuba_lock` are cached per process
(``functools.lru_cache``); there is no other module state.
"""

from __future__ import annotations

import ctypes.util
import dataclasses
import functools
import glob
import importlib
import json
import os
import re
import signal
import subprocess
import sys
import sysconfig
import threading
import warnings

ENV_VARIANT = "LOCALILLUM_MI_VARIANT"
ENV_LIBLLVM = "DRJIT_LIBLLVM_PATH"

#: Variants tried by :func:`select_variant`, fastest first.
AUTO_ORDER = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")

#: Oldest LLVM that Dr.Jit 1.5 compiles with correctly (14 is refused, 15 aborts).
MIN_LLVM_MAJOR = 16

PROBE_TIMEOUT_S = 180.0

# Renders a tiny scene with the path tracer (covers ray tracing, BSDF sampling,
# emitter sampling and the film) and evaluates dr.minimum explicitly, the
# operation that LLVM 15 cannot select. Prints one JSON line on success.
_PROBE_SCRIPT = r"""
import json, math, sys
variant = sys.argv[1]
import drjit as dr
import mitsuba as mi
mi.set_variant(variant)
m = dr.minimum(mi.Float([1.0, 3.0]), mi.Float([2.0, 2.0]))
dr.eval(m)
scene = mi.load_dict({
    "type": "scene",
    "integrator": {"type": "path", "max_depth": 3},
    "sensor": {
        "type": "perspective", "fov": 40.0,
        "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4], target=[0, 0, 0],
                                                   up=[0, 1, 0]),
        "film": {"type": "hdrfilm", "width": 4, "height": 4, "rfilter": {"type": "box"}},
    },
    "sphere": {"type": "sphere", "bsdf": {"type": "diffuse"}},
    "light": {"type": "point", "position": [0, 0, 3], "intensity": {"type": "rgb", "value": 10.0}},
})
img = mi.render(scene, spp=4, seed=0)
import numpy as np
total = float(np.asarray(img, dtype=np.float64).sum())
llvm = None
if variant.startswith("llvm"):
    llvm = list(dr.detail.llvm_version())
print(json.dumps({"variant": variant, "sum": total, "min": [float(m[0]), float(m[1])],
                  "mitsuba": mi.__version__, "llvm": llvm}))
"""


class VariantError(RuntimeError):
    """A requested Mitsuba variant does not work, or none does."""


class VariantFallbackWarning(UserWarning):
    """The fast (JIT) variants failed and Mitsuba falls back to ``scalar_rgb``."""


@dataclasses.dataclass(frozen=True)
class ProbeResult:
    """Outcome of probing one variant.

    ``reason`` is empty when ``ok``; otherwise it says why the variant failed
    (exit status / signal and the end of the child's stderr). ``libllvm`` is
    the ``DRJIT_LIBLLVM_PATH`` the probe ran with (None: not set).
    ``llvm_version`` is the version Dr.Jit reported for LLVM variants.
    """

    variant: str
    ok: bool
    reason: str
    libllvm: str | None
    llvm_version: tuple[int, ...] | None = None


def _llvm_major(path: str) -> int | None:
    match = re.search(r"libLLVM(?:-|\.so\.)(\d+)", os.path.basename(path))
    return int(match.group(1)) if match else None


def _library_dirs() -> list[str]:
    multiarch = sysconfig.get_config_var("MULTIARCH") or ""
    dirs = [
        os.path.join("/usr/lib", multiarch) if multiarch else "",
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib/aarch64-linux-gnu",
        "/usr/lib64",
        "/usr/lib",
        "/usr/local/lib",
        *sorted(glob.glob("/usr/lib/llvm-*/lib")),
    ]
    seen: list[str] = []
    for d in dirs:
        if d and d not in seen and os.path.isdir(d):
            seen.append(d)
    return seen


def _dpkg_libllvm_files() -> list[str]:
    """Files of installed Debian ``libllvmN`` packages (empty if no dpkg)."""
    try:
        listed = subprocess.run(
            ["dpkg-query", "-W", "-f", "${Package}\n", "libllvm*"],
            capture_output=True,
            text=True,
            timeout=20,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return []
    files: list[str] = []
    for package in listed.stdout.split():
        try:
            out = subprocess.run(
                ["dpkg", "-L", package], capture_output=True, text=True, timeout=20, check=False
            )
        except (OSError, subprocess.SubprocessError):
            continue
        files += [f for f in out.stdout.split() if "libLLVM" in os.path.basename(f)]
    return files


@functools.cache
def find_libllvm() -> str | None:
    """Path of the newest libLLVM shared library with major version >= 16.

    Searches the usual library directories, then the file lists of installed
    Debian ``libllvm*`` packages. Returns None if there is none.
    """
    candidates: list[str] = []
    for d in _library_dirs():
        for pattern in ("libLLVM-*.so", "libLLVM-*.so.*", "libLLVM.so.*"):
            candidates += glob.glob(os.path.join(d, pattern))
    if not candidates:
        candidates = _dpkg_libllvm_files()
    best: tuple[int, str] | None = None
    for path in candidates:
        major = _llvm_major(path)
        if major is None or major < MIN_LLVM_MAJOR or not os.path.isfile(path):
            continue
        real = os.path.realpath(path)
        if best is None or major > best[0]:
            best = (major, real)
    return best[1] if best else None


def libllvm_path() -> str | None:
    """The libLLVM path Dr.Jit will use: the user's ``DRJIT_LIBLLVM_PATH`` if
    set, else :func:`find_libllvm`."""
    return os.environ.get(ENV_LIBLLVM) or find_libllvm()


def _cuda_driver_present() -> bool:
    return ctypes.util.find_library("cuda") is not None or os.path.exists("/proc/driver/nvidia/version")


def _describe_exit(returncode: int) -> str:
    if returncode < 0:
        try:
            return f"killed by signal {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exit status {returncode}"


def _tail(text: str, lines: int = 4) -> str:
    """The informative end of a child's output: its error lines if any (LLVM
    prints a long DAG dump after its 'LLVM ERROR' line), else its last lines."""
    kept = [line.strip() for line in text.strip().splitlines() if line.strip()]
    errors = [line for line in kept if re.search(r"LLVM ERROR|Error\b|error\b|Unable", line)]
    return " | ".join((errors or kept)[-lines:])


@functools.cache
def _probe_cached(variant: str, libllvm: str | None) -> ProbeResult:
    if variant.startswith("scalar"):
        # The scalar backend compiles nothing at run time: it cannot abort.
        return ProbeResult(variant, True, "", libllvm)
    if variant.startswith("cuda") and not _cuda_driver_present():
        return ProbeResult(variant, False, "no CUDA driver (libcuda) on this machine", libllvm)
    env = dict(os.environ)
    if libllvm:
        env[ENV_LIBLLVM] = libllvm
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE_SCRIPT, variant],
            capture_output=True,
            text=True,
            env=env,
            timeout=PROBE_TIMEOUT_S,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return ProbeResult(variant, False, f"probe timed out after {PROBE_TIMEOUT_S:.0f} s", libllvm)
    except OSError as exc:
        return ProbeResult(variant, False, f"could not start the probe: {exc}", libllvm)
    if proc.returncode != 0:
        return ProbeResult(
            variant,
            False,
            f"probe process failed ({_describe_exit(proc.returncode)}): {_tail(proc.stderr)}",
            libllvm,
        )
    try:
        report = json.loads(proc.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        return ProbeResult(variant, False, f"probe printed no result: {_tail(proc.stdout)}", libllvm)
    if report.get("min") != [1.0, 2.0] or not (report.get("sum", 0.0) > 0.0):
        return ProbeResult(variant, False, f"probe computed wrong values: {report}", libllvm)
    llvm = tuple(report["llvm"]) if report.get("llvm") else None
    return ProbeResult(variant, True, "", libllvm, llvm)


def probe_variant(variant: str) -> ProbeResult:
    """Check, without risk to this process, whether ``variant`` works here.

    JIT variants are tried in a child process with the ``DRJIT_LIBLLVM_PATH``
    of :func:`libllvm_path`. Cached per (variant, libLLVM path).
    """
    return _probe_cached(variant, libllvm_path())


def _prepare_process_environment() -> str | None:
    """Point ``DRJIT_LIBLLVM_PATH`` of this process at :func:`libllvm_path`.

    Dr.Jit loads libLLVM when ``drjit`` is first imported, so this must happen
    before that; once ``drjit`` is imported the variable is left alone (it
    would have no effect) and :func:`_loaded_llvm_major` tells what was loaded.
    """
    libllvm = libllvm_path()
    if libllvm and not os.environ.get(ENV_LIBLLVM) and "drjit" not in sys.modules:
        os.environ[ENV_LIBLLVM] = libllvm
    return libllvm


def _available_variants() -> tuple[str, ...]:
    import mitsuba  # lazy: Mitsuba is optional; importing is safe, only compiling a kernel can abort

    return tuple(mitsuba.variants())


def _loaded_llvm_major() -> int:
    """Major version of the libLLVM this process's Dr.Jit loaded (-1: none)."""
    import drjit  # lazy: loads libLLVM, so only after the path is set (module docstring)

    return int(drjit.detail.llvm_version()[0])


def _check_in_process(result: ProbeResult) -> ProbeResult:
    """A probe that passed in the child may still fail here if this process
    imported ``drjit`` (and so loaded libLLVM) before the path was set."""
    if not (result.ok and result.variant.startswith("llvm")):
        return result
    major = _loaded_llvm_major()
    if major >= MIN_LLVM_MAJOR:
        return result
    return ProbeResult(
        result.variant,
        False,
        f"this process loaded LLVM {major if major >= 0 else '(none)'} when drjit was first "
        f"imported, before {ENV_LIBLLVM} pointed at {result.libllvm!r}; import "
        "reference.variant (or set the variable) before drjit/mitsuba",
        result.libllvm,
    )


@functools.cache
def _select_cached(requested: str | None, source: str, libllvm: str | None) -> str:
    available = _available_variants()
    if requested is not None:
        if requested not in available:
            raise VariantError(
                f"Mitsuba variant {requested!r} ({source}) is not in this Mitsuba build; "
                f"expected one of {', '.join(available)}"
            )
        result = _check_in_process(_probe_cached(requested, libllvm))
        if not result.ok:
            raise VariantError(
                f"Mitsuba variant {requested!r} ({source}) does not work here: {result.reason}"
            )
        return requested
    failures: list[ProbeResult] = []
    for variant in AUTO_ORDER:
        if variant not in available:
            failures.append(ProbeResult(variant, False, "not in this Mitsuba build", libllvm))
            continue
        result = _check_in_process(_probe_cached(variant, libllvm))
        if result.ok:
            if variant.startswith("scalar"):
                reasons = "; ".join(f"{f.variant}: {f.reason}" for f in failures)
                warnings.warn(
                    "Mitsuba falls back to the slow 'scalar_rgb' variant because the JIT "
                    f"variants failed ({reasons}). For the LLVM variant install libLLVM >= "
                    f"{MIN_LLVM_MAJOR} (Debian: 'apt-get install libllvm19') or point "
                    f"{ENV_LIBLLVM} at it (currently {libllvm!r}).",
                    VariantFallbackWarning,
                    stacklevel=4,
                )
            return variant
        failures.append(result)
    raise VariantError(
        "no Mitsuba variant works here: " + "; ".join(f"{f.variant}: {f.reason}" for f in failures)
    )


def select_variant(preferred: str | None = None) -> str:
    """Name of the Mitsuba variant to use.

    ``preferred`` (or else ``LOCALILLUM_MI_VARIANT``) forces a variant, which
    must then work (:class:`VariantError` otherwise). Without either, the first
    working one of :data:`AUTO_ORDER` is returned; falling back to
    ``scalar_rgb`` issues a :class:`VariantFallbackWarning` that says why.
    Never aborts the calling process.
    """
    libllvm = _prepare_process_environment()
    if preferred:
        return _select_cached(preferred, "argument 'preferred'", libllvm)
    forced = os.environ.get(ENV_VARIANT) or None
    if forced:
        return _select_cached(forced, f"environment variable {ENV_VARIANT}", libllvm)
    return _select_cached(None, "automatic choice", libllvm)


@functools.cache
def mitsuba_lock() -> threading.RLock:
    """The process's one lock around Mitsuba calls that compile or launch kernels (``mi.load_dict``
    of a scene, ``mi.render``). Dr.Jit's JIT state is per process: two Python threads rendering at
    once (the lab's worker beside a caller's ``render_reference``) ended in a segmentation fault or
    ``drjit.custom(<mitsuba.python.util._RenderOp>): error while performing a custom
    differentiable operation`` in 2 of 3 runs here. Re-entrant: a render may load a scene."""
    return threading.RLock()


def import_mitsuba(variant: str | None = None):
    """Import ``mitsuba`` with a working variant set and return the module.

    ``variant`` as in :func:`select_variant` (``preferred``), which also sets
    ``DRJIT_LIBLLVM_PATH`` in this process (if unset and a libLLVM >= 16 was
    found) before ``drjit`` is first imported, so that this process loads the
    same library the probe tested.
    """
    chosen = select_variant(variant)
    import mitsuba as mi  # lazy: Mitsuba is optional, and must load after DRJIT_LIBLLVM_PATH is set

    if mi.variant() != chosen:
        mi.set_variant(chosen)
    return mi


#: Fewest Dr.Jit worker threads :func:`set_thread_count` sets: with one (``drjit.set_thread_count(1)``)
#: Mitsuba 3.9.1 hangs for ever in its next OpenEXR read (``Bitmap::read_exr`` waits on an IlmThread
#: task group no worker serves; ``mi.load_dict({"type": "envmap", "filename": ...})`` reproduces it,
#: tests/reference/test_reference_variant.py); with two it does not.
MIN_DRJIT_THREADS = 2


def set_thread_count(threads: int, variant: str | None = None) -> int:
    """Set Dr.Jit's worker thread count for this process to max(``threads``, 2)
    (:data:`MIN_DRJIT_THREADS`: one thread deadlocks Mitsuba's EXR reader); returns the count set.
    Imports Mitsuba first (``variant`` as in :func:`import_mitsuba`), so the LLVM path is set
    before Dr.Jit loads."""
    if threads < 1:
        raise ValueError(f"set_thread_count: expected threads >= 1, got {threads}")
    import_mitsuba(variant)
    import drjit as dr  # lazy: loaded by import_mitsuba above, after DRJIT_LIBLLVM_PATH is set

    count = max(int(threads), MIN_DRJIT_THREADS)
    dr.set_thread_count(count)
    return count


class VariantNamespace:
    """Attribute access to one variant's Mitsuba types, independent of the
    variant set later: names are looked up in ``mitsuba.<variant>`` first,
    then in ``mitsuba`` itself (where the variant-independent ones such as
    ``BSDFContext`` and the flag enums live)."""

    def __init__(self, variant: str):
        import mitsuba  # lazy: Mitsuba is optional

        self.variant = variant
        self._module = importlib.import_module(f"mitsuba.{variant}")
        self._common = mitsuba

    def __getattr__(self, name: str):
        try:
            return getattr(self._module, name)
        except AttributeError:
            return getattr(self._common, name)


def _construct(cls, props):
    return cls(props)


def plugin_factory(cls):
    """The constructor Mitsuba's ``register_bsdf`` / ``register_integrator`` / ``register_emitter``
    expect for a Python plugin class: a plain callable ``props -> instance``."""
    return functools.partial(_construct, cls)
