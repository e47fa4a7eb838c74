"""Options of a comparison report run, in one frozen object, with the default and quick presets.

What comes from the scene
-------------------------
A scene's optional ``[study]`` table (:class:`comparison.study.table.Study`) says how the report studies
it: the judged empirical configuration (shading, tessellation, normals: image I0 of the gap
chain), the tessellation levels of its sweep and refinement measures, its relMSE error budget and
the artefact measures its page shows. Without the table the parser's defaults apply (Gouraud,
tessellation 16, levels 4..128, budget 0.02).

Error budget ("model no more than the scene needs")
---------------------------------------------------
relMSE against the converged GI reference (the definition of :func:`comparison.measures.metrics.relmse`):
``ReportConfig.scene_budgets`` (name -> budget) overrides the scene's ``study.error_budget``. The
sweep marks the cheapest configuration (either renderer) whose error is within the budget.

Sizes and sample counts
-----------------------
The report renders every scene with about ``size``^2 pixels (aspect ratio kept), so
that the default run on all built-in scenes fits ~10 minutes on 2 cores with Mitsuba's LLVM
variant (docs/FACTS.md: 128^2 Cornell box, path depth 8, 256 spp ~1.5 s); references dominate that
time and are cached, so a second run takes seconds.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from localillum.hashing import stable_hash
from localillum.settings import RenderSettings

from ..stability import EMPIRICAL_SWEEPS, StabilityConfig
from .table import study_of

__all__ = [
    "DEFAULT_SCENE_BUDGETS",
    "DEFAULT_STABILITY",
    "QUICK_STABILITY",
    "STABILITY_REFERENCES",
    "ReportConfig",
    "default_config",
    "quick_config",
]

#: Stability options of the default report: the module's defaults, with the trust ladder run to
#: 65536 spp (the n = 1000 Phong sphere becomes trustworthy at 16384 spp at 32 x 32 px; measured
#: on 2 cores: empirical sweeps ~5 s, the two reference cases ~65 s).
DEFAULT_STABILITY = StabilityConfig(max_spp=65536)

#: Stability options of ``--quick``: smaller images and ladders (~10 s in all; a look, not a result).
QUICK_STABILITY = StabilityConfig(
    resolution=25,
    tessellation=32,
    reference_resolution=16,
    spp_ladder=(4, 16, 64),
    converged_factor=8,
    max_spp=256,
)

#: The reference-side noise cases of the report (:func:`comparison.stability.noise_scenes`): the
#: high-exponent Phong sphere and the small (1 cm) area light.
STABILITY_REFERENCES = ("phong1000_point", "small_area_gi")

#: Report-level per-scene relMSE budget overrides (scene name -> budget); none by default: the
#: scenes' own ``[study] error_budget`` applies.
DEFAULT_SCENE_BUDGETS: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class ReportConfig:
    """Every option of a report run (frozen; hashed into each scene's inputs for resume).

    size: images have about size^2 pixels (the scene's aspect ratio is kept).
    fine: the fine-tessellation Phong-shaded configuration (image I1 of the gap chain); the judged
        configuration I0 is the scene's ``[study]`` (:meth:`chosen_for`), other fields as ``fine``.
    gi_spp, direct_spp, unshadowed_spp: samples per pixel of the converged references.
    ladder_spp: spp rungs of the reference sweep (direct and GI), timed, each its own seed.
    sweep_shading, sweep_local_viewer, sweep_area_samples: the rasterizer grid (area-light sample
        counts only for scenes with an area light); its tessellation levels are the scene's
        ``study.tessellation_levels``, at most ``max_sweep_levels`` of them (evenly picked,
        always the coarsest and the finest).
    sweep_samples_per_pixel: samples_per_pixel levels of the grid; levels above 1 are swept on the
        Phong, local-viewer configurations only (the footprint error is what they trade time for).
    repeats, warmup, max_timing_seconds: timing protocol (median of ``repeats`` after ``warmup``
        untimed calls; fewer repeats, at least 1, when they would take over ``max_timing_seconds``).
    metrics: secondary metrics of the sweep (relMSE is always computed, it is the primary).
    scene_budgets: (name, budget) overrides of the scenes' ``study.error_budget``.
    seed: seed of the converged references (ladder rung i uses seed + 1 + i, + 100 for GI).
    tonemap: display tone map of the image strip (exposure is chosen per scene, stated on the page).
    gap_tolerance: relative tolerance the norm-based gap split is checked to add up within.
    stability: options of the Stability page's sweeps (:mod:`comparison.stability`);
    stability_sweeps: the empirical sweeps it runs (names of ``EMPIRICAL_SWEEPS``, default all);
    sweep_shadow_maps: (shadow-map resolution, PCF size) of the shadowed raster configurations
        of the sweep (Phong, local viewer, at the two finest sweep levels, each with
        ``shadows = "map"``); sweep_shadow_area_samples: the N of their N x N area-light samples
        (each sample casts its own map, a hemicube of five faces, or its own vertex rays: at 4 x 4
        one 1024^2 Cornell box frame took 18 s, at 2 x 2 about a quarter); sweep_vertex_shadows: also sweep the lecture's vertex visibility
        (``shadows = "vertex"``, Gouraud and Phong, the sweep levels up to ``max_vertex_level``:
        its ray cast grows with vertices x triangles).
    gap_shadows: (resolution, PCF size) of the shadow maps of I2s (1024: a 2048^2 map per area-light
        sample cost the Cornell box 72 s of its 4 min report), which splits the gap chain's
        shadow step into what the raster's shadows recover and the residual (``comparison.gap.chain``).
    sweep_radiosity_patches, sweep_hemicube_resolutions: the radiosity configurations of the sweep
        for scenes whose study asks for them (``study.radiosity``): the judged configuration with
        ``indirect`` = vertex and lightmap at each target patch count x hemicube resolution
        (``comparison.sweep.points.radiosity_grid``).

    cost_engine: the engine whose frame times are the raster side's speed axis
        (:mod:`comparison.sweep.cost`): "gl" (the OpenGL peer, where it runs and its image agrees with
        the NumPy raster's; else NumPy, flagged) or "numpy". amortise_frames: frames over which a
        static scene's light passes (shadow maps, vertex visibility) and precomputation
        (radiosity) are amortised in a point's cost (1000: about 17 s at 60 Hz). gl_repeats: timed
        GL frames per configuration (after the warm-up). hd_size: the second cost column renders
        about hd_size^2 pixels (1440^2 = 1920 x 1080), aspect ratio kept, for the points the page
        discusses (0: no such column).
    stability_references: the reference-side noise cases it runs.
    noise_target_fraction, max_gi_spp: the GI reference's noise target (:mod:`comparison.measures.convergence`):
        its noise level at most this fraction of the smallest error the page reports; gi_spp is
        raised 4x at a time up to max_gi_spp to meet it. None of these last stability ones is part of
    :meth:`digest` (the scenes' inputs): the Stability page has its own inputs hash.
    """

    size: int = 128
    fine: RenderSettings = field(default_factory=lambda: RenderSettings(shading="phong", tessellation=128))
    gi_spp: int = 256
    direct_spp: int = 128
    unshadowed_spp: int = 64
    ladder_spp: tuple[int, ...] = (2, 4, 8, 16, 32, 64)
    sweep_shading: tuple[str, ...] = ("flat", "gouraud", "phong")
    max_sweep_levels: int = 5
    sweep_local_viewer: tuple[bool, ...] = (True, False)
    sweep_area_samples: tuple[int, ...] = (1, 4)
    sweep_samples_per_pixel: tuple[int, ...] = (1, 16)
    repeats: int = 3
    warmup: int = 1
    max_timing_seconds: float = 1.0
    metrics: tuple[str, ...] = ("flip_hdr", "delta_e2000")
    scene_budgets: tuple[tuple[str, float], ...] = DEFAULT_SCENE_BUDGETS
    seed: int = 0
    tonemap: str = "reinhard"
    gap_tolerance: float = 1e-6
    quick: bool = False
    stability: StabilityConfig = DEFAULT_STABILITY
    stability_sweeps: tuple[str, ...] = tuple(EMPIRICAL_SWEEPS)
    stability_references: tuple[str, ...] = STABILITY_REFERENCES
    sweep_shadow_maps: tuple[tuple[int, int], ...] = (
        (512, 1),
        (1024, 3),
    )
    sweep_shadow_area_samples: int = 2
    sweep_vertex_shadows: bool = True
    max_vertex_level: int = 64
    gap_shadows: tuple[int, int] = (1024, 3)
    sweep_radiosity_patches: tuple[int, ...] = (
        256,
        1024,
    )  # 248 and 1020 patches on the Cornell box at any tessellation (radiosity world: exact polygons)
    sweep_hemicube_resolutions: tuple[int, ...] = (
        32,
    )  # 64 moved relMSE by 3e-4 (bench_radiosity) at twice the cost
    noise_target_fraction: float = 0.1
    max_gi_spp: int = 4096
    cost_engine: str = "gl"
    amortise_frames: int = 1000
    gl_repeats: int = 5
    hd_size: int = 1440

    def __post_init__(self) -> None:
        if self.size < 8:
            raise ValueError(f"ReportConfig.size: expected >= 8 pixels, got {self.size}")
        for name, low in (("gi_spp", 2), ("direct_spp", 2), ("unshadowed_spp", 2), ("repeats", 1)):
            if getattr(self, name) < low:
                raise ValueError(f"ReportConfig.{name}: expected >= {low}, got {getattr(self, name)}")
        if not self.ladder_spp or min(self.ladder_spp) < 2:
            raise ValueError(
                f"ReportConfig.ladder_spp: expected spp values >= 2 (the reference measures its variance from >= 2 batches), got {self.ladder_spp}"
            )
        if not self.sweep_radiosity_patches or not self.sweep_hemicube_resolutions:
            raise ValueError(
                "ReportConfig.sweep_radiosity_patches / sweep_hemicube_resolutions: expected non-empty tuples"
            )
        if self.cost_engine not in ("gl", "numpy"):
            raise ValueError(f"ReportConfig.cost_engine: expected 'gl' or 'numpy', got {self.cost_engine!r}")
        if self.amortise_frames < 1 or self.gl_repeats < 1 or self.hd_size < 0:
            raise ValueError(
                "ReportConfig: expected amortise_frames >= 1, gl_repeats >= 1 and hd_size >= 0, got "
                f"{self.amortise_frames}, {self.gl_repeats}, {self.hd_size}"
            )
        if self.max_sweep_levels < 1:
            raise ValueError(f"ReportConfig.max_sweep_levels: expected >= 1, got {self.max_sweep_levels}")
        spp = self.sweep_samples_per_pixel
        if not spp or any(not isinstance(n, int) or n < 1 or math.isqrt(n) ** 2 != n for n in spp):
            raise ValueError(
                "ReportConfig.sweep_samples_per_pixel: expected perfect squares >= 1 "
                f"(1, 4, 16, ...), got {spp!r}"
            )

    def budget_for(self, scene) -> float:
        """The relMSE budget of one scene: the report override, else its ``study.error_budget``."""
        return dict(self.scene_budgets).get(scene.name, study_of(scene).error_budget)

    def chosen_for(self, scene) -> RenderSettings:
        """The judged empirical configuration (I0): the scene's study, other options as ``fine``."""
        study = study_of(scene)
        return self.fine.replace(
            shading=study.shading, tessellation=study.tessellation, normals=study.normals
        )

    def radiosity_for(self, scene) -> RenderSettings:
        """The gap chain's radiosity image: the judged configuration with vertex radiosity at the
        sweep's largest patch count and hemicube resolution (its precomputation is the sweep's)."""
        return self.chosen_for(scene).replace(
            indirect="vertex",
            radiosity_patches=int(max(self.sweep_radiosity_patches)),
            hemicube_resolution=int(max(self.sweep_hemicube_resolutions)),
        )

    def sweep_levels(self, scene) -> tuple[int, ...]:
        """The tessellation levels of the scene's sweep (see the class docstring)."""
        levels = sorted(set(study_of(scene).tessellation_levels))
        if len(levels) <= self.max_sweep_levels:
            return tuple(levels)
        picks = np.unique(np.round(np.linspace(0, len(levels) - 1, self.max_sweep_levels)).astype(int))
        return tuple(levels[i] for i in picks)

    def replace(self, **changes) -> ReportConfig:
        return replace(self, **changes)

    def to_dict(self) -> dict:
        data = asdict(self)
        data["fine"] = self.fine.to_dict()
        data["scene_budgets"] = dict(self.scene_budgets)
        data["stability"] = asdict(self.stability)
        return data

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of every option but the stability ones (part of each
        scene's inputs hash: changing the Stability page's options does not redo the scenes)."""
        data = self.to_dict()
        for key in ("stability", "stability_sweeps", "stability_references"):
            data.pop(key)
        return stable_hash(data)

    def stability_digest(self) -> str:
        """SHA-256 of the stability options (part of the Stability page's inputs hash)."""
        data = {
            "stability": asdict(self.stability),
            "sweeps": list(self.stability_sweeps),
            "references": list(self.stability_references),
        }
        return stable_hash(data)


def default_config() -> ReportConfig:
    """The preset of ``localillum report``."""
    return ReportConfig()


def quick_config(size: int = 64) -> ReportConfig:
    """The ``--quick`` preset: small images, low spp, a coarse sweep (a fast look, not a result)."""
    return ReportConfig(
        size=size,
        fine=RenderSettings(shading="phong", tessellation=64),
        gi_spp=64,
        direct_spp=32,
        unshadowed_spp=16,
        ladder_spp=(2, 4, 16),
        sweep_shading=("flat", "gouraud", "phong"),
        max_sweep_levels=2,
        sweep_local_viewer=(True,),
        sweep_area_samples=(2,),
        sweep_samples_per_pixel=(1, 4),
        repeats=2,
        warmup=1,
        quick=True,
        stability=QUICK_STABILITY,
        sweep_shadow_maps=((256, 1), (512, 3)),
        max_vertex_level=32,
        gap_shadows=(512, 3),
        sweep_radiosity_patches=(128, 256),
        sweep_hemicube_resolutions=(32,),
        max_gi_spp=64,
    )
