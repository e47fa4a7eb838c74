"""The report's folder cache: a finished scene's (or the Stability page's) output folder, kept by
its inputs hash under ``<cache>/comparison/scenes/<inputs hash>/`` so that a report into a new
``--out`` with a warm cache copies unchanged folders instead of recomputing them.

An entry is written by copying into a temporary sibling folder and renaming it into place, so a
reader sees a whole entry or none; on restore, ``results.json`` is copied last (it is what says
"this folder is finished").
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from .results import read_json, write_text

__all__ = ["cache_entry", "restore_folder", "store_folder"]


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


def restore_folder(cache_dir: str | os.PathLike | None, inputs_hash: str,
                   folder: Path) -> dict[str, Any] | None:
    """Copy a cached finished folder into ``folder`` (results.json last); its parsed results.json,
    or None when the cache has no finished entry for ``inputs_hash``."""
    entry = cache_entry(cache_dir, inputs_hash)
    if entry is None:
        return None
    stored = read_json(entry / "results.json")
    if not stored or stored.get("status") != "ok" or stored.get("inputs_hash") != inputs_hash:
        return None
    folder.mkdir(parents=True, exist_ok=True)
    for item in sorted(entry.iterdir()):
        if item.is_file() and item.name != "results.json":
            shutil.copy2(item, folder / item.name)
    write_text(folder / "results.json", (entry / "results.json").read_bytes())
    return dict(stored)
