"""The options of ``localillum render``, generated from :class:`localillum.settings.RenderSettings`.

Every field of the settings dataclass becomes one option, named after it (``radiosity_patches``
-> ``--radiosity-patches``), with the field's default, its type (``int``, a finite ``float``, one
of ``settings.CHOICES`` for named modes) and the help text of its entry in the class docstring.
A boolean field becomes a pair ``--NAME`` / ``--no-NAME`` (plus the older spellings of
``ALIASES``). Nothing is repeated by hand: a field added to the settings has its option at once,
and ``tests/cli`` fails if a field has none. Options that are not settings (the radiosity cache,
static lighting) are added by :func:`add_render_options` after them.
"""

from __future__ import annotations

import argparse
import math
import re
import typing
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any

from localillum.errors import InputError
from localillum.settings import CHOICES, RenderSettings

__all__ = ["ALIASES", "add_render_options", "field_help", "render_settings", "setting_options"]

#: Older spellings kept for boolean fields: field -> (extra positive, extra negative) flags.
ALIASES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "local_viewer": ((), ("--non-local-viewer",)),
}


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def field_help() -> dict[str, str]:
    """Field name -> its entry of the ``RenderSettings`` docstring (one line; entries naming
    several fields, ``a, b: text``, give each the same text)."""
    doc = RenderSettings.__doc__ or ""
    entries: dict[str, str] = {}
    current: list[str] = []
    text: list[str] = []

    def flush() -> None:
        for name in current:
            entries[name] = " ".join(" ".join(text).split())

    for line in doc.splitlines():
        match = re.match(r"^    ([a-z_][a-z0-9_]*(?:, [a-z_][a-z0-9_]*)*): (.*)$", line)
        if match:
            flush()
            current, text = match.group(1).split(", "), [match.group(2)]
        elif line.startswith("        ") and current:
            text.append(line.strip())
        else:
            flush()
            current, text = [], []
    flush()
    return entries


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def setting_options() -> dict[str, tuple[str, ...]]:
    """Field name -> the option strings of ``localillum render`` that set it."""
    options: dict[str, tuple[str, ...]] = {}
    hints = typing.get_type_hints(RenderSettings)
    for f in fields(RenderSettings):
        if hints[f.name] is bool:
            positive, negative = ALIASES.get(f.name, ((), ()))
            options[f.name] = (_flag(f.name), *positive, "--no-" + f.name.replace("_", "-"), *negative)
        else:
            options[f.name] = (_flag(f.name),)
    return options


def _add_setting(
    parser: argparse._ActionsContainer, name: str, kind: Any, default: Any, help_text: str
) -> None:
    flag = _flag(name)
    if kind is bool:
        positive, negative = ALIASES.get(name, ((), ()))
        group = parser.add_mutually_exclusive_group()
        group.add_argument(
            flag, *positive, dest=name, action="store_true", default=default,
            help=help_text + (" (default)" if default else ""),
        )  # fmt: skip
        group.add_argument(
            "--no-" + name.replace("_", "-"), *negative, dest=name, action="store_false",
            help=f"the opposite of {flag}" + ("" if default else " (default)"),
        )  # fmt: skip
        return
    if name in CHOICES:
        parser.add_argument(flag, dest=name, choices=CHOICES[name], default=default, help=help_text)
        return
    convert = {int: _integer, float: _finite_float}.get(kind)
    if convert is None:
        raise TypeError(f"render options: no command-line type for RenderSettings.{name} ({kind!r})")
    parser.add_argument(
        flag, dest=name, type=convert, default=default, help=f"{help_text} (default {default})"
    )


def add_render_options(parser: argparse.ArgumentParser) -> None:
    """Add one option per ``RenderSettings`` field (module docstring), then ``--static-lighting``
    and ``--radiosity-cache``."""
    hints = typing.get_type_hints(RenderSettings)
    helps = field_help()
    group = parser.add_argument_group("render settings (localillum.settings.RenderSettings)")
    for f in fields(RenderSettings):
        default = f.default if f.default is not MISSING else None
        text = helps.get(f.name, f.name.replace("_", " ")).replace("%", "%%")
        _add_setting(group, f.name, hints[f.name], default, text)
    extra = parser.add_argument_group("precomputed lighting")
    extra.add_argument(
        "--static-lighting",
        action="store_true",
        help="precompute the diffuse and ambient light at the vertices once and add only the "
        "specular term per frame (the lecture's optimisation 8, localillum.static_lighting)",
    )
    extra.add_argument(
        "--radiosity-cache",
        type=Path,
        default=None,
        metavar="DIR",
        help="with --indirect vertex or lightmap: keep the radiosity solution in DIR/radiosity "
        "(reused by content; default: computed for this render only)",
    )


def render_settings(args: argparse.Namespace) -> RenderSettings:
    """The RenderSettings of ``localillum render``'s options.

    Raises :class:`InputError` naming the option (``--tessellation``) for a value the settings refuse.
    """
    values = {f.name: getattr(args, f.name) for f in fields(RenderSettings)}
    try:
        return RenderSettings(**values)
    except ValueError as error:
        match = re.match(r"RenderSettings\.(\w+): (.*)", str(error))
        if match is None:
            raise InputError(f"render options: {error}") from None
        raise InputError(f"{_flag(match.group(1))}: {match.group(2)}") from None
