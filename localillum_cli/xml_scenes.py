"""Mitsuba XML scenes on the command line: ``localillum import`` and XML paths wherever a scene
file is taken (``render``, ``reference``, ``report --scenes``).

An XML given in place of a scene is imported (``reference.xmlimport.import_xml``, which needs
Mitsuba) into ``<cache>/imports/<hash of its path>/<stem>.toml`` with its mesh files and import
record, then used as that TOML. It is imported afresh every time (about a second), so included
files and meshes that changed are always picked up.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

__all__ = ["add_import_parser", "imported_toml", "is_xml", "run_import"]


def is_xml(path: str | Path) -> bool:
    """True for a path that names a Mitsuba XML scene (by its suffix)."""
    return Path(path).suffix.lower() == ".xml"


def imported_toml(xml_path: str | Path) -> Path:
    """Import ``xml_path`` into the cache and return the TOML's path (errors: XMLImportError)."""
    from reference.cache import default_cache_dir  # lazy: Mitsuba is optional
    from reference.xmlimport import import_xml

    resolved = Path(xml_path).resolve()
    digest = hashlib.sha256(str(resolved).encode("utf-8")).hexdigest()[:16]
    target = Path(default_cache_dir()) / "imports" / digest / f"{resolved.stem}.toml"
    return import_xml(resolved, target).toml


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
    return p


def run_import(args: argparse.Namespace) -> int:
    """``localillum import``: write the TOML, mesh files and record; print the mapping."""
    from reference.xmlimport import XMLImportError, import_xml  # lazy: Mitsuba is optional

    params: dict[str, str] = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep or not name:
            print(f"localillum: error: --param {item!r}: expected NAME=VALUE", file=sys.stderr)
            return 2
        params[name] = value
    try:
        imported = import_xml(args.xml, args.output, params=params)
    except XMLImportError as error:
        print(f"localillum: error: {error}", file=sys.stderr)
        return 2
    scene = imported.scene
    print(
        f"{imported.toml}: {len(scene.shapes)} shapes, {len(scene.lights)} lights, "
        f"{len(scene.materials)} materials, {scene.camera.width}x{scene.camera.height}"
    )
    for entry in imported.mapping.entries:
        print(f"  {entry.line()}")
    counts = {
        status: len(imported.mapping.with_status(status))
        for status in ("exact", "approximated", "not represented")
    }
    print("mapping: " + ", ".join(f"{n} {status}" for status, n in counts.items()))
    return 0
