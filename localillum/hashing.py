"""One stable content hash for every cache key and digest of the project.

:func:`stable_hash` is the SHA-256 of a canonical JSON text: keys sorted, NumPy arrays and tuples
written as lists, NumPy scalars as Python numbers, floats by ``repr`` (the shortest text that
reads back to the same float, which is what :mod:`json` writes), bytes by their own SHA-256. A value
made only of JSON types hashes exactly as ``sha256(json.dumps(value, sort_keys=True))`` did, so
keys written before this module existed stay valid. A dataclass field whose metadata has
``HASH_OMIT_DEFAULT`` set is left out while it holds its default: a field added later then keeps
every earlier hash (and the reference caches keyed by them) valid.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np

__all__ = ["HASH_OMIT_DEFAULT", "canonical", "stable_hash"]

#: Field metadata key: omit the field from the hash while it equals its default.
HASH_OMIT_DEFAULT = "hash_omit_default"


def canonical(value: Any) -> Any:
    """``value`` as plain JSON types (dict with str keys, list, str, int, float, bool, None).

    Mappings (also read-only ones), sequences, NumPy arrays and scalars, paths, bytes and
    dataclass instances (as a mapping of their fields) are converted; anything else is a TypeError,
    so that a hash never silently depends on an object's ``repr``.
    """
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.ndarray):
        return canonical(value.tolist())
    if isinstance(value, np.generic):
        return canonical(value.item())
    if isinstance(value, Mapping):
        return {str(key): canonical(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [canonical(item) for item in value]
    if isinstance(value, (bytes, bytearray, memoryview)):
        return {"sha256": hashlib.sha256(bytes(value)).hexdigest()}
    if isinstance(value, PurePath):
        return value.as_posix()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: canonical(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if not (f.metadata.get(HASH_OMIT_DEFAULT) and _at_default(getattr(value, f.name), f.default))
        }
    raise TypeError(f"stable_hash: cannot hash a value of type {type(value).__name__}")


def _at_default(value: Any, default: Any) -> bool:
    """Whether a field holds its default: ``is`` for a None default (an array field set to an
    array is then simply not at its default), ``==`` otherwise."""
    if default is None or isinstance(value, np.ndarray):
        return value is default
    return bool(value == default)


def stable_hash(value: Any) -> str:
    """SHA-256 hex digest (64 characters) of the canonical JSON of ``value`` (see the module)."""
    text = json.dumps(canonical(value), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()
