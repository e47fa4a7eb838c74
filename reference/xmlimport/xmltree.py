"""Reading a Mitsuba 3 XML scene as text, before Mitsuba loads it: every element with its file and
line, every file the scene reads, and the checks that must come before any of them is opened.

Mitsuba's loader (``reference.xmlimport.loader``) decides what the scene *is*; this module says
what the XML *says* and what it *reads*, so that the import can

* name an element by its file and line (``include/veach_mis.xml:7 <shape type="sphere">``);
* account for every element (``reference.xmlimport.inventory``);
* list every file read and refuse reads outside the scene's folder (``../``, absolute paths,
  symbolic links out of it) unless the caller allows them;
* refuse, with the element named, numbers no scene can hold (NaN, Inf, beyond float32 such as
  ``1e39``) and text that is not UTF-8 (or the encoding its declaration names).

Resolution follows Mitsuba 3's parser and file resolver: ``$name`` parameters are substituted in
every attribute (the longest name first; ``<default>`` supplies those the caller did not give);
``<include>`` is resolved against the including file's folder, then the search folders;
``<path value>`` adds a search folder (relative: to its file's folder), searched before the
earlier ones; a plugin's ``filename`` is resolved, when Mitsuba instantiates it, against the
search folders, then the scene file's folder, then the current directory.
"""

from __future__ import annotations

import math
import os
import re
import xml.parsers.expat
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reference.xmlimport.loader import XMLImportError

__all__ = [
    "FLOAT32_MAX",
    "MAX_INCLUDE_DEPTH",
    "FileRead",
    "XMLDocument",
    "XMLElement",
    "read_xml",
]

#: Mitsuba's limit on nested ``<include>``.
MAX_INCLUDE_DEPTH = 15
#: The largest finite float32: Mitsuba stores scene values as float32.
FLOAT32_MAX = 3.4028234663852886e38

#: Property tags whose attributes hold numbers, and which of their attributes do.
_NUMERIC = {
    "float": ("value",),
    "integer": ("value",),
    "rgb": ("value",),
    "spectrum": ("value",),
    "point": ("value", "x", "y", "z"),
    "vector": ("value", "x", "y", "z"),
    "translate": ("value", "x", "y", "z"),
    "scale": ("value", "x", "y", "z"),
    "rotate": ("value", "x", "y", "z", "angle"),
    "matrix": ("value",),
    "lookat": ("origin", "target", "up"),
}
_NUMBER = re.compile(r"^[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)$", re.IGNORECASE)
_PARAM = re.compile(r"(?<!\\)\$(\w+)")


@dataclass(frozen=True)
class XMLElement:
    """One element of the XML (includes expanded): ``tag``, its ``attrs`` after ``$name``
    substitution, the ``file`` and ``line`` it is written at, its ``children`` in order."""

    tag: str
    attrs: Mapping[str, str]
    file: Path
    line: int
    children: tuple[XMLElement, ...] = ()

    def where(self, root: Path | None = None) -> str:
        """``file:line <tag type="..." id="...">`` (the file relative to ``root``'s folder)."""
        shown = self.file
        if root is not None:
            try:
                shown = self.file.relative_to(root.parent)
            except ValueError:
                shown = self.file
        keys = [k for k in ("type", "name", "id", "filename") if k in self.attrs]
        text = " ".join(f'{k}="{self.attrs[k]}"' for k in keys)
        return f"{shown}:{self.line} <{self.tag}{' ' + text if text else ''}>"

    def walk(self) -> Iterator[XMLElement]:
        """This element and all below it, in document order."""
        yield self
        for child in self.children:
            yield from child.walk()

    def property(self, name: str) -> XMLElement | None:
        """The child property element ``name`` (``<float name="radius">``), or None."""
        return next((c for c in self.children if c.attrs.get("name") == name), None)


@dataclass(frozen=True)
class FileRead:
    """A file the scene reads: its resolved ``path``, what it is (``role``: scene, include, mesh,
    texture, ...), the ``element`` that names it, and whether it lies ``inside`` the folder of
    the scene file (after following symbolic links)."""

    path: Path
    role: str
    element: str
    inside: bool


@dataclass(frozen=True)
class XMLDocument:
    """The scene file read as text: its ``root`` (``<scene>``, includes expanded: an included
    scene's elements take the ``<include>``'s place), the ``files`` it reads (the scene first),
    the parameter values used (``params``: given, else ``<default>``)."""

    path: Path
    root: XMLElement
    files: tuple[FileRead, ...]
    params: Mapping[str, str]
    includes: tuple[XMLElement, ...] = field(default=())

    @property
    def folder(self) -> Path:
        return self.path.parent

    def outside(self) -> tuple[FileRead, ...]:
        """The files read from outside the scene's folder."""
        return tuple(f for f in self.files if not f.inside)

    def file_named_by(self, element: XMLElement) -> FileRead | None:
        """The file that ``element``'s ``<string name="filename">`` child resolved to, or None."""
        child = element.property("filename")
        if child is None:
            return None
        where = f"{_relative(child.file, self.path)}:{child.line} <{child.tag}>"
        return next((f for f in self.files if f.element == where), None)


