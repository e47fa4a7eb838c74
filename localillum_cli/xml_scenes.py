"""Mitsuba XML scenes on the command line: ``localillum import`` and XML paths wherever a scene
file is taken (``render``, ``reference``, ``report --scenes``).

An XML given in place of a scene is imported (``reference.xmlimport.import_xml``, which needs
Mitsuba) into ``<cache>/imports/<hash of its path and the import version>/<stem>.toml`` with its
mesh files and import record, then used as that TOML. The import is reused while every file it
read (the record lists each with its SHA-256) and the parameters are unchanged, and done again
otherwise. Such an import refuses reads outside the scene's folder and dropped lights or shapes;
the message says how to import it with ``localillum import --allow-outside/--allow-drop``.

``localillum import X.xml -o X.toml [--param NAME=VALUE] [--allow-drop] [--allow-outside]``
prints the files read and the item-by-item mapping. Exit 2 with one line naming the file and the
element for every input it refuses; nothing half written is left, and nothing it did not write
is overwritten or deleted (``reference.xmlimport.writer``).
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

from localillum.errors import InputError

__all__ = ["add_import_parser", "imported_toml", "is_xml", "run_import"]


def is_xml(path: str | Path) -> bool:
    """True for a path that names a Mitsuba XML scene (by its suffix)."""
    return Path(path).suffix.lower() == ".xml"


def _current(toml: Path, xml: Path) -> bool:
    """True when ``toml`` is the import of ``xml`` by this version, with no parameter, and every
    file it read is unchanged."""
    from reference.xmlimport import IMPORT_VERSION, file_digests, read_record
    from reference.xmlimport.xmltree import read_xml

    record = read_record(toml)
    if record is None or record.get("version") != IMPORT_VERSION or record.get("params"):
        return False
    try:
        digests = file_digests(read_xml(xml, allow_outside=bool(record["options"]["allow_outside"])))
    except (ValueError, OSError, KeyError, TypeError):
        return False
    return digests == {path: digest for path, _, _, digest in record["files"]}


def imported_toml(xml_path: str | Path) -> Path:
    """Import ``xml_path`` into the cache (or reuse its current import) and return the TOML's
    path. Errors: XMLImportError, with how to import the scene by hand where an option of
    ``localillum import`` would let it through."""
    from reference.cache import default_cache_dir  # lazy: Mitsuba is optional
    from reference.xmlimport import IMPORT_VERSION, XMLImportError, import_xml

    resolved = Path(xml_path).resolve()
    digest = hashlib.sha256(f"{resolved}\0{IMPORT_VERSION}".encode()).hexdigest()[:16]
    target = Path(default_cache_dir()) / "imports" / digest / f"{resolved.stem}.toml"
    if target.is_file() and _current(target, resolved):
        return target
    try:
        return import_xml(resolved, target).toml
    except XMLImportError as error:
        flags = [flag for flag in ("--allow-outside", "--allow-drop") if flag in str(error)]
        if not flags:
            raise
        raise XMLImportError(
            error.source,
            error.key,
            str(error)[len(f"{error.source}: {error.key}: ") :]
            + f" (import it with `localillum import {xml_path} -o "
            f"SCENE.toml {' '.join(flags)}` and give SCENE.toml instead)",
        ) from None


def add_import_parser(commands: argparse._SubParsersAction) -> argparse.ArgumentParser:  # type: ignore[type-arg]
    """The ``import`` subcommand's arguments."""
    p = commands.add_parser("import", help="import a Mitsuba 3 XML scene into a scene TOML")
    p.add_argument("xml", type=Path, help="Mitsuba 3 XML scene file")
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        help="scene TOML to write (its meshes go to <stem>_meshes/ beside it)",
    )
    p.add_argument(
        "-D",
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a value for the XML's $NAME parameter (repeatable)",
    )
    p.add_argument(
        "--allow-drop",
        action="store_true",
        help="import even when a light or a visible shape has no local counterpart "
        "(each is listed as dropped, with its measured effect)",
    )
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="let the scene read files outside its folder (.., absolute paths, links out)",
    )
    return p


def run_import(args: argparse.Namespace) -> int:
    """``localillum import``: write the TOML, mesh files and record; print the mapping."""
    from reference.xmlimport import import_xml  # lazy: Mitsuba is optional

    # Errors (XMLImportError, OutputError: input errors) end in main's one line, exit 2.

    params: dict[str, str] = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep or not name or not name.replace("_", "a").isalnum():
            raise InputError(f"--param {item!r}: expected NAME=VALUE (NAME letters, digits and _)")
        params[name] = value
    imported = import_xml(
        args.xml, args.output, params=params, allow_drop=args.allow_drop, allow_outside=args.allow_outside
    )
    scene = imported.scene
    print(
        f"{imported.toml}: {len(scene.shapes)} shapes, {len(scene.lights)} lights, "
        f"{len(scene.materials)} materials, {scene.camera.width}x{scene.camera.height}"
    )
    print(f"files read ({len(imported.files)}):")
    for path in imported.files:
        print(f"  {path}")
    for entry in imported.mapping.entries:
        print(f"  {entry.line()}")
    counts = {
        status: len(imported.mapping.with_status(status))
        for status in ("exact", "approximated", "not represented")
    }
    print("mapping: " + ", ".join(f"{n} {status}" for status, n in counts.items()))
    return 0
