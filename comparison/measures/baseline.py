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

A baseline is input, and every file of it is checked before it is believed
(:func:`check_baseline_dir` for the folder, before the run: not a folder, no ``index.json``, an
``index.json`` that is not a JSON object, the baseline being ``--out`` or inside it; then per
scene: a ``results.json`` that is not a JSON object, a scene marked failed, a headline number
that is not a number, an EXR that is unreadable, truncated, of integer channels, of the wrong
size, non-finite, or a variance layer that is partial or negative). A per-scene problem never
stops the run: the scene's check says what could not be compared (``problem``, naming the file
and the key; ``bad_input``), the index shows it, and :attr:`BaselineComparison.input_problems`
lets the caller end with one line and exit 2 after the index is written.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localillum.imageio import read_exr
from localillum.ztest import z_test

from ..results.files import read_json

__all__ = [
    "COMPARED_NUMBERS",
    "VARIANCE_FLOOR",
    "BaselineComparison",
    "BaselineError",
    "ImageCheck",
    "SceneCheck",
    "changed_numbers",
    "check_baseline_dir",
    "compare_scene",
    "compare_with_baseline",
]


class BaselineError(ValueError):
    """A ``--baseline`` that cannot be compared with at all (one line naming the file)."""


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
    bad_input: bool = False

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
    bad_input: bool = False

    @property
    def passed(self) -> bool:
        return self.problem is None and all(i.passed for i in self.images)

    @property
    def input_problems(self) -> list[str]:
        """What of the baseline could not be compared (file, key, what was expected)."""
        own = [self.problem] if self.bad_input and self.problem else []
        return own + [f"{i.problem}" for i in self.images if i.bad_input and i.problem]

    def to_json(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "passed": self.passed,
            "problem": self.problem,
            "bad_input": self.bad_input,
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

    @property
    def input_problems(self) -> list[str]:
        """Every file of the baseline that could not be compared, one line each."""
        return [p for s in self.scenes for p in s.input_problems]

    def to_json(self) -> dict[str, Any]:
        return {
            "baseline": self.baseline,
            "passed": self.passed,
            "input_problems": self.input_problems,
            "scenes": [s.to_json() for s in self.scenes],
        }


def _image(path: Path, shape: tuple[int, ...] | None, what: str, variance: bool) -> np.ndarray:
    """The RGB layer of one EXR of a report folder, checked; raises ValueError naming the file."""
    channels, _ = read_exr(path)  # ImageFileError (a ValueError) names the file
    parts = sorted(n for n in channels if n.startswith("RGB.") or n in ("R", "G", "B"))
    if "RGB" not in channels:
        raise ValueError(
            f"{path}: no RGB layer ({', '.join(parts or sorted(channels)) or 'no channels'}); expected R, G, B"
        )
    rgb = channels["RGB"]
    if rgb.dtype.kind != "f":
        raise ValueError(f"{path}: layer RGB holds {rgb.dtype} integers; expected floating-point {what}")
    values = rgb.astype(np.float64)
    if shape is not None and values.shape != shape:
        raise ValueError(f"{path}: {what} of shape {values.shape}; expected {shape}")
    if not np.isfinite(values).all():
        raise ValueError(
            f"{path}: {int((~np.isfinite(values)).sum())} non-finite values; expected a finite {what}"
        )
    if variance and (values < 0).any():
        raise ValueError(f"{path}: {int((values < 0).sum())} negative values; expected variances >= 0")
    return values


def _variance(directory: Path, name: str, shape: tuple[int, ...]) -> np.ndarray:
    path = directory / f"var_{name}.exr"
    return _image(path, shape, "variance", True) if path.is_file() else np.zeros(shape)


def _check_image(current: Path, baseline: Path, name: str) -> ImageCheck:
    mine, theirs = current / f"img_{name}.exr", baseline / f"img_{name}.exr"
    if not theirs.is_file():
        return ImageCheck(name, False, None, None, None, f"no {theirs.name} in the baseline")
    image = read_exr(mine)[0]["RGB"].astype(np.float64)  # this run's own file
    try:
        other = _image(theirs, None, "image", False)
    except ValueError as error:
        return ImageCheck(name, False, None, None, None, str(error), bad_input=True)
    if image.shape != other.shape:
        return ImageCheck(
            name,
            False,
            None,
            None,
            None,
            f"size {image.shape[1]}x{image.shape[0]} vs baseline {other.shape[1]}x{other.shape[0]}",
        )
    try:
        variance_true = _variance(baseline, name, other.shape)
    except ValueError as error:
        return ImageCheck(name, False, None, None, None, str(error), bad_input=True)
    result = z_test(
        image_true=other,
        image_test=image,
        variance_true=variance_true,
        variance_test=_variance(current, name, image.shape),
        min_variance_of_mean=VARIANCE_FLOOR,
    )
    return ImageCheck(
        name, bool(result.passed), result.accepted_fraction, result.n_rejected, float(result.z.max())
    )


#: The headline keys that hold a label, not a number.
_LABELS = ("pick", "pick_renderer", "budget")


def _headline_problem(path: Path, data: Mapping[str, Any]) -> str | None:
    """What of a baseline's ``results.json`` headline is not what a report writes, or None."""
    headline = data.get("headline")
    if headline is None:
        return None
    if not isinstance(headline, Mapping):
        return f"{path}: key 'headline' is {type(headline).__name__}; expected an object"
    for key in COMPARED_NUMBERS:
        value = headline.get(key)
        if value is None:
            continue
        if key in _LABELS:
            if not isinstance(value, str):
                return f"{path}: key 'headline.{key}' is {value!r}; expected a label (a string)"
        elif isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            return f"{path}: key 'headline.{key}' is {value!r}; expected a number"
    fractions = headline.get("fractions") or {}
    if not isinstance(fractions, Mapping):
        return f"{path}: key 'headline.fractions' is {type(fractions).__name__}; expected an object"
    for key, value in fractions.items():
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            return f"{path}: key 'headline.fractions.{key}' is {value!r}; expected a number"
    return None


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
    theirs_path = baseline / "results.json"
    mine = read_json(current / "results.json")
    if not theirs_path.is_file():
        return SceneCheck(scene, (), (), f"not in the baseline ({theirs_path} missing)")
    theirs = read_json(theirs_path)
    if not isinstance(theirs, Mapping):
        return SceneCheck(scene, (), (), f"{theirs_path}: not a JSON object (unreadable or truncated)", True)
    if theirs.get("status") != "ok":
        return SceneCheck(
            scene,
            (),
            (),
            f"{theirs_path}: key 'status' is {theirs.get('status')!r}; the baseline scene did not finish "
            "(expected 'ok'): nothing to compare against",
            True,
        )
    problem = _headline_problem(theirs_path, theirs)
    if problem is not None:
        return SceneCheck(scene, (), (), problem, True)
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


def check_baseline_dir(baseline: Path, out: Path) -> None:
    """Refuse a ``--baseline`` that cannot be one before the run starts (module docstring);
    raises :class:`BaselineError` naming the file."""
    baseline, out = Path(baseline), Path(out)
    if not baseline.is_dir():
        raise BaselineError(f"--baseline {baseline}: not a report directory (not a folder)")
    real, real_out = Path(os.path.realpath(baseline)), Path(os.path.realpath(out))
    if real == real_out or real.is_relative_to(real_out):
        raise BaselineError(
            f"--baseline {baseline}: is --out {out} or inside it; the run would write into the "
            "report it is compared with (give a copy of the previous report)"
        )
    index = baseline / "index.json"
    if not index.is_file():
        raise BaselineError(f"--baseline {baseline}: not a report directory (no index.json)")
    data = read_json(index)
    if not isinstance(data, Mapping):
        raise BaselineError(
            f"--baseline {baseline}: {index}: not a JSON object (unreadable, truncated or not JSON)"
        )


def compare_with_baseline(out: Path, baseline: Path, scenes: Sequence[str]) -> BaselineComparison:
    """Every scene of this run (folders under ``out``) against ``baseline``/<scene>."""
    baseline = Path(baseline)
    if not (baseline / "index.json").is_file():
        raise FileNotFoundError(f"--baseline {baseline}: not a report directory (no index.json)")
    return BaselineComparison(
        str(baseline), tuple(compare_scene(Path(out) / s, baseline / s, s) for s in scenes)
    )
