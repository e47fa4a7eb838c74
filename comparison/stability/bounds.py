"""Bounds the sweeps check against and the :class:`~comparison.stability.results.Check` builders.

Smoothness bounds are Lipschitz bounds of a quantity in the parameter (or its logarithm); the
check builders turn a measured series and its bound into one :class:`Check`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .results import Check

#: Slack for float32 output against float64 bounds: relative and absolute parts.
_REL = 1e-5


def log_step_bound(values: Sequence[float] | np.ndarray, lipschitz: float) -> np.ndarray:
    """Largest relative jump allowed between neighbouring values for a log-Lipschitz quantity.

    If |d ln q / d ln x| <= K, then between x_i and x_{i+1} (step Delta = |ln(x_{i+1}/x_i)|)
    |q_{i+1} - q_i| / max(q_i, q_{i+1}) = 1 - exp(-|ln q_{i+1} - ln q_i|) <= 1 - exp(-K Delta).
    values: (K,) > 0. Returns (K-1,) bounds.
    """
    x = np.asarray(values, dtype=np.float64)
    return 1.0 - np.exp(-lipschitz * np.abs(np.diff(np.log(x))))


def lattice_count_bounds(area: float, perimeter: float) -> tuple[float, float]:
    """Bounds on the number N of pixel centres inside a convex polygon (pixels as units).

    Each counted centre owns its unit pixel cell, which lies inside the polygon grown by
    r = sqrt(2)/2, so N <= A + P r + pi r^2 (Steiner's formula); the polygon shrunk by r is
    covered by cells whose centres are inside, so N >= A - P r. Returns (lower, upper).
    """
    r = math.sqrt(0.5)
    return max(0.0, area - perimeter * r), area + perimeter * r + math.pi * r * r


def loglog_slope(x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray) -> float:
    """Least-squares slope of ln y against ln x (NaN when fewer than two positive points)."""
    xs = np.asarray(x, dtype=np.float64)
    ys = np.asarray(y, dtype=np.float64)
    keep = (xs > 0) & (ys > 0) & np.isfinite(xs) & np.isfinite(ys)
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(xs[keep]), np.log(ys[keep]), 1)[0])


def _step_jumps(stack: np.ndarray, floor: float = 1e-12) -> np.ndarray:
    """(K-1,) relative jump of each step, maximised over the other axes (as max_relative_jump)."""
    v = np.asarray(stack, dtype=np.float64).reshape(len(stack), -1)
    a, b = v[:-1], v[1:]
    with np.errstate(invalid="ignore"):
        jump = np.abs(b - a) / np.maximum(np.maximum(np.abs(a), np.abs(b)), floor)
    return np.where(np.isfinite(jump), jump, np.inf).max(axis=1)


def _step_changes(stack: np.ndarray) -> np.ndarray:
    """(K-1,) largest absolute change of each step over the other axes (inf if non-finite)."""
    v = np.asarray(stack, dtype=np.float64).reshape(len(stack), -1)
    with np.errstate(invalid="ignore"):
        change = np.abs(np.diff(v, axis=0))
    return np.where(np.isfinite(change), change, np.inf).max(axis=1)


def _ratio_check(
    name: str, measured: np.ndarray, bound: np.ndarray, rule: str, *, slack: float = 1e-6
) -> Check:
    """Check measured <= bound elementwise; reports the worst measured/bound ratio against 1."""
    m = np.asarray(measured, dtype=np.float64)
    b = np.asarray(bound, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(b > 0, m / b, np.where(m > 0, np.inf, 0.0))
    ratio = np.where(np.isfinite(ratio), ratio, np.inf)
    worst = float(ratio.max()) if ratio.size else 0.0
    return Check(name, bool(worst <= 1.0 + slack), worst, 1.0, rule)


def _finite_check(stack, what: str) -> Check:
    v = np.asarray(stack, dtype=np.float64)
    bad = int(np.count_nonzero(~np.isfinite(v)))
    return Check(
        f"finite ({what})",
        bad == 0,
        float(bad),
        0.0,
        "count of NaN/Inf values in every rendered image; must be 0",
    )


def _closeness_check(name: str, measured, expected, rule: str, *, rtol: float, atol: float = 0.0) -> Check:
    m = np.asarray(measured, dtype=np.float64)
    e = np.asarray(expected, dtype=np.float64)
    err = np.abs(m - e)
    tol = rtol * np.abs(e) + atol
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(tol > 0, err / tol, np.where(err > 0, np.inf, 0.0))
    ratio = np.where(np.isfinite(ratio), ratio, np.inf)
    worst = float(ratio.max()) if ratio.size else 0.0
    return Check(
        name, worst <= 1.0, worst, 1.0, rule + f" (|error| / (rtol {rtol:g} |expected| + atol {atol:g}))"
    )
