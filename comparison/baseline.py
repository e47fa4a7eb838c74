"""Regression mode: this report against a previous report directory (``localillum report
--baseline DIR``; issue 12, scope 4).

Per scene, every image of its viewer (``viewer.json``: the gap chain and the best-ambient image)
is z-tested against the baseline's EXR of the same name (:func:`localillum.ztest.z_test`, both
variances: a reference's ``var_<name>.exr``, 0 for a rasterizer image, which is deterministic),
with the per-pixel variance floor :data:`VARIANCE_FLOOR` (float32 rounding of values ~1) so that a
bit-identical rasterizer image passes and any real change fails. The headline numbers of the two
``results.json`` (:data:`COMPARED_NUMBERS`) are compared too; those that changed are listed and
highlighted on the index. A scene fails when any image fails its z-test or an image is missing
on one side; changed numbers alone do not fail it (they follow from the images).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localillum.imageio import read_exr
from localillum.ztest import z_test

from .results import read_json

__all__ = [
    "COMPARED_NUMBERS",
    "VARIANCE_FLOOR",
    "BaselineComparison",
    "ImageCheck",
    "SceneCheck",
    "changed_numbers",
    "compare_scene",
    "compare_with_baseline",
]

#: Floor of the summed variance of the mean per pixel-channel: (float32 epsilon x 10)^2 for
#: values of order 1.
VARIANCE_FLOOR = (10 * float(np.finfo(np.float32).eps)) ** 2

#: The headline numbers (results.json ``headline`` keys) compared with the baseline.
COMPARED_NUMBERS = (
    "total_relmse",
    "best_ambient",
    "ambient_recovered",
    "pick",
    "pick_seconds",
    "crossover_relmse",
    "rasterizer_floor_relmse",
)

#: Relative difference above which a number counts as changed (timings: 10 %).
RELATIVE_CHANGE = 1e-6
TIMING_CHANGE = 0.1


@dataclass(frozen=True)
class ImageCheck:
    """One image's z-test against the baseline (``problem``: why it could not be tested)."""

    image: str
    passed: bool
    accepted_fraction: float | None
    rejected: int | None
    max_z: float | None
    problem: str | None = None

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class SceneCheck:
    """One scene against the baseline: its image checks and the headline numbers that changed,
    as (key, baseline value, this value)."""

    scene: str
    images: tuple[ImageCheck, ...]
    changed: tuple[tuple[str, Any, Any], ...]
    problem: str | None = None

    @property
    def passed(self) -> bool:
        return self.problem is None and all(i.passed for i in self.images)

    def to_json(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "passed": self.passed,
            "problem": self.problem,
            "images": [i.to_json() for i in self.images],
            "changed": [list(c) for c in self.changed],
        }


@dataclass(frozen=True)
class BaselineComparison:
    """Every scene of this run against the baseline directory."""

    baseline: str
    scenes: tuple[SceneCheck, ...]

    @property
    def passed(self) -> bool:
        return all(s.passed for s in self.scenes)

    def of(self, scene: str) -> SceneCheck | None:
        return next((s for s in self.scenes if s.scene == scene), None)

    def to_json(self) -> dict[str, Any]:
        return {
            "baseline": self.baseline,
            "passed": self.passed,
            "scenes": [s.to_json() for s in self.scenes],
        }


def _variance(directory: Path, name: str, shape: tuple[int, ...]) -> np.ndarray:
    path = directory / f"var_{name}.exr"
    return read_exr(path)[0]["RGB"].astype(np.float64) if path.is_file() else np.zeros(shape)


def _check_image(current: Path, baseline: Path, name: str) -> ImageCheck:
    mine, theirs = current / f"img_{name}.exr", baseline / f"img_{name}.exr"
    if not theirs.is_file():
        return ImageCheck(name, False, None, None, None, f"no {theirs.name} in the baseline")
    image = read_exr(mine)[0]["RGB"].astype(np.float64)
    other = read_exr(theirs)[0]["RGB"].astype(np.float64)
    if image.shape != other.shape:
        return ImageCheck(
            name,
            False,
            None,
            None,
            None,
            f"size {image.shape[1]}x{image.shape[0]} vs baseline {other.shape[1]}x{other.shape[0]}",
        )
    result = z_test(
        image_true=other,
        image_test=image,
        variance_true=_variance(baseline, name, other.shape),
        variance_test=_variance(current, name, image.shape),
        min_variance_of_mean=VARIANCE_FLOOR,
    )
    return ImageCheck(
        name, bool(result.passed), result.accepted_fraction, result.n_rejected, float(result.z.max())
    )


def _differs(key: str, old: Any, new: Any) -> bool:
    if isinstance(old, (int, float)) and isinstance(new, (int, float)) and not isinstance(old, bool):
        if math.isinf(old) or math.isinf(new):
            return old != new
        limit = TIMING_CHANGE if key.endswith("seconds") else RELATIVE_CHANGE
        return abs(new - old) > limit * max(abs(old), abs(new), 1e-300)
    return old != new


def changed_numbers(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """(key, baseline, this) of the headline numbers (and cause fractions) that changed."""
    out = [(k, old.get(k), new.get(k)) for k in COMPARED_NUMBERS if _differs(k, old.get(k), new.get(k))]
    old_f, new_f = old.get("fractions") or {}, new.get("fractions") or {}
    out += [
        (f"fraction_{k}", old_f.get(k), new_f.get(k))
        for k in sorted(set(old_f) | set(new_f))
        if _differs(k, old_f.get(k), new_f.get(k))
    ]
    return out


def compare_scene(current: Path, baseline: Path, scene: str) -> SceneCheck:
    """Scene folder ``current`` against the baseline's folder of the same scene."""
    mine, theirs = read_json(current / "results.json"), read_json(baseline / "results.json")
    if not theirs:
        return SceneCheck(scene, (), (), f"not in the baseline ({baseline / 'results.json'} missing)")
    if not mine or mine.get("status") != "ok":
        return SceneCheck(scene, (), (), "failed in this run")
    manifest = read_json(current / "viewer.json") or {}
    names = [i["name"] for i in manifest.get("images", [])]
    if not names:
        return SceneCheck(scene, (), (), f"no images to compare ({current / 'viewer.json'} missing)")
    checks = tuple(_check_image(current, baseline, name) for name in names)
    return SceneCheck(
        scene, checks, tuple(changed_numbers(theirs.get("headline") or {}, mine.get("headline") or {}))
    )


def compare_with_baseline(out: Path, baseline: Path, scenes: Sequence[str]) -> BaselineComparison:
    """Every scene of this run (folders under ``out``) against ``baseline``/<scene>."""
    baseline = Path(baseline)
    if not (baseline / "index.json").is_file():
        raise FileNotFoundError(f"--baseline {baseline}: not a report directory (no index.json)")
    return BaselineComparison(
        str(baseline), tuple(compare_scene(Path(out) / s, baseline / s, s) for s in scenes)
    )
