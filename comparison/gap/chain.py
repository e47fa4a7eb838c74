"""The empirical-vs-global-illumination gap of a scene, split into its causes.

The chain
---------
Six images of the same scene and camera, each one cause away from the previous one:

====  ===========================================================================================
I0    the judged empirical image: the scene's ``[study]`` configuration (e.g. Gouraud at
      tessellation 16), its own materials and its ambient term
I1    Phong shading at fine tessellation (``ReportConfig.fine``, analytic normals), same materials
I2    the same with every classic material switched to the physical normalisation as the
      reference maps it (:func:`comparison.study.variants.physical_scene`: same lobe shape and
      peak at normal incidence, k_s' = 2 k_s / (n + 2) for Phong, 8 k_s / (n + 8) for Blinn)
I3    Mitsuba, unshadowed direct light (emitter sampling without visibility: the local model);
      I3 = I2 up to noise where the mapping of ``reference`` is exact
I4    Mitsuba, direct light with shadows
I5    Mitsuba, full global illumination (the truth)
====  ===========================================================================================

The error of the empirical image, e = I0 - I5 (per pixel and channel), telescopes exactly:

    e = sum_k e_k,   e_k = I_k - I_{k+1},   k = 0..4
    (interpolation, BRDF model, mapping residual, shadows, indirect light)

With the raster's shadows (the report's chain) one more image splits the shadow step: I3' =
I3 - (I2 - I2s), the unshadowed reference darkened by exactly what the raster's shadow maps take
away from I2 (I2s: I2 rendered with ``shadows = "map"``, ``ReportConfig.gap_shadows``). Seven
images, six steps (:data:`SHADOW_SPLIT_STEPS`, :data:`SHADOW_SPLIT_CHAIN_NAMES`):

    interpolation (I0 - I1), BRDF model (I1 - I2), mapping residual (I2 - I3),
    shadows the raster recovers (I3 - I3' = I2 - I2s),
    shadow residual (I3' - I4 = (I3 - I4) - (I2 - I2s): aliasing, bias, penumbra, light leaks),
    indirect light (I4 - I5)

and the two shadow shares add up to the unsplit chain's "shadows" share exactly (the other
steps are unchanged), so the telescoping below holds as it does for six images.

so a cause's *signed* contribution is e_k itself (negative: it makes the empirical image too dark).
Norm-based split: with the relMSE weights w = 1 / (I5^2 + epsilon) of
:func:`comparison.measures.metrics.relmse` (epsilon = 1e-2) and "mean" over pixels and channels,

    relMSE(I5, I0) = mean(w e^2) = sum_k mean(w e_k e) =: sum_k c_k

exactly (it is the projection of each step onto the total error; c_k < 0 when a cause cancels
part of another's error). The same holds for MSE (w = 1) and for the mean signed error
mean(e) = sum_k mean(e_k). The split is computed in float64 and checked to add up within
``tolerance`` (default 1e-6) relative to the sum of the magnitudes of the terms added
(sum_k |c_k|, sum_k mean|e_k|, ...): the identities are exact, the only discrepancy is float
rounding (~1e-16 relative in practice). The order of the chain is a
choice: each cause is measured with the causes before it already removed.

Noise: I3..I5 are Monte Carlo estimates. With independent renders, the noise of I5 biases the
total relMSE by mean(w Var[I5]), and all of that bias lands in the last share (indirect); the
other shares are unbiased. Each step also reports the expected noise part of its stand-alone
relMSE(I_{k+1}, I_k), mean(w (Var[I_k] + Var[I_{k+1}])), so a step that is pure noise can be told
from a real cause.

The ambient term
----------------
:func:`fit_ambient`: the best grey ambient intensity I_a* for the local model, i.e. the
least-squares fit, in the relMSE weights, of ``base + a K`` to I5, a >= 0, where ``base`` is I2
rendered without ambient light and K = (I2 with ambient 1) - base (= k_a per pixel, times the depth
cue where there is one). Reported: relMSE without ambient, with the scene's own ambient, with the
best ambient, the fraction of the no-ambient error the best ambient recovers, and the same for a
per-channel (RGB) fit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "SHADOW_SPLIT_CHAIN_NAMES",
    "SHADOW_SPLIT_STEPS",
    "SHADOW_STEP_KEYS",
    "STEPS",
    "AmbientFit",
    "ChainImage",
    "GapDecomposition",
    "GapStep",
    "decompose",
    "fit_ambient",
    "raster_shadowed_image",
    "relmse_weights",
]

RELMSE_EPSILON = 1e-2

#: (key, label) of each step of the chain, in order: step k goes from image k to image k + 1.
STEPS: tuple[tuple[str, str], ...] = (
    ("interpolation", "interpolation / tessellation"),
    ("brdf", "BRDF model (classic -> physical)"),
    ("mapping", "mapping residual (rasterizer -> unshadowed ref.)"),
    ("shadows", "shadows"),
    ("indirect", "indirect light"),
)

#: The steps of the chain with the shadow step split (seven images; module docstring).
SHADOW_SPLIT_STEPS: tuple[tuple[str, str], ...] = (
    ("interpolation", "interpolation / tessellation"),
    ("brdf", "BRDF model (classic -> physical)"),
    ("mapping", "mapping residual (rasterizer -> unshadowed ref.)"),
    ("shadows_raster", "shadows the raster recovers (shadow maps)"),
    ("shadows_residual", "shadow residual (aliasing, bias, penumbra)"),
    ("indirect", "indirect light"),
)

#: Keys of the steps that together are the unsplit chain's "shadows" step.
SHADOW_STEP_KEYS = ("shadows_raster", "shadows_residual")

#: (name, label) of the seven images of the split chain.
SHADOW_SPLIT_CHAIN_NAMES: tuple[tuple[str, str], ...] = (
    ("empirical", "I0 empirical (chosen)"),
    ("fine_phong", "I1 Phong, fine tessellation"),
    ("physical", "I2 physical BRDF"),
    ("unshadowed", "I3 unshadowed reference"),
    ("raster_shadowed", "I3' unshadowed reference with the raster's shadows, I3 - (I2 - I2s)"),
    ("direct", "I4 direct reference"),
    ("gi", "I5 GI reference"),
)

CHAIN_NAMES: tuple[tuple[str, str], ...] = (
    ("empirical", "I0 empirical (chosen)"),
    ("fine_phong", "I1 Phong, fine tessellation"),
    ("physical", "I2 physical BRDF"),
    ("unshadowed", "I3 unshadowed reference"),
    ("direct", "I4 direct reference"),
    ("gi", "I5 GI reference"),
)


@dataclass(frozen=True)
class ChainImage:
    """One image of the chain. radiance: (H, W, 3) float linear RGB. variance_of_mean: (H, W, 3)
    per-pixel variance of the Monte Carlo mean, or None for a deterministic (rasterizer) image."""

    name: str
    label: str
    radiance: np.ndarray
    variance_of_mean: np.ndarray | None = None


@dataclass(frozen=True)
class GapStep:
    """One cause (step k: image k -> image k + 1); scalars are means over pixels and channels.

    mean_signed: mean(e_k), e_k = I_k - I_{k+1} (radiance units). relmse_share: c_k =
    mean(w e_k e). mse_share: mean(e_k e). fraction: c_k / relMSE total. standalone_relmse:
    mean(w e_k^2). noise_relmse: the expected MC-noise part of ``standalone_relmse``.
    error_signed: (H, W, 3) float64 e_k (not serialised).
    """

    key: str
    label: str
    source: str
    target: str
    mean_signed: float
    relmse_share: float
    mse_share: float
    fraction: float
    standalone_relmse: float
    noise_relmse: float
    error_signed: np.ndarray = field(repr=False, compare=False)

    def to_dict(self) -> dict:
        return {
            k: getattr(self, k)
            for k in (
                "key",
                "label",
                "source",
                "target",
                "mean_signed",
                "relmse_share",
                "mse_share",
                "fraction",
                "standalone_relmse",
                "noise_relmse",
            )
        }


@dataclass(frozen=True)
class GapDecomposition:
    """The chain's split. total_*: of e = I0 - I_last. closure_*: |sum of shares - total|.

    noise_bias_relmse: mean(w Var[I_last]), the expected noise part of ``total_relmse`` (all of it
    sits in the last step's share). adds_up: every closure within ``tolerance`` (relative).
    """

    images: tuple[str, ...]
    steps: tuple[GapStep, ...]
    total_relmse: float
    total_mse: float
    total_mean_signed: float
    closure_relmse: float
    closure_mse: float
    closure_mean_signed: float
    closure_pixels: float
    noise_bias_relmse: float
    tolerance: float
    adds_up: bool
    #: Further records of the chain written into :meth:`to_dict` (e.g. ``import``: the import
    #: cause of an XML scene, :mod:`comparison.gap.import_cause`).
    extras: dict = field(default_factory=dict, compare=False)

    def step(self, key: str) -> GapStep:
        for step in self.steps:
            if step.key == key:
                return step
        raise KeyError(f"no gap step {key!r}; steps are {[s.key for s in self.steps]}")

    def to_dict(self) -> dict:
        data = {
            k: getattr(self, k)
            for k in (
                "total_relmse",
                "total_mse",
                "total_mean_signed",
                "closure_relmse",
                "closure_mse",
                "closure_mean_signed",
                "closure_pixels",
                "noise_bias_relmse",
                "tolerance",
                "adds_up",
            )
        }
        data["images"] = list(self.images)
        data["steps"] = [step.to_dict() for step in self.steps]
        data.update(self.extras)
        return data


def raster_shadowed_image(
    unshadowed: np.ndarray, physical: np.ndarray, physical_shadowed: np.ndarray
) -> np.ndarray:
    """I3' = I3 - (I2 - I2s), (H, W, 3) float64: the unshadowed reference ``unshadowed`` (I3)
    darkened by what the raster's shadows take from ``physical`` (I2 -> ``physical_shadowed``,
    I2s). All (H, W, 3) linear radiance; it may dip below 0 where I3 < I2 (mapping noise)."""
    i3, i2, i2s = (np.asarray(a, dtype=np.float64) for a in (unshadowed, physical, physical_shadowed))
    if not (i3.shape == i2.shape == i2s.shape):
        raise ValueError(f"raster_shadowed_image: shapes {i3.shape}, {i2.shape}, {i2s.shape} differ")
    return i3 - (i2 - i2s)


def relmse_weights(image_true: np.ndarray, epsilon: float = RELMSE_EPSILON) -> np.ndarray:
    """w = 1 / (r^2 + epsilon), (H, W, 3) float64: the per-pixel-channel weights of relMSE."""
    r = np.asarray(image_true, dtype=np.float64)
    return 1.0 / (r * r + epsilon)


def _check_images(chain: Sequence[ChainImage]) -> list[np.ndarray]:
    if len(chain) < 2:
        raise ValueError(f"decompose: expected a chain of at least 2 images, got {len(chain)}")
    shape = np.shape(chain[0].radiance)
    arrays = []
    for item in chain:
        a = np.asarray(item.radiance, dtype=np.float64)
        if a.shape != shape or a.ndim != 3 or a.shape[2] != 3:
            raise ValueError(
                f"decompose: image {item.name!r} has shape {a.shape}; expected {shape} (H, W, 3)"
            )
        if not np.isfinite(a).all():
            raise ValueError(f"decompose: image {item.name!r} has non-finite values")
        arrays.append(a)
    return arrays


def _masked_mean_function(exclude, shape):
    if exclude is None:
        return lambda a: float(np.mean(a))
    e = np.asarray(exclude, dtype=bool)
    if e.shape != tuple(shape[:2]):
        raise ValueError(f"exclude has shape {e.shape}; expected {tuple(shape[:2])}")
    include = ~e
    if not include.any():
        raise ValueError("exclude leaves out every pixel")
    return lambda a: float(np.mean(a[include]))


def decompose(
    chain: Sequence[ChainImage],
    *,
    steps: Sequence[tuple[str, str]] | None = None,
    epsilon: float = RELMSE_EPSILON,
    tolerance: float = 1e-6,
    exclude=None,
) -> GapDecomposition:
    """Split e = I0 - I_last into the steps of ``chain`` (module docstring).

    chain: ChainImage I0 .. I_n, same (H, W, 3) shape; the last one is the truth.
    steps: (key, label) of each of the n steps (default :data:`STEPS` when n = 5,
    :data:`SHADOW_SPLIT_STEPS` when n = 6, else step_k).
    exclude: optional (H, W) bool, True = pixel left out of every mean (e.g. light sources seen
    by the camera); the signed per-pixel maps cover every pixel.
    """
    images = _check_images(chain)
    mean = _masked_mean_function(exclude, images[0].shape)
    n = len(images) - 1
    if steps is None:
        known = {len(STEPS): STEPS, len(SHADOW_SPLIT_STEPS): SHADOW_SPLIT_STEPS}
        steps = known.get(n, tuple((f"step{k}", f"step {k}") for k in range(n)))
    if len(steps) != n:
        raise ValueError(f"decompose: {len(steps)} step labels for a chain of {n} steps")
    truth = images[-1]
    w = relmse_weights(truth, epsilon)
    total = images[0] - truth
    total_relmse = mean(w * total * total)
    total_mse = mean(total * total)
    total_mean = mean(total)
    variances = [
        None if c.variance_of_mean is None else np.asarray(c.variance_of_mean, np.float64) for c in chain
    ]
    built = []
    sum_signed_map = np.zeros_like(total)
    for k, (key, label) in enumerate(steps):
        e_k = images[k] - images[k + 1]
        sum_signed_map += e_k
        share = mean(w * e_k * total)
        noise = sum(mean(w * v) for v in (variances[k], variances[k + 1]) if v is not None)
        built.append(
            GapStep(
                key=key,
                label=label,
                source=chain[k].name,
                target=chain[k + 1].name,
                mean_signed=mean(e_k),
                relmse_share=share,
                mse_share=mean(e_k * total),
                fraction=share / total_relmse if total_relmse > 0 else 0.0,
                standalone_relmse=mean(w * e_k * e_k),
                noise_relmse=noise,
                error_signed=e_k,
            )
        )
    closure_relmse = abs(sum(s.relmse_share for s in built) - total_relmse)
    closure_mse = abs(sum(s.mse_share for s in built) - total_mse)
    closure_mean = abs(sum(s.mean_signed for s in built) - total_mean)
    closure_pixels = float(np.max(np.abs(sum_signed_map - total))) if total.size else 0.0
    # Closures are judged relative to the size of the terms being added (not of the total, which
    # may be ~0 when causes cancel); tiny is the absolute floor for an all-zero chain.
    tiny = 1e-300
    scale_relmse = max(total_relmse, sum(abs(s.relmse_share) for s in built), tiny)
    scale_mse = max(total_mse, sum(abs(s.mse_share) for s in built), tiny)
    scale_mean = max(sum(mean(np.abs(s.error_signed)) for s in built), tiny)
    scale_pixels = max(sum(float(np.max(np.abs(s.error_signed))) for s in built), tiny)
    adds_up = (
        closure_relmse <= tolerance * scale_relmse
        and closure_mse <= tolerance * scale_mse
        and closure_mean <= tolerance * scale_mean
        and closure_pixels <= tolerance * scale_pixels
    )
    noise_bias = mean(w * variances[-1]) if variances[-1] is not None else 0.0
    return GapDecomposition(
        images=tuple(c.name for c in chain),
        steps=tuple(built),
        total_relmse=total_relmse,
        total_mse=total_mse,
        total_mean_signed=total_mean,
        closure_relmse=closure_relmse,
        closure_mse=closure_mse,
        closure_mean_signed=closure_mean,
        closure_pixels=closure_pixels,
        noise_bias_relmse=noise_bias,
        tolerance=tolerance,
        adds_up=bool(adds_up),
    )


@dataclass(frozen=True)
class AmbientFit:
    """Best ambient term of the local model against the truth (module docstring).

    scene_ambient: the scene's own grey-equivalent I_a (mean over channels of the summed ambient
    lights). best_ambient: the relMSE-optimal grey I_a* >= 0; best_ambient_rgb: per channel.
    relmse_*: relMSE(truth, base + a K) for a = 0, the scene's I_a, I_a*, I_a* per channel.
    recovered: 1 - relmse_best / relmse_without (the share of the no-ambient error the best
    ambient term removes; 0 when there is nothing to recover).
    """

    base: str
    scene_ambient: float
    best_ambient: float
    best_ambient_rgb: tuple[float, float, float]
    relmse_without: float
    relmse_scene: float
    relmse_best: float
    relmse_best_rgb: float
    recovered: float
    recovered_rgb: float

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def _fit_scalar(base: np.ndarray, basis: np.ndarray, target: np.ndarray, w: np.ndarray) -> float:
    denominator = float(np.sum(w * basis * basis))
    if denominator <= 0:
        return 0.0
    return max(0.0, float(np.sum(w * basis * (target - base))) / denominator)


def fit_ambient(
    image_true: np.ndarray,
    base: np.ndarray,
    basis: np.ndarray,
    *,
    scene_ambient: np.ndarray,
    base_name: str = "local model without ambient",
    epsilon: float = RELMSE_EPSILON,
    exclude=None,
) -> AmbientFit:
    """Fit the grey ambient intensity a >= 0 minimising relMSE(image_true, base + a * basis).

    image_true: (H, W, 3) the GI reference (first, as in every comparison function).
    base: (H, W, 3) the local-model image without ambient light. basis: (H, W, 3) the image of an
    ambient light of intensity 1 alone (k_a per pixel).
    scene_ambient: (3,) the scene's own I_a. The weights are the relMSE weights of ``image_true``.
    exclude: optional (H, W) bool, pixels left out of the fit and of the errors.
    """
    base, basis, image_true = (np.asarray(a, dtype=np.float64) for a in (base, basis, image_true))
    if not (base.shape == basis.shape == image_true.shape):
        raise ValueError(f"fit_ambient: shapes {base.shape}, {basis.shape}, {image_true.shape} differ")
    w = relmse_weights(image_true, epsilon)
    if exclude is not None:
        # Zero weight = left out of the sums; the errors are renormalised to the included pixels.
        w = w * ~np.asarray(exclude, dtype=bool)[..., None]
    scale = w.size / max(int(np.count_nonzero(w)), 1)

    def relmse_with(a) -> float:
        d = base + np.asarray(a) * basis - image_true
        return float(np.mean(w * d * d)) * scale

    a_grey = _fit_scalar(base, basis, image_true, w)
    a_rgb = tuple(_fit_scalar(base[..., c], basis[..., c], image_true[..., c], w[..., c]) for c in range(3))
    scene_a = np.asarray(scene_ambient, dtype=np.float64)
    without = relmse_with(0.0)
    best = relmse_with(a_grey)
    best_rgb = relmse_with(np.array(a_rgb))
    return AmbientFit(
        base=base_name,
        scene_ambient=float(np.mean(scene_a)),
        best_ambient=a_grey,
        best_ambient_rgb=(float(a_rgb[0]), float(a_rgb[1]), float(a_rgb[2])),
        relmse_without=without,
        relmse_scene=relmse_with(scene_a),
        relmse_best=best,
        relmse_best_rgb=best_rgb,
        recovered=1.0 - best / without if without > 0 else 0.0,
        recovered_rgb=1.0 - best_rgb / without if without > 0 else 0.0,
    )
