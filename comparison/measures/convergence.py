"""The noise target of a scene's GI reference (issue 12, item 6).

A reference shown as ground truth must be quieter than anything the page measures against it. Its
noise level is the expected relMSE that its own Monte Carlo noise adds to any image measured
against it, mean(w Var[mean]) with w = 1/(I^2 + 0.01) (relMSE's weights) over the measured pixels.
The target: that level at most ``fraction`` (``ReportConfig.noise_target_fraction``, 0.1) of the
smallest error the page reports. The report renders the GI reference with 4x more samples per
pixel until the target is met or ``ReportConfig.max_gi_spp`` is reached; a page whose reference
misses the target is flagged "reference not converged".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["ReferenceNoise", "noise_level", "reference_noise", "smallest_error"]


def noise_level(image: np.ndarray, variance_of_mean: np.ndarray, exclude: np.ndarray | None = None) -> float:
    """mean(w Var[mean]), w = 1/(I^2 + 0.01): ``image``, ``variance_of_mean`` (H, W, 3) float64
    linear radiance and its per-pixel variance of the mean; ``exclude`` (H, W) bool pixels left out."""
    level = np.asarray(variance_of_mean, np.float64) / (np.asarray(image, np.float64) ** 2 + 1e-2)
    return float(np.mean(level if exclude is None else level[~exclude]))


def smallest_error(errors: Sequence[float | None]) -> float | None:
    """The smallest positive finite error of ``errors`` (None when there is none)."""
    values = [float(e) for e in errors if e is not None and np.isfinite(e) and e > 0]
    return min(values) if values else None


@dataclass(frozen=True)
class ReferenceNoise:
    """The GI reference's noise against the page's smallest error.

    spp: samples per pixel of the reference used; level: its noise level (module docstring);
    smallest: the smallest error the page reports (relMSE), None if none; fraction: the target
    fraction; converged: level <= fraction * smallest; history: (spp, level) of each render tried.
    """

    spp: int
    level: float
    smallest: float | None
    fraction: float
    converged: bool
    history: tuple[tuple[int, float], ...]

    def statement(self) -> str:
        """One sentence for the page."""
        if self.smallest is None:
            return (
                f"GI reference at {self.spp} spp, noise level relMSE {self.level:.3g} (nothing to compare)."
            )
        verdict = "meets" if self.converged else "misses"
        return (
            f"GI reference at {self.spp} spp: its noise adds relMSE {self.level:.3g}, which {verdict} the "
            f"target of {self.fraction:g} x the smallest error this page reports ({self.smallest:.3g})."
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "spp": self.spp,
            "level": self.level,
            "smallest": self.smallest,
            "fraction": self.fraction,
            "converged": self.converged,
            "history": [list(h) for h in self.history],
            "statement": self.statement(),
        }


def reference_noise(
    spp: int, level: float, smallest: float | None, fraction: float, history: Sequence[tuple[int, float]]
) -> ReferenceNoise:
    """The record of a reference at ``spp`` with noise ``level`` against the ``smallest`` error."""
    converged = smallest is None or level <= fraction * smallest
    return ReferenceNoise(
        int(spp),
        float(level),
        smallest,
        float(fraction),
        bool(converged),
        tuple((int(s), float(v)) for s, v in history),
    )
