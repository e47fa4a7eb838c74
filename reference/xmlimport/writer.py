"""Writing an imported scene: the TOML, its mesh files and the import record, atomically, and
never over anything the import did not write.

:func:`plan_outputs` decides where everything goes before any work is done: the TOML path must
end in ``.toml`` and may not be a file the scene reads (the XML, an include, a mesh, a texture;
symbolic links followed); an existing TOML or record is replaced only when the import wrote it
(the record keeps the SHA-256 of the TOML and of every mesh file it wrote, and they still
match); the mesh folder ``<stem>_meshes`` is replaced only under the same condition, otherwise
the first free ``<stem>_meshes-2``, ``-3``, ... is used, so a user's folder of that name is
never touched. Special files and directories in the way are refused (:class:`OutputError`).

:func:`write_scene` writes everything into a fresh temporary folder beside the output and
validates it there (the TOML is loaded back with :func:`localillum.scenefile.load_scene`; an
error names the XML element, not the temporary file); only then are the mesh folder, the record
and finally the TOML moved into place. On any error, SIGINT or SIGTERM the temporary folder is
removed and nothing of the output exists half-written.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from localillum.errors import OutputError
from localillum.scene import Scene, SceneError
from localillum.scenefile import load_scene
from reference.mapping import Mapping
from reference.xmlimport.loader import XMLImportError
from reference.xmlimport.meshfiles import MeshBuffers, write_ply
from reference.xmlimport.tomltext import toml_text

__all__ = [
    "RECORD_VERSION",
    "OutputPlan",
    "mesh_folder",
    "plan_outputs",
    "read_record",
    "record_path",
    "write_scene",
]

#: The ``version`` every import record starts with (``reference.xmlimport.IMPORT_VERSION``).
RECORD_VERSION = "localillum-xmlimport-"


def mesh_folder(toml_path: Path) -> Path:
    """The default folder of an imported scene's mesh files: ``<stem>_meshes`` beside the TOML."""
    return toml_path.with_name(f"{toml_path.stem}_meshes")


def record_path(toml_path: Path) -> Path:
    """The import record (source XML, mapping, film filter): ``<stem>.import.json``."""
    return toml_path.with_name(f"{toml_path.stem}.import.json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(frozen=True)
class OutputPlan:
    """Where an import writes: ``toml``, ``record`` and the mesh folder ``meshes`` (all
    absolute, links resolved); ``previous``: the mesh folder of the import being replaced, when
    it is still as that import wrote it (removed once the new one is in place), else None."""

    toml: Path
    record: Path
    meshes: Path
    previous: Path | None


def _own_record(toml: Path) -> dict[str, Any] | None:
    """The record beside ``toml`` when the import wrote both and the TOML is unchanged."""
    path = record_path(toml)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        outputs = data["outputs"]
        if not str(data["version"]).startswith(RECORD_VERSION):
            return None
        if toml.exists() and _sha256(toml) != outputs["toml"]:
            return None
        return data if isinstance(outputs.get("mesh_files"), dict) else None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _folder_is(folder: Path, files: dict[str, str]) -> bool:
    """True when ``folder`` holds exactly ``files`` (name -> SHA-256), unchanged."""
    try:
        present = {p.name for p in folder.iterdir()}
        if folder.is_symlink() or present != set(files):
            return False
        return all(
            (folder / name).is_file() and _sha256(folder / name) == digest for name, digest in files.items()
        )
    except OSError:
        return False


def plan_outputs(toml_path: str | os.PathLike[str], inputs: Iterable[Path]) -> OutputPlan:
    """Check ``-o`` and choose the output paths (module docstring); raises :class:`OutputError`."""
    given = Path(toml_path)
    if given.suffix.lower() != ".toml" or given.name.startswith("."):
        raise OutputError(f"-o {str(given)!r}: expected a scene file name ending in .toml")
    toml = Path(os.path.realpath(given))
    ancestor = toml.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(f"-o {str(given)!r}: {ancestor} is not a directory")
    read = {Path(os.path.realpath(p)) for p in inputs}
    record = record_path(toml)
    for path, what in ((toml, "the scene TOML"), (record, "the import record")):
        if path in read:
            raise OutputError(
                f"-o {str(given)!r}: {what} {path} is an input of this run (the scene reads it)"
            )
        if path.exists() and not path.is_file():
            raise OutputError(f"-o {str(given)!r}: {path} exists and is not a regular file")
    previous_record = _own_record(toml)
    for path, what in ((toml, "exists"), (record, "exists")):
        if path.exists() and previous_record is None:
            raise OutputError(
                f"-o {str(given)!r}: {path} {what} and was not written by localillum import (or was "
                "changed since); choose another -o or move it away: nothing is overwritten"
            )
    previous = None
    if previous_record is not None:
        name = str(previous_record["outputs"].get("meshes", ""))
        if name and os.sep not in name and name not in (".", ".."):
            folder = toml.parent / name
            holds_input = any(p.is_relative_to(Path(os.path.realpath(folder))) for p in read)
            if not holds_input and _folder_is(folder, previous_record["outputs"]["mesh_files"]):
                previous = folder
    meshes = mesh_folder(toml)
    number = 1
    while (meshes.exists() or meshes.is_symlink()) and meshes != previous:
        number += 1
        meshes = toml.with_name(f"{toml.stem}_meshes-{number}")
    return OutputPlan(toml, record, meshes, previous)


def write_scene(
    plan: OutputPlan,
    table: dict[str, Any],
    meshes: dict[str, MeshBuffers],
    record: dict[str, Any],
    header: str,
    source: str,
    element_of: Callable[[str], str],
) -> Scene:
    """Write ``table`` (its mesh files named ``<plan.meshes name>/<file>``) and ``meshes``
    ({file name: buffers}) as ``plan`` says; return the scene loaded back from its final place.
    A scene table the scene format refuses raises :class:`XMLImportError` naming ``source`` and
    ``element_of(key)`` (the XML element behind the TOML key)."""
    plan.toml.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{plan.toml.name}.", dir=plan.toml.parent))
    try:
        staged_meshes = staging / plan.meshes.name
        staged_meshes.mkdir()
        digests = {}
        for name, mesh in meshes.items():
            write_ply(staged_meshes / name, mesh)
            digests[name] = _sha256(staged_meshes / name)
        staged_toml = staging / plan.toml.name
        staged_toml.write_text(toml_text(table, header), encoding="utf-8")
        try:
            load_scene(staged_toml)  # validate before anything is moved into place
        except SceneError as error:
            raise XMLImportError(source, element_of(error.key), str(error).split(": ", 2)[-1]) from None
        record = dict(
            record,
            outputs={
                "toml": _sha256(staged_toml),
                "meshes": plan.meshes.name if meshes else "",
                "mesh_files": digests if meshes else {},
            },
        )
        staged_record = staging / plan.record.name
        staged_record.write_text(json.dumps(record, indent=1, allow_nan=False) + "\n", encoding="utf-8")
        if plan.previous is not None:
            os.replace(plan.previous, staging / "previous_meshes")  # ours, unchanged: removed below
        if meshes:
            os.replace(staged_meshes, plan.meshes)
        os.replace(staged_record, plan.record)
        os.replace(staged_toml, plan.toml)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return load_scene(plan.toml)


def read_record(toml_path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The import record of a TOML written by the import (``mapping`` as a :class:`Mapping`), or
    None for other scenes (or a record that is not one)."""
    path = record_path(Path(os.path.realpath(toml_path)))
    if not path.is_file():
        return None
    try:
        data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
        data["mapping"] = Mapping.from_json(data["mapping"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return data
