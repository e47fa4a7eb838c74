"""Typed results of the report: one scene (:class:`SceneResult`), the Stability page
(:class:`StabilityResult`) and the index (:class:`ReportIndex`), each with ``to_json`` /
``from_json``.

``to_json()`` gives exactly the JSON of results format 1 (``results.json`` of a scene, of the
Stability page, and ``index.json``; reports/README.md describes the keys), and
``from_json(to_json())`` gives back an equal object, so a page can be rebuilt from its file and
files written before these types existed read unchanged (tests/fixtures/report_format1).

The parts computed by other modules keep those modules' own JSON (``JsonMap``, read-only by
convention): the gap decomposition and ambient fits (:meth:`comparison.gap.GapResult.to_dict`),
the sweep (:mod:`comparison.sweep`), the artefact measures and the stability sweeps. Non-finite
numbers are floats here and become ``"inf"`` / ``null`` in the files (:func:`comparison.results.to_jsonable`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .results import to_jsonable

__all__ = [
    "RESULTS_FORMAT",
    "STABILITY_FORMAT",
    "ChainImageRecord",
    "ChainMetrics",
    "FigureFiles",
    "Headline",
    "IndexRow",
    "JsonMap",
    "ReportIndex",
    "SceneFindings",
    "SceneResult",
    "StabilityEntry",
    "StabilityIndex",
    "StabilityResult",
]

#: Version of a scene's results.json (bump it, and say what changed in reports/README.md, when a
#: key changes meaning).
RESULTS_FORMAT = 1
#: Version of the Stability page's results.json.
STABILITY_FORMAT = 1

JsonMap = Mapping[str, Any]


def _number(value: Any) -> Any:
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
    set) the reference's provenance and translation record (``mapping``: (item, status, note))."""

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

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"label": self.label, "png": self.png}
        if self.integrator is None:
            data["seconds"] = self.seconds
            return data
        data.update(integrator=self.integrator, spp=self.spp, seed=self.seed, variant=self.variant,
                    mitsuba_version=self.mitsuba_version, seconds=self.seconds, cache_hit=self.cache_hit,
                    scene_hash=self.scene_hash, mapping=[list(m) for m in self.mapping])
        return data

    @classmethod
    def from_json(cls, name: str, data: JsonMap) -> ChainImageRecord:
        return cls(name=name, label=data["label"], png=data["png"], seconds=data.get("seconds"),
                   integrator=data.get("integrator"), spp=data.get("spp"), seed=data.get("seed"),
                   variant=data.get("variant"), mitsuba_version=data.get("mitsuba_version"),
                   cache_hit=data.get("cache_hit"), scene_hash=data.get("scene_hash"),
                   mapping=tuple((str(a), str(b), str(c)) for a, b, c in data.get("mapping", ())))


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
        values = {k: _number(v) for k, v in data.items() if k != "undefined"}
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
        return {"total_relmse": self.total_relmse, "fractions": dict(self.fractions),
                "ambient_recovered": self.ambient_recovered, "best_ambient": self.best_ambient,
                "budget": self.budget, "pick": self.pick, "pick_renderer": self.pick_renderer,
                "pick_seconds": self.pick_seconds, "crossover_relmse": self.crossover_relmse,
                "rasterizer_floor_relmse": self.rasterizer_floor_relmse}

    @classmethod
    def from_json(cls, data: JsonMap) -> Headline:
        return cls(total_relmse=_number(data.get("total_relmse")),
                   fractions={k: _number(v) for k, v in (data.get("fractions") or {}).items()},
                   ambient_recovered=_number(data.get("ambient_recovered")),
                   best_ambient=_number(data.get("best_ambient")), budget=_number(data.get("budget")),
                   pick=data.get("pick"), pick_renderer=data.get("pick_renderer"),
                   pick_seconds=_number(data.get("pick_seconds")),
                   crossover_relmse=_number(data.get("crossover_relmse")),
                   rasterizer_floor_relmse=_number(data.get("rasterizer_floor_relmse")))


#: Keys of a scene's results.json that belong to :class:`SceneFindings`.
_FINDING_KEYS = ("scene_name", "size", "scene_hash", "triangles", "excluded_pixels", "exposure", "tonemap",
                 "images", "metrics", "gap", "ambient", "ambient_shadowed", "sweep", "headline", "artefacts",
                 "figures", "notes", "settings")


