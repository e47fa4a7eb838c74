"""Render settings of the empirical pipeline: every option lives here, in one frozen object."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from .hashing import HASH_OMIT_DEFAULT

__all__ = [
    "CHOICES",
    "FLAT_AT",
    "INDIRECT_MODES",
    "INTERPOLATIONS",
    "NORMAL_MODES",
    "RADIOSITY_SOLVERS",
    "SHADING_MODES",
    "SHADOW_MODES",
    "RenderSettings",
]

SHADING_MODES = ("flat", "gouraud", "phong")
NORMAL_MODES = ("analytic", "face", "average", "area", "angle")
INTERPOLATIONS = ("perspective", "screen", "scanline")
FLAT_AT = ("centroid", "first", "last")
SHADOW_MODES = ("none", "vertex", "map")
INDIRECT_MODES = ("none", "vertex", "lightmap")
RADIOSITY_SOLVERS = ("progressive", "jacobi", "gauss_seidel")

#: The settings that take one of a few names, with the names they accept (the command line's
#: ``choices`` come from here too).
CHOICES: dict[str, tuple[str, ...]] = {
    "shading": SHADING_MODES,
    "normals": NORMAL_MODES,
    "interpolation": INTERPOLATIONS,
    "flat_at": FLAT_AT,
    "shadows": SHADOW_MODES,
    "indirect": INDIRECT_MODES,
    "radiosity_solver": RADIOSITY_SOLVERS,
}


@dataclass(frozen=True)
class RenderSettings:
    """Options of :func:`localillum.render`.

    shading: "flat" (one colour per triangle, lit at ``flat_at`` with the face normal), "gouraud"
        (lit at the vertices, colours interpolated) or "phong" (normals interpolated, lit per pixel).
    tessellation: level for analytic shapes (segments around a circle; see ``tessellation``).
    normals: vertex normals: "analytic" (exact for analytic shapes; file normals or "angle" for
        mesh files; given normals or the exact face normals for inline polygon meshes), "face" (each corner gets its face normal), "average", "area" or "angle" weighted
        averages of the adjacent face normals (vertices welded by position first).
    interpolation: "perspective" (correct), "screen" (linear in raster space: the lecture's
        perspective-dependent artefact) or "scanline" (screen-linear, and quads kept whole and
        interpolated edge-then-span over their four corners: the lecture's orientation-dependent
        artefact; ``localillum.scanline``).
    culling: drop back faces (of one-sided materials only; two-sided materials are never culled).
    local_viewer: v = normalize(eye - p) per point; False uses the constant direction to the
        camera (the lecture's non-local viewer: with directional lights h is then one vector per
        scene).
    flat_at: where a flat-shaded triangle is lit: "centroid", or the "first"/"last" vertex
        (OpenGL's provoking vertex is the last one).
    area_light_samples: an area light becomes N x N point lights (stratified cell centres).
    max_fragments: upper bound on candidate pixel tests the rasterizer holds in memory at once.
    threads: worker threads for the rasterizer and the shaders (0: ``$LOCALILLUM_THREADS`` when
        set, else one per core). The output is bit-for-bit the same for any thread count.
    aovs: also produce the world-normal buffer (``Image.normal``); off saves a little time.
    samples_per_pixel: n^2 stratified samples per pixel on the regular n x n grid of sub-pixel
        centres ((i + (a + 1/2) / n, j + (b + 1/2) / n), a, b < n), box-filtered: the mean over
        the pixel's area, as Mitsuba's box reconstruction of the same pixel. Must be a perfect
        square; 1 (the default) is the pixel centre. Depth, normal and ids take the sample
        nearest the centre (``framebuffer.box_downsample``). Time and memory grow n^2-fold.
    shadows: "none" (the local model: every light reaches every point), "vertex" (the lecture's
        vertex visibility: a ray cast from each vertex to each light, interpolated by the shading)
        or "map" (shadow maps rendered by the rasterizer; ``localillum.shadows``). A shadowed
        light contributes neither diffuse nor specular.
    shadow_map_resolution: texels per side of each shadow map (and of each cube-map face).
    shadow_bias_constant, shadow_bias_slope: depth bias in texels at the receiver,
        texel * (constant + slope * tan(theta)), theta the angle between face normal and light.
    shadow_pcf: percentage-closer filtering kernel size k (odd; k x k bilinear taps; 1 = one).
    indirect: global diffuse light from a precomputed radiosity solution (``localillum.radiosity``):
        "none" (the local model alone), "vertex" (radiosity at the patch mesh's vertices, Gouraud
        interpolated) or "lightmap" (per-triangle texel grids, bilinear lookup). When not "none",
        the stored radiosity *replaces* the local model's diffuse and ambient terms (it already
        holds the direct diffuse light, shadowed, plus all diffuse interreflection; ambient light
        stands in for exactly that interreflection, so it is dropped) and the renderer adds only
        the view-dependent specular term of the lights (radiosity transports diffuse light only).
    radiosity_patches: target patch count of the radiosity mesh (``localillum.radiosity.patches``:
        a uniform subdivision of the radiosity world's triangles, then adaptive subdivision);
        used when ``radiosity_max_edge`` is 0.
    radiosity_max_edge: if > 0, subdivide every receiving world triangle until no patch edge is
        longer than this [scene units] (then ``radiosity_patches`` and the refinement are unused).
    radiosity_refinement: the fraction of ``radiosity_patches`` placed by adaptive subdivision
        where the radiosity changes fast (``localillum.radiosity.refinement``), in [0, 1); 0 (the
        default): the uniform mesh alone. Measured: sharp shadows of a point light gain (relMSE
        against a fine solution 0.011 -> 0.0064 at ~260 patches with 0.2), the Cornell box's smooth
        field loses (against Mitsuba GI 0.0156 -> 0.0192 at ~300).
    radiosity_emitter_ratio: area lights are meshed so that a patch is at most this fraction of
        its distance to the nearest receiver (> 0; their patches capped at a quarter of the
        target).
    hemicube_resolution: cells per side of a hemicube's top face (the side faces have half as many
        rows); the form factors' visibility resolution.
    radiosity_solver: "progressive" (shoot the largest unshot power first), "jacobi" or
        "gauss_seidel" (gathering over the full form-factor matrix).
    radiosity_tolerance: convergence: stop when the unshot (progressive) or residual (gathering)
        power is below this fraction of the power put in by the lights.
    radiosity_max_iterations: cap on shots (progressive) or sweeps (gathering).
    lightmap_resolution: texels per side of each world triangle's light map.

    The lecture's lighting optimisations (``docs/optimisations.md``; the ones that keep the image
    are on by default, the ones that change it off):
    light_constants: (2) directional l and, with a non-local viewer, Blinn's h once per light
        and scene; grey lights as one channel; the spot in-cone test as an early out. Off: l, h
        per point, three channels, the spot falloff evaluated everywhere (same image; h to 1e-12).
    skip_zero_specular: (7) no specular term for materials with k_s = 0 (same image).
    prenormalised_normals: (4) skip renormalising vertex normals after the world transform
        (right only for rigid transforms: a scaled model gets non-unit normals).
    one_sided_lighting: (6) back-facing points get the ambient term only (no light loop, no second
        Gouraud pass for flipped corners): wrong where the back of an open mesh is seen.

    Mirrors (materials with ``k_m``; ``localillum.environment``):
    environment_maps: add k_m L_env(r) from a cube environment map per mirror shape (stage 6.5 of
        :func:`localillum.render`); off: the local model alone (k_a, k_d, k_s terms only). With
        ``local_viewer`` off, r reflects the constant direction to the camera (the lecture's
        non-local viewer applied to environment mapping).
    environment_resolution: texels per side of each of the six cube-map faces.
    Fields added after the settings were first hashed carry ``HASH_OMIT_DEFAULT``: :meth:`to_dict`
    (and so every digest of a settings object) leaves them out while they hold their default.
    """

    shading: str = "phong"
    tessellation: int = 64
    normals: str = "analytic"
    interpolation: str = "perspective"
    culling: bool = True
    local_viewer: bool = True
    flat_at: str = "centroid"
    area_light_samples: int = 4
    max_fragments: int = 1 << 20
    threads: int = 0
    aovs: bool = True
    samples_per_pixel: int = 1
    shadows: str = "none"
    shadow_map_resolution: int = 1024
    shadow_bias_constant: float = 1.0
    shadow_bias_slope: float = 1.0
    shadow_pcf: int = 3
    indirect: str = "none"
    radiosity_patches: int = 1024
    radiosity_max_edge: float = 0.0
    hemicube_resolution: int = 64
    radiosity_solver: str = "progressive"
    radiosity_tolerance: float = 1e-3
    radiosity_max_iterations: int = 100000
    lightmap_resolution: int = 8
    radiosity_refinement: float = field(default=0.0, metadata={HASH_OMIT_DEFAULT: True})
    radiosity_emitter_ratio: float = field(default=0.5, metadata={HASH_OMIT_DEFAULT: True})
    light_constants: bool = True
    skip_zero_specular: bool = True
    prenormalised_normals: bool = False
    one_sided_lighting: bool = False
    environment_maps: bool = field(default=True, metadata={HASH_OMIT_DEFAULT: True})
    environment_resolution: int = field(default=128, metadata={HASH_OMIT_DEFAULT: True})

    def __post_init__(self) -> None:
        for name, choices in CHOICES.items():
            if getattr(self, name) not in choices:
                raise ValueError(
                    f"RenderSettings.{name}: expected one of {', '.join(choices)}, "
                    f"got {getattr(self, name)!r}"
                )
        if not isinstance(self.tessellation, int) or self.tessellation < 3:
            raise ValueError(
                f"RenderSettings.tessellation: expected an integer >= 3, got {self.tessellation!r}"
            )
        if not isinstance(self.area_light_samples, int) or self.area_light_samples < 1:
            raise ValueError(
                "RenderSettings.area_light_samples: expected an integer >= 1, "
                f"got {self.area_light_samples!r}"
            )
        if not isinstance(self.threads, int) or self.threads < 0:
            raise ValueError(f"RenderSettings.threads: expected an integer >= 0, got {self.threads!r}")
        spp = self.samples_per_pixel
        if not isinstance(spp, int) or isinstance(spp, bool) or spp < 1 or math.isqrt(spp) ** 2 != spp:
            raise ValueError(
                "RenderSettings.samples_per_pixel: expected a perfect square >= 1 "
                f"(1, 4, 9, 16, ...), got {spp!r}"
            )
        if not isinstance(self.shadow_map_resolution, int) or not 16 <= self.shadow_map_resolution <= 16384:
            raise ValueError(
                "RenderSettings.shadow_map_resolution: expected an integer in [16, 16384], "
                f"got {self.shadow_map_resolution!r}"
            )
        for name in ("shadow_bias_constant", "shadow_bias_slope"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ValueError(f"RenderSettings.{name}: expected a finite number >= 0, got {value!r}")
        if not isinstance(self.shadow_pcf, int) or self.shadow_pcf < 1 or self.shadow_pcf % 2 == 0:
            raise ValueError(
                f"RenderSettings.shadow_pcf: expected an odd integer >= 1, got {self.shadow_pcf!r}"
            )
        for name in (
            "light_constants",
            "skip_zero_specular",
            "prenormalised_normals",
            "one_sided_lighting",
            "environment_maps",
        ):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"RenderSettings.{name}: expected true or false, got {getattr(self, name)!r}"
                )
        resolution = self.environment_resolution
        if isinstance(resolution, bool) or not isinstance(resolution, int) or not 1 <= resolution <= 8192:
            raise ValueError(
                f"RenderSettings.environment_resolution: expected an integer in [1, 8192], got {resolution!r}"
            )
        if self.max_fragments < 1024:
            raise ValueError("RenderSettings.max_fragments: expected >= 1024")
        for name, low in (
            ("radiosity_patches", 1),
            ("hemicube_resolution", 4),
            ("radiosity_max_iterations", 1),
            ("lightmap_resolution", 1),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"RenderSettings.{name}: expected an integer >= {low}, got {value!r}")
        if self.hemicube_resolution % 2:
            raise ValueError(
                "RenderSettings.hemicube_resolution: expected an even integer (the side faces "
                f"are half a face), got {self.hemicube_resolution!r}"
            )
        for name in ("radiosity_max_edge", "radiosity_tolerance"):
            value = getattr(self, name)
            finite = isinstance(value, (int, float)) and 0.0 <= value < float("inf")
            if isinstance(value, bool) or not finite:
                raise ValueError(f"RenderSettings.{name}: expected a finite number >= 0, got {value!r}")
        refinement = self.radiosity_refinement
        if (
            isinstance(refinement, bool)
            or not isinstance(refinement, (int, float))
            or not 0.0 <= refinement < 1.0
        ):
            raise ValueError(
                f"RenderSettings.radiosity_refinement: expected a fraction in [0, 1), got {refinement!r}"
            )
        ratio = self.radiosity_emitter_ratio
        if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not 0.0 < ratio < float("inf"):
            raise ValueError(
                f"RenderSettings.radiosity_emitter_ratio: expected a finite number > 0, got {ratio!r}"
            )
        if not 0.0 < self.radiosity_tolerance < 1.0:
            raise ValueError(
                "RenderSettings.radiosity_tolerance: expected a fraction in (0, 1), "
                f"got {self.radiosity_tolerance!r}"
            )

    @property
    def samples_per_side(self) -> int:
        """n of the n x n sample grid."""
        return math.isqrt(self.samples_per_pixel)

    def replace(self, **changes: Any) -> RenderSettings:
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Every field, except the later ones (``HASH_OMIT_DEFAULT``) while at their default: the
        report's digests of settings written before those fields existed stay valid."""
        data = asdict(self)
        for f in fields(self):
            if f.metadata.get(HASH_OMIT_DEFAULT) and data[f.name] == f.default:
                del data[f.name]
        return data
