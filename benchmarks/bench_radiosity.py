"""Benchmark of radiosity on the Cornell box: relMSE against converged GI vs patch count, with the
precomputation time, the per-frame time and the fitted convergence rate. Errors leave out the pixels where the camera sees the light, dilated
by one pixel (``comparison.analysis.emitter_mask``), as the report does.

For each target patch count: precompute (patches, hemicubes at ``--hemicube``, progressive
refinement to an unshot fraction of 1e-3), then draw 128^2 frames with ``indirect = "vertex"`` and
``"lightmap"`` (median of ``--repeats`` after a warm-up). The peers measured in the same run: the
plain rasterizer frame (local model, no radiosity) and the Mitsuba GI reference's own time (read
from the cache when it was rendered before; then it is the stored time of that render). The rate is
the least-squares slope of log relMSE against log patch count (relMSE ~ P^slope). The reference's
own noise (variance of its mean over radiance^2, ~1e-4 at 4096 spp) is printed as the floor.
This is a benchmark, not a test: it asserts nothing. The machine may be shared: timings then vary.

    python benchmarks/bench_radiosity.py [--patches 128 256 512 1024] [--hemicube 64] [--spp 4096]
                                         [--split 512] [--refinement 0.0]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from comparison.analysis.scene import emitter_mask
from comparison.measures.convergence import noise_level
from comparison.measures.metrics import relmse, silhouette_band
from localillum import RenderSettings, load_scene, render
from localillum.radiosity.precompute import precompute
from localillum.radiosity.storage import VertexRadiance
from reference.cache import default_cache_dir
from reference.render import render_reference

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "cornell_box.toml"


def frame_ms(scene, settings, baked, repeats: int) -> float:
    render(scene, settings, radiosity=baked)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        render(scene, settings, radiosity=baked)
        times.append(time.perf_counter() - start)
    return 1000.0 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--patches", type=int, nargs="+", default=[128, 256, 512, 1024])
    parser.add_argument("--hemicube", type=int, default=64)
    parser.add_argument(
        "--refinement", type=float, default=0.0, help="RenderSettings.radiosity_refinement of every row"
    )
    parser.add_argument("--spp", type=int, default=4096)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--split", type=int, default=512, help="patch count of the error split (0: none)")
    args = parser.parse_args()
    scene = load_scene(SCENE)
    reference = render_reference(
        scene, "gi", spp=args.spp, seed=0, cache_dir=default_cache_dir(), progress=False
    )
    noise = noise_level(reference.radiance, reference.variance_of_mean)
    base = RenderSettings(
        shading="gouraud",
        tessellation=4,
        hemicube_resolution=args.hemicube,
        radiosity_tolerance=1e-3,
        radiosity_refinement=args.refinement,
        threads=1,
    )
    local = render(scene, base)
    exclude = emitter_mask(local, scene)
    local_ms = frame_ms(scene, base, None, args.repeats)
    print(f"Cornell box {scene.camera.width}x{scene.camera.height}; {os.cpu_count()} cores (possibly shared)")
    print(
        f"reference: Mitsuba GI {reference.spp} spp, {reference.seconds:.1f} s "
        f"({'cache hit, stored time' if reference.cache_hit else 'rendered now'}); "
        f"noise floor relMSE {noise:.1e}"
    )
    print(
        f"local model (no radiosity): relMSE {relmse(reference.radiance, local.radiance, exclude=exclude).value:.4f}, "
        f"frame {local_ms:.1f} ms"
    )
    print(
        f"{'target':>6s} {'patches':>7s} {'hemicubes':>9s} {'shots':>6s} {'precompute s':>12s} "
        f"{'relMSE vertex':>13s} {'relMSE lmap':>11s} {'vertex ms':>9s} {'lmap ms':>8s} {'x local':>7s}"
    )
    counts, errors = [], []
    for target in args.patches:
        settings = base.replace(radiosity_patches=target)
        start = time.perf_counter()
        baked = precompute(scene, settings)
        seconds = time.perf_counter() - start
        row = {}
        for mode in ("vertex", "lightmap"):
            image = render(scene, settings.replace(indirect=mode), radiosity=baked)
            row[mode] = (
                relmse(reference.radiance, image.radiance, exclude=exclude).value,
                frame_ms(scene, settings.replace(indirect=mode), baked, args.repeats),
            )
        counts.append(baked.patches.count)
        errors.append(row["vertex"][0])
        print(
            f"{target:6d} {baked.patches.count:7d} {baked.stats['hemicubes']:9d} "
            f"{baked.stats['iterations']:6d} "
            f"{seconds:12.1f} {row['vertex'][0]:13.4f} {row['lightmap'][0]:11.4f} {row['vertex'][1]:9.1f} "
            f"{row['lightmap'][1]:8.1f} {row['vertex'][1] / local_ms:7.2f}",
            flush=True,
        )
    if len(counts) >= 2:
        slope = np.polyfit(np.log(counts), np.log(errors), 1)[0]
        print(f"fitted rate (vertex): relMSE ~ P^{slope:.2f}")
    if args.split:
        split(scene, reference.radiance, base.replace(radiosity_patches=args.split), args.hemicube, exclude)


def split(scene, truth: np.ndarray, settings: RenderSettings, hemicube: int, exclude) -> None:
    """The remaining error at one patch count, in parts: form factors (hemicube at 2x resolution),
    interpolation (the patch constants drawn flat vs Gouraud vertex values vs light maps); what
    is left is meshing (falls with the patch count: the table above) and the local specular/
    emitter pixels."""

    def error(baked, mode: str) -> float:
        image = render(scene, settings.replace(indirect=mode), radiosity=baked).radiance
        return relmse(truth, image, exclude=exclude).value

    coarse = precompute(scene, settings)
    fine_settings = settings.replace(hemicube_resolution=2 * hemicube)
    fine = precompute(scene, fine_settings)
    count = coarse.patches.count
    flat = replace(
        coarse,
        vertex=VertexRadiance(
            np.repeat(coarse.reflected, 3, axis=0), np.arange(3 * count, dtype=np.int64).reshape(count, 3)
        ),
    )
    vertex, lightmap, constant = error(coarse, "vertex"), error(coarse, "lightmap"), error(flat, "vertex")
    fine_vertex = relmse(
        truth,
        render(scene, fine_settings.replace(indirect="vertex"), radiosity=fine).radiance,
        exclude=exclude,
    ).value
    image = render(scene, settings.replace(indirect="vertex"), radiosity=coarse)
    band = silhouette_band(image.shape_id, 1)
    inside = relmse(truth, image.radiance, exclude=band | exclude).value
    print(
        f"pixel footprint: outside a 1-pixel band around shape edges ({band.mean():.0%} of pixels) "
        f"relMSE {inside:.4f} (Mitsuba's pixels are area averages, the raster's centre samples)"
    )
    print(
        f"error split at {count} patches: vertex {vertex:.4f}; hemicube {2 * hemicube} instead of "
        f"{hemicube}: {fine_vertex:.4f} (form-factor part {vertex - fine_vertex:+.4f}); patch constants "
        f"drawn flat {constant:.4f} (interpolation gain {constant - vertex:+.4f}); light map "
        f"{lightmap:.4f} ({lightmap - vertex:+.4f} vs vertex)"
    )


if __name__ == "__main__":
    main()
