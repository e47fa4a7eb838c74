"""Render settings of the empirical pipeline: every option lives here, in one frozen object."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

__all__ = ["RenderSettings", "SHADING_MODES", "NORMAL_MODES", "INTERPOLATIONS", "FLAT_AT"]

SHADING_MODES = ("flat", "gouraud", "phong")
NORMAL_MODES = ("analytic", "face", "average", "area", "angle")
INTERPOLATIONS = ("perspective", "screen")
FLAT_AT = ("centroid", "first", "last")


@dataclass(frozen=True)
class RenderSettings:
    """Options of :func:`localillum.render`.

    shading: "flat" (one colour per triangle, lit at ``flat_at`` with the face normal), "gouraud"
        (lit at the vertices, colours interpolated) or "phong" (normals interpolated, lit per pixel).
    tessellation: level for analytic shapes (segments around a circle; see ``tessellation``).
    normals: vertex normals: "analytic" (exact for analytic shapes; file normals or "angle" for
        mesh files; given normals or the exact face normals for inline polygon meshes), "face" (each corner gets its face normal), "average", "area" or "angle" weighted
        averages of the adjacent face normals (vertices welded by position first).
    interpolation: "perspective" (correct) or "screen" (linear in raster space: the lecture's
        perspective-dependent artefact).
    culling: drop back faces (of one-sided materials only; two-sided materials are never culled).
    local_viewer: v = normalize(eye - p) per point; False uses the constant direction to the
        camera (the lecture's non-local viewer: with directional lights h is then one vector per
        scene).
    flat_at: where a flat-shaded triangle is lit: "centroid", or the "first"/"last" vertex
        (OpenGL's provoking vertex is the last one).
    area_light_samples: an area light becomes N x N point lights (stratified cell centres).
    max_fragments: upper bound on candidate pixel tests the rasterizer holds in memory at once.
    threads: worker threads for the rasterizer and the shaders (0: one per core). The output is
        bit-for-bit the same for any thread count.
    aovs: also produce the world-normal buffer (``Image.normal``); off saves a little time.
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

    def __post_init__(self) -> None:
        checks = [("shading", SHADING_MODES), ("normals", NORMAL_MODES),
                  ("interpolation", INTERPOLATIONS), ("flat_at", FLAT_AT)]
        for name, choices in checks:
            if getattr(self, name) not in choices:
                raise ValueError(f"RenderSettings.{name}: expected one of {', '.join(choices)}, "
                                 f"got {getattr(self, name)!r}")
        if not isinstance(self.tessellation, int) or self.tessellation < 3:
            raise ValueError(f"RenderSettings.tessellation: expected an integer >= 3, got {self.tessellation!r}")
        if not isinstance(self.area_light_samples, int) or self.area_light_samples < 1:
            raise ValueError("RenderSettings.area_light_samples: expected an integer >= 1, "
                             f"got {self.area_light_samples!r}")
        if not isinstance(self.threads, int) or self.threads < 0:
            raise ValueError(f"RenderSettings.threads: expected an integer >= 0, got {self.threads!r}")
        if self.max_fragments < 1024:
            raise ValueError("RenderSettings.max_fragments: expected >= 1024")

    def replace(self, **changes) -> "RenderSettings":
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return asdict(self)
