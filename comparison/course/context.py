"""What a claim measure of a scene gets (:class:`ClaimContext`) and the helpers they share.

A claim measure is a function ``ClaimContext -> Measured`` (:mod:`comparison.course.claims`). It
reads what the scene's analysis already computed (the gap chain's images, the converged
references, the artefact measures' JSON, the ambient fit) and renders what it needs beside it at
the report's size; its A/B images go into the scene's folder with the page's display mapping.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image as PilImage

from localillum.imageio import atomic_write, to_display_srgb
from localillum.radiometry import REC709_LUMINANCE
from localillum.render import Image, render
from localillum.scene import Scene
from localillum.settings import RenderSettings

from ..study.config import ReportConfig
from .claims import AbImage

__all__ = ["ClaimContext", "claim_context", "luminance", "measure_of", "relmse_with_noise", "write_srgb_png"]

LUMINANCE = np.asarray(REC709_LUMINANCE)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) linear RGB -> (...) float64 Rec. 709 luminance."""
    return np.asarray(rgb, np.float64) @ LUMINANCE


def relmse_with_noise(
    truth: np.ndarray, variance: np.ndarray, test: np.ndarray, exclude: np.ndarray | None = None
) -> tuple[float, float]:
    """relMSE of ``test`` against a noisy ``truth`` (both (H, W, 3) linear; ``variance``: truth's
    per-pixel variance of the mean), debiased, and its standard error.

    With r = R + n (noise of variance v) and w = 1/(r^2 + 0.01): E[w (t - r)^2] = w (t - R)^2 + w v,
    so the debiased value is mean(w (t - r)^2) - mean(w v); for Gaussian noise its variance is
    sum(4 w^2 (t - R)^2 v + 2 w^2 v^2) / M^2 (t - r standing in for t - R)."""
    r, t, v = (np.asarray(a, np.float64) for a in (truth, test, variance))
    keep = np.ones(r.shape[:2], bool) if exclude is None else ~np.asarray(exclude, bool)
    w = 1.0 / (r[keep] ** 2 + 1e-2)
    d2 = (t[keep] - r[keep]) ** 2
    vk = v[keep]
    value = float(np.mean(w * d2) - np.mean(w * vk))
    spread = float(np.sqrt(np.sum(4 * w * w * d2 * vk + 2 * w * w * vk * vk))) / w.size
    return value, spread


def write_srgb_png(path: Path, srgb: np.ndarray) -> Path:
    """Write (H, W, 3) display values in [0, 1] as an 8-bit PNG (round half up), atomically."""
    pixels = np.ascontiguousarray(np.floor(np.clip(srgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8))
    picture = PilImage.fromarray(pixels)
    return atomic_write(Path(path), lambda tmp: picture.save(tmp, format="PNG"))


@dataclass(frozen=True, eq=False)
class ClaimContext:
    """One scene as a claim measure sees it.

    scene: resized as the report draws it; config: the report's options; chosen: the judged
    settings (I0); scene_dir: the scene's output folder (A/B PNGs go there); refs: integrator ->
    converged ``reference.render`` result ("unshadowed", "direct", "gi"; each with ``radiance``
    and ``variance_of_mean`` (H, W, 3) float64); arrays: gap-chain image name -> (H, W, 3) float64
    radiance (may be empty); exclude: (H, W) bool pixels left out (seen area lights) or None;
    artefacts: artefact measure name -> its JSON (the scene's ``[study] measures``); ambient: the
    ambient fit's JSON (``comparison.gap.chain.AmbientFit.to_dict``) or None; gap: the gap's JSON or None;
    references: the report's :class:`comparison.report.scene.References` (extra references, cached) or
    None; exposure: the page's display exposure [stops].
    """

    scene: Scene
    config: ReportConfig
    chosen: RenderSettings
    scene_dir: Path
    refs: Mapping[str, Any]
    arrays: Mapping[str, np.ndarray]
    exclude: np.ndarray | None = None
    artefacts: Mapping[str, Any] | None = None
    ambient: Mapping[str, Any] | None = None
    gap: Mapping[str, Any] | None = None
    references: Any = None
    exposure: float = 0.0

    def render(self, settings: RenderSettings | None = None, scene: Scene | None = None) -> Image:
        return render(scene if scene is not None else self.scene, settings or self.chosen)

    def reference(self, integrator: str) -> tuple[np.ndarray, np.ndarray]:
        """(radiance, variance of the mean), (H, W, 3) float64, of a converged reference."""
        ref = self.refs[integrator]
        return np.asarray(ref.radiance, np.float64), np.asarray(ref.variance_of_mean, np.float64)

    def png(self, stem: str, radiance: np.ndarray, label: str, mark_negative: bool = False) -> AbImage:
        """Write ``<stem>.png`` into the scene folder with the page's display mapping; negative
        pixels are painted magenta when ``mark_negative`` (a constructed image: they are not
        radiance)."""
        rgb = np.asarray(radiance, np.float64)
        negative = np.any(rgb < 0, axis=-1)
        shown = np.where(np.isfinite(rgb), np.maximum(rgb, 0.0), 0.0)
        name = f"{stem}.png"
        srgb = to_display_srgb(shown, self.exposure, self.config.tonemap)
        if mark_negative:
            srgb[negative] = (1.0, 0.0, 1.0)
        write_srgb_png(Path(self.scene_dir) / name, srgb)
        return AbImage(label, name, (int(rgb.shape[1]), int(rgb.shape[0])))

    def measure(self, name: str) -> Mapping[str, Any] | None:
        return measure_of(self.artefacts, name)


def measure_of(artefacts: Mapping[str, Any] | None, name: str) -> Mapping[str, Any] | None:
    """The JSON of the artefact measure ``name`` (None when the scene's study did not run it or
    it failed)."""
    for measure in (artefacts or {}).get("measures", []):
        if measure.get("name") == name and not measure.get("failed"):
            return measure
    return None


def claim_context(
    analysis: Any, config: ReportConfig, scene_dir: Path, artefacts: Any, references: Any
) -> ClaimContext:
    """The context of a scene's claims from its :class:`comparison.analysis.scene.SceneAnalysis`."""
    gap = analysis.gap.to_dict()
    if analysis.radiosity is not None:
        gap["radiosity"] = analysis.radiosity.to_dict()
    return ClaimContext(
        scene=analysis.scene,
        config=config,
        chosen=analysis.chosen,
        scene_dir=Path(scene_dir),
        refs=analysis.refs,
        arrays=analysis.arrays,
        exclude=analysis.exclude,
        artefacts=artefacts,
        ambient=analysis.ambient.to_dict(),
        gap=gap,
        references=references,
        exposure=analysis.exposure,
    )
