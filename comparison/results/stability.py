"""Typed results of the Stability page (its results.json): :class:`StabilityResult`, one
:class:`StabilityEntry` per sweep, with ``to_json`` / ``from_json`` as the scene results of
:mod:`comparison.results.scene` (results format 1; reports/README.md describes the keys).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .files import to_jsonable
from .scene import FigureFiles, JsonMap

__all__ = ["STABILITY_FORMAT", "StabilityEntry", "StabilityResult"]

#: Version of the Stability page's results.json.
STABILITY_FORMAT = 1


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
        body = {
            k: v
            for k, v in data.items()
            if k not in ("name", "side", "figure", "seconds", "error", "traceback")
        }
        return cls(
            name=data["name"],
            side=data.get("side", ""),
            body=body,
            figure=FigureFiles.from_json(data.get("figure")),
            seconds=data.get("seconds"),
            error=data.get("error"),
            traceback=data.get("traceback"),
        )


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
        data: dict[str, Any] = {
            "name": self.name,
            "status": self.status,
            "format": self.format,
            "config": self.config,
            "cases": list(self.cases),
            "versions": self.versions,
            "reference": self.reference,
            "sweeps": [s.to_json() for s in self.sweeps],
        }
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
        return cls(
            status=data.get("status", "failed"),
            config=data.get("config", {}),
            cases=tuple(data.get("cases", ())),
            versions=data.get("versions", {}),
            reference=data.get("reference", {}),
            sweeps=tuple(StabilityEntry.from_json(s) for s in data.get("sweeps", ())),
            name=data.get("name", "stability"),
            format=data.get("format", STABILITY_FORMAT),
            inputs=data.get("inputs"),
            inputs_hash=data.get("inputs_hash"),
            error=data.get("error"),
            traceback=data.get("traceback"),
            seconds=data.get("seconds"),
            skipped=bool(data.get("skipped")),
            restored_from_cache=bool(data.get("restored_from_cache")),
        )
