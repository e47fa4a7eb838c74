"""The mapping record: item by item, how a scene was represented in Mitsuba.

A :class:`Mapping` says for every item of a translated scene (camera, shapes, materials, lights,
ambient, background, depth cueing) whether the physical scene is an *exact* counterpart of the
empirical one, an *approximation* (and which), or whether the item is *not represented*
(:data:`STATUSES`). ``reference.translate`` fills it through a :class:`MappingRecorder`; references
carry it (``reference.result.Reference.mapping``) and the report shows it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["STATUSES", "TRANSLATION_VERSION", "Mapping", "MappingEntry", "MappingRecorder"]

#: Changes whenever the translation (and so every reference rendered through it) changes; part of
#: every :class:`Mapping` and of the reference cache key.
# 2: directly visible area emitters; 3: meshes no longer carry the area-light rectangles.
TRANSLATION_VERSION = "localillum-translate-3"

STATUSES = ("exact", "approximated", "not represented")


@dataclass(frozen=True)
class MappingEntry:
    """How one scene item is represented: ``status`` in :data:`STATUSES`, ``note`` says how/why."""

    item: str
    status: str
    note: str

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(
                f"MappingEntry {self.item!r}: status must be one of {STATUSES}, got {self.status!r}"
            )

    def line(self) -> str:
        """``"item: status: note"``."""
        return f"{self.item}: {self.status}: {self.note}"


@dataclass(frozen=True)
class Mapping:
    """Item-by-item record of the translation of one scene (in scene order).

    Items are named like the scene keys: ``camera``, ``shapes[0] (sphere 'ball')``,
    ``materials.shiny``, ``lights[2] (spot)``, ``ambient``, ``background``, ``depth_cue``.
    """

    entries: tuple[MappingEntry, ...]
    version: str = TRANSLATION_VERSION

    @property
    def exact(self) -> bool:
        """True when every item is represented exactly."""
        return all(entry.status == "exact" for entry in self.entries)

    def with_status(self, status: str) -> tuple[MappingEntry, ...]:
        """The entries whose status is ``status``, in scene order."""
        return tuple(entry for entry in self.entries if entry.status == status)

    @property
    def approximations(self) -> tuple[MappingEntry, ...]:
        return self.with_status("approximated")

    @property
    def not_represented(self) -> tuple[MappingEntry, ...]:
        return self.with_status("not represented")

    def __getitem__(self, item: str) -> MappingEntry:
        """The entry whose item is ``item`` or starts with ``item + " "`` (``"shapes[0]"``)."""
        for entry in self.entries:
            if entry.item == item or entry.item.startswith(item + " "):
                return entry
        raise KeyError(item)

    def notes(self) -> list[str]:
        """One line per item that is not exact (empty when the mapping is exact)."""
        return [entry.line() for entry in self.entries if entry.status != "exact"]

    def to_json(self) -> dict:
        """``{"version": ..., "entries": [[item, status, note], ...]}`` (read by :meth:`from_json`)."""
        return {
            "version": self.version,
            "entries": [[entry.item, entry.status, entry.note] for entry in self.entries],
        }

    @classmethod
    def from_json(cls, data: dict) -> Mapping:
        try:
            entries = tuple(MappingEntry(str(i), str(s), str(n)) for i, s, n in data["entries"])
            return cls(entries, str(data["version"]))
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"Mapping.from_json: not a mapping record ({error})") from None


class MappingRecorder:
    """Collects the :class:`MappingEntry` records of one translation, in the order they are added."""

    def __init__(self) -> None:
        self.entries: list[MappingEntry] = []

    def add(self, item: str, status: str, note: str) -> None:
        """Record ``item`` as ``status`` (one of :data:`STATUSES`) with an explanatory ``note``."""
        self.entries.append(MappingEntry(item, status, note))

    def mapping(self) -> Mapping:
        """The :class:`Mapping` of everything recorded so far."""
        return Mapping(tuple(self.entries))
