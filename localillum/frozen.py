"""Read-only arrays for the frozen dataclasses of the package.

A frozen dataclass only stops attribute rebinding; its arrays stay writable unless locked. The
scene model copies what it is given (:func:`read_only`, small arrays that a caller may still hold);
the pipeline stages lock their own, possibly large, arrays in place (:func:`lock_arrays`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

__all__ = ["lock_arrays", "read_only"]


def read_only(value: Any, dtype: Any = np.float64) -> np.ndarray:
    """A read-only copy of ``value`` as an array of ``dtype`` (the caller's array stays writable)."""
    array = np.array(value, dtype=dtype, copy=True)
    array.setflags(write=False)
    return array


def lock_arrays(obj: Any) -> None:
    """Make every array field of a dataclass read-only in place (no copy: for the pipeline's own,
    possibly large, arrays that no one else holds)."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
