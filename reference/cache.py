"""On-disk cache of references, one EXR per reference.

Key: SHA-256 of the JSON of (``scene.content_hash()`` (the canonical scene including the bytes of
every mesh file), integrator, spp, seed, batches, Mitsuba variant, Mitsuba version,
``reference.mapping.TRANSLATION_VERSION``, the render settings that change the translation
(``reference.translate.translation_settings``: mesh normals)). Anything that can change the pixels
changes the key; nothing else does.

File: ``<cache_dir>/<key[:2]>/<key>.exr``, written by :func:`write_reference_exr` (also the
CLI's output format): layers ``RGB`` = radiance, ``var`` = variance of the mean, ``A`` = coverage
(float32, ZIP, lossless) and the header attribute ``localillum_reference`` holding the JSON of
:meth:`reference.result.Reference.metadata` (settings, seed, spp, variant, versions, timing and
the translation mapping). Writes are atomic (``localillum.imageio.write_exr``: temporary file +
``os.replace``), so a reader sees either no file or a whole one.

A cache file that cannot be read (truncated, corrupt, not an EXR), whose header does not carry
the expected key, or whose arrays have the wrong shape, non-finite values or negative variances
is reported with a warning (:class:`CacheWarning`) and treated as a miss: the reference is
rendered again and the file replaced.

Default directory: ``$LOCALILLUM_CACHE`` or ``~/.cache/localillum`` (:func:`default_cache_dir`);
``reference.render.render_reference`` caches only when given a ``cache_dir``.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from localillum.hashing import stable_hash
from localillum.imageio import ImageFileError, read_exr, write_exr
from localillum.scene import Scene
from localillum.settings import RenderSettings
from reference.mapping import TRANSLATION_VERSION, Mapping
from reference.result import Reference
from reference.translate import translation_settings

__all__ = [
    "CACHE_ENV",
    "HEADER_KEY",
    "CacheWarning",
    "cache_path",
    "default_cache_dir",
    "load_reference",
    "read_reference_exr",
    "reference_key",
    "store_reference",
    "write_reference_exr",
]

CACHE_ENV = "LOCALILLUM_CACHE"
HEADER_KEY = "localillum_reference"


class CacheWarning(UserWarning):
    """A cache file was unusable and is being re-rendered."""


def default_cache_dir() -> Path:
    """``$LOCALILLUM_CACHE`` if set, else ``~/.cache/localillum``."""
    configured = os.environ.get(CACHE_ENV)
    return Path(configured).expanduser() if configured else Path.home() / ".cache" / "localillum"


def reference_key(
    scene: Scene,
    integrator: str,
    spp: int,
    seed: int,
    variant: str,
    mitsuba_version: str,
    settings: RenderSettings | None,
    batches: int,
) -> str:
    """Hex SHA-256 cache key of a reference (what goes in: module docstring)."""
    record = {
        "scene": scene.content_hash(),
        "integrator": integrator,
        "spp": int(spp),
        "seed": int(seed),
        "batches": int(batches),
        "variant": variant,
        "mitsuba": mitsuba_version,
        "translation": TRANSLATION_VERSION,
        "settings": translation_settings(scene, settings),
    }
    return stable_hash(record)


def cache_path(cache_dir, key: str) -> Path:
    return Path(cache_dir) / key[:2] / f"{key}.exr"


def write_reference_exr(path, reference: Reference) -> Path:
    """Write a :class:`~reference.result.Reference` as EXR (layout: module docstring), atomically."""
    return write_exr(
        path,
        {"RGB": reference.radiance, "var": reference.variance_of_mean, "A": reference.coverage},
        {HEADER_KEY: reference.metadata()},
    )


def read_reference_exr(path, *, cache_hit: bool = True) -> Reference:
    """Read a reference EXR back; raises ``ImageFileError`` or ``ValueError`` when malformed."""
    channels, header = read_exr(path)
    meta = header.get(HEADER_KEY)
    if not isinstance(meta, dict):
        raise ValueError(f"{str(path)!r}: no {HEADER_KEY!r} header attribute")
    missing = [name for name in ("RGB", "var", "A") if name not in channels]
    if missing:
        raise ValueError(f"{str(path)!r}: missing layers {missing}")
    radiance, variance, coverage = channels["RGB"], channels["var"], channels["A"]
    shape = (int(meta["height"]), int(meta["width"]))
    if radiance.shape != (*shape, 3) or variance.shape != (*shape, 3) or coverage.shape != shape:
        raise ValueError(
            f"{str(path)!r}: layer shapes {radiance.shape}, {variance.shape}, "
            f"{coverage.shape} do not match the header's {shape}"
        )
    if not (np.isfinite(radiance).all() and np.isfinite(variance).all() and np.isfinite(coverage).all()):
        raise ValueError(f"{str(path)!r}: non-finite pixel values")
    if (variance < 0).any():
        raise ValueError(f"{str(path)!r}: negative variances")
    return Reference(
        radiance=radiance.astype(np.float32),
        variance_of_mean=variance.astype(np.float32),
        coverage=coverage.astype(np.float32),
        spp=int(meta["spp"]),
        seed=int(meta["seed"]),
        batches=int(meta["batches"]),
        integrator=str(meta["integrator"]),
        variant=str(meta["variant"]),
        mitsuba_version=str(meta["mitsuba_version"]),
        scene_hash=str(meta["scene_hash"]),
        key=str(meta["key"]),
        seconds=float(meta["seconds"]),
        mapping=Mapping.from_json(meta["mapping"]),
        settings=dict(meta.get("settings", {})),
        cache_hit=cache_hit,
    )


def load_reference(cache_dir, key: str, scene: Scene) -> Reference | None:
    """The cached reference for ``key``, or None (missing, or unusable: then a CacheWarning)."""
    path = cache_path(cache_dir, key)
    if not path.exists():
        return None
    try:
        reference = read_reference_exr(path)
        camera = scene.camera
        if reference.key != key:
            raise ValueError(f"header key {reference.key[:12]}... is not the expected {key[:12]}...")
        if reference.radiance.shape != (camera.height, camera.width, 3):
            raise ValueError(
                f"image is {reference.radiance.shape[:2]}, the camera {(camera.height, camera.width)}"
            )
    except (ImageFileError, ValueError, KeyError, TypeError) as error:
        warnings.warn(
            f"reference cache file {str(path)!r} is unusable ({error}); rendering again",
            CacheWarning,
            stacklevel=3,
        )
        return None
    return reference


def store_reference(cache_dir, reference: Reference) -> Path:
    """Write ``reference`` to its cache file (atomically; directories are created)."""
    path = cache_path(cache_dir, reference.key)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_reference_exr(path, reference)
