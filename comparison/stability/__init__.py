"""Stability where methods fail: parameter sweeps that must stay finite, bounded and smooth.

Each sweep renders a small scene built with :func:`localillum.scene.parse_scene` over a range of
one parameter and returns a :class:`StabilitySweep`: the parameter values, the measured series,
the bound curves, the :class:`Check` results (each with the bound it used and how that bound is
derived), headline numbers, ``to_dict()`` (strict-JSON-ready) and ``plot(ax)`` (matplotlib).

Modules (imports go down this list only: no cycles):

- :mod:`.results`: :class:`Check`, :class:`StabilitySweep`, :class:`NoiseRung`, :class:`Trust`;
- :mod:`.options`: :class:`StabilityConfig`, every option of the sweeps;
- :mod:`.bounds`: Lipschitz step bounds, lattice-count bounds, log-log slopes, the check builders;
- :mod:`.pinhole`: the camera model written out independently, exact ray casts (the oracle);
- :mod:`.builders`: scene tables, OBJ files and the render helpers the sweeps share;
- one module per sweep family, empirical side (the rasterizer, :func:`localillum.render.render`):

  * :mod:`.shininess`: :func:`shininess_sweep`, n = 1 .. 1e4 on a Phong-shaded sphere, classic and
    physical lobes;
  * :mod:`.distance`: :func:`distance_sweep`, a point light 1e-3 .. 1e3 above a plane, 1/d^2 vs
    1/(c1 + c2 d + c3 d^2) with and without the clamp min(., 1);
  * :mod:`.grazing`: :func:`grazing_light_sweep`, :func:`grazing_view_sweep`: light / camera tilted
    to 90 degrees;
  * :mod:`.tessellation`: :func:`tessellation_sweep`, sphere tessellation 3 .. 512 against the
    exact image and a 1024 one;
  * :mod:`.robustness`, :mod:`.sliver`, :mod:`.far_vertex`: :func:`robustness_cases`,
    :func:`sliver_sweep`, :func:`far_vertex_sweep`: triangles crossing the near plane, the camera
    inside objects, degenerate, needle and huge triangles;
  * :mod:`.shadows`: :func:`shadow_bias_sweep` (acne and peter-panning against the depth bias),
    :func:`shadow_resolution_sweep` (aliasing against the map resolution),
    :func:`shadow_grazing_sweep` (the light sinking to 3 degrees), against the exact shadow of a box;

- :mod:`.registry`: :data:`EMPIRICAL_SWEEPS`, the empirical sweeps by name;
- :mod:`.noise`, reference side (Mitsuba, :func:`reference.render.render_reference`):
  :func:`noise_ladder`: variance and fireflies against spp for one scene and integrator;
  :func:`trustworthy_spp`: the smallest spp of a ladder at which a reference is trustworthy
  (definition in its docstring); :func:`noise_scenes` gives the built-in cases (diffuse and
  n = 1000 modified-Phong spheres under a point light, a point light 1 cm above a glossy plane, a
  1 cm area light over a diffuse floor with a glossy sphere, full GI).

Smoothness bounds are Lipschitz bounds of the quantity in the parameter (or its logarithm),
derived from the model's closed form, so that "no jump larger than the bound between neighbouring
values" follows from the step between them; every sweep's ``method`` gives the derivation. All
closed forms used as expected values (ray casts, lighting, pixel counts) are computed here from the
documented conventions (``docs/CONVENTIONS.md``), never by the code under test.

Importing this package does not import Mitsuba (nor matplotlib).
"""

from __future__ import annotations

# The ``_`` names are package-private helpers shared by the modules; they are re-exported
# (``x as x``: an explicit re-export) because tests/comparison/test_stability.py exercises them directly.
from .bounds import _finite_check as _finite_check
from .bounds import _ratio_check as _ratio_check
from .bounds import _step_jumps as _step_jumps
from .bounds import lattice_count_bounds, log_step_bound, loglog_slope
from .distance import distance_sweep
from .far_vertex import far_vertex_sweep
from .grazing import grazing_light_sweep, grazing_view_sweep
from .noise import noise_ladder, noise_scenes, trustworthy_spp
from .options import StabilityConfig
from .pinhole import _Pinhole as _Pinhole
from .pinhole import _polygon_area_perimeter as _polygon_area_perimeter
from .registry import EMPIRICAL_SWEEPS
from .results import Check, NoiseRung, StabilitySweep, Trust
from .robustness import robustness_cases
from .shadows import shadow_bias_sweep, shadow_grazing_sweep, shadow_resolution_sweep
from .shininess import shininess_sweep
from .sliver import sliver_sweep
from .tessellation import tessellation_sweep

__all__ = [
    "EMPIRICAL_SWEEPS",
    "Check",
    "NoiseRung",
    "StabilityConfig",
    "StabilitySweep",
    "Trust",
    "distance_sweep",
    "far_vertex_sweep",
    "grazing_light_sweep",
    "grazing_view_sweep",
    "lattice_count_bounds",
    "log_step_bound",
    "loglog_slope",
    "noise_ladder",
    "noise_scenes",
    "robustness_cases",
    "shadow_bias_sweep",
    "shadow_grazing_sweep",
    "shadow_resolution_sweep",
    "shininess_sweep",
    "sliver_sweep",
    "tessellation_sweep",
    "trustworthy_spp",
]
