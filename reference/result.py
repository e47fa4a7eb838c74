"""The result of a reference render: :class:`Reference`, a Monte Carlo image with its measured noise.

Produced by ``reference.render.render_reference`` and read back from disk by ``reference.cache``;
both import it from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from localillum.display import RadianceDisplay
from localillum.frozen import lock_arrays
from reference.mapping import Mapping

__all__ = ["Reference"]


@dataclass(frozen=True, eq=False)
class Reference(RadianceDisplay):
    """A Monte Carlo reference image and its measured noise (H x W pixels, row 0 at the top).

    radiance: (H, W, 3) float32 linear RGB radiance [W m^-2 sr^-1], the mean over all samples.
    variance_of_mean: (H, W, 3) float32 estimated variance of ``radiance`` [(W m^-2 sr^-1)^2]
    (how: ``reference.render``).
    coverage: (H, W) float32 fraction of the pixel's samples that hit a surface (0 = background).
    spp, seed, batches: samples per pixel, the seed, the number of batches K.
    integrator: "gi", "direct" or "unshadowed". variant, mitsuba_version: what rendered it.
    scene_hash: ``scene.content_hash()``. key: the cache key (``reference.cache``).
    seconds: wall time of the render (translation + all batches), also on a cache hit (then it
    is the stored time of the original render). mapping: the translation record. settings: the
    render settings that shaped the translation (``reference.translate.translation_settings``).
    cache_hit: True when this object was read from the cache.

    Equality (``==``) is bitwise equality of the arrays and equality of everything else except
    ``cache_hit``.
    """

    radiance: np.ndarray
    variance_of_mean: np.ndarray
    coverage: np.ndarray
    spp: int
    seed: int
    batches: int
    integrator: str
    variant: str
    mitsuba_version: str
    scene_hash: str
    key: str
    seconds: float
    mapping: Mapping
    settings: dict = field(default_factory=dict)
    cache_hit: bool = field(default=False, compare=False)

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Reference):
            return NotImplemented
        arrays = ("radiance", "variance_of_mean", "coverage")
        return (
            all(
                getattr(self, a).shape == getattr(other, a).shape
                and getattr(self, a).tobytes() == getattr(other, a).tobytes()
                for a in arrays
            )
            and self.metadata() == other.metadata()
        )

    @property
    def standard_error(self) -> np.ndarray:
        """(H, W, 3) float32 sqrt(variance_of_mean)."""
        return np.sqrt(self.variance_of_mean)

    def metadata(self) -> dict:
        """JSON-serialisable description (everything but the arrays)."""
        return {
            "spp": self.spp,
            "seed": self.seed,
            "batches": self.batches,
            "integrator": self.integrator,
            "variant": self.variant,
            "mitsuba_version": self.mitsuba_version,
            "scene_hash": self.scene_hash,
            "key": self.key,
            "seconds": self.seconds,
            "mapping": self.mapping.to_json(),
            "settings": dict(self.settings),
            "height": int(self.radiance.shape[0]),
            "width": int(self.radiance.shape[1]),
        }
