"""The report's folder cache: a finished scene's (or the Stability page's) output folder, kept by
its inputs hash under ``<cache>/comparison/scenes/<inputs hash>/`` so that a report into a new
``--out`` with a warm cache copies unchanged folders instead of recomputing them.

An entry is written by copying into a temporary sibling folder and renaming it into place, so a
reader sees a whole entry or none; on restore, ``results.json`` is copied last (it is what says
"this folder is finished").

Checksums: every finished folder (in ``--out`` and in the cache) holds ``checksums.json``, the
SHA-256 of each of its other files (:func:`write_checksums`). A folder is reused only when every
listed file is present with its checksum (:func:`verify_checksums`): a truncated PNG, a zero-length
page or a missing chart makes a cache entry be deleted and the scene recomputed, never copied.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import shutil
import tempfile
from pathlib import Path
from typing import Any

from ..results.files import read_json, write_text

__all__ = [
    "CHECKSUMS",
    "StageCheckpoints",
    "cache_entry",
    "restore_folder",
    "store_folder",
    "verify_checksums",
    "write_checksums",
]

#: The checksum manifest of a finished folder: {file name: SHA-256 hex}, results.json excluded
#: (it is written after the manifest and says the folder is finished).
CHECKSUMS = "checksums.json"


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_checksums(folder: Path) -> None:
    """Write ``folder/checksums.json`` for every file in it but results.json and itself."""
    sums = {
        item.name: _sha256(item)
        for item in sorted(folder.iterdir())
        if item.is_file() and item.name not in (CHECKSUMS, "results.json") and not item.name.startswith(".")
    }
    write_text(folder / CHECKSUMS, json.dumps(sums, indent=1, sort_keys=True))


def verify_checksums(folder: Path) -> bool:
    """True when ``folder`` has a manifest and every file it lists has its recorded SHA-256."""
    sums = read_json(folder / CHECKSUMS)
    if not isinstance(sums, dict) or not sums:
        return False
    try:
        return all(isinstance(v, str) and _sha256(folder / k) == v for k, v in sums.items())
    except OSError:
        return False


def cache_entry(cache_dir: str | os.PathLike | None, inputs_hash: str | None) -> Path | None:
    """The cache folder of one inputs hash, or None without a cache or a hash."""
    if cache_dir is None or not inputs_hash:
        return None
    return Path(cache_dir) / "comparison" / "scenes" / inputs_hash


def store_folder(cache_dir: str | os.PathLike | None, inputs_hash: str | None, folder: Path) -> None:
    """Keep a finished folder's files in the cache (no-op when the entry exists already).

    A failed copy (disk full, permissions) leaves no entry: the cache is an optimisation.
    """
    entry = cache_entry(cache_dir, inputs_hash)
    if entry is None or entry.is_dir():
        return
    entry.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=entry.parent, prefix=f".{entry.name}."))
    try:
        for item in folder.iterdir():
            if item.is_file():
                shutil.copy2(item, staging / item.name)
        os.replace(staging, entry)
    except OSError:
        shutil.rmtree(staging, ignore_errors=True)


def restore_folder(
    cache_dir: str | os.PathLike | None, inputs_hash: str, folder: Path
) -> dict[str, Any] | None:
    """Copy a cached finished folder into ``folder`` (results.json last); its parsed results.json,
    or None when the cache has no finished entry for ``inputs_hash``."""
    entry = cache_entry(cache_dir, inputs_hash)
    if entry is None:
        return None
    if not entry.is_dir():
        return None
    stored = read_json(entry / "results.json")
    valid = (
        isinstance(stored, dict) and stored.get("status") == "ok" and stored.get("inputs_hash") == inputs_hash
    )
    if not valid or not verify_checksums(entry):
        # Corrupt (only finished, verified folders are stored): drop it, so that the recomputed
        # scene is stored again (store_folder keeps an existing entry).
        shutil.rmtree(entry, ignore_errors=True)
        return None
    folder.mkdir(parents=True, exist_ok=True)
    for item in sorted(entry.iterdir()):
        if item.is_file() and item.name != "results.json" and not item.name.startswith("."):
            shutil.copy2(item, folder / item.name)
    write_text(folder / "results.json", (entry / "results.json").read_bytes())
    return dict(stored)


class StageCheckpoints:
    """A scene's finished stages (``analysis``, ``artefacts``), kept while the scene is unfinished so
    that a killed batch resumes *inside* the scene instead of at its first stage.

    Stored under ``<cache>/comparison/checkpoints/<inputs hash>/<stage>.pkl`` (pickle: the stages
    return dataclasses of arrays; the cache is the user's own directory, trusted as the reference
    cache is) with a SHA-256 beside each, verified on load; a corrupt or unreadable checkpoint is
    recomputed. :meth:`clear` removes them once the scene's folder is finished. Without a cache
    directory nothing is kept.
    """

    def __init__(self, cache_dir: str | os.PathLike | None, inputs_hash: str | None) -> None:
        self.folder = (
            None
            if cache_dir is None or not inputs_hash
            else Path(cache_dir) / "comparison" / "checkpoints" / inputs_hash
        )

    def load(self, stage: str) -> Any:
        """The saved value of ``stage``, or None when there is none (or it does not verify)."""
        if self.folder is None:
            return None
        path = self.folder / f"{stage}.pkl"
        try:
            data = path.read_bytes()
            expected = (self.folder / f"{stage}.sha256").read_text(encoding="ascii").strip()
        except OSError:
            return None
        if hashlib.sha256(data).hexdigest() != expected:
            return None
        try:
            return pickle.loads(data)
        except Exception:  # a checkpoint of an older code version: recompute the stage
            return None

    def save(self, stage: str, value: Any) -> None:
        """Keep ``value`` as the result of ``stage`` (atomically; a failure only loses the checkpoint)."""
        if self.folder is None:
            return
        try:
            data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
            self.folder.mkdir(parents=True, exist_ok=True)
            write_text(self.folder / f"{stage}.pkl", data)
            write_text(self.folder / f"{stage}.sha256", hashlib.sha256(data).hexdigest())
        except (OSError, pickle.PicklingError, TypeError):
            return

    def clear(self) -> None:
        if self.folder is not None:
            shutil.rmtree(self.folder, ignore_errors=True)
