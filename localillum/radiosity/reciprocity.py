"""Reciprocal, conservative exchange between patches.

Reciprocity (:class:`ReciprocalRows`): a shot reaches patch j through the cells j covers in the
shooter's hemicube, few for a small or distant j (a shot's aliasing is then large: a refined mesh
of unequal patches showed radiance errors of +-20 % in a uniform enclosure), while j's own
hemicube sees the shooter through many. The exchange A_i F_ij of each pair is therefore taken as
the mean of its two estimates A_i F_ij and A_j F_ji weighted by their cell shares F_ij and F_ji
(the estimate with more cells counts more), which makes the matrix reciprocal, and then scaled
symmetrically (s_i s_j, Sinkhorn's iteration) until every row keeps its hemicube's total
(sum_j F_ij, so that what escapes or meets back sides is unchanged): reciprocal and conservative
at once ("smoothing of exchange areas" in radiative heat transfer). Shooting and gathering then
solve the same system, and a uniform enclosure comes out uniform to rounding.

These rows are what the solver shoots or gathers with (``precompute``), for meshes of at most
``solver.MAX_MATRIX_PATCHES`` patches (the P x P matrix is held); larger meshes shoot with the
raw hemicube rows.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .formfactors import HemicubeRows

__all__ = ["ReciprocalRows", "enforce_reciprocity"]


def enforce_reciprocity(matrix: np.ndarray, area: np.ndarray) -> np.ndarray:
    """(P, P) float64 form factors made reciprocal and conservative (module docstring) from the
    rows ``matrix`` (P, P) of patches of areas ``area`` (P,): A_i F'_ij = A_j F'_ji and
    sum_j F'_ij = sum_j F_ij (to 1e-13)."""
    f = np.asarray(matrix, dtype=np.float64)
    a = np.asarray(area, dtype=np.float64)
    exchange = a[:, None] * f
    weight = f + f.T
    symmetric = np.divide(f * exchange + f.T * exchange.T, weight, out=np.zeros_like(f), where=weight > 0)
    target = exchange.sum(axis=1)
    for _ in range(1000):
        total = symmetric.sum(axis=1)
        scale = np.sqrt(np.divide(target, total, out=np.ones_like(total), where=total > 0))
        symmetric *= scale[:, None]
        symmetric *= scale[None, :]
        total = symmetric.sum(axis=1)
        if np.all(np.abs(total - target) <= 1e-13 * np.maximum(target, 1e-300)):
            break
    out: np.ndarray = np.divide(symmetric, a[:, None], out=np.zeros_like(f), where=a[:, None] > 0)
    return out


@dataclass
class ReciprocalRows:
    """The rows of ``rows`` (a :class:`HemicubeRows`) after :func:`enforce_reciprocity`: the first
    call renders every hemicube and builds the P x P matrix (P^2 floats: keep P to a few thousand)."""

    rows: HemicubeRows
    _matrix: np.ndarray | None = field(init=False, repr=False, default=None)

    def _full(self) -> np.ndarray:
        if self._matrix is None:
            count = self.rows.patches.count
            raw = np.stack([self.rows(i) for i in range(count)]) if count else np.zeros((0, 0))
            self._matrix = enforce_reciprocity(raw, np.asarray(self.rows.patches.area))
        return self._matrix

    def __call__(self, i: int) -> np.ndarray:
        row: np.ndarray = self._full()[i].copy()
        return row

    def back(self, i: int) -> float:
        """The fraction of patch i's hemicube that sees back sides (unchanged by the enforcement)."""
        self._full()
        return self.rows.back(i)

    @property
    def renders(self) -> int:
        return self.rows.renders

    @property
    def seconds(self) -> float:
        return self.rows.seconds
