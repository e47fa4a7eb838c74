"""Typed results of the report for one scene (:class:`SceneResult`), with ``to_json`` / ``from_json``;
the Stability page's are in :mod:`comparison.results.stability`, the index's in
:mod:`comparison.results.index` (same conventions, described here).

``to_json()`` gives exactly the JSON of results format 1 (``results.json`` of a scene, of the
Stability page, and ``index.json``; reports/README.md describes the keys), and
``from_json(to_json())`` gives back an equal object, so a page can be rebuilt from its file and
files written before these types existed read unchanged (tests/fixtures/report_format1).

The parts computed by other modules keep those modules' own JSON (``JsonMap``, read-only by
convention): the gap decomposition and ambient fits (:meth:`comparison.gap.chain.GapResult.to_dict`),
the sweep (:mod:`comparison.sweep.points`), the artefact measures and the stability sweeps. Non-finite
numbers are floats here and become ``"inf"`` / ``null`` in the files (:func:`comparison.results.files.to_jsonable`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .files import to_jsonable

__all__ = [
    "RESULTS_FORMAT",
    "ChainImageRecord",
    "ChainMetrics",
    "FigureFiles",
    "Headline",
    "JsonMap",
    "SceneFindings",
    "SceneResult",
    "constructed_records",
    "number_from_json",
]

#: Version of a scene's results.json (bump it, and say what changed in reports/README.md, when a
#: key changes meaning).
RESULTS_FORMAT = 1

JsonMap = Mapping[str, Any]


def number_from_json(value: Any) -> Any:
    """A JSON number back to a float: ``"inf"`` / ``"-inf"`` (how files store infinity) too."""
    if value == "inf":
        return math.inf
    if value == "-inf":
        return -math.inf
    return value


@dataclass(frozen=True)
class FigureFiles:
    """A chart's file names (relative to its page's folder)."""

    png: str
    svg: str

    def to_json(self) -> dict[str, str]:
        return {"png": self.png, "svg": self.svg}

    @classmethod
    def from_json(cls, data: JsonMap | None) -> FigureFiles | None:
        return None if not data else cls(png=data["png"], svg=data["svg"])


@dataclass(frozen=True)
class ChainImageRecord:
    """One image of the gap chain: its label and preview; for a reference image (``integrator``
    set) the reference's provenance and translation record (``mapping``: (item, status, note));
    negative_fraction: for a constructed image (I3'), the fraction of its pixels with a negative
    channel (not radiance; the preview marks them), else None."""

    name: str
    label: str
    png: str
    seconds: float | None
    integrator: str | None = None
    spp: int | None = None
    seed: int | None = None
    variant: str | None = None
    mitsuba_version: str | None = None
    cache_hit: bool | None = None
    scene_hash: str | None = None
    mapping: tuple[tuple[str, str, str], ...] = ()
    negative_fraction: float | None = None

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"label": self.label, "png": self.png}
        if self.negative_fraction is not None:
            data["negative_fraction"] = self.negative_fraction
        if self.integrator is None:
            data["seconds"] = self.seconds
            return data
        data.update(
            integrator=self.integrator,
            spp=self.spp,
            seed=self.seed,
            variant=self.variant,
            mitsuba_version=self.mitsuba_version,
            seconds=self.seconds,
            cache_hit=self.cache_hit,
            scene_hash=self.scene_hash,
            mapping=[list(m) for m in self.mapping],
        )
        return data

    @classmethod
    def from_json(cls, name: str, data: JsonMap) -> ChainImageRecord:
        return cls(
            name=name,
            label=data["label"],
            png=data["png"],
            seconds=data.get("seconds"),
            integrator=data.get("integrator"),
            spp=data.get("spp"),
            seed=data.get("seed"),
            variant=data.get("variant"),
            mitsuba_version=data.get("mitsuba_version"),
            cache_hit=data.get("cache_hit"),
            scene_hash=data.get("scene_hash"),
            mapping=tuple((str(a), str(b), str(c)) for a, b, c in data.get("mapping", ())),
            negative_fraction=data.get("negative_fraction"),
        )


@dataclass(frozen=True)
class ChainMetrics:
    """Every metric of one chain image against the GI reference: ``values`` (metric -> value,
    None where undefined) and ``undefined`` (metric -> why)."""

    image: str
    values: Mapping[str, float | None]
    undefined: Mapping[str, str] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = dict(self.values)
        if self.undefined:
            data["undefined"] = dict(self.undefined)
        return data

    @classmethod
    def from_json(cls, image: str, data: JsonMap) -> ChainMetrics:
        values = {k: number_from_json(v) for k, v in data.items() if k != "undefined"}
        return cls(image=image, values=values, undefined=dict(data.get("undefined", {})))


@dataclass(frozen=True)
class Headline:
    """The numbers of a scene's index row: total relMSE and each cause's fraction of it, the
    ambient fit, the error budget, the sweep's budget pick and the crossover."""

    total_relmse: float | None
    fractions: Mapping[str, float | None]
    ambient_recovered: float | None
    best_ambient: float | None
    budget: float | None
    pick: str | None
    pick_renderer: str | None
    pick_seconds: float | None
    crossover_relmse: float | None
    rasterizer_floor_relmse: float | None

    def to_json(self) -> dict[str, Any]:
        return {
            "total_relmse": self.total_relmse,
            "fractions": dict(self.fractions),
            "ambient_recovered": self.ambient_recovered,
            "best_ambient": self.best_ambient,
            "budget": self.budget,
            "pick": self.pick,
            "pick_renderer": self.pick_renderer,
            "pick_seconds": self.pick_seconds,
            "crossover_relmse": self.crossover_relmse,
            "rasterizer_floor_relmse": self.rasterizer_floor_relmse,
        }

    @classmethod
    def from_json(cls, data: JsonMap) -> Headline:
        return cls(
            total_relmse=number_from_json(data.get("total_relmse")),
            fractions={k: number_from_json(v) for k, v in (data.get("fractions") or {}).items()},
            ambient_recovered=number_from_json(data.get("ambient_recovered")),
            best_ambient=number_from_json(data.get("best_ambient")),
            budget=number_from_json(data.get("budget")),
            pick=data.get("pick"),
            pick_renderer=data.get("pick_renderer"),
            pick_seconds=number_from_json(data.get("pick_seconds")),
            crossover_relmse=number_from_json(data.get("crossover_relmse")),
            rasterizer_floor_relmse=number_from_json(data.get("rasterizer_floor_relmse")),
        )


def constructed_records(analysis: Any) -> tuple[ChainImageRecord, ...]:
    """The chain records of a :class:`comparison.analysis.scene.SceneAnalysis` with the constructed
    image I3' (``raster_shadowed`` = I3 - (I2 - I2s)) marked: no render time of its own (its
    ``seconds`` were I2s's) and the fraction of its pixels with a negative channel."""
    out = []
    for record in analysis.images:
        if record.name == "raster_shadowed":
            negative = float(np.mean(np.any(np.asarray(analysis.arrays[record.name]) < 0, axis=-1)))
            record = replace(record, seconds=None, negative_fraction=negative)
        out.append(record)
    return tuple(out)


#: Keys of a scene's results.json that belong to :class:`SceneFindings`.
_FINDING_KEYS = (
    "scene_name",
    "size",
    "scene_hash",
    "triangles",
    "excluded_pixels",
    "exposure",
    "tonemap",
    "images",
    "metrics",
    "gap",
    "ambient",
    "ambient_shadowed",
    "sweep",
    "headline",
    "artefacts",
    "figures",
    "notes",
    "settings",
    "reference_noise",
    "claims",
)


@dataclass(frozen=True)
class SceneFindings:
    """What the analysis of one scene found (the computed part of a successful SceneResult).

    size: (width, height) px of the resized scene; triangles: chain image -> triangle count;
    excluded_pixels: pixels left out of every measure (area lights seen by the camera); exposure:
    display exposure in stops; images / metrics: in gap-chain order; figures: chart name -> files;
    claims: the lecture's claims measured on the scene (comparison.course.scene_measures: value,
    noise, detail, A/B images, verdict), in registry order.
    """

    scene_name: str
    size: tuple[int, int]
    scene_hash: str
    triangles: Mapping[str, int]
    excluded_pixels: int
    exposure: float
    tonemap: str
    images: tuple[ChainImageRecord, ...]
    metrics: tuple[ChainMetrics, ...]
    gap: JsonMap
    ambient: JsonMap
    ambient_shadowed: JsonMap | None
    sweep: JsonMap
    headline: Headline
    artefacts: JsonMap | None
    figures: Mapping[str, FigureFiles]
    notes: tuple[str, ...]
    settings: JsonMap
    reference_noise: JsonMap | None = None
    claims: tuple[JsonMap, ...] = ()

    def to_json(self) -> dict[str, Any]:
        extra: dict[str, Any] = (
            {} if self.reference_noise is None else {"reference_noise": self.reference_noise}
        )
        if self.claims:
            extra["claims"] = list(self.claims)
        return to_jsonable(
            {
                **extra,
                "scene_name": self.scene_name,
                "size": list(self.size),
                "scene_hash": self.scene_hash,
                "triangles": dict(self.triangles),
                "excluded_pixels": self.excluded_pixels,
                "exposure": self.exposure,
                "tonemap": self.tonemap,
                "images": {r.name: r.to_json() for r in self.images},
                "metrics": {m.image: m.to_json() for m in self.metrics},
                "gap": self.gap,
                "ambient": self.ambient,
                "ambient_shadowed": self.ambient_shadowed,
                "sweep": self.sweep,
                "headline": self.headline.to_json(),
                "artefacts": self.artefacts,
                "figures": {k: f.to_json() for k, f in self.figures.items()},
                "notes": list(self.notes),
                "settings": self.settings,
            }
        )

    @classmethod
    def from_json(cls, data: JsonMap) -> SceneFindings:
        figures = {k: FigureFiles.from_json(v) for k, v in data["figures"].items()}
        width, height = data["size"]
        return cls(
            scene_name=data["scene_name"],
            size=(width, height),
            scene_hash=data["scene_hash"],
            triangles=dict(data["triangles"]),
            excluded_pixels=data["excluded_pixels"],
            exposure=data["exposure"],
            tonemap=data["tonemap"],
            images=tuple(ChainImageRecord.from_json(k, v) for k, v in data["images"].items()),
            metrics=tuple(ChainMetrics.from_json(k, v) for k, v in data["metrics"].items()),
            gap=data["gap"],
            ambient=data["ambient"],
            ambient_shadowed=data.get("ambient_shadowed"),
            sweep=data["sweep"],
            headline=Headline.from_json(data["headline"]),
            artefacts=data.get("artefacts"),
            figures={k: f for k, f in figures.items() if f},
            notes=tuple(data.get("notes", ())),
            settings=data["settings"],
            reference_noise=data.get("reference_noise"),
            claims=tuple(data.get("claims", ())),
        )


@dataclass(frozen=True)
class SceneResult:
    """One scene of the report, ok or failed (then ``findings`` is None and ``error`` says why).

    timings: stage -> seconds of this run; seconds: their sum. skipped / restored_from_cache: this
    run reused the results (from ``--out`` / from the cache); not stored in the file.
    """

    scene: str
    source: str | None
    status: str
    format: int = RESULTS_FORMAT
    description: str | None = None
    name_in_file: str | None = None
    findings: SceneFindings | None = None
    inputs: JsonMap | None = None
    inputs_hash: str | None = None
    reference: JsonMap | None = None
    versions: JsonMap = field(default_factory=dict)
    config: JsonMap = field(default_factory=dict)
    error: str | None = None
    traceback: str | None = None
    timings: Mapping[str, float] = field(default_factory=dict)
    seconds: float = 0.0
    skipped: bool = False
    restored_from_cache: bool = False
    import_source: str | None = None
    import_mapping: tuple[tuple[str, str, str], ...] | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {
            "scene": self.scene,
            "source": self.source,
            "status": self.status,
            "format": self.format,
        }
        for key in ("description", "name_in_file"):
            if getattr(self, key) is not None:
                data[key] = getattr(self, key)
        if self.findings is not None:
            data.update(self.findings.to_json())
        for key in ("inputs", "inputs_hash", "reference", "error", "traceback", "import_source"):
            if getattr(self, key) is not None:
                data[key] = getattr(self, key)
        if self.import_mapping is not None:
            data["import_mapping"] = [list(entry) for entry in self.import_mapping]
        data.update(
            versions=self.versions, config=self.config, timings=dict(self.timings), seconds=self.seconds
        )
        for key in ("skipped", "restored_from_cache"):
            if getattr(self, key):
                data[key] = True
        return to_jsonable(data)

    @classmethod
    def from_json(cls, data: JsonMap) -> SceneResult:
        findings = SceneFindings.from_json(data) if all(k in data for k in ("images", "headline")) else None
        return cls(
            scene=data["scene"],
            source=data.get("source"),
            status=data.get("status", "failed"),
            format=data.get("format", RESULTS_FORMAT),
            description=data.get("description"),
            name_in_file=data.get("name_in_file"),
            findings=findings,
            inputs=data.get("inputs"),
            inputs_hash=data.get("inputs_hash"),
            reference=data.get("reference"),
            versions=data.get("versions", {}),
            config=data.get("config", {}),
            error=data.get("error"),
            traceback=data.get("traceback"),
            timings=dict(data.get("timings", {})),
            seconds=data.get("seconds", 0.0),
            skipped=bool(data.get("skipped")),
            restored_from_cache=bool(data.get("restored_from_cache")),
            import_source=data.get("import_source"),
            import_mapping=None
            if data.get("import_mapping") is None
            else tuple((str(a), str(b), str(c)) for a, b, c in data["import_mapping"]),
        )
