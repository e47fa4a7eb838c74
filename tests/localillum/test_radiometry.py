"""localillum.radiometry against closed forms written here independently, and the one-home rule."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum import radiometry

ROOT = Path(__file__).resolve().parents[2]


def test_light_unit_mappings():
    i_p = np.array([1.0, 0.5, 2.0])
    expected = np.array([math.pi, math.pi / 2, 2 * math.pi])
    np.testing.assert_array_equal(radiometry.radiant_intensity(i_p), expected)
    np.testing.assert_array_equal(radiometry.irradiance(i_p), expected)
    np.testing.assert_allclose(radiometry.empirical_intensity(expected), i_p, rtol=1e-15)
    assert radiometry.radiant_intensity(2.0).dtype == np.float64


def _hemisphere_integral(f, count: int = 4000) -> float:
    """Integral of f(cos theta) over the hemisphere (d omega = sin theta d theta d phi), midpoint rule."""
    theta = (np.arange(count) + 0.5) * (math.pi / 2) / count
    return float(np.sum(f(np.cos(theta)) * np.sin(theta)) * (math.pi / 2) / count * 2 * math.pi)


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0])
def test_phong_normalisation_conserves_energy_at_normal_incidence(n):
    # At normal incidence the reflected lobe is centred on the normal: alpha = theta_o.
    norm = radiometry.lobe_normalization("phong", n)
    albedo = _hemisphere_integral(lambda c: norm * c**n * c)
    assert albedo == pytest.approx(1.0, rel=1e-5)
    assert norm == pytest.approx((n + 2) / (2 * math.pi), rel=1e-15)


@pytest.mark.parametrize("n", [1.0, 8.0, 64.0])
def test_blinn_normalisation_and_the_peak_factors(n):
    assert radiometry.lobe_normalization("blinn", n) == pytest.approx((n + 8) / (8 * math.pi), rel=1e-15)
    for specular, c in (("phong", 2.0), ("blinn", 8.0)):
        # pi times the BRDF factor is the factor of the empirical ``physical`` shading formula.
        assert radiometry.lobe_peak_factor(specular, n) == pytest.approx(
            math.pi * radiometry.lobe_normalization(specular, n), rel=1e-14
        )
        assert radiometry.lobe_peak_factor(specular, n) * radiometry.classic_to_physical_factor(
            specular, n
        ) == pytest.approx(1.0, rel=1e-15)
        assert radiometry.classic_to_physical_factor(specular, n) == pytest.approx(c / (n + c), rel=1e-15)
    exponents = np.array([0.0, 2.0, 6.0])
    np.testing.assert_array_equal(radiometry.lobe_peak_factor("phong", exponents), [1.0, 2.0, 4.0])
    np.testing.assert_array_equal(radiometry.lobe_peak_factor("blinn", exponents), [1.0, 1.25, 1.75])


def test_classic_to_physical_k_s_keeps_the_peak_and_conserves_energy():
    k_s, lowered = radiometry.physical_k_s(np.array([0.6, 0.6, 0.6]), np.array([0.2, 0.5, 0.9]), "phong", 4.0)
    # 2/(n+2) k_s = 0.2, lowered to 1 - k_d = 0.1 in the blue channel only.
    np.testing.assert_allclose(k_s, [0.2, 0.2, 0.1], rtol=1e-15)
    assert lowered
    k_s, lowered = radiometry.physical_k_s(np.array([0.5, 0.0, 0.5]), np.array([0.3, 0.3, 1.2]), "blinn", 8.0)
    np.testing.assert_allclose(k_s, [0.25, 0.0, 0.0], rtol=1e-15)  # 1 - k_d floored at 0
    assert lowered
    k_s, lowered = radiometry.physical_k_s(np.array([0.5, 0.5, 0.5]), np.zeros(3), "blinn", 8.0)
    assert not lowered and k_s.tolist() == [0.25, 0.25, 0.25]
    with pytest.raises(ValueError, match="specular model must be one of phong, blinn, got 'ward'"):
        radiometry.physical_k_s(np.ones(3), np.zeros(3), "ward", 1.0)


def test_luminance_weights():
    assert radiometry.REC709_LUMINANCE == (0.2126, 0.7152, 0.0722)
    assert sum(radiometry.REC709_LUMINANCE) == pytest.approx(1.0, abs=1e-12)


def test_the_luminance_weights_are_written_only_in_radiometry():
    """One home: no package module writes the Rec. 709 weights again (tests may, as checks)."""
    copies = []
    for package in ("localillum", "reference", "comparison", "peers", "localillum_cli"):
        for path in sorted((ROOT / package).rglob("*")):
            if (
                path.suffix in (".py", ".glsl", ".vert", ".frag")
                and path.name != "radiometry.py"
                and "0.7152" in path.read_text(errors="replace")
            ):
                copies.append(str(path.relative_to(ROOT)))
    assert not copies, copies
