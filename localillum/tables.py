"""Typed reading of the tables of a parsed TOML file, with errors that name the file and the key.

Used by the scene reader (:mod:`localillum.scenefile`), the transform operations
(:mod:`localillum.transforms`) and the report's ``[study]`` table (``comparison.study.table``).
"""

from __future__ import annotations

import difflib
import math
from typing import Any

import numpy as np

from .scene import SceneError

__all__ = ["FLOAT32_MAX", "TableReader", "describe", "typename"]

#: Largest magnitude of any number in a scene file: the physical side (Mitsuba) stores every
#: parameter as float32, so a larger finite float64 would become infinite there.
FLOAT32_MAX = float(np.finfo(np.float32).max)


class TableReader:
    """Reads one table of a parsed TOML file with type checks; remembers the keys it consumed.

    Every error is a :class:`SceneError` naming ``source`` (the file), the key path below
    ``path`` and what was expected. ``finish()`` refuses keys that were never read.
    """

    def __init__(self, source: str, path: str, table: Any):
        self.source = source
        self.path = path
        if not isinstance(table, dict):
            raise SceneError(source, path or "<root>", f"expected a table, got {typename(table)}")
        self.table = table
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> SceneError:
        return SceneError(self.source, self.key(name), message)

    def has(self, name: str) -> bool:
        return name in self.table

    def get(self, name: str, default: Any = None, required: bool = False) -> Any:
        """The raw value of ``name`` (marked as read), unchecked."""
        self.used.add(name)
        if name not in self.table:
            if required:
                raise self.error(name, "missing required key")
            return default
        return self.table[name]

    def string(
        self,
        name: str,
        default: str | None = None,
        choices: tuple[str, ...] | None = None,
        required: bool = False,
    ) -> str:
        value = self.get(name, default, required)
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {typename(value)}")
        if choices is not None and value not in choices:
            close = difflib.get_close_matches(value, choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise self.error(name, f"expected one of {', '.join(choices)}; got {value!r}{hint}")
        return value

    def boolean(self, name: str, default: bool) -> bool:
        value = self.get(name, default, False)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {typename(value)}")
        return value

    def number(
        self,
        name: str,
        default: float | None = None,
        *,
        required: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive_minimum: bool = False,
    ) -> float:
        value = self.get(name, default, required)
        return _check_number(self, name, value, minimum, maximum, exclusive_minimum)

    def integer(
        self,
        name: str,
        default: int | None = None,
        *,
        required: bool = False,
        minimum: int | None = None,
        maximum: int | None = None,
    ) -> int:
        value = self.get(name, default, required)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"expected an integer, got {typename(value)}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"expected an integer >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.error(name, f"expected an integer <= {maximum}, got {value}")
        return value

    def vector(
        self,
        name: str,
        default: Any = None,
        *,
        required: bool = False,
        size: int = 3,
        allow_scalar: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
        nonzero: bool = False,
    ) -> np.ndarray:
        value = self.get(name, default, required)
        if allow_scalar and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * size
        expected = f"a list of {size} numbers" + (" or one number" if allow_scalar else "")
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise self.error(name, f"expected {expected}, got {describe(value)}")
        for i, item in enumerate(value):
            _check_number(self, f"{name}[{i}]", item, minimum, maximum, False)
        array = np.asarray(value, dtype=np.float64)
        if nonzero and not np.any(array):
            raise self.error(name, "expected a non-zero vector")
        return array

    def finish(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            name = unknown[0]
            close = difflib.get_close_matches(name, sorted(self.used), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            valid = ", ".join(sorted(self.used))
            raise self.error(name, f"unknown key (valid keys here: {valid}){hint}")


def _check_number(
    reader: TableReader,
    name: str,
    value: Any,
    minimum: float | None,
    maximum: float | None,
    exclusive_minimum: bool,
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise reader.error(name, f"expected a number, got {typename(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond float64
        raise reader.error(
            name, f"expected a number within the float32 range, got a {len(str(value))}-digit integer"
        ) from None
    if not math.isfinite(value):
        raise reader.error(name, f"expected a finite number, got {value}")
    if abs(value) > FLOAT32_MAX:
        raise reader.error(
            name, f"expected a number within the float32 range (|x| <= {FLOAT32_MAX:.4g}), got {value:g}"
        )
    number = value
    if minimum is not None:
        if exclusive_minimum and number <= minimum:
            raise reader.error(name, f"expected a number > {minimum}, got {number}")
        if not exclusive_minimum and number < minimum:
            raise reader.error(name, f"expected a number >= {minimum}, got {number}")
    if maximum is not None and number > maximum:
        raise reader.error(name, f"expected a number <= {maximum}, got {number}")
    return float(number)


def typename(value: Any) -> str:
    """'a table', 'a list', ... for an error message."""
    return {
        dict: "a table",
        list: "a list",
        str: "a string",
        bool: "a boolean",
        int: "an integer",
        float: "a number",
    }.get(type(value), type(value).__name__)


def describe(value: Any) -> str:
    if isinstance(value, list):
        return f"a list of {len(value)} items"
    return typename(value)
