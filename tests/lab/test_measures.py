"""The lab's measures and their noise. The noise of the Mach-band strength and of the highlight
peak is checked against Monte Carlo: the reference redrawn with its stated variance, the report's
own measure recomputed on each draw, the spread compared (no Mitsuba: the truth here is a fine
Phong render standing in for a reference)."""

from __future__ import annotations

import numpy as np
import pytest

from comparison import artefacts as art
from comparison.measures.convergence import noise_level
from comparison.measures.metrics import relmse
from lab.measures import REAL_FACTOR, measure
from lab.state import SceneLibrary, initial_state, lab_scene
from localillum import RenderSettings, render


@pytest.fixture(scope="module")
def case():
    library = SceneLibrary()
    state = initial_state(library, "shading_lowpoly", 96)
    scene = lab_scene(library, state)
    test = render(scene, RenderSettings(shading="flat", tessellation=8))
    truth = render(scene, RenderSettings(shading="phong", tessellation=64)).radiance.astype(np.float64)
    variance = (0.02 * truth) ** 2 + 1e-6
    return scene, state, test, truth, variance


def test_relmse_and_its_noise_are_the_reports(case) -> None:
    scene, state, test, truth, variance = case
    m = measure(scene, test.radiance, test.shape_id, truth, variance, material=state.material)
    assert m.relmse == relmse(truth, test.radiance).value
    assert m.noise == noise_level(truth, variance)
    assert m.real == (m.relmse >= REAL_FACTOR * m.noise)
    lone = measure(scene, test.radiance, test.shape_id, truth, None, material=state.material)
    assert lone.noise is None and lone.real is None and lone.relmse == m.relmse
    # Noise a third of the error: not yet real (it must be a tenth or less).
    scale = m.relmse / 3 / m.noise
    noisy = measure(scene, test.radiance, test.shape_id, truth, variance * scale, material=state.material)
    assert noisy.noise == pytest.approx(m.relmse / 3) and noisy.real is False
    ciede = measure(
        scene, test.radiance, test.shape_id, truth, variance, material=state.material, error_kind="ciede2000"
    )
    assert ciede.delta_e is not None and ciede.delta_e > 0 and ciede.error_map.shape == truth.shape[:2]


def test_artefact_noise_matches_monte_carlo(case) -> None:
    scene, state, test, truth, variance = case
    m = measure(scene, test.radiance, test.shape_id, truth, variance, material=state.material)
    assert m.mach is not None and m.highlight is not None  # shading_lowpoly studies both
    rng = np.random.default_rng(7)
    row, column = m.mach["row"], m.mach["column"]
    valid = test.shape_id[row] >= 0
    peak = float(np.max(art.luminance(truth)[row]))
    responses, peaks = [], []
    glossy = [i for i, s in enumerate(scene.shapes) if s.material == state.material] or [0]
    for _ in range(400):
        drawn = truth + rng.standard_normal(truth.shape) * np.sqrt(variance)
        bands = art.mach_band_overshoot(
            art.luminance(test.radiance)[row], reference=art.luminance(drawn)[row], valid=valid
        )
        responses.append(bands.response[column])
        peaks.append(art.luminance(drawn)[m_peak(truth, test.shape_id, glossy[0])])
    assert np.std(responses) / peak == pytest.approx(m.mach["noise"], rel=0.15)
    top = art.luminance(truth)[m_peak(truth, test.shape_id, glossy[0])]
    assert np.std(peaks) / top == pytest.approx(m.highlight["noise"], rel=0.15)


def m_peak(truth: np.ndarray, shape_id: np.ndarray, index: int) -> tuple[int, int]:
    import scipy.ndimage

    mask = scipy.ndimage.binary_erosion(shape_id == index, iterations=1)
    peak = art.highlight_peak(truth, mask)
    return peak.row, peak.col
