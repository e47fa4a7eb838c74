"""Adaptive subdivision: more patches where the radiosity changes fast (the lecture's refinement).

A uniform mesh spends its patches evenly; the error of showing a patch's constant (or its
Gouraud interpolation) is largest where the radiosity changes fast across it: at shadow
boundaries, where a surface meets another (a block standing on the floor: the floor patches
that reach under it), near lights. The estimate per patch is the change across it seen from its
corners: d_i = |mean over its corners of Y(V_c) - Y(L_i)|, with V_c the area-weighted vertex
values (``storage``), L_i the patch's reflected radiance and Y the Rec. 709 luminance: the mean of
the displayed (Gouraud) field over the patch against the patch's own value, zero where the field
is linear (the display reproduces it) and large where it bends or jumps. Made relative,
r_i = d_i / (Y(L_i) + 0.1 Y_mean) (Y_mean: the area-weighted mean over the patches, so that
nearly black patches do not dominate), and weighted by area: e_i = A_i r_i^2, the patch's share
of an area integral of the relative squared error (halving the patch's size about quarters it).
:func:`refine` cuts the k patches of largest e_i into four (ties: the lower index, so the mesh is
deterministic); emitters (their radiance is their emission, drawn as it is) are never cut here.

``precompute`` runs it in rounds (:func:`rounds`): a uniform mesh for part of the patch target,
a quick solve, the patches with the largest estimate cut, again, then the final solve.
"""

from __future__ import annotations

import numpy as np

from ..database import WorldGeometry
from ..radiometry import REC709_LUMINANCE
from .patches import Patches, split_patches
from .storage import vertex_radiance

__all__ = ["REFINEMENT_ROUNDS", "error_estimate", "refine", "rounds"]

#: Refinement rounds between the uniform mesh and the final solve.
REFINEMENT_ROUNDS = 2


def error_estimate(patches: Patches, reflected: np.ndarray) -> np.ndarray:
    """(P,) float64 e_i >= 0 (module docstring); 0 for emitters and degenerate patches."""
    if patches.count == 0:
        return np.zeros(0)
    weights = np.asarray(REC709_LUMINANCE)
    luminance = np.asarray(reflected) @ weights
    vertex = vertex_radiance(patches, np.asarray(reflected)).values @ weights
    # The Gouraud field's mean over the patch against the patch's own value: zero for a linear
    # field (which the display reproduces), large where the field bends or jumps across the patch.
    change = np.abs(vertex[np.asarray(patches.faces)].mean(axis=1) - luminance)
    area = np.asarray(patches.area)
    receiving = ~patches.emitting & (area > 0)
    total = float(area[receiving].sum())
    mean = float((luminance * area)[receiving].sum()) / total if total > 0 else 0.0
    scale = luminance + 0.1 * mean
    relative = np.divide(change, scale, out=np.zeros_like(change), where=scale > 0)
    estimate: np.ndarray = np.where(receiving, area * relative**2, 0.0)
    return estimate


def refine(patches: Patches, world: WorldGeometry, reflected: np.ndarray, splits: int) -> Patches:
    """``patches`` with the ``splits`` patches of largest :func:`error_estimate` cut into four
    (only those with an estimate > 0)."""
    estimate = error_estimate(patches, reflected)
    order = np.lexsort((np.arange(estimate.size), -estimate))[: max(0, int(splits))]
    chosen = np.zeros(estimate.size, dtype=bool)
    chosen[order[estimate[order] > 0]] = True
    if not chosen.any():
        return patches
    return split_patches(patches, world, chosen)


def rounds(target: int, fraction: float) -> tuple[int, list[int]]:
    """(patch target of the uniform mesh, splits per round) for a final count of about
    ``target`` with ``fraction`` of it placed by refinement (each split adds 3 patches)."""
    initial = max(1, round(target * (1.0 - fraction)))
    remaining = max(0, (target - initial) // 3)
    if remaining == 0 or fraction <= 0.0:
        return target, []  # no split fits: the whole target uniform
    first = remaining // 2
    steps = [first, remaining - first] if first else [remaining]
    return initial, steps[:REFINEMENT_ROUNDS]
