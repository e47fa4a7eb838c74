"""The NumPy raster's slow paths against their peers, all in one run (issue 20 item 5).

Prints three ratios, each measured in the same process and run (compare ratios, not seconds; the
machine's load moves both sides), and a summary of the three against their targets:

1. Shadow maps: the 1920x1080 / ~100k-triangle Phong frame of ``bench_shadows.py`` (a sphere on a
   floor, one point light) with ``shadows = "none"`` and ``"map"`` (each ``--resolutions``, PCF 3x3),
   median of ``--repeats`` frames taken alternately, the world prebuilt. Target: map <= 2x none
   (at the first resolution, 1024^2 by default).
2. Radiosity with shadows: the Cornell box (``scenes/cornell_box.toml``, its own 128x128 camera,
   Gouraud, ``indirect = "vertex"``; the solution precomputed once, not timed) with ``shadows =
   "none"`` and ``"map"``. Every Cornell material has k_s = 0, so the frame has no shadow pass
   (``localillum.shadows.lights_reach``); the row says whether the pass ran. Target: <= 2x.
3. Gouraud against Mesa's fixed function: ``bench_opengl.py``'s two spheres on a floor at 1920x1080
   with ~100k triangles (Blinn materials, two lights and ambient), ours (world prebuilt) against
   ``peers.opengl.render_opengl(pipeline="fixed")``'s draw + glFinish + readback of the radiance
   (context, upload and compile excluded: the world is already on the "GPU"), the two taken in
   turn ``--repeats`` times, medians. Ours with and without the normal buffer (``aovs``): GL
   writes no normal buffer, so the like-with-like row, which the target uses, is ``aovs off``;
   ours still writes depth, face and surface-id buffers, which GL's timed draw does not read
   back. Our scene database build (stage 1, cacheable per tessellation like GL's upload) is
   excluded from both rows and printed apart, with the ratio that includes it. Target: <= 3x.
   Skipped with a note where GL is unavailable.

Each row prints the per-stage split of its median frame (``Image.timings``, ms).

    python benchmarks/bench_slow_paths.py [--repeats 5] [--resolutions 1024 2048]

This is a benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_shadows import scene as shadow_scene  # noqa: E402

from localillum import RenderSettings, load_scene, render  # noqa: E402
from localillum.database import build_world  # noqa: E402
from localillum.parallel import thread_count  # noqa: E402
from localillum.radiosity.precompute import precompute  # noqa: E402


def stages(timings: dict[str, float]) -> str:
    return " ".join(f"{name}={1e3 * seconds:.0f}" for name, seconds in timings.items() if name != "database")


def alternate(frames: dict[str, object], repeats: int) -> dict[str, tuple[float, dict[str, float]]]:
    """Median seconds and the median frame's timings of each labelled frame function, the labels
    taken in turn ``repeats`` times after one warm-up each."""
    for frame in frames.values():
        frame()
    runs: dict[str, list[tuple[float, dict[str, float]]]] = {label: [] for label in frames}
    for _ in range(repeats):
        for label, frame in frames.items():
            start = time.perf_counter()
            image = frame()
            runs[label].append((time.perf_counter() - start, image.timings))
    out = {}
    for label, times in runs.items():
        ordered = sorted(times, key=lambda run: run[0])
        out[label] = (statistics.median(t for t, _ in times), ordered[len(ordered) // 2][1])
    return out


def shadow_maps(repeats: int, resolutions: list[int]) -> float:
    """Row 1; returns the ratio at the first resolution."""
    scene = shadow_scene(1920, 1080)
    base = RenderSettings(shading="phong", tessellation=320)
    world = build_world(scene, base)
    configs = {"none": base}
    for resolution in resolutions:
        configs[f"map {resolution}^2"] = base.replace(
            shadows="map", shadow_map_resolution=resolution, shadow_pcf=3
        )
    frames = {label: (lambda s=s: render(scene, s, world=world)) for label, s in configs.items()}
    results = alternate(frames, repeats)
    plain = results["none"][0]
    print(f"\n## 1. shadow maps: Phong 1920x1080, {world.triangle_count} triangles, one point light")
    for label, (seconds, timings) in results.items():
        print(
            f"  shadows {label:12s} {1e3 * seconds:8.1f} ms  {seconds / plain:5.2f}x none   {stages(timings)}"
        )
    return results[f"map {resolutions[0]}^2"][0] / plain if resolutions else float("nan")


def cornell(repeats: int) -> float:
    """Row 2; returns the ratio."""
    scene = load_scene(ROOT / "scenes" / "cornell_box.toml")
    base = RenderSettings(
        shading="gouraud", tessellation=4, radiosity_patches=256, hemicube_resolution=32, indirect="vertex"
    )
    start = time.perf_counter()
    baked = precompute(scene, base)
    print(
        f"\n## 2. Cornell box {scene.camera.width}x{scene.camera.height}, radiosity at vertices "
        f"({baked.patches.count} patches, precomputed once in {time.perf_counter() - start:.1f} s, not timed)"
    )
    configs = {"none": base, "map": base.replace(shadows="map")}
    frames = {label: (lambda s=s: render(scene, s, radiosity=baked)) for label, s in configs.items()}
    results = alternate(frames, repeats)
    plain = results["none"][0]
    for label, (seconds, timings) in results.items():
        ran = "" if label == "none" else ("  shadow pass ran" if "shadows" in timings else "  no shadow pass")
        print(
            f"  shadows {label:5s} {1e3 * seconds:8.1f} ms  {seconds / plain:5.2f}x none{ran}   {stages(timings)}"
        )
    return results["map"][0] / plain


def gouraud_vs_fixed(repeats: int) -> tuple[float, float] | None:
    """Row 3; returns (aovs off, aovs on) ratios, None where GL is unavailable."""
    try:
        from bench_opengl import two_spheres

        from peers import opengl
    except ImportError as error:
        print(f"\n## 3. Gouraud vs GL fixed function: skipped, the OpenGL peer is unavailable ({error})")
        return None
    info = opengl.gl_info()
    scene = two_spheres(1920, 1080)
    base = RenderSettings(shading="gouraud", tessellation=224, flat_at="last")
    builds = []
    for _ in range(3):
        start = time.perf_counter()
        world = build_world(scene, base)
        builds.append(time.perf_counter() - start)
    database = statistics.median(builds)
    configs = {"aovs off (like GL)": base.replace(aovs=False), "aovs on (default)": base}
    frames = {label: (lambda s=s: render(scene, s, world=world)) for label, s in configs.items()}

    def gl_frame() -> float:
        image = opengl.render_opengl(scene, base, world=world, repeats=1, warmup=1, pipeline="fixed")
        return float(image.timings["draw"] + image.timings["readback"])

    # GL and ours in turn, so that the machine's load moves both alike.
    gl_runs: list[float] = []
    ours: dict[str, list[tuple[float, dict[str, float]]]] = {label: [] for label in frames}
    for frame in frames.values():
        frame()
    for _ in range(repeats):
        gl_runs.append(gl_frame())
        for label, frame in frames.items():
            start = time.perf_counter()
            image = frame()
            ours[label].append((time.perf_counter() - start, image.timings))
    gl_seconds = statistics.median(gl_runs)
    print(
        f"\n## 3. Gouraud vs GL fixed function ({info['renderer']}): 1920x1080, "
        f"{world.triangle_count} triangles; GL draw + glFinish + readback {1e3 * gl_seconds:.1f} ms "
        f"(median of {repeats}); our stage 1 (build_world, excluded below) {1e3 * database:.1f} ms"
    )
    ratios = []
    for label, runs in ours.items():
        seconds = statistics.median(t for t, _ in runs)
        timings = sorted(runs, key=lambda run: run[0])[len(runs) // 2][1]
        ratios.append(seconds / gl_seconds)
        print(
            f"  ours {label:18s} {1e3 * seconds:8.1f} ms  {seconds / gl_seconds:5.2f}x GL "
            f"({(seconds + database) / gl_seconds:5.2f}x with stage 1)   {stages(timings)}"
        )
    return ratios[0], ratios[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--resolutions", type=int, nargs="*", default=[1024])
    args = parser.parse_args()
    print(
        f"# Python {platform.python_version()}, {platform.machine()}, {thread_count(0)} render threads; "
        f"median of {args.repeats} frames after one warm-up; a shared machine moves the seconds, "
        "the ratios less"
    )
    shadow = shadow_maps(args.repeats, args.resolutions)
    radiosity = cornell(args.repeats)
    gouraud = gouraud_vs_fixed(args.repeats)
    print("\n## summary (ratio, target)")
    if args.resolutions:
        print(f"  1. shadows map {args.resolutions[0]}^2 / none      {shadow:5.2f}x  (<= 2x)")
    print(f"  2. Cornell radiosity, map / none  {radiosity:5.2f}x  (<= 2x)")
    if gouraud is None:
        print("  3. Gouraud / GL fixed function    skipped (no OpenGL)")
    else:
        print(
            f"  3. Gouraud / GL fixed function    {gouraud[0]:5.2f}x  (<= 3x; aovs off, like GL; "
            f"with the normal buffer {gouraud[1]:.2f}x)"
        )


if __name__ == "__main__":
    main()
