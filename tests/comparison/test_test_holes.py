"""Issue 24, item 3: holes in the test net, each closed by a test that fails on the wrong code.

- the budget rule at exactly the budget (``comparison.sweep.budget.pick_within_budget``,
  ``comparison.sweep.points.cheapest_within_budget``): a point whose error equals the budget meets it;
- the gap chain's shadow split as the analysis builds it, by image name (``comparison.gap``):
  each step is the difference of the two named images it stands for;
- one noise-floor function: every relative noise level of a reference in ``comparison`` is
  ``comparison.measures.convergence.noise_level`` (no module computes its own copy).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from comparison.gap.chain import SHADOW_SPLIT_CHAIN_NAMES, ChainImage, decompose, raster_shadowed_image
from comparison.measures.convergence import noise_level
from comparison.sweep.budget import pick_within_budget
from comparison.sweep.points import cheapest_within_budget

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class _Point:
    renderer: str
    params: dict[str, Any]
    seconds: float
    relmse: float
    timing: Any = None


@dataclass(frozen=True)
class _Timing:
    samples: tuple[float, ...] = field(default=())


def test_a_point_exactly_at_the_budget_meets_it():
    budget = 0.02
    points = [
        _Point("rasterizer", {"shading": "phong", "tessellation": 64}, 0.010, 0.01, _Timing((0.009, 0.011))),
        _Point(
            "rasterizer", {"shading": "flat", "tessellation": 8}, 0.001, budget, _Timing((0.0009, 0.0011))
        ),
        _Point("reference", {"integrator": "gi", "spp": 64}, 0.5, 0.001, _Timing((0.4, 0.6))),
    ]
    pick = pick_within_budget(points, budget)
    assert pick.index == 1 and pick.fastest == 1 and pick.rasterizer_meets
    # One ulp above the budget it does not.
    above = [
        *points[:1],
        _Point("rasterizer", points[1].params, 0.001, np.nextafter(budget, 1.0), points[1].timing),
        points[2],
    ]
    assert pick_within_budget(above, budget).index == 0
    # The same rule in the sweep's own pick.
    times, errors = [0.010, 0.001, 0.5], [0.01, budget, 0.001]
    assert cheapest_within_budget(times, errors, budget) == 1
    assert cheapest_within_budget(times, [0.01, np.nextafter(budget, 1.0), 0.001], budget) == 0
    # Only the budget itself: a sweep where the one point sits exactly at it.
    assert cheapest_within_budget([1.0], [budget], budget) == 0
    assert pick_within_budget(points[1:2], budget).index == 0


#: The step each key stands for, by the names of its two images (what the analysis means).
STEP_IMAGES = {
    "interpolation": ("empirical", "fine_phong"),
    "brdf": ("fine_phong", "physical"),
    "mapping": ("physical", "unshadowed"),
    "shadows_raster": ("unshadowed", "raster_shadowed"),
    "shadows_residual": ("raster_shadowed", "direct"),
    "indirect": ("direct", "gi"),
}


def test_the_shadow_split_built_by_name_gives_each_step_its_named_images():
    rng = np.random.default_rng(7)
    shape = (5, 6, 3)
    arrays = {
        name: rng.uniform(0.0, 2.0, shape)
        for name in ("empirical", "fine_phong", "physical", "unshadowed", "direct", "gi")
    }
    physical_shadowed = arrays["physical"] * rng.uniform(0.0, 1.0, shape)
    # As comparison.analysis builds it: a dict of images by name, the chain from the names.
    arrays["raster_shadowed"] = raster_shadowed_image(
        arrays["unshadowed"], arrays["physical"], physical_shadowed
    )
    chain = [ChainImage(name, label, arrays[name]) for name, label in SHADOW_SPLIT_CHAIN_NAMES]
    gap = decompose(chain)
    assert gap.adds_up
    assert {step.key for step in gap.steps} == set(STEP_IMAGES)
    for key, (a, b) in STEP_IMAGES.items():
        np.testing.assert_allclose(gap.step(key).error_signed, arrays[a] - arrays[b], atol=1e-14, err_msg=key)
    # What the raster's shadows recover is its own darkening of I2.
    np.testing.assert_allclose(
        gap.step("shadows_raster").error_signed, arrays["physical"] - physical_shadowed, atol=1e-14
    )


def _own_noise_floors(path: Path) -> list[int]:
    """Lines where ``path`` divides something named variance_of_mean by (... + 1e-2) itself."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    lines = []
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            left = ast.unparse(node.left)
            right = ast.unparse(node.right)
            if "variance" in left and ("1e-2" in right or "0.01" in right or "EPSILON" in right):
                lines.append(node.lineno)
    return lines


def test_one_noise_floor_function():
    offenders = {
        str(path.relative_to(ROOT)): lines
        for path in sorted((ROOT / "comparison").rglob("*.py"))
        if path.name != "convergence.py" and (lines := _own_noise_floors(path))
    }
    assert offenders == {}, (
        f"compute the noise floor with comparison.measures.convergence.noise_level: {offenders}"
    )
    # And the function is the mean relative variance the report states.
    rng = np.random.default_rng(1)
    image, variance = rng.uniform(0, 2, (4, 5, 3)), rng.uniform(0, 1e-3, (4, 5, 3))
    exclude = np.zeros((4, 5), bool)
    exclude[0, 0] = True
    expected = np.mean((variance / (image**2 + 1e-2))[~exclude])
    assert noise_level(image, variance, exclude) == pytest.approx(expected, rel=1e-12)
