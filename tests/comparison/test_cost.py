"""The report's cost model (comparison.sweep.cost, issue 20 item 3): which engine's time a raster point
carries, how one-off work is amortised, and what a frame of each engine holds."""

from __future__ import annotations

import pytest

from comparison.study.config import ReportConfig
from comparison.sweep.cost import COST_ENGINES, Engine, FrameCost, numpy_frame_cost, point_cost, select_engine

NUMPY = FrameCost(0.050, 0.030, 0.020, (0.049, 0.050, 0.052), (0.029, 0.030, 0.031))
GL_OK = {
    "cost": FrameCost(0.004, 0.001, 0.003, (0.004, 0.004), (0.001, 0.0012)).to_dict(),
    "passed": True,
    "gate": {"worst": 2e-6},
}
GL = Engine("gl", "gl", "llvmpipe (LLVM 15.0.6, 256 bits)", "4.5 (Core Profile) Mesa 22.3.6")


def test_a_gated_gl_time_is_the_cost_with_light_passes_and_precomputation_amortised():
    seconds, timing, costs = point_cost(NUMPY, GL_OK, {"radiosity": 2.0}, GL, 1000)
    assert costs["engine"] == "gl" and costs["flag"] is None
    assert seconds == pytest.approx(0.001 + (0.003 + 2.0) / 1000, rel=1e-12)
    assert costs["dynamic"] == pytest.approx(0.004 + 2.0 / 1000, rel=1e-12)
    # the pick's timing noise is GL's static frames, shifted by the same amortised work
    assert timing.samples == pytest.approx((0.001 + 0.002003, 0.0012 + 0.002003), rel=1e-12)
    assert timing.seconds == seconds


def test_a_failed_gate_keeps_the_numpy_time_flagged():
    failed = {**GL_OK, "passed": False, "gate": {"worst": 0.3}}
    seconds, _, costs = point_cost(NUMPY, failed, {}, GL, 10)
    assert costs["engine"] == "numpy"
    assert "disagrees" in costs["flag"] and "0.3" in costs["flag"]
    assert seconds == pytest.approx(0.030 + 0.020 / 10, rel=1e-12)


def test_a_configuration_gl_refuses_keeps_the_numpy_time_with_the_reason():
    seconds, _, costs = point_cost(NUMPY, {"refused": "scan-line interpolation"}, {}, GL, 1)
    assert costs["engine"] == "numpy" and "scan-line interpolation" in costs["flag"]
    assert seconds == pytest.approx(0.050, rel=1e-12)  # one frame: the light passes count whole


def test_a_fallback_engine_flags_every_point_with_its_note():
    fallback = Engine("gl", "numpy", note="OpenGL cannot run here (no libOSMesa)")
    _, _, costs = point_cost(NUMPY, None, {}, fallback, 1000)
    assert costs["engine"] == "numpy" and costs["flag"] == fallback.note
    _, _, costs = point_cost(NUMPY, None, {}, Engine("numpy", "numpy"), 1000)
    assert costs["flag"] is None


def test_amortise_frames_must_be_positive():
    with pytest.raises(ValueError, match="amortise_frames"):
        point_cost(NUMPY, None, {}, GL, 0)
    with pytest.raises(ValueError, match="amortise_frames"):
        ReportConfig(amortise_frames=0)
    with pytest.raises(ValueError, match="cost_engine"):
        ReportConfig(cost_engine="vulkan")


def test_engine_selection():
    assert COST_ENGINES == ("gl", "numpy")
    assert select_engine("numpy") == Engine("numpy", "numpy")
    with pytest.raises(ValueError, match="cost engine"):
        select_engine("directx")


class _Image:
    def __init__(self, shadows: float) -> None:
        self.timings = {"shadows": shadows, "shading": 0.001}


def test_numpy_frame_cost_splits_the_light_passes_of_each_repeat():
    sequence = iter([0.5, 0.01, 0.02, 0.03])  # the warm-up's value is not timed

    def render_once():
        return _Image(next(sequence))

    config = ReportConfig(repeats=3, warmup=1, max_timing_seconds=100.0)
    _, cost, timing = numpy_frame_cost(render_once, config)
    assert len(timing.samples) == 3
    assert cost.light_passes == pytest.approx(0.02)
    for total, static, light in zip(timing.samples, cost.static_samples, (0.01, 0.02, 0.03), strict=True):
        assert static == pytest.approx(max(total - light, 0.0), abs=1e-15)


def test_the_mitsuba_1080p_estimate_is_a_fixed_cost_plus_a_cost_per_sample():
    from comparison.sweep.measure import ladder_fit
    from comparison.sweep.points import SweepPoint

    def rung(integrator, spp, seconds):
        return SweepPoint(
            "reference", f"{integrator} {spp}", {"integrator": integrator, "spp": spp}, seconds, 0.1
        )

    points = [rung("gi", spp, 0.004 + 0.0005 * spp) for spp in (2, 4, 8, 16)] + [rung("direct", 2, 0.5)]
    fixed, per_spp = ladder_fit(points, "gi")
    assert fixed == pytest.approx(0.004, rel=1e-9) and per_spp == pytest.approx(0.0005, rel=1e-9)
    assert ladder_fit(points, "direct") == (0.0, 0.25)  # one rung: all of it per sample
    assert ladder_fit(points, "unshadowed") == (0.0, 0.0)