class _Node:
    """A mutable element while parsing."""

    def __init__(self, tag: str, attrs: dict[str, str], file: Path, line: int):
        self.tag, self.attrs, self.file, self.line = tag, attrs, file, line
        self.children: list[_Node] = []


def _parse_file(path: Path, shown: str) -> _Node:
    """The element tree of one file (no substitution yet), refusing what is not XML text."""
    try:
        data = path.read_bytes()
    except OSError as error:
        raise XMLImportError(
            shown, "<file>", f"cannot read the XML file: {error.strerror or error}"
        ) from None
    parser = xml.parsers.expat.ParserCreate()
    stack: list[_Node] = []
    roots: list[_Node] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        node = _Node(tag, dict(attrs), path, parser.CurrentLineNumber)
        (stack[-1].children if stack else roots).append(node)
        stack.append(node)

    def end(tag: str) -> None:
        stack.pop()

    def entity(*_: Any) -> None:
        raise XMLImportError(
            shown, f"line {parser.CurrentLineNumber}", "entity declarations are not accepted in a scene"
        )

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.EntityDeclHandler = entity
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as error:
        line, column = error.lineno, error.offset + 1
        text = xml.parsers.expat.ErrorString(error.code)
        if error.code == xml.parsers.expat.errors.codes[xml.parsers.expat.errors.XML_ERROR_INVALID_TOKEN]:
            bad = _first_bad_byte(data)
            if bad is not None:
                raise XMLImportError(
                    shown,
                    f"line {line}, col {column}",
                    f"byte 0x{bad:02x} is not UTF-8 text; expected a UTF-8 file (or an XML "
                    "declaration naming its encoding)",
                ) from None
        raise XMLImportError(shown, f"line {line}, col {column}", f"not well-formed XML: {text}") from None
    if not roots or roots[0].tag != "scene":
        raise XMLImportError(shown, "<scene>", "the root element must be <scene version=...>")
    return roots[0]


def _first_bad_byte(data: bytes) -> int | None:
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as error:
        return data[error.start]
    return None


def _substitute(value: str, params: dict[str, str], shown: str, node: _Node) -> str:
    for name in sorted(params, key=len, reverse=True):
        value = re.sub(r"(?<!\\)\$" + re.escape(name), params[name].replace("\\", r"\\"), value)
    missing = _PARAM.search(value)
    if missing:
        raise XMLImportError(
            shown,
            f"line {node.line} <{node.tag}>",
            f"undefined parameter ${missing.group(1)}; give it with --param {missing.group(1)}=VALUE",
        )
    return value.replace("\\$", "$")


def _check_numbers(node: _Node, shown: str) -> None:
    """Refuse NaN, Inf and numbers beyond float32 in the numeric attributes of a property."""
    for key in _NUMERIC.get(node.tag, ()):
        text = node.attrs.get(key)
        if text is None:
            continue
        for token in re.split(r"[\s,]+", text.strip()):
            number = token.split(":")[-1] if node.tag == "spectrum" else token
            if not number or not _NUMBER.match(number):
                continue  # not a number: Mitsuba names the element when it cannot parse it
            value = float(number)
            if not math.isfinite(value) or abs(value) > FLOAT32_MAX:
                label = f"<{node.tag}{' name=' + repr(node.attrs['name']) if 'name' in node.attrs else ''}>"
                raise XMLImportError(
                    shown,
                    f"line {node.line} {label} {key}",
                    f"{token!r} is not a finite number within float32 (|x| <= 3.4e38): a scene value "
                    "must be finite",
                )


@dataclass
class _State:
    root_file: Path
    params: dict[str, str]
    search: list[Path]
    files: list[FileRead]
    includes: list[XMLElement]
    allow_outside: bool
    pending: list[tuple[str, str, _Node]] = field(default_factory=list)

    def inside(self, path: Path) -> bool:
        try:
            return Path(os.path.realpath(path)).is_relative_to(Path(os.path.realpath(self.root_file.parent)))
        except OSError:
            return False


