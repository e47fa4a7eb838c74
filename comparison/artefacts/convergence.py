"""Convergence order: error ~ C level^-p fitted in log-log.

Pure functions of images or arrays; conventions in :mod:`comparison.artefacts`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConvergenceFit:
    """error ~ constant * level^-order, fitted by least squares in log-log.

    residual_rms: RMS of the log(error) residuals (0 for an exact power law).
    """

    order: float
    constant: float
    residual_rms: float

    def predict(self, level) -> np.ndarray:
        return self.constant * np.asarray(level, dtype=np.float64) ** (-self.order)


def fit_convergence_order(levels: Sequence[float], errors: Sequence[float]) -> ConvergenceFit:
    """Order p of error ~ C n^-p: ordinary least squares of log(error) on log(level).

    levels: (K,) > 0, e.g. tessellation levels; errors: (K,) > 0 and finite. K >= 2 distinct levels.
    Non-positive or non-finite errors raise ValueError (an error that reached exactly 0 has no
    order: drop it, or fit above the noise floor).
    """
    n = np.asarray(levels, dtype=np.float64).reshape(-1)
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if n.shape != e.shape or n.size < 2:
        raise ValueError(
            f"fit_convergence_order: expected >= 2 levels and as many errors, got {n.size}, {e.size}"
        )
    if not (np.all(np.isfinite(n)) and np.all(n > 0)):
        raise ValueError("fit_convergence_order: levels must be finite and > 0")
    if not (np.all(np.isfinite(e)) and np.all(e > 0)):
        raise ValueError(f"fit_convergence_order: errors must be finite and > 0, got {e.tolist()}")
    x, y = np.log(n), np.log(e)
    if np.ptp(x) == 0:
        raise ValueError("fit_convergence_order: needs at least two distinct levels")
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    return ConvergenceFit(float(-slope), float(math.exp(intercept)), float(np.sqrt(np.mean(residual**2))))
