"""The shadow-map stability sweeps: their checks pass on the renderer, and they have power (a bias
far too large leaks, no bias gives acne, a coarse map misjudges more than a fine one)."""

from __future__ import annotations

from comparison.stability import EMPIRICAL_SWEEPS
from comparison.stability.shadows import shadow_bias_sweep, shadow_grazing_sweep, shadow_resolution_sweep


def test_shadow_sweeps_are_registered():
    assert EMPIRICAL_SWEEPS["shadow_bias"] is shadow_bias_sweep
    assert EMPIRICAL_SWEEPS["shadow_resolution"] is shadow_resolution_sweep
    assert EMPIRICAL_SWEEPS["shadow_grazing"] is shadow_grazing_sweep


def test_bias_sweep_sees_acne_and_peter_panning():
    sweep = shadow_bias_sweep(values=[0.0, 1.0, 128.0])
    assert sweep.passed, sweep.failures()
    acne = sweep.series["acne (lit points darkened)"]
    leak = sweep.series["leak (umbra points lit)"]
    assert acne[0] > 0.3 and acne[1] == 0.0  # no bias: the floor shadows itself
    assert leak[1] == 0.0 and leak[2] > 0.5  # a 128-texel bias detaches the shadow (peter-panning)


def test_resolution_sweep_error_falls_with_resolution():
    sweep = shadow_resolution_sweep(values=[64, 128, 256])
    assert sweep.passed, sweep.failures()
    error = sweep.series["mean |V - exact|"]
    assert error[0] > 1.5 * error[2] > 0


def test_grazing_sweep_passes_at_moderate_and_grazing_light():
    sweep = shadow_grazing_sweep(values=[30.0, 10.0, 3.0])
    assert sweep.passed, sweep.failures()
    assert sweep.check("finite").measured == 0.0
