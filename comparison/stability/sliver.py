"""Sliver sweep: a square split so that one triangle is a needle of height eps -> 0."""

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


def sliver_sweep(
    config: StabilityConfig | None = None, *, values: Sequence[float] | None = None
) -> StabilitySweep:
    """A square split so that one triangle is a needle of height eps (aspect 2/eps), eps -> 0.

    Square [-1, 1]^2 + (0.013, 0.021) offset (so no pixel centre lies on its outline) facing the
    camera; vertex m = (0, -1 + eps) on its bottom edge's normal; faces (p0, p1, m) (the needle)
    and the fan (m, p1, p2), (m, p2, p3), (m, p3, p0). At eps = 0 the needle is collinear (zero
    area) and m a repeated point of the edge. Whatever eps, the four faces tile the square: the
    covered pixels must be exactly the pixel centres inside it, and each must have the radiance
    of the lit square.
    """
    cfg = config or StabilityConfig()
    eps_values = np.asarray(
        values
        if values is not None
        else [1.0, 0.3, 0.1, 3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 0.0],
        dtype=np.float64,
    )
    k_d, i_p = 0.8, 1.0
    offset = np.array([0.013, 0.021, 0.0])
    square = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]) + offset
    covered_counts, expected_counts, peaks, lows, ambiguous_counts = [], [], [], [], []
    checks = []
    wrong_total, radiance_error, nonfinite = 0, 0.0, 0
    with tempfile.TemporaryDirectory(prefix="localillum-stability-") as tmp:
        for k, eps in enumerate(eps_values):
            m = np.array([0.0, -1.0 + eps, 0.0]) + offset
            positions = np.concatenate([square, m[None]])
            faces = np.array([[0, 1, 4], [4, 1, 2], [4, 2, 3], [4, 3, 0]])
            obj = _write_obj(Path(tmp), f"sliver{k}", positions, faces)
            scene = _scene(
                "sliver",
                {
                    "camera": _camera([0, 0, 3], [0, 0, 0], cfg.resolution, fov=60.0),
                    "materials": {"m": {"k_d": k_d, "k_a": 0.0}},
                    "shapes": [{"type": "mesh", "material": "m", "file": obj}],
                    "lights": [{"type": "directional", "direction": [0.0, 0.0, -1.0], "intensity": i_p}],
                },
                tmp,
            )
            radiance, image, _ = _render(scene, cfg.settings())
            pin = _Pinhole.of(scene)
            expected, ambiguous = _expected_coverage(pin, square[[[0, 1, 2], [0, 2, 3]]])
            covered = image.coverage
            wrong_total += int(np.sum((covered != expected) & ~ambiguous))
            nonfinite += int(np.count_nonzero(~np.isfinite(radiance)))
            values_in = radiance[covered][:, 0]
            if values_in.size:
                radiance_error = max(radiance_error, float(np.abs(values_in - k_d * i_p).max()))
            covered_counts.append(int(covered.sum()))
            expected_counts.append(int(expected.sum()))
            ambiguous_counts.append(int(ambiguous.sum()))
            peaks.append(float(radiance.max()))
            lows.append(float(values_in.min()) if values_in.size else float("nan"))
    checks.append(Check("finite", nonfinite == 0, float(nonfinite), 0.0, "NaN/Inf pixels over the sweep"))
    checks.append(
        Check(
            "covered = pixel centres inside the square (watertight for every eps)",
            wrong_total == 0,
            float(wrong_total),
            0.0,
            "ray cast against the square's two triangles; pixels within "
            "1/256 px of its outline may go either way",
        )
    )
    checks.append(
        Check(
            "every covered pixel = k_d I_p",
            radiance_error <= _REL * k_d * i_p,
            radiance_error,
            _REL * k_d * i_p,
            "Lambert facing the directional light; needle normals are exact",
        )
    )
    headline = {
        "aspect ratio 2/eps at the smallest eps > 0": float(2.0 / eps_values[eps_values > 0].min()),
        "covered pixels (expected)": f"{covered_counts[0]} ({expected_counts[0]})",
        "worst |L - k_d I_p| on covered pixels": radiance_error,
    }
    method = (
        f"{cfg.resolution}^2 px, Phong shading, square facing the camera split into a needle of height eps "
        "and a fan; eps from 1 to 1e-7 and 0 (collinear). Coverage must equal the ray-cast coverage of the "
        "unsplit square (watertight top-left fill rule), radiance the lit square's k_d I_p."
    )
    return StabilitySweep(
        "sliver",
        "Needle triangles: aspect ratio up to 2e7 and zero area",
        "needle height eps",
        tuple(float(e) for e in eps_values),
        {
            "covered pixels": tuple(float(c) for c in covered_counts),
            "expected pixels": tuple(float(c) for c in expected_counts),
            "min covered radiance": tuple(lows),
        },
        {},
        tuple(checks),
        headline,
        method,
        log_x=False,
        log_y=False,
        labels=tuple(f"{e:g}" for e in eps_values),
        hidden=("min covered radiance",),
        extra={"ambiguous_pixels": ambiguous_counts, "peak": peaks},
    )
