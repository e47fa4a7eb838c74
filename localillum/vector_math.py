"""Small helpers of the illumination model's arithmetic: 3-vectors as three components, and powers.

NumPy is slow on a trailing axis of length 3, so the light loop (``localillum.light_loop``) keeps
a per-point vector as three (C,) float64 arrays (:data:`Columns3`) and a constant one as three
floats (:data:`Vec3`); :func:`dot3` sums their products in a fixed order (no BLAS), so a point's
result does not depend on the chunking or on the other points. :func:`power` is base^n with
x^0 = 1 and binary exponentiation for integer n.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, overload

import numpy as np

__all__ = ["Columns3", "Vec3", "as_vec3", "dot3", "map3", "minus_unit_vec3", "power", "unit_vec3"]

# A 3-vector as its components (NumPy is slow on a trailing axis of length 3): floats for one
# constant vector, or three (C,) float64 arrays with one value per point.
Vec3 = tuple[float, float, float]
Columns3 = tuple[np.ndarray, np.ndarray, np.ndarray]


def as_vec3(vector: np.ndarray) -> Vec3:
    """A (3,) array as a tuple of 3 Python floats."""
    x, y, z = (float(c) for c in np.asarray(vector, dtype=np.float64))
    return (x, y, z)


def unit_vec3(vector: np.ndarray) -> Vec3:
    """vector / |vector| as a tuple of 3 Python floats."""
    vector = np.asarray(vector, dtype=np.float64)
    return as_vec3(vector / np.linalg.norm(vector))


def minus_unit_vec3(vector: np.ndarray | None) -> tuple[float, float, float] | None:
    """-vector / |vector| as a tuple, or None for None."""
    if vector is None:
        return None
    x, y, z = unit_vec3(vector)
    return (-x, -y, -z)


@overload
def dot3(x: Vec3, y: Vec3) -> float: ...
@overload
def dot3(x: Columns3, y: Vec3 | Columns3) -> np.ndarray: ...
@overload
def dot3(x: Vec3, y: Columns3) -> np.ndarray: ...
def dot3(x: Vec3 | Columns3, y: Vec3 | Columns3) -> float | np.ndarray:
    """x . y for vectors given as 3 components (arrays (C,) or floats); fixed summation order.

    Returns a (C,) array, or a float when both are constant vectors. Column-wise products keep
    the result bit-for-bit independent of chunking and BLAS (a matvec may reorder the sum).
    """
    result: float | np.ndarray = x[0] * y[0]
    result += x[1] * y[1]
    result += x[2] * y[2]
    return result


def map3(function: Callable[[Any], np.ndarray], x: Vec3 | Columns3 | np.ndarray) -> Columns3:
    """(function(x[0]), function(x[1]), function(x[2])): a 3-vector's components mapped."""
    return (function(x[0]), function(x[1]), function(x[2]))


def power(base: np.ndarray, exponent: float | np.ndarray) -> np.ndarray:
    """base^exponent for base >= 0 (already clamped), with x^0 = 1 (also for x = 0).

    ``base`` is a temporary of the caller and may be overwritten.

    A scalar integer exponent uses binary exponentiation (a few in-place multiplies, ~10x
    cheaper than ``np.power`` and exact for base 0 and 1); other exponents use ``np.power``.
    """
    if np.ndim(exponent) == 0:
        exponent = float(exponent)
        if exponent == 0.0:
            return np.ones_like(base)
        # k >= 1: a negative k never reaches 0 under >>= (-1 >> 1 == -1); np.power handles it.
        if 1.0 <= exponent <= 2.0**31 and exponent == int(exponent):
            k = int(exponent)
            result: np.ndarray | None = None
            square = base  # consumed: the caller passes a temporary
            while True:
                if k & 1:
                    if result is None:
                        if k == 1:
                            return square
                        result = square.copy()
                    else:
                        result *= square
                k >>= 1
                if not k:
                    assert result is not None  # k >= 1 has a highest set bit
                    return result
                np.multiply(square, square, out=square)
    with np.errstate(under="ignore"):
        powered: np.ndarray = np.power(base, exponent)
        return powered
