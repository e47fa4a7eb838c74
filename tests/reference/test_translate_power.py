"""The lecture's general falloff 1/(a d^n + b) on the physical side: exact only for n = 2, b = 0."""

import numpy as np
import pytest

from localillum.scene import Light
from reference.translate import _point_intensity


@pytest.mark.parametrize(
    ("power", "status"),
    [((2.0, 2.0, 0.0), "exact"), ((1.0, 1.0, 0.0), "approximated"), ((1.0, 2.0, 0.5), "approximated")],
)
def test_power_attenuation_maps_exactly_only_for_the_inverse_square(power, status):
    light = Light(kind="point", intensity=np.full(3, 2.0), position=np.zeros(3), attenuation_power=power)
    intensity, got, note = _point_intensity(light)
    assert got == status
    np.testing.assert_allclose(intensity, np.pi * 2.0 / power[0])  # I = pi I_p / a
    assert ("approximated" in note) == (status == "approximated")
