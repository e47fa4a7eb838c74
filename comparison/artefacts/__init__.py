"""Numbers for the artefacts the lecture names: Mach bands, missed highlights, silhouette faceting,
orientation and perspective dependence, "refine the triangulation", and stability of sweeps.

Every measure is a pure function of images or arrays (NumPy/SciPy), never of the renderer, so each
can be pinned on a synthetic case whose answer is known in closed form (``tests/comparison/test_artefacts.py``).
Image conventions are those of :class:`localillum.render.Image`: arrays (H, W) or (H, W, C), row 0
at the top, pixel (row i, col j) centred at raster (j + 0.5, i + 0.5). Where a measure needs one
value per pixel, colour images are reduced to the Rec. 709 luminance of linear RGB (:func:`luminance`).
"""

from __future__ import annotations

from .common import luminance
from .convergence import ConvergenceFit, fit_convergence_order
from .highlights import HighlightError, HighlightPeak, highlight_peak, missed_highlight_error
from .orientation import (
    OrientationDependence,
    orientation_dependence,
    roll_up_vector,
    rotate_image,
    rotate_image_back,
    split_quad_gap,
)
from .perspective import DifferenceStats, perspective_error, screen_linear_max_error
from .profiles import MachBands, dog_kernel, mach_band_overshoot
from .refinement import RefinementKnee, refinement_knee
from .silhouettes import SilhouetteError, silhouette_band_error
from .stability import is_finite_bounded, max_relative_jump

__all__ = [
    "ConvergenceFit",
    "DifferenceStats",
    "HighlightError",
    "HighlightPeak",
    "MachBands",
    "OrientationDependence",
    "RefinementKnee",
    "SilhouetteError",
    "dog_kernel",
    "fit_convergence_order",
    "highlight_peak",
    "is_finite_bounded",
    "luminance",
    "mach_band_overshoot",
    "max_relative_jump",
    "missed_highlight_error",
    "orientation_dependence",
    "perspective_error",
    "refinement_knee",
    "roll_up_vector",
    "rotate_image",
    "rotate_image_back",
    "screen_linear_max_error",
    "silhouette_band_error",
    "split_quad_gap",
]
