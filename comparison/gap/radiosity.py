"""The radiosity image as an extra comparison beside the gap chain (not a link of it).

The chain of :mod:`comparison.gap.chain` ends with the indirect step e_ind = I4 - I5 (direct reference
minus GI) and gives it the share c_ind = mean(w e_ind e) of the empirical image's error
e = I0 - I5 (w: the relMSE weights of I5). The radiosity image R (the judged configuration drawn
with precomputed radiosity, ``ReportConfig.radiosity_for``) is compared against I5 on its own:

    relMSE(I5, R)                                        its error against GI
    gap_recovered = 1 - relMSE(I5, R) / relMSE(I5, I0)   the share of the whole gap it closes
    c_ind(R) = mean(w e_ind (R - I5))                    R's error along the indirect cause
    indirect_recovered = 1 - c_ind(R) / c_ind            the share of the indirect cause recovered

indirect_recovered is 0 for R = I0 and 1 when R's error has nothing left along e_ind (R = I5);
it may leave [0, 1] where R over- or under-shoots the indirect light. The chain itself is not
changed: its images, steps and telescoping are as without R.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .chain import RELMSE_EPSILON, GapDecomposition, relmse_weights

__all__ = ["RadiosityComparison", "compare_radiosity"]


@dataclass(frozen=True)
class RadiosityComparison:
    """The radiosity image against GI (module docstring). Scalars are means over the pixels not
    excluded and the channels. settings: the radiosity fields of the image's RenderSettings;
    precompute_seconds: its precomputation (patches, form factors, solve); frame_seconds: its
    per-frame render time."""

    label: str
    settings: dict[str, Any]
    relmse: float
    total_relmse: float
    gap_recovered: float
    indirect_share: float
    indirect_residual: float
    indirect_recovered: float
    precompute_seconds: float
    frame_seconds: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def compare_radiosity(
    gap: GapDecomposition,
    empirical: np.ndarray,
    gi: np.ndarray,
    radiosity: np.ndarray,
    *,
    label: str,
    settings: dict[str, Any],
    precompute_seconds: float,
    frame_seconds: float,
    exclude: np.ndarray | None = None,
    epsilon: float = RELMSE_EPSILON,
) -> RadiosityComparison:
    """Compare ``radiosity`` (R) against ``gi`` (I5) beside ``gap`` (the chain's split, which
    holds the indirect step's signed error). empirical: I0. All (H, W, 3) linear radiance;
    exclude: (H, W) bool pixels left out, as in the chain's decomposition."""
    truth = np.asarray(gi, dtype=np.float64)
    images = [np.asarray(a, dtype=np.float64) for a in (empirical, radiosity)]
    for a in images:
        if a.shape != truth.shape:
            raise ValueError(f"compare_radiosity: image shape {a.shape} differs from GI {truth.shape}")
        if not np.isfinite(a).all():
            raise ValueError("compare_radiosity: the images must be finite")
    include = np.ones(truth.shape[:2], bool) if exclude is None else ~np.asarray(exclude, bool)
    w = relmse_weights(truth, epsilon)
    e_ind = gap.step("indirect").error_signed

    def mean(a: np.ndarray) -> float:
        return float(np.mean(a[include]))

    e0, er = images[0] - truth, images[1] - truth
    total, value = mean(w * e0 * e0), mean(w * er * er)
    share, residual = mean(w * e_ind * e0), mean(w * e_ind * er)
    return RadiosityComparison(
        label=label,
        settings=dict(settings),
        relmse=value,
        total_relmse=total,
        gap_recovered=1.0 - value / total if total > 0 else 0.0,
        indirect_share=share,
        indirect_residual=residual,
        indirect_recovered=1.0 - residual / share if share != 0 else 0.0,
        precompute_seconds=float(precompute_seconds),
        frame_seconds=float(frame_seconds),
    )
