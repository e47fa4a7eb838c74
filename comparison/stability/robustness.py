"""Robustness cases: triangles through the near plane, the camera inside closed objects,
degenerate triangles; each judged against a ray cast and the model's closed form."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from localillum.scene import Scene
from localillum.settings import RenderSettings

from .bounds import _closeness_check, _finite_check
from .builders import _camera, _plane, _plane_normal, _render, _scene, _write_obj
from .options import StabilityConfig
from .pinhole import _coverage_check, _expected_coverage, _Pinhole
from .results import Check, StabilitySweep


@dataclass(frozen=True)
class _Case:
    name: str
    scene: Scene
    settings: RenderSettings
    # (image, radiance) -> list of Checks specific to the case
    judge: Callable


def _robustness_case_list(cfg: StabilityConfig, directory: Path) -> list[_Case]:
    size = cfg.resolution
    k_d, i_p = 0.8, 1.0
    cases = []
    settings = cfg.settings(tessellation=8)

    # Floor plane y = 0 (100 x 100) under a camera at height 0.5: its triangles pass through the
    # near plane and behind the camera.
    l_floor = np.array([0.0, 1.0, 0.5]) / math.sqrt(1.25)
    floor = _scene(
        "near_floor",
        {
            "camera": _camera([0.0, 0.5, 0.0], [0.0, 0.2, -3.0], size, fov=70.0, near=0.01, far=1000.0),
            "materials": {"m": {"k_d": k_d, "k_a": 0.0}},
            "shapes": [_plane("m", 50.0)],
            "lights": [{"type": "directional", "direction": (-l_floor).tolist(), "intensity": i_p}],
        },
    )

    def judge_floor(image, radiance, scene=floor):
        pin = _Pinhole.of(scene)
        corners = np.array([[-50, 0, -50], [50, 0, -50], [50, 0, 50], [-50, 0, 50]], dtype=float)
        tris = np.stack([corners[[0, 1, 2]], corners[[0, 2, 3]]])
        expected, ambiguous = _expected_coverage(pin, tris)
        value = k_d * i_p * float(_plane_normal(scene) @ l_floor)
        return [
            _coverage_check(
                "coverage = ray cast",
                image.coverage,
                expected,
                ambiguous,
                "pixel-centre rays against the floor within [near, far]",
            ),
            _closeness_check(
                "radiance = k_d I_p (n.l)",
                radiance[image.coverage][:, 0],
                value,
                "Lambert under a directional light is constant on a plane",
                rtol=1e-5,
            ),
        ]

    cases.append(_Case("floor through the near plane", floor, settings, judge_floor))

    # One triangle from in front of the camera to 1e8 behind it.
    tri = np.array([[-1.0, -1.0, -5.0], [1.0, -1.0, -5.0], [0.0, 0.3, 1e8]])
    l_behind = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    obj = _write_obj(directory, "behind", tri, np.array([[0, 1, 2]]))
    behind = _scene(
        "behind",
        {
            "camera": _camera([0, 0, 0], [0, 0, -1], size, fov=60.0),
            "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
            "shapes": [{"type": "mesh", "material": "m", "file": obj}],
            "lights": [{"type": "directional", "direction": (-l_behind).tolist(), "intensity": i_p}],
        },
        directory,
    )

    def judge_behind(image, radiance, scene=behind):
        expected, ambiguous = _expected_coverage(_Pinhole.of(scene), tri[None])
        n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
        n /= np.linalg.norm(n)
        # Two-sided: the side facing the camera (at the origin) is lit.
        n = n if n @ (-tri[0]) > 0 else -n
        value = k_d * i_p * max(float(n @ l_behind), 0.0)
        return [
            _coverage_check(
                "coverage = ray cast",
                image.coverage,
                expected,
                ambiguous,
                "pixel-centre rays against the triangle, t in [near, far]",
            ),
            _closeness_check(
                "radiance = k_d I_p (n.l)",
                radiance[image.coverage][:, 0],
                value,
                "Lambert under a directional light, face normal",
                rtol=1e-5,
            ),
        ]

    cases.append(_Case("triangle from z = -5 to 1e8 behind the camera", behind, settings, judge_behind))

    # A triangle entirely behind the camera: nothing drawn.
    obj = _write_obj(
        directory, "all_behind", np.array([[-1.0, -1, 2], [1, -1, 2], [0, 1, 2]]), np.array([[0, 1, 2]])
    )
    all_behind = _scene(
        "all_behind",
        {
            "camera": _camera([0, 0, 0], [0, 0, -1], size, fov=60.0),
            "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
            "shapes": [{"type": "mesh", "material": "m", "file": obj}],
            "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
        },
        directory,
    )
    cases.append(
        _Case(
            "triangle entirely behind the camera",
            all_behind,
            settings,
            lambda image, radiance: [
                Check(
                    "nothing covered",
                    not image.coverage.any(),
                    float(image.coverage.sum()),
                    0.0,
                    "all vertices have view depth < 0",
                )
            ],
        )
    )

    # Camera at the centre of a two-sided sphere with a point light there too.
    n_sphere = 64
    inside_sphere = _scene(
        "inside_sphere",
        {
            "camera": _camera([0, 0, 0], [0, 0, -1], size, fov=90.0),
            "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
            "shapes": [{"type": "sphere", "material": "m", "radius": 1.0}],
            "lights": [{"type": "point", "position": [0.0, 0.0, 0.0], "intensity": i_p}],
        },
    )

    def judge_sphere(image, radiance):
        alpha = 2.0 * math.pi / n_sphere
        low, high = k_d * i_p * math.cos(2 * alpha), k_d * i_p / math.cos(alpha) ** 2
        values = radiance[..., 0]
        return [
            Check(
                "all pixels covered",
                bool(image.coverage.all()),
                float((~image.coverage).sum()),
                0.0,
                "every ray from the centre hits the closed sphere",
            ),
            Check(
                f"L in [{low:.4f}, {high:.4f}]",
                bool(values.min() >= low and values.max() <= high),
                float(max(low - values.min(), values.max() - high)),
                0.0,
                "facet points lie within angle a = 2 pi / n of a vertex: distance >= cos(a), interpolated "
                "normal within 2a of the radial light direction; L = k_d I_p (n.l) / d^2",
            ),
        ]

    cases.append(
        _Case("camera inside a sphere", inside_sphere, settings.replace(tessellation=n_sphere), judge_sphere)
    )

    # Camera at the centre of a two-sided box [-1, 1]^3, point light at the camera.
    inside_box = _scene(
        "inside_box",
        {
            "camera": _camera([0, 0, 0], [0.3, 0.2, -1], size, fov=100.0),
            "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
            "shapes": [{"type": "box", "material": "m"}],
            "lights": [{"type": "point", "position": [0.0, 0.0, 0.0], "intensity": i_p}],
        },
    )

    def judge_box(image, radiance, scene=inside_box):
        # Exact hit with the box [-1, 1]^3 from its centre: the nearest face plane |p_axis| = 1.
        d = _Pinhole.of(scene).rays()
        p = d / np.abs(d).max(axis=-1, keepdims=True)
        distance = np.linalg.norm(p, axis=-1)
        # Face at distance 1 along its normal: cos(theta) = 1 / distance, L = k_d I_p / distance^3.
        expected = k_d * i_p / distance**3
        return [
            Check(
                "all pixels covered",
                bool(image.coverage.all()),
                float((~image.coverage).sum()),
                0.0,
                "every ray from the centre hits the closed box",
            ),
            _closeness_check(
                "L = k_d I_p / |p|^3",
                radiance[..., 0],
                expected,
                "Lambert, light at the centre, face planes at distance 1",
                rtol=1e-4,
            ),
        ]

    cases.append(_Case("camera inside a box", inside_box, settings, judge_box))

    # A unit square (two triangles) plus degenerate triangles: collinear points, repeated vertices,
    # a needle of aspect 1e6 and a triangle with a vertex at 1e8.
    square = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    extra_v = np.array(
        [
            [-1.5, 1.2, 0.0],
            [0.0, 1.2, 0.0],
            [1.5, 1.2, 0.0],  # collinear (4, 5, 6)
            [-1.5, -1.3, 0.0],
            [1.5, -1.3, 0.0],  # repeated-vertex faces (7, 8)
            [-1.5, 1.5, 0.0],
            [1.5, 1.5, 0.0],
            [0.0, 1.5 + 3e-6, 0.0],  # needle, aspect 1e6 (9, 10, 11)
            [1e8, 1e8, -1e8],  # far vertex (12)
            [0.0, 0.0, 1e-30],  # a point (13)
        ]
    )
    positions = np.concatenate([square, extra_v])
    faces = np.array(
        [[0, 1, 2], [0, 2, 3], [4, 5, 6], [7, 7, 8], [8, 8, 8], [9, 10, 11], [13, 13, 13], [4, 6, 12]]
    )
    obj = _write_obj(directory, "degenerate", positions, faces)
    degenerate = _scene(
        "degenerate",
        {
            "camera": _camera([0, 0, 3], [0, 0, 0], size, fov=70.0),
            "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
            "shapes": [{"type": "mesh", "material": "m", "file": obj}],
            "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
        },
        directory,
    )

    def judge_degenerate(image, radiance, scene=degenerate):
        pin = _Pinhole.of(scene)
        tris = positions[faces]
        in_square, ambiguous = _expected_coverage(pin, tris[:2])
        others, ambiguous_others = _expected_coverage(pin, tris[2:])
        values = radiance[..., 0][in_square]
        return [
            _coverage_check(
                "square covered exactly",
                image.coverage & ~others,
                in_square & ~others,
                ambiguous | ambiguous_others,
                "pixel-centre rays against the two square triangles",
            ),
            _closeness_check(
                "square radiance = k_d I_p",
                values,
                k_d * i_p,
                "Lambert facing a directional light head-on",
                rtol=1e-5,
            ),
        ]

    cases.append(
        _Case(
            "zero-area, repeated-vertex, needle and far-vertex triangles",
            degenerate,
            settings,
            judge_degenerate,
        )
    )
    return cases


def robustness_cases(config: StabilityConfig | None = None) -> StabilitySweep:
    """Cases where a rasterizer can break: near-plane crossings, the camera inside closed objects,
    degenerate triangles. Each case must render without an exception, with finite pixels, and
    match its closed form (coverage from a ray cast written here, radiance from the model)."""
    cfg = config or StabilityConfig()
    labels: list[str] = []
    coverage: list[float] = []
    peaks: list[float] = []
    checks: list[Check] = []
    notes: dict[str, object] = {}
    with tempfile.TemporaryDirectory(prefix="localillum-stability-") as tmp:
        for case in _robustness_case_list(cfg, Path(tmp)):
            labels.append(case.name)
            try:
                radiance, image, _ = _render(case.scene, case.settings)
            except Exception as error:  # a crash is a finding: record it, do not hide it
                checks.append(
                    Check(
                        f"{case.name}: renders",
                        False,
                        1.0,
                        0.0,
                        f"render raised {type(error).__name__}: {error}",
                    )
                )
                coverage.append(float("nan"))
                peaks.append(float("nan"))
                continue
            checks.append(Check(f"{case.name}: renders", True, 0.0, 0.0, "no exception"))
            checks.append(_finite_check(radiance, case.name))
            for check in case.judge(image, radiance):
                checks.append(replace(check, name=f"{case.name}: {check.name}"))
            coverage.append(float(image.coverage.mean()))
            peaks.append(float(np.max(radiance)) if radiance.size else 0.0)
    headline = {"cases": len(labels), "failed checks": sum(not c.passed for c in checks)}
    method = (
        f"{cfg.resolution}^2 px, Phong shading. Expected coverage: pixel-centre rays against the exact "
        "triangles or quadrics (Moller-Trumbore / ray-sphere written here), within [near, far]. Radiance: "
        "the model's closed form (directional light: k_d I_p n.l; light at the camera in a box: "
        "k_d I_p / |p|^3; in a sphere: bounds from the facet geometry)."
    )
    return StabilitySweep(
        "robustness",
        "Near plane, camera inside, degenerate triangles",
        "case",
        tuple(float(i) for i in range(len(labels))),
        {"covered fraction": tuple(coverage), "peak radiance": tuple(peaks)},
        {},
        tuple(checks),
        headline,
        method,
        log_x=False,
        log_y=False,
        labels=tuple(labels),
        extra=notes,
    )