def _resolve(state: _State, name: str, first: Path | None) -> Path | None:
    """The file Mitsuba's resolver finds for ``name``: absolute as given; relative in ``first``
    (an including file's folder), then the search folders, the scene's folder, the cwd."""
    candidate = Path(name)
    if candidate.is_absolute():
        return candidate if candidate.exists() else None
    folders = ([first] if first is not None else []) + state.search + [state.root_file.parent, Path.cwd()]
    for folder in folders:
        path = folder / candidate
        if path.exists():
            return path
    return None


def _read(state: _State, role: str, name: str, node: _Node, first: Path | None) -> Path | None:
    """Record the file ``name`` of ``node`` and refuse it when it is outside the scene's folder."""
    path = _resolve(state, name, first)
    if path is None:
        return None  # Mitsuba reports the missing file, naming the element
    inside = state.inside(path)
    where = f"{_relative(node.file, state.root_file)}:{node.line} <{node.tag}>"
    state.files.append(FileRead(Path(os.path.abspath(path)), role, where, inside))
    if not inside and not state.allow_outside:
        raise XMLImportError(
            str(state.root_file),
            f"{_relative(node.file, state.root_file)}:{node.line} <{node.tag}>",
            f"reads {os.path.abspath(path)} ({role}), outside the scene's folder {state.root_file.parent} "
            "(.., an absolute path or a symbolic link out of it); give --allow-outside to read it",
        )
    return path


def _relative(path: Path, root: Path) -> str:
    try:
        return str(path.relative_to(root.parent))
    except ValueError:
        return str(path)


_ROLES = {
    "shape": "mesh",
    "emitter": "environment map",
    "texture": "texture",
    "bsdf": "data",
    "spectrum": "spectrum",
}


def _build(state: _State, node: _Node, parent_tag: str, depth: int) -> list[XMLElement]:
    """The elements of ``node`` (a list: an included scene gives its children)."""
    shown = str(node.file)
    attrs = {k: _substitute(v, state.params, shown, node) for k, v in node.attrs.items()}
    node.attrs = attrs
    _check_numbers(node, shown)
    if node.tag == "default":
        name = attrs.get("name", "")
        if name and name not in state.params:
            state.params[name] = attrs.get("value", "")
    elif node.tag == "path" and "value" in attrs:
        folder = Path(attrs["value"])
        if not folder.is_absolute():
            local = node.file.parent / folder
            folder = local if local.exists() else (_resolve(state, attrs["value"], None) or local)
        state.search.insert(0, folder)
    elif node.tag == "include" and "filename" in attrs:
        if depth >= MAX_INCLUDE_DEPTH:
            raise XMLImportError(
                shown, f"line {node.line} <include>", f"includes nested deeper than {MAX_INCLUDE_DEPTH}"
            )
        path = _read(state, "include", attrs["filename"], node, node.file.parent)
        if path is not None:
            included = _parse_file(path, str(path))
            element = XMLElement("include", attrs, node.file, node.line)
            state.includes.append(element)
            expanded = [c for child in included.children for c in _build(state, child, "scene", depth + 1)]
            return [element, *expanded]
    elif attrs.get("name") == "filename" and node.tag == "string":
        # Resolved when Mitsuba instantiates the plugin: after every <path> (below, in read_xml).
        state.pending.append((_ROLES.get(parent_tag, "data"), attrs.get("value", ""), node))
    elif node.tag == "spectrum" and "filename" in attrs:
        state.pending.append(("spectrum", attrs["filename"], node))
    children = tuple(c for child in node.children for c in _build(state, child, node.tag, depth))
    return [XMLElement(node.tag, attrs, node.file, node.line, children)]


def read_xml(
    path: str | Path, params: Mapping[str, Any] | None = None, *, allow_outside: bool = False
) -> XMLDocument:
    """Read the scene file ``path`` (module docstring). ``params``: the ``$name`` values given by
    the caller (strings, as ``mi.load_file`` takes them). Raises :class:`XMLImportError` naming
    the file and line: not XML, not UTF-8, an undefined parameter, a non-finite number, or (unless
    ``allow_outside``) a file read from outside the scene's folder."""
    path = Path(os.path.abspath(path))
    if path.exists() and not path.is_file():
        raise XMLImportError(str(path), "<file>", "not a regular file; expected an XML scene file")
    if not path.is_file():
        raise XMLImportError(str(path), "<file>", "XML scene file not found")
    state = _State(path, {str(k): str(v) for k, v in (params or {}).items()}, [], [], [], allow_outside)
    state.files.append(FileRead(path, "scene", "the scene file", True))
    tree = _parse_file(path, str(path))
    children = tuple(c for child in tree.children for c in _build(state, child, "scene", 0))
    for role, name, node in state.pending:
        _read(state, role, name, node, None)
    root = XMLElement("scene", dict(tree.attrs), path, tree.line, children)
    return XMLDocument(path, root, tuple(state.files), dict(state.params), tuple(state.includes))