@dataclass(frozen=True)
class SceneFindings:
    """What the analysis of one scene found (the computed part of a successful SceneResult).

    size: (width, height) px of the resized scene; triangles: chain image -> triangle count;
    excluded_pixels: pixels left out of every measure (area lights seen by the camera); exposure:
    display exposure in stops; images / metrics: in gap-chain order; figures: chart name -> files.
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

    def to_json(self) -> dict[str, Any]:
        return to_jsonable({
            "scene_name": self.scene_name, "size": list(self.size), "scene_hash": self.scene_hash,
            "triangles": dict(self.triangles), "excluded_pixels": self.excluded_pixels,
            "exposure": self.exposure, "tonemap": self.tonemap,
            "images": {r.name: r.to_json() for r in self.images},
            "metrics": {m.image: m.to_json() for m in self.metrics},
            "gap": self.gap, "ambient": self.ambient, "ambient_shadowed": self.ambient_shadowed,
            "sweep": self.sweep, "headline": self.headline.to_json(), "artefacts": self.artefacts,
            "figures": {k: f.to_json() for k, f in self.figures.items()}, "notes": list(self.notes),
            "settings": self.settings})

    @classmethod
    def from_json(cls, data: JsonMap) -> SceneFindings:
        figures = {k: FigureFiles.from_json(v) for k, v in data["figures"].items()}
        width, height = data["size"]
        return cls(scene_name=data["scene_name"], size=(width, height), scene_hash=data["scene_hash"],
                   triangles=dict(data["triangles"]), excluded_pixels=data["excluded_pixels"],
                   exposure=data["exposure"], tonemap=data["tonemap"],
                   images=tuple(ChainImageRecord.from_json(k, v) for k, v in data["images"].items()),
                   metrics=tuple(ChainMetrics.from_json(k, v) for k, v in data["metrics"].items()),
                   gap=data["gap"], ambient=data["ambient"], ambient_shadowed=data.get("ambient_shadowed"),
                   sweep=data["sweep"], headline=Headline.from_json(data["headline"]),
                   artefacts=data.get("artefacts"), figures={k: f for k, f in figures.items() if f},
                   notes=tuple(data.get("notes", ())), settings=data["settings"])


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
        data: dict[str, Any] = {"scene": self.scene, "source": self.source, "status": self.status,
                                "format": self.format}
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
        data.update(versions=self.versions, config=self.config, timings=dict(self.timings), seconds=self.seconds)
        for key in ("skipped", "restored_from_cache"):
            if getattr(self, key):
                data[key] = True
        return to_jsonable(data)

    @classmethod
    def from_json(cls, data: JsonMap) -> SceneResult:
        findings = SceneFindings.from_json(data) if all(k in data for k in ("images", "headline")) else None
        return cls(scene=data["scene"], source=data.get("source"), status=data.get("status", "failed"),
                   format=data.get("format", RESULTS_FORMAT), description=data.get("description"),
                   name_in_file=data.get("name_in_file"), findings=findings, inputs=data.get("inputs"),
                   inputs_hash=data.get("inputs_hash"), reference=data.get("reference"),
                   versions=data.get("versions", {}), config=data.get("config", {}), error=data.get("error"),
                   traceback=data.get("traceback"), timings=dict(data.get("timings", {})),
                   seconds=data.get("seconds", 0.0), skipped=bool(data.get("skipped")),
                   restored_from_cache=bool(data.get("restored_from_cache")),
                   import_source=data.get("import_source"),
                   import_mapping=None if data.get("import_mapping") is None else
                   tuple((str(a), str(b), str(c)) for a, b, c in data["import_mapping"]))


@dataclass(frozen=True)
class StabilityEntry:
    """One sweep of the Stability page: its name, side ("empirical" / "reference"), chart and
    time, and either ``body`` (the sweep's own JSON: checks, headline, method, series; for a
    reference case also case, integrator, trust, trustworthy_spp, max_spp) or ``error``."""

    name: str
    side: str
    body: JsonMap = field(default_factory=dict)
    figure: FigureFiles | None = None
    seconds: float | None = None
    error: str | None = None
    traceback: str | None = None

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {**self.body, "name": self.name, "side": self.side}
        if self.error is not None:
            data.update(error=self.error, traceback=self.traceback)
            return to_jsonable(data)
        data.update(figure=None if self.figure is None else self.figure.to_json(), seconds=self.seconds)
        return to_jsonable(data)

    @classmethod
    def from_json(cls, data: JsonMap) -> StabilityEntry:
        body = {k: v for k, v in data.items()
                if k not in ("name", "side", "figure", "seconds", "error", "traceback")}
        return cls(name=data["name"], side=data.get("side", ""), body=body,
                   figure=FigureFiles.from_json(data.get("figure")), seconds=data.get("seconds"),
                   error=data.get("error"), traceback=data.get("traceback"))


@dataclass(frozen=True)
class StabilityResult:
    """The Stability page (its results.json): status, options, versions and one entry per sweep."""

    status: str
    config: JsonMap
    cases: tuple[str, ...]
    versions: JsonMap
    reference: JsonMap
    sweeps: tuple[StabilityEntry, ...] = ()
    name: str = "stability"
    format: int = STABILITY_FORMAT
    inputs: JsonMap | None = None
    inputs_hash: str | None = None
    error: str | None = None
    traceback: str | None = None
    seconds: float | None = None
    skipped: bool = False
    restored_from_cache: bool = False

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"name": self.name, "status": self.status, "format": self.format,
                                "config": self.config, "cases": list(self.cases), "versions": self.versions,
                                "reference": self.reference, "sweeps": [s.to_json() for s in self.sweeps]}
        for key in ("inputs", "inputs_hash", "error", "traceback"):
            if getattr(self, key) is not None:
                data[key] = getattr(self, key)
        if self.seconds is not None:
            data["seconds"] = self.seconds
        for key in ("skipped", "restored_from_cache"):
            if getattr(self, key):
                data[key] = True
        return to_jsonable(data)

    @classmethod
    def from_json(cls, data: JsonMap) -> StabilityResult:
        return cls(status=data.get("status", "failed"), config=data.get("config", {}),
                   cases=tuple(data.get("cases", ())), versions=data.get("versions", {}),
                   reference=data.get("reference", {}),
                   sweeps=tuple(StabilityEntry.from_json(s) for s in data.get("sweeps", ())),
                   name=data.get("name", "stability"), format=data.get("format", STABILITY_FORMAT),
                   inputs=data.get("inputs"), inputs_hash=data.get("inputs_hash"), error=data.get("error"),
                   traceback=data.get("traceback"), seconds=data.get("seconds"),
                   skipped=bool(data.get("skipped")), restored_from_cache=bool(data.get("restored_from_cache")))


@dataclass(frozen=True)
class IndexRow:
    """The index.json / index.csv row of one scene (``values``: column -> value, the columns of
    :data:`comparison.site.INDEX_COLUMNS` plus ``page`` and ``results``)."""

    values: JsonMap

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def to_json(self) -> dict[str, Any]:
        return to_jsonable(dict(self.values))

    @classmethod
    def from_json(cls, data: JsonMap) -> IndexRow:
        return cls(values={k: _number(v) for k, v in data.items()})


@dataclass(frozen=True)
class StabilityIndex:
    """The index.json entry of the Stability page: status, where its files are, one row per sweep
    (the stability.csv columns plus checks, passed and headline)."""

    status: str
    skipped: bool
    error: str | None
    seconds: float | None
    inputs_hash: str | None
    page: str
    results: str
    csv: str
    sweeps: tuple[JsonMap, ...]

    def to_json(self) -> dict[str, Any]:
        return to_jsonable({"status": self.status, "skipped": self.skipped, "error": self.error,
                            "seconds": self.seconds, "inputs_hash": self.inputs_hash, "page": self.page,
                            "results": self.results, "csv": self.csv, "sweeps": list(self.sweeps)})

    @classmethod
    def from_json(cls, data: JsonMap) -> StabilityIndex:
        return cls(status=data["status"], skipped=bool(data["skipped"]), error=data.get("error"),
                   seconds=data.get("seconds"), inputs_hash=data.get("inputs_hash"), page=data["page"],
                   results=data["results"], csv=data["csv"], sweeps=tuple(data.get("sweeps", ())))


@dataclass(frozen=True)
class ReportIndex:
    """index.json: one row per scene, the Stability entry, the options, versions and run time."""

    scenes: tuple[IndexRow, ...]
    stability: StabilityIndex | None
    config: JsonMap
    versions: JsonMap
    seconds: float

    def to_json(self) -> dict[str, Any]:
        return to_jsonable({"scenes": [r.to_json() for r in self.scenes],
                            "stability": None if self.stability is None else self.stability.to_json(),
                            "config": self.config, "versions": self.versions, "seconds": self.seconds})

    @classmethod
    def from_json(cls, data: JsonMap) -> ReportIndex:
        stability = data.get("stability")
        return cls(scenes=tuple(IndexRow.from_json(r) for r in data.get("scenes", ())),
                   stability=None if stability is None else StabilityIndex.from_json(stability),
                   config=data.get("config", {}), versions=data.get("versions", {}),
                   seconds=data.get("seconds", 0.0))
