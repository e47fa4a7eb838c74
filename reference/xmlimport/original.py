"""The physical side of an imported scene: the ORIGINAL XML rendered by Mitsuba.

The imported TOML is the local model's view of the scene; its translation back to Mitsuba
(``reference.translate``) would only show what the import kept. :func:`render_original` renders
the source XML itself with Mitsuba's own BSDFs, textures, emitters and film filter, the XML's
integrator replaced by a rung of the ladder (``path`` with max_depth -1 = gi, 2 = direct; the
project's ``unshadowed``), all with ``hide_emitters = False``: the camera sees the emitters and
the environment as the XML means it (the local side draws area lights and the background too).

The difference between this and the translated reference of the imported scene, on the same
rung, is the "import / material mapping" cause of the gap chain, measured: (original XML) - (the
imported scene translated back) is what the import approximated or dropped (a fitted plastic,
a texture's mean, a Gaussian filter, a luminaire's reflectance); the rest of the chain
(rungs, shading) then starts from the imported scene as for any built-in scene.

Noise: K batches with seeds ``seed * SEED_STRIDE + k``, the mean and the variance of the mean
from the spread of the batch means (as ``reference.render``), so the z-test applies.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from localillum.imageio import ImageFileError
from localillum.scene import Scene
from reference.cache import cache_path, read_reference_exr, store_reference
from reference.mapping import Mapping
from reference.plugins import register_plugins
from reference.render import SEED_STRIDE, batch_plan, render_reference
from reference.result import Reference
from reference.translate import INTEGRATORS
from reference.variant import import_mitsuba, select_variant
from reference.xmlimport.loader import load_xml
from reference.xmlimport.writer import read_record

__all__ = ["original_key", "render_imported_reference", "render_original"]


def _resize(mi: Any, scene: Any, size: tuple[int, int] | None) -> tuple[int, int]:
    """Set the first sensor's film to ``size`` (width, height; None: keep); return the size."""
    sensor = scene.sensors()[0]
    if size is not None:
        params = mi.traverse(sensor)
        params["film.size"] = mi.ScalarVector2u(int(size[0]), int(size[1]))
        params["film.crop_size"] = mi.ScalarVector2u(int(size[0]), int(size[1]))
        params.update()
    width, height = (int(c) for c in np.array(sensor.film().size()).reshape(-1)[:2])
    return width, height


def original_key(
    xml_path: str | Path,
    integrator: str,
    spp: int,
    seed: int,
    batches: int,
    variant: str,
    mitsuba_version: str,
    params: dict[str, Any] | None,
    size: tuple[int, int] | None,
    files: dict[str, str] | None = None,
) -> str:
    """Hex SHA-256 cache key of a render of the original XML: every file it reads by content
    (``files``: path -> SHA-256, as the import record lists them; default: the XML alone),
    parameters, rung, spp, seed, batches, variant, Mitsuba version, film size."""
    record = {
        "kind": "original-xml",
        "xml": str(Path(xml_path).resolve()),
        "files": files or {"xml": hashlib.sha256(Path(xml_path).read_bytes()).hexdigest()},
        "params": {str(k): str(v) for k, v in (params or {}).items()},
        "rung": integrator,
        "spp": int(spp),
        "seed": int(seed),
        "batches": int(batches),
        "variant": variant,
        "mitsuba": mitsuba_version,
        "size": list(size) if size is not None else None,
    }
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()


