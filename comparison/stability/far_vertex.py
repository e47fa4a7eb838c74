"""Far-vertex sweep: triangles with vertices at distance 1 .. 1e8, through the near and far planes."""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .bounds import _REL
from .builders import _camera, _render, _scene, _write_obj
from .options import StabilityConfig
from .pinhole import _expected_coverage, _Pinhole
from .results import Check, StabilitySweep


def far_vertex_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None
) -> StabilitySweep:
    """Triangles whose vertices lie at distance s from the view (s = 1 .. 1e8).

    Two scenes per s: (a) "facing": a triangle (-2s, -s), (2s, -s), (0, 2s) in the plane z = 0
    facing a camera at distance 3: for s >= 2 it covers the whole view; (b) "floor": a triangle of
    the plane y = -1 from (+-s, -1, 1) (behind the camera, through the near plane) to
    (0, -1, -2s) (beyond the far plane at 1000 for large s). Coverage must match a float64 ray
    cast and radiance the closed form.
    """
    cfg = config or StabilityConfig()
    s_values = np.asarray(values if values is not None else np.logspace(0.0, 8.0, 17), dtype=np.float64)
    k_d, i_p = 0.8, 1.0
    l = np.array([0.2, 0.9, 0.4])
    l /= np.linalg.norm(l)
    series: dict[str, list[float]] = {
        "facing covered fraction": [],
        "floor covered fraction": [],
        "facing peak": [],
        "floor peak": [],
    }
    wrong = {"facing": 0, "floor": 0}
    error = {"facing": 0.0, "floor": 0.0}
    nonfinite = 0
    crashes = []
    with tempfile.TemporaryDirectory(prefix="localillum-stability-") as tmp:
        for k, s in enumerate(s_values):
            for kind in ("facing", "floor"):
                if kind == "facing":
                    tri = np.array([[-2 * s, -s, 0.0], [2 * s, -s, 0.0], [0.0, 2 * s, 0.0]])
                    camera = _camera([0.1, 0.05, 3.0], [0.1, 0.05, 0.0], cfg.resolution, fov=40.0)
                    light = np.array([0.0, 0.0, 1.0])
                else:
                    tri = np.array([[-s, -1.0, 1.0], [s, -1.0, 1.0], [0.0, -1.0, -2 * s]])
                    camera = _camera([0.0, 0.0, 0.0], [0.0, -0.2, -1.0], cfg.resolution, fov=60.0)
                    light = l
                obj = _write_obj(Path(tmp), f"{kind}{k}", tri, np.array([[0, 1, 2]]))
                scene = _scene(
                    "far_vertex",
                    {
                        "camera": camera,
                        "materials": {"m": {"k_d": k_d, "k_a": 0.0, "two_sided": True}},
                        "shapes": [{"type": "mesh", "material": "m", "file": obj}],
                        "lights": [{"type": "directional", "direction": (-light).tolist(), "intensity": i_p}],
                    },
                    tmp,
                )
                try:
                    radiance, image, _ = _render(scene, cfg.settings())
                except Exception as exc:  # a crash is a finding
                    crashes.append(f"{kind} s={s:g}: {type(exc).__name__}: {exc}")
                    series[f"{kind} covered fraction"].append(float("nan"))
                    series[f"{kind} peak"].append(float("nan"))
                    continue
                pin = _Pinhole.of(scene)
                expected, ambiguous = _expected_coverage(pin, tri[None])
                covered = image.coverage
                wrong[kind] += int(np.sum((covered != expected) & ~ambiguous))
                nonfinite += int(np.count_nonzero(~np.isfinite(radiance)))
                n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
                n /= np.linalg.norm(n)
                n = n if n @ (pin.eye - tri[0]) > 0 else -n
                value = k_d * i_p * max(float(n @ light), 0.0)
                if covered.any():
                    error[kind] = max(error[kind], float(np.abs(radiance[covered][:, 0] - value).max()))
                series[f"{kind} covered fraction"].append(float(covered.mean()))
                series[f"{kind} peak"].append(float(radiance.max()))
    checks = [
        Check(
            "renders (no exception)",
            not crashes,
            float(len(crashes)),
            0.0,
            "; ".join(crashes) or "no exception",
        ),
        Check("finite", nonfinite == 0, float(nonfinite), 0.0, "NaN/Inf pixels over the sweep"),
    ]
    for kind in ("facing", "floor"):
        checks.append(
            Check(
                f"{kind}: coverage = ray cast",
                wrong[kind] == 0,
                float(wrong[kind]),
                0.0,
                "float64 ray cast within [near, far]; pixels within 1/256 px of an edge may go either way",
            )
        )
        checks.append(
            Check(
                f"{kind}: radiance = k_d I_p (n.l)",
                error[kind] <= _REL * k_d * i_p,
                error[kind],
                _REL * k_d * i_p,
                "Lambert under a directional light on a flat triangle",
            )
        )
    headline = {
        "largest vertex distance": float(s_values.max()),
        "facing covered fraction at s_max": series["facing covered fraction"][-1],
        "floor covered fraction at s_max": series["floor covered fraction"][-1],
    }
    method = (
        f"{cfg.resolution}^2 px, Phong shading. (a) a triangle in the view plane with vertices at distance "
        "~s, covering the view for s >= 2; (b) a floor triangle from behind the camera (through the near "
        "plane) to 2 s ahead (beyond the far plane). Coverage against a float64 ray cast, radiance against "
        "k_d I_p (n.l). Clipping against near, far and the guard band keeps raster coordinates small."
    )
    return StabilitySweep(
        "far_vertex",
        "Vertices at distance 1 .. 1e8",
        "vertex distance s",
        tuple(float(v) for v in s_values),
        {k: tuple(v) for k, v in series.items()},
        {},
        tuple(checks),
        headline,
        method,
        log_x=True,
        log_y=False,
    )
