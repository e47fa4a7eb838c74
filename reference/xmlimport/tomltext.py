"""A scene table (:func:`localillum.scenefile.scene_table`'s layout) written as TOML text.

Only what scene tables hold is supported: strings, booleans, integers, finite floats, lists and
tables. Floats are written with ``repr`` (shortest round-trip form), so the file parses back to the
very same numbers.
"""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["toml_text"]


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"toml_text: TOML scene files hold finite numbers only, got {value}")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string (JSON escapes are TOML escapes)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"toml_text: cannot write {type(value).__name__}")


def _key(key: str) -> str:
    bare = key.replace("_", "").replace("-", "").isalnum() and key.isascii()
    return key if bare else json.dumps(key)


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(item, dict) for item in value)


def _table(lines: list[str], path: str, table: dict[str, Any]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict) and not _is_table_array(v)}
    for key, value in scalars.items():
        lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in table.items():
        name = f"{path}.{_key(key)}" if path else _key(key)
        if isinstance(value, dict):
            lines.extend(["", f"[{name}]"])
            _table(lines, name, value)
        elif _is_table_array(value):
            for item in value:
                lines.extend(["", f"[[{name}]]"])
                _table(lines, name, item)


def toml_text(table: dict[str, Any], header: str = "") -> str:
    """TOML text of ``table``; ``header`` lines are written first as ``#`` comments."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    _table(lines, "", table)
    return "\n".join(lines).lstrip("\n") + "\n"