def render_original(
    xml_path: str | Path,
    integrator: str = "gi",
    spp: int = 256,
    seed: int = 0,
    *,
    params: dict[str, Any] | None = None,
    mapping: Mapping | None = None,
    scene_hash: str = "",
    batches: int | None = None,
    variant: str | None = None,
    size: tuple[int, int] | None = None,
    files: dict[str, str] | None = None,
    cache_dir: str | Path | None = None,
) -> Reference:
    """Mitsuba's render of the XML itself with its integrator replaced by rung ``integrator``.

    params: the XML's ``$name`` parameters (those the import used, from its record). mapping,
    scene_hash: of the imported scene, carried into the :class:`Reference`. size: (width,
    height) of the film (the report's resized camera; None: the XML's). files: the import
    record's file digests (part of the cache key). cache_dir: where the render is cached
    (``reference.cache`` files; None: not cached). Returns radiance (H, W, 3) float32 with its
    variance of the mean (the film's filter from the XML).
    """
    if integrator not in INTEGRATORS:
        raise ValueError(
            f"render_original: integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}"
        )
    chosen = select_variant(variant)
    plan = batch_plan(int(spp), batches)
    total = sum(plan)
    mi = import_mitsuba(chosen)
    key = original_key(
        xml_path, integrator, total, seed, len(plan), chosen, mi.__version__, params, size, files
    )
    if cache_dir is not None:
        cached = _cached(cache_dir, key, size)
        if cached is not None:
            return cached
    start = time.perf_counter()
    mi, scene = load_xml(xml_path, params, chosen)
    register_plugins(mi)
    rung = dict(INTEGRATORS[integrator], hide_emitters=False)
    mi_integrator = mi.load_dict(rung)
    width, height = _resize(mi, scene, size)
    sum_x = np.zeros((height, width, 3))
    sum_x2 = np.zeros((height, width, 3))
    for k, samples in enumerate(plan):
        image = np.asarray(
            mi.render(scene, integrator=mi_integrator, seed=seed * SEED_STRIDE + k, spp=samples),
            dtype=np.float64,
        )[..., :3]
        sum_x += samples * image
        sum_x2 += samples * image * image
    mean = sum_x / total
    variance_of_mean = np.maximum(sum_x2 / total - mean * mean, 0.0) / (len(plan) - 1)
    reference = Reference(
        radiance=mean.astype(np.float32),
        variance_of_mean=variance_of_mean.astype(np.float32),
        coverage=np.ones(mean.shape[:2], np.float32),
        spp=total,
        seed=seed,
        batches=len(plan),
        integrator=integrator,
        variant=chosen,
        mitsuba_version=mi.__version__,
        scene_hash=scene_hash,
        key=key,
        seconds=time.perf_counter() - start,
        mapping=mapping or Mapping(()),
        settings={"source": "original XML", "xml": str(Path(xml_path).resolve())},
    )
    if cache_dir is not None:
        store_reference(cache_dir, reference)
    return reference


def _cached(cache_dir: str | Path, key: str, size: tuple[int, int] | None) -> Reference | None:
    path = cache_path(cache_dir, key)
    if not path.is_file():
        return None
    try:
        reference = read_reference_exr(path)
    except (ImageFileError, ValueError, KeyError, TypeError):
        return None  # unusable: rendered again and replaced
    if reference.key != key or (size is not None and reference.radiance.shape[:2] != (size[1], size[0])):
        return None
    return reference


def render_imported_reference(
    scene: Scene,
    integrator: str = "gi",
    spp: int = 256,
    seed: int = 0,
    *,
    source: str = "original",
    variant: str | None = None,
    cache_dir: Any = None,
) -> Reference:
    """The reference of an imported scene: ``source = "original"`` renders the XML it came from
    (:func:`render_original`, with the parameters and mapping of its import record),
    ``"translated"`` the imported TOML through ``reference.translate`` as any scene
    (``reference.render.render_reference``). Their difference on one rung is the gap chain's
    "import / material mapping" cause. Raises ValueError for a scene without an import record.
    """
    record = read_record(scene.source)
    if record is None:
        raise ValueError(
            f"render_imported_reference: {scene.source} has no import record "
            "(<stem>.import.json): not written by localillum import"
        )
    if source == "translated":
        return render_reference(
            scene, integrator, spp, seed, variant=variant, cache_dir=cache_dir, progress=False
        )
    if source != "original":
        raise ValueError(
            f"render_imported_reference: source must be 'original' or 'translated', got {source!r}"
        )
    return render_original(
        record["source"],
        integrator,
        spp,
        seed,
        params=record["params"],
        mapping=record["mapping"],
        scene_hash=scene.content_hash(),
        variant=variant,
        size=(scene.camera.width, scene.camera.height),
        files={str(f[0]): str(f[3]) for f in record.get("files", [])} or None,
        cache_dir=cache_dir,
    )
