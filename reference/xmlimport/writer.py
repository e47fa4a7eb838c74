"""Writing an imported scene: the TOML, its mesh files and the import record, atomically.

Everything is written into a fresh temporary folder beside the output and validated there (the
TOML is loaded back with :func:`localillum.scenefile.load_scene`); only then are the mesh folder,
the record and finally the TOML moved into place. On any error the temporary folder is removed
and nothing of the output exists half-written.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from localillum.scene import Scene
from localillum.scenefile import load_scene
from reference.mapping import Mapping
from reference.xmlimport.meshfiles import MeshBuffers, write_ply
from reference.xmlimport.tomltext import toml_text

__all__ = ["mesh_folder", "read_record", "record_path", "write_scene"]


def mesh_folder(toml_path: Path) -> Path:
    """The folder of an imported scene's mesh files: ``<stem>_meshes`` beside the TOML."""
    return toml_path.with_name(f"{toml_path.stem}_meshes")


def record_path(toml_path: Path) -> Path:
    """The import record (source XML, mapping, film filter): ``<stem>.import.json``."""
    return toml_path.with_name(f"{toml_path.stem}.import.json")


def write_scene(
    toml_path: Path,
    table: dict[str, Any],
    meshes: dict[str, MeshBuffers],
    record: dict[str, Any],
    header: str,
) -> Scene:
    """Write ``table`` (mesh files named relative to the TOML's folder) and ``meshes`` ({relative
    name: buffers}); return the scene loaded back from its final place."""
    toml_path = Path(toml_path).resolve()
    toml_path.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{toml_path.name}.", dir=toml_path.parent))
    try:
        folder = mesh_folder(toml_path)
        staged_meshes = staging / folder.name
        staged_meshes.mkdir()
        for name, mesh in meshes.items():
            write_ply(staging / name, mesh)
        staged_toml = staging / toml_path.name
        staged_toml.write_text(toml_text(table, header), encoding="utf-8")
        load_scene(staged_toml)  # validate before anything is moved into place
        staged_record = staging / record_path(toml_path).name
        staged_record.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        if folder.exists():
            old = staging / "previous_meshes"
            os.replace(folder, old)
        if meshes:
            os.replace(staged_meshes, folder)
        os.replace(staged_record, record_path(toml_path))
        os.replace(staged_toml, toml_path)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return load_scene(toml_path)


def read_record(toml_path: str | Path) -> dict[str, Any] | None:
    """The import record of a TOML written by the import (``mapping`` as a :class:`Mapping`), or
    None for other scenes."""
    path = record_path(Path(toml_path).resolve())
    if not path.is_file():
        return None
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    data["mapping"] = Mapping.from_json(data["mapping"])
    return data
