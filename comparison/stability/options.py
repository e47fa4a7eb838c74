"""Options of the stability sweeps: :class:`StabilityConfig` (one object, no module state)."""

from __future__ import annotations

from dataclasses import dataclass

from localillum.settings import RenderSettings


@dataclass(frozen=True)
class StabilityConfig:
    """Options of the sweeps (one object, no module state).

    resolution: image side in pixels of the empirical sweeps; odd, so that the camera axis goes
        through a pixel centre (peaks under the light / at the mirror point are then sampled
        exactly). tessellation: level of analytic shapes where the sweep does not vary it.
    threads: rasterizer threads (0: one per core).
    spp_ladder: samples per pixel of :func:`noise_ladder`; converged_factor: the converged image
        of a ladder has ``converged_factor`` times its top rung. reference_resolution: film side.
    seed: base seed of the references (each rung gets its own). variant: Mitsuba variant (None:
        ``reference.variant.select_variant``). target: relative standard error of a trustworthy
        reference. quantile: the share of lit pixel-channels that must meet it. firefly_k: the
        z-score of a firefly. max_firefly_fraction: the firefly share a trustworthy reference may
        have. lit_fraction: a pixel-channel is lit when its converged value is at least this
        fraction of the 90th percentile over covered pixels. max_spp: end of the trust ladder.
    """

    resolution: int = 49
    tessellation: int = 64
    threads: int = 0
    spp_ladder: tuple[int, ...] = (4, 16, 64, 256, 1024)
    converged_factor: int = 16
    reference_resolution: int = 32
    seed: int = 0
    variant: str | None = None
    target: float = 0.02
    quantile: float = 0.99
    firefly_k: float = 5.0
    max_firefly_fraction: float = 1e-3
    lit_fraction: float = 0.05
    max_spp: int = 16384

    def __post_init__(self) -> None:
        if not (isinstance(self.resolution, int) and self.resolution >= 9 and self.resolution % 2 == 1):
            raise ValueError(
                f"StabilityConfig.resolution: expected an odd integer >= 9, got {self.resolution!r}"
            )
        if not (isinstance(self.tessellation, int) and self.tessellation >= 3):
            raise ValueError(
                f"StabilityConfig.tessellation: expected an integer >= 3, got {self.tessellation!r}"
            )
        ladder = tuple(self.spp_ladder)
        if (
            len(ladder) < 2
            or any((not isinstance(s, int)) or s < 2 for s in ladder)
            or list(ladder) != sorted(set(ladder))
        ):
            raise ValueError(
                f"StabilityConfig.spp_ladder: expected >= 2 increasing integers >= 2, got {self.spp_ladder!r}"
            )
        if not 0 < self.target < 1:
            raise ValueError(
                f"StabilityConfig.target: expected a relative error in (0, 1), got {self.target!r}"
            )
        if not 0 < self.quantile <= 1:
            raise ValueError(f"StabilityConfig.quantile: expected a value in (0, 1], got {self.quantile!r}")
        if self.converged_factor < 2:
            raise ValueError("StabilityConfig.converged_factor: expected >= 2")

    def settings(self, **changes) -> RenderSettings:
        base = RenderSettings(shading="phong", tessellation=self.tessellation, threads=self.threads)
        return base.replace(**changes)
