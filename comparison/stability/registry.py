"""The registry of the empirical sweeps: name -> sweep function (each takes a StabilityConfig)."""

from __future__ import annotations

from collections.abc import Callable

from .distance import distance_sweep
from .far_vertex import far_vertex_sweep
from .grazing import grazing_light_sweep, grazing_view_sweep
from .options import StabilityConfig
from .results import StabilitySweep
from .robustness import robustness_cases
from .shadows import shadow_bias_sweep, shadow_grazing_sweep, shadow_resolution_sweep
from .shininess import shininess_sweep
from .sliver import sliver_sweep
from .tessellation import tessellation_sweep

#: The empirical sweeps by name (each takes a StabilityConfig).
EMPIRICAL_SWEEPS: dict[str, Callable[[StabilityConfig], StabilitySweep]] = {
    "shininess": shininess_sweep,
    "distance": distance_sweep,
    "grazing_light": grazing_light_sweep,
    "grazing_view": grazing_view_sweep,
    "tessellation": tessellation_sweep,
    "robustness": robustness_cases,
    "sliver": sliver_sweep,
    "far_vertex": far_vertex_sweep,
    "shadow_bias": shadow_bias_sweep,
    "shadow_resolution": shadow_resolution_sweep,
    "shadow_grazing": shadow_grazing_sweep,
}
