"""Typed index of the report (index.json): :class:`ReportIndex`, one :class:`IndexRow` per scene and
the :class:`StabilityIndex` entry, with ``to_json`` / ``from_json`` as the scene results of
:mod:`comparison.results.scene` (results format 1; reports/README.md describes the keys).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .files import to_jsonable
from .scene import JsonMap, number_from_json

__all__ = ["IndexRow", "ReportIndex", "StabilityIndex"]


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
        return cls(values={k: number_from_json(v) for k, v in data.items()})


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
        return to_jsonable(
            {
                "status": self.status,
                "skipped": self.skipped,
                "error": self.error,
                "seconds": self.seconds,
                "inputs_hash": self.inputs_hash,
                "page": self.page,
                "results": self.results,
                "csv": self.csv,
                "sweeps": list(self.sweeps),
            }
        )

    @classmethod
    def from_json(cls, data: JsonMap) -> StabilityIndex:
        return cls(
            status=data["status"],
            skipped=bool(data["skipped"]),
            error=data.get("error"),
            seconds=data.get("seconds"),
            inputs_hash=data.get("inputs_hash"),
            page=data["page"],
            results=data["results"],
            csv=data["csv"],
            sweeps=tuple(data.get("sweeps", ())),
        )


@dataclass(frozen=True)
class ReportIndex:
    """index.json: one row per scene, the Stability entry, the options, versions and run time."""

    scenes: tuple[IndexRow, ...]
    stability: StabilityIndex | None
    config: JsonMap
    versions: JsonMap
    seconds: float

    def to_json(self) -> dict[str, Any]:
        return to_jsonable(
            {
                "scenes": [r.to_json() for r in self.scenes],
                "stability": None if self.stability is None else self.stability.to_json(),
                "config": self.config,
                "versions": self.versions,
                "seconds": self.seconds,
            }
        )

    @classmethod
    def from_json(cls, data: JsonMap) -> ReportIndex:
        stability = data.get("stability")
        return cls(
            scenes=tuple(IndexRow.from_json(r) for r in data.get("scenes", ())),
            stability=None if stability is None else StabilityIndex.from_json(stability),
            config=data.get("config", {}),
            versions=data.get("versions", {}),
            seconds=data.get("seconds", 0.0),
        )
