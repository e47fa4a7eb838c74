"""The lab's control table and the validation of every value a browser sends (no Mitsuba, no server)."""

from __future__ import annotations

import math

import pytest

from lab.controls import CONTROLS, LabInputError, check_value, control
from localillum.settings import RenderSettings


def test_every_control_has_a_name_symbol_and_a_valid_default_range() -> None:
    names = [c.name for c in CONTROLS]
    assert len(names) == len(set(names))
    # The lecture's symbols are all there.
    for name in ("k_a", "k_d", "k_s", "n", "intensity", "c1", "c2", "c3", "spot_exponent", "spot_cutoff"):
        assert control(name).symbol
    for c in CONTROLS:
        if c.kind in ("int", "float"):
            assert c.minimum < c.maximum, c
        if c.target == "settings":
            assert c.name in RenderSettings.__dataclass_fields__, c  # each names a real setting


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("k_s", "0.5", "expected a finite number"),
        ("k_s", True, "expected a finite number"),
        ("k_s", 1.5, "expected a number in [0, 1]"),
        ("k_s", -0.1, "expected a number in [0, 1]"),
        ("n", math.inf, "expected a finite number"),
        ("n", math.nan, "expected a finite number"),
        ("tessellation", 16.0, "expected an integer"),
        ("seed", True, "expected an integer"),
        ("tessellation", 2, "expected an integer in [3, 256]"),
        ("local_viewer", 1, "expected true or false"),
        ("shading", "toon", "expected one of flat, gouraud, phong"),
        ("samples_per_pixel", 4.0, "expected one of 1, 4, 9, 16"),
        ("samples_per_pixel", "4", "expected one of 1, 4, 9, 16"),
        ("shading", "/etc/passwd", "file paths are not accepted"),
        ("scene", "../scenes/x", "file paths are not accepted"),
        ("scene", "~root", "file paths are not accepted"),
        ("error_map", None, "expected one of relmse, ciede2000"),
    ],
)
def test_invalid_values_are_refused_with_the_control_and_what_was_expected(name, value, message) -> None:
    with pytest.raises(LabInputError) as refused:
        check_value(name, value)
    assert str(refused.value).startswith(f"{name}: ") and message in str(refused.value)


def test_valid_values_come_back_in_their_type() -> None:
    assert check_value("k_s", 1) == 1.0 and isinstance(check_value("k_s", 1), float)
    assert check_value("tessellation", 3) == 3
    assert check_value("local_viewer", False) is False
    assert check_value("samples_per_pixel", 9) == 9
    assert check_value("scene", "b", ("a", "b")) == "b"
    with pytest.raises(LabInputError):
        check_value("scene", "c", ("a", "b"))


def test_unknown_controls_are_named() -> None:
    with pytest.raises(LabInputError, match="unknown control 'k_x'"):
        control("k_x")
    with pytest.raises(LabInputError, match="unknown control"):
        control(["k_s"])  # type: ignore[arg-type]
