"""The import cause of a scene imported from a Mitsuba XML: what the translation costs, as the
first cause of its gap chain.

For a scene written by ``localillum import`` (it has an import record), the report renders the
ORIGINAL XML with Mitsuba (``reference.xmlimport.original.render_original``: the XML's own BSDFs,
textures, environment map and film filter, its integrator replaced by each rung of the ladder,
at the report's image size and the spp of the imported scene's references, other seeds) and

* measures, at each rung (unshadowed, direct, gi), relMSE(original, translated): the import's
  error on that rung, with its expected noise part mean(w (Var[O] + Var[T])), w = 1 / (O^2 +
  0.01);
* extends the gap chain by one image, I6 = the original XML's GI, which becomes the truth: the
  chain then splits e = I0 - I6, and its extra step e_import = I5 - I6 (the imported scene's GI
  minus the XML's) is listed first. Placing the step first or last gives the same e_k for
  every step (moving it shifts every image after it by the same I5 - I6, which cancels in each
  difference), so the telescoping and the shares are those of :func:`comparison.gap.chain.decompose`.

The sweep, the metrics table and the artefact measures stay measured against the imported
scene's GI (what the local model is asked to reproduce); the page says so.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..results.scene import ChainImageRecord
from ..study.config import ReportConfig
from .chain import SHADOW_SPLIT_CHAIN_NAMES, SHADOW_SPLIT_STEPS, ChainImage, decompose

__all__ = ["IMPORT_STEP", "ORIGINAL_IMAGE", "RUNGS", "ImportCause", "RungImport", "add_import_cause"]

#: The gap step of the import, and the chain image it ends at.
IMPORT_STEP = ("import", "import (imported scene -> the original XML)")
ORIGINAL_IMAGE = ("gi_original", "I6 original XML, GI (Mitsuba renders the XML itself)")
#: The rungs at which the original XML is rendered, and the seed offset of those renders.
RUNGS = ("unshadowed", "direct", "gi")
SEED_OFFSET = 500


@dataclass(frozen=True)
class RungImport:
    """The import's error on one rung: relMSE(original, translated) and its noise part."""

    rung: str
    spp: int
    relmse: float
    noise: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class ImportCause:
    """What the import costs: the ``source`` XML and the error on each rung."""

    source: str
    rungs: tuple[RungImport, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "rungs": [r.to_dict() for r in self.rungs]}


def _rung(name: str, original: Any, translated: Any, exclude: np.ndarray | None) -> RungImport:
    o = np.asarray(original.radiance, np.float64)
    t = np.asarray(translated.radiance, np.float64)
    w = 1.0 / (o * o + 1e-2)
    keep = np.ones(o.shape[:2], bool) if exclude is None else ~np.asarray(exclude, bool)
    noise = w * (np.asarray(original.variance_of_mean, np.float64) + np.asarray(translated.variance_of_mean))
    return RungImport(
        name,
        int(original.spp),
        float(np.mean((w * (o - t) ** 2)[keep])),
        float(np.mean(noise[keep])),
    )


def add_import_cause(analysis: Any, record: Mapping[str, Any], config: ReportConfig, cache_dir: Any) -> Any:
    """``analysis`` (a :class:`comparison.analysis.scene.SceneAnalysis` of an imported scene) with the
    original XML's renders, the chain extended by I6 and its import step first, the per-rung
    errors in the gap's ``import`` entry and a note (module docstring)."""
    # lazy: Mitsuba loads only when a reference is needed
    from reference.xmlimport.original import render_original

    scene = analysis.scene
    size = (scene.camera.width, scene.camera.height)
    files = {str(f[0]): str(f[3]) for f in record.get("files", [])} or None
    originals = {
        rung: render_original(
            record["source"],
            rung,
            spp=int(analysis.refs[rung].spp),
            seed=config.seed + SEED_OFFSET,
            params=record.get("params") or {},
            mapping=record["mapping"],
            scene_hash=scene.content_hash(),
            size=size,
            files=files,
            cache_dir=cache_dir,
        )
        for rung in RUNGS
    }
    cause = ImportCause(
        str(record["source"]),
        tuple(_rung(r, originals[r], analysis.refs[r], analysis.exclude) for r in RUNGS),
    )
    name, label = ORIGINAL_IMAGE
    arrays = dict(analysis.arrays)
    arrays[name] = np.asarray(originals["gi"].radiance, np.float64)
    chain = [
        ChainImage(
            n,
            lab,
            arrays[n],
            None if n not in analysis.refs and n != "raster_shadowed" else _variance(analysis, n),
        )
        for n, lab in SHADOW_SPLIT_CHAIN_NAMES
    ]
    chain.append(
        ChainImage(name, label, arrays[name], np.asarray(originals["gi"].variance_of_mean, np.float64))
    )
    gap = decompose(
        chain,
        steps=(*SHADOW_SPLIT_STEPS, IMPORT_STEP),
        tolerance=config.gap_tolerance,
        exclude=analysis.exclude,
    )
    gap = replace(gap, steps=(gap.steps[-1], *gap.steps[:-1]), extras={"import": cause.to_dict()})
    gi = next(r for r in cause.rungs if r.rung == "gi")
    note = (
        f"Imported from {cause.source}: the chain's truth is the original XML rendered by Mitsuba "
        f"(I6), and its first cause, import, is the imported scene's GI minus the XML's (relMSE "
        f"{gi.relmse:.3g}, noise part {gi.noise:.2g}). The sweep, the metrics table and the "
        "artefact measures are against the imported scene's GI (I5)."
    )
    image = ChainImageRecord(
        name,
        label,
        f"img_{name}.png",
        originals["gi"].seconds,
        integrator="gi",
        spp=originals["gi"].spp,
        seed=originals["gi"].seed,
        variant=originals["gi"].variant,
        mitsuba_version=originals["gi"].mitsuba_version,
        cache_hit=originals["gi"].cache_hit,
        scene_hash=originals["gi"].scene_hash,
        mapping=tuple((e.item, e.status, e.note) for e in record["mapping"].entries),
    )
    return replace(
        analysis,
        arrays=arrays,
        refs={**analysis.refs, name: originals["gi"]},
        gap=gap,
        images=(*analysis.images, image),
        notes=(*analysis.notes, note),
    )


def _variance(analysis: Any, name: str) -> np.ndarray | None:
    """The variance of the mean of chain image ``name`` (I3' carries I3's)."""
    source = "unshadowed" if name == "raster_shadowed" else name
    ref = analysis.refs.get(source)
    return None if ref is None else np.asarray(ref.variance_of_mean, np.float64)
