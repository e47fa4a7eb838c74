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

from localillum.scene import Scene
from reference.mapping import Mapping
from reference.plugins import register_plugins
from reference.render import SEED_STRIDE, batch_plan, render_reference
from reference.result import Reference
from reference.translate import INTEGRATORS
from reference.variant import select_variant
from reference.xmlimport.loader import load_xml
from reference.xmlimport.writer import read_record

__all__ = ["render_imported_reference", "render_original"]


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
) -> Reference:
    """Mitsuba's render of the XML itself with its integrator replaced by rung ``integrator``.

    params: the XML's ``$name`` parameters (those the import used, from its record). mapping,
    scene_hash: of the imported scene, carried into the :class:`Reference`. Returns radiance
    (H, W, 3) float32 with its variance of the mean (the film's size and filter from the XML).
    """
    if integrator not in INTEGRATORS:
        raise ValueError(
            f"render_original: integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}"
        )
    chosen = select_variant(variant)
    start = time.perf_counter()
    mi, scene = load_xml(xml_path, params, chosen)
    register_plugins(mi)
    rung = dict(INTEGRATORS[integrator], hide_emitters=False)
    mi_integrator = mi.load_dict(rung)
    plan = batch_plan(int(spp), batches)
    total = sum(plan)
    width, height = (int(c) for c in np.array(scene.sensors()[0].film().size()).reshape(-1)[:2])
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
    key_text = json.dumps(
        {
            "xml": str(Path(xml_path).resolve()),
            "bytes": hashlib.sha256(Path(xml_path).read_bytes()).hexdigest(),
            "params": params or {},
            "rung": integrator,
            "spp": total,
            "seed": seed,
            "variant": chosen,
        },
        sort_keys=True,
    )
    return Reference(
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
        key="original-xml-" + hashlib.sha256(key_text.encode()).hexdigest(),
        seconds=time.perf_counter() - start,
        mapping=mapping or Mapping(()),
        settings={"source": "original XML"},
    )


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
    )
