"""Machine-readable results: strict JSON, atomic writes, and the inputs hash that drives resume.

JSON encoding (:func:`to_jsonable`): numpy scalars and arrays become numbers and lists; a
non-finite float becomes the string ``"inf"``, ``"-inf"`` (e.g. the PSNR of identical images) or
``None`` for NaN, so every file is valid JSON (``allow_nan=False``); tuples become lists, paths
strings, dataclasses with ``to_dict`` their dict.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from pathlib import Path

import numpy as np

from localillum.imageio import atomic_write

__all__ = ["code_digest", "read_json", "to_jsonable", "write_csv", "write_json", "write_text"]


def to_jsonable(value):
    """``value`` as plain JSON types (module docstring)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        if math.isnan(value):
            return None
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return value
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "to_dict"):
        return to_jsonable(value.to_dict())
    raise TypeError(f"to_jsonable: cannot encode {type(value).__name__}")


def write_text(path: str | os.PathLike, text: str | bytes) -> Path:
    """Write ``text`` to ``path`` atomically (temporary file in the same directory + os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = text.encode("utf-8") if isinstance(text, str) else text
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))


def write_json(path: str | os.PathLike, value) -> Path:
    """Strict JSON (sorted keys, indent 1) of :func:`to_jsonable` (value), written atomically."""
    return write_text(path, json.dumps(to_jsonable(value), indent=1, sort_keys=True, allow_nan=False) + "\n")


def read_json(path: str | os.PathLike):
    """The parsed JSON of ``path``, or None when it is missing or not valid JSON (e.g. truncated)."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None


def write_csv(path: str | os.PathLike, rows: list[dict], columns: list[str]) -> Path:
    """A CSV with a header row; missing or None values are empty cells."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else to_jsonable(row.get(k))) for k in columns})
    return write_text(path, buffer.getvalue())


def code_digest(packages: tuple[str, ...] = ("localillum", "reference", "comparison")) -> str:
    """SHA-256 over the source of the project's packages: a code change invalidates results."""
    root = Path(__file__).resolve().parents[2]
    digest = hashlib.sha256()
    for package in packages:
        # every module and page file of the package, subpackages included (comparison.site, ...)
        files = [
            p
            for p in (root / package).rglob("*")
            if p.suffix in (".py", ".css") and p.is_file() and "__pycache__" not in p.parts
        ]
        for path in sorted(files):
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()
