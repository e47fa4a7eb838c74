"""Closed-form checks of ``illuminate`` where its mutation survivors pointed (docs/mutation-testing.md).

The per-material specular flag with a coloured k_s, the visibility (shadow) factor of a point light,
a linear spot with the default beam width 0, and the row named by the non-finite-input error. Every
expected value is the classic model written out here:

    L = k_a I_a + sum_lights vis f_att f_spot I_p [k_d max(n.l, 0) + [n.l > 0] k_s max(r.v, 0)^n].
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from localillum.database import MaterialTable
from localillum.illumination import illuminate
from localillum.scene import Light

UP = np.array([0.0, 0.0, 1.0])


def _table(
    k_s: list[tuple[float, float, float]], k_d: float = 0.5, k_a: float = 0.1, shininess: float = 8.0
) -> MaterialTable:
    count = len(k_s)
    return MaterialTable(
        names=tuple(f"m{i}" for i in range(count)),
        k_a=np.full((count, 3), k_a),
        k_d=np.full((count, 3), k_d),
        k_s=np.array(k_s, dtype=np.float64),
        shininess=np.full(count, shininess),
        blinn=np.zeros(count, bool),
        physical=np.zeros(count, bool),
        two_sided=np.zeros(count, bool),
    )


def _point_light(position: tuple[float, float, float], intensity: float = 1.0) -> Light:
    return Light("point", np.full(3, intensity), position=np.asarray(position, float))


def _run(
    p: np.ndarray,
    materials: MaterialTable,
    lights: tuple[Light, ...],
    *,
    mid: np.ndarray | None = None,
    ambient: float = 0.0,
    **kw: object,
) -> np.ndarray:
    n = np.broadcast_to(UP, p.shape).copy()
    v = np.broadcast_to(UP, p.shape).copy()  # the viewer straight above: the mirror direction of l = up
    mid = np.zeros(p.shape[0], np.int64) if mid is None else mid
    return illuminate(p, n, v, mid, materials, lights, np.full(3, ambient), **kw)  # type: ignore[arg-type]


def test_specular_is_kept_per_material_when_k_s_is_coloured() -> None:
    # Light and viewer straight above the points at distance 1: n.l = r.v = 1, so L = k_d + k_s per
    # channel. Four materials; k_s is zero in some channels of the specular ones.
    k_s = [(0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.5)]
    p = np.zeros((4, 3))
    radiance = _run(p, _table(k_s), (_point_light((0.0, 0.0, 1.0)),), mid=np.arange(4))
    np.testing.assert_allclose(radiance, 0.5 + np.array(k_s), rtol=1e-14)


def test_visibility_scales_the_share_of_a_point_light() -> None:
    # Same point three times, light 2 above (f_att = 1/4): L = k_a I_a + vis (k_d + k_s) / 4.
    p = np.zeros((3, 3))
    visibility = np.array([[1.0], [0.0], [0.5]])
    radiance = _run(
        p, _table([(0.2, 0.2, 0.2)]), (_point_light((0.0, 0.0, 2.0)),), ambient=0.4, visibility=visibility
    )
    expected = 0.1 * 0.4 + visibility[:, 0] * (0.5 + 0.2) / 4.0
    np.testing.assert_allclose(radiance, np.repeat(expected[:, None], 3, axis=1), rtol=1e-14)


def test_linear_spot_with_the_default_beam_width_zero_is_linear_from_the_axis() -> None:
    # Spot 1 above the plane z = 0, pointing down, cutoff 40 degrees, beam_width 0 (the default):
    # f_spot = (40 - theta) / 40. At theta = 20: d = 1 / cos 20, n.l = cos 20, L = k_d f n.l / d^2.
    light = Light(
        "spot",
        np.ones(3),
        position=np.array([0.0, 0.0, 1.0]),
        direction=np.array([0.0, 0.0, -1.0]),
        cutoff=40.0,
        falloff="linear",
    )
    theta = math.radians(20.0)
    p = np.array([[0.0, 0.0, 0.0], [math.tan(theta), 0.0, 0.0]])
    radiance = _run(p, _table([(0.0, 0.0, 0.0)]), (light,))
    np.testing.assert_allclose(radiance[:, 0], [0.5, 0.5 * 0.5 * math.cos(theta) ** 3], rtol=1e-12)


def test_non_finite_input_error_names_the_first_bad_row() -> None:
    p = np.zeros((5, 3))
    p[1, 0] = math.nan
    p[3, 2] = math.inf
    with pytest.raises(ValueError, match=r"p_world must be finite; row 1 is"):
        _run(p, _table([(0.0, 0.0, 0.0)]), (_point_light((0.0, 0.0, 1.0)),))
