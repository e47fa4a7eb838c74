"""Value semantics of ``reference.result.Reference`` and ``reference.render.Aovs``.

Before: the arrays of both were writable (``reference.radiance[0, 0, 0] = 1`` succeeded on an object
that is also the cache's record), and ``Aovs == Aovs`` raised "the truth value of an array is
ambiguous".
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reference.mapping import Mapping, MappingEntry
from reference.render import Aovs
from reference.result import Reference


def _reference(radiance: np.ndarray) -> Reference:
    return Reference(
        radiance=radiance,
        variance_of_mean=np.full((2, 3, 3), 1e-4, np.float32),
        coverage=np.ones((2, 3), np.float32),
        spp=4,
        seed=1,
        batches=2,
        integrator="direct",
        variant="scalar_rgb",
        mitsuba_version="3",
        scene_hash="h",
        key="k",
        seconds=0.5,
        mapping=Mapping((MappingEntry("camera", "exact", "pinhole"),)),
    )


def test_reference_equality_is_by_value_and_its_arrays_are_read_only() -> None:
    a = _reference(np.zeros((2, 3, 3), np.float32))
    b = _reference(np.zeros((2, 3, 3), np.float32))
    assert a == b
    assert a != _reference(np.full((2, 3, 3), 0.5, np.float32))
    for name in ("radiance", "variance_of_mean", "coverage"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(a, name)[0, 0] = 1.0


def test_aovs_compare_without_raising_and_their_arrays_are_read_only() -> None:
    fields = [f.name for f in dataclasses.fields(Aovs)]
    a = Aovs(**{name: np.zeros((2, 3)) for name in fields})
    b = Aovs(**{name: np.zeros((2, 3)) for name in fields})
    assert a == a and isinstance(a == b, bool)
    for name in fields:
        with pytest.raises(ValueError, match="read-only"):
            getattr(a, name)[0, 0] = 1.0
