"""Object-to-world transforms: rotations, Mitsuba's ``look_at`` and the scene file's operations.

Matrices are (4, 4) float64, named target-from-source (``world_from_object``), acting on column
vectors: ``p_world = world_from_object @ [p_object, 1]``.
"""

from __future__ import annotations

import difflib
import math
from typing import Any

import numpy as np

from .scene import SceneError
from .tables import TableReader, typename

__all__ = ["MAX_SCALE", "MAX_TRANSLATION", "look_at_matrix", "rotation", "transform_from_ops"]

#: Bounds of a composed transform (singular values of its linear part in [1/MAX_SCALE, MAX_SCALE],
#: translation at most MAX_TRANSLATION): with object coordinates bounded alike, world coordinates
#: stay far inside float32 (Mitsuba, the z-buffer) and the inverse (normals) exists.
MAX_SCALE = 1e12
MAX_TRANSLATION = 1e15


def rotation(axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """(4, 4) rotation by ``angle_deg`` degrees about ``axis`` (3,), right-handed (Rodrigues)."""
    axis = axis / np.linalg.norm(axis)
    x, y, z = axis
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    t = 1.0 - c
    m = np.eye(4)
    m[:3, :3] = [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
    return m


def look_at_matrix(origin: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Mitsuba's ``look_at``: (4, 4) world_from_local with columns (left, up', forward, origin)."""
    forward = target - origin
    forward = forward / np.linalg.norm(forward)
    left = np.cross(up, forward)
    left = left / np.linalg.norm(left)
    new_up = np.cross(forward, left)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = left, new_up, forward, origin
    return m


def transform_from_ops(ops: Any, source: str = "<dict>", path: str = "transform") -> np.ndarray:
    """(4, 4) world_from_object from a list of single-key tables, applied first to last.

    Each entry is one of ``{translate = [x, y, z]}``, ``{scale = s or [sx, sy, sz]}``,
    ``{rotate = {axis = [x, y, z], angle = degrees}}``, ``{look_at = {origin, target, up}}`` or
    ``{matrix = [[...] x 4]}`` (row-major).
    """
    if not isinstance(ops, list):
        raise SceneError(source, path, f"expected a list of operations, got {typename(ops)}")
    matrix = np.eye(4)
    for index, op in enumerate(ops):
        key = f"{path}[{index}]"
        if not isinstance(op, dict) or len(op) != 1:
            raise SceneError(
                source, key, "expected a table with exactly one of translate, scale, rotate, look_at, matrix"
            )
        reader = TableReader(source, key, op)
        name = next(iter(op))
        if name == "translate":
            step: np.ndarray = np.eye(4)
            step[:3, 3] = reader.vector("translate")
        elif name == "scale":
            factors = reader.vector("scale", allow_scalar=True)
            if np.any(factors == 0):
                raise reader.error("scale", "expected non-zero scale factors")
            step = np.diag([*factors, 1.0])
        elif name == "rotate":
            rot = TableReader(source, f"{key}.rotate", op["rotate"])
            reader.used.add("rotate")
            step = rotation(
                rot.vector("axis", required=True, nonzero=True), rot.number("angle", required=True)
            )
            rot.finish()
        elif name == "look_at":
            la = TableReader(source, f"{key}.look_at", op["look_at"])
            reader.used.add("look_at")
            origin = la.vector("origin", required=True)
            target = la.vector("target", required=True)
            up = la.vector("up", [0.0, 1.0, 0.0])
            la.finish()
            if np.linalg.norm(target - origin) == 0 or np.linalg.norm(np.cross(up, target - origin)) < 1e-12:
                raise reader.error(
                    "look_at",
                    "origin and target must differ and up must not be parallel to the viewing direction",
                )
            step = look_at_matrix(origin, target, up)
        elif name == "matrix":
            reader.used.add("matrix")
            value = op["matrix"]
            try:
                step = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                step = np.zeros(0)
            if step.shape != (4, 4) or not np.all(np.isfinite(step)):
                raise reader.error("matrix", "expected 4 rows of 4 finite numbers")
            if abs(np.linalg.det(step)) < 1e-12:
                raise reader.error("matrix", "expected an invertible matrix")
        else:
            close = difflib.get_close_matches(
                name, ["translate", "scale", "rotate", "look_at", "matrix"], n=1
            )
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SceneError(source, f"{key}.{name}", f"unknown transform operation{hint}")
        reader.finish()
        matrix = step @ matrix
    _check_bounded(matrix, source, path)
    return matrix


def _check_bounded(matrix: np.ndarray, source: str, path: str) -> None:
    """Refuse a composed transform that is singular or beyond the bounds (:data:`MAX_SCALE`)."""
    with np.errstate(all="ignore"):
        finite = bool(np.all(np.isfinite(matrix)))
        singular = np.linalg.svd(matrix[:3, :3], compute_uv=False) if finite else np.array([np.inf])
    if not finite or not np.all(np.isfinite(singular)) or singular.max() > MAX_SCALE:
        raise SceneError(
            source,
            path,
            f"expected the composed transform to scale by at most {MAX_SCALE:g} (its product overflows)",
        )
    if singular.min() < 1.0 / MAX_SCALE:
        raise SceneError(
            source,
            path,
            f"expected an invertible transform (every scale >= {1.0 / MAX_SCALE:g}); "
            f"the composed one is singular or nearly so (smallest scale {singular.min():.3g})",
        )
    if np.abs(matrix[:3, 3]).max() > MAX_TRANSLATION:
        raise SceneError(source, path, f"expected the composed translation within {MAX_TRANSLATION:g}")
