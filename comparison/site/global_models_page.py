"""The course page "Global models: radiosity vs path tracing" (``global_models.html``).

:func:`write_global_models_page` renders a :class:`comparison.analysis.global_models.GlobalModels` (the
pure analysis) into ``<out>/global_models.html`` with ``global_models.json`` and its images and
charts under ``<out>/global_models/``; :func:`build_global_models_page` runs the analysis from the
report's reference cache first (for the Cornell box by default). The index links the page when it
exists. Every interpolated value goes through :func:`comparison.site.markup.fmt` (which escapes
text) or the number formats of that module.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from localillum.imageio import write_png_preview
from localillum.scenefile import load_scene

from ..analysis.global_models import GlobalModels, analyse_global_models
from ..analysis.scene import display_exposure
from ..figures.charts import heatmap_figure, save_figure, series_chart
from ..results.files import write_json, write_text
from ..study.config import ReportConfig
from ..study.table import study_of
from ..study.variants import resized_scene
from .markup import fmt, fmt_seconds, html_table, page, pct, stylesheet

__all__ = [
    "BUDGET_RULE",
    "DEFAULT_SCENE",
    "PAGE",
    "build_global_models_page",
    "global_models_job",
    "report_global_models",
    "write_global_models_page",
]

#: The page's file name under the report folder (the index links it when present).
PAGE = "global_models.html"
#: The scene the page is built for unless told otherwise.
DEFAULT_SCENE = "cornell_box"
_FOLDER = "global_models"

#: The budget rule the report applies to precomputed configurations (also on the scene pages).
BUDGET_RULE = (
    "The report's budget pick ranks configurations by their per-frame time alone: a "
    "radiosity configuration's precomputation is paid once per scene and its solution "
    "is cached by content, so it is shown beside the per-frame time, not amortised into it."
)


def _figure(files: tuple[Path, Path], alt: str) -> str:
    png, svg = (f"{_FOLDER}/{p.name}" for p in files)
    return (
        f'<p><img class="chart" src="{fmt(png)}" alt="{fmt(alt)}"><br>'
        f'<a href="{fmt(svg)}">SVG</a> &middot; <a href="{fmt(png)}">PNG</a></p>'
    )


def write_global_models_page(result: GlobalModels, out: Path, tonemap: str = "reinhard") -> Path:
    """Write the page, its JSON, images and charts into ``out``; returns the page's path."""
    out = Path(out)
    folder = out / _FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    write_text(out / "style.css", stylesheet())
    data = result.to_json()
    write_json(out / "global_models.json", data)
    exposure = display_exposure(result.gi)
    write_png_preview(folder / "radiosity.png", result.radiosity, exposure=exposure, tonemap=tonemap)
    write_png_preview(folder / "gi.png", result.gi, exposure=exposure, tonemap=tonemap)
    heat = save_figure(
        heatmap_figure([("relMSE per pixel (radiosity vs GI)", result.error_map, "log")], result.scene),
        folder / "error_map",
    )
    levels, best = result.levels, result.best
    patches_chart = save_figure(
        series_chart(
            [level.patches for level in levels],
            {
                "vertex": [level.relmse_vertex for level in levels],
                "light map": [level.relmse_lightmap for level in levels],
            },
            xlabel="patches",
            ylabel="relMSE vs converged GI",
            title="relMSE against patch count",
            logx=True,
            logy=True,
        ),
        folder / "relmse_patches",
    )
    shots_chart = save_figure(
        series_chart(
            [s.shots for s in result.shots],
            {
                "relMSE (vertex)": [s.relmse for s in result.shots],
                "unshot power fraction": [s.unshot_fraction for s in result.shots],
            },
            xlabel="shots (progressive refinement)",
            ylabel="relMSE / unshot fraction",
            title=f"against shots, {result.shot_patches} patches",
            logx=True,
            logy=True,
        ),
        folder / "relmse_shots",
    )
    rows = [
        [
            fmt(level.target),
            fmt(level.patches),
            fmt(level.shots),
            fmt(level.converged),
            fmt(level.relmse_vertex),
            fmt(level.relmse_lightmap),
            fmt_seconds(level.frame_vertex),
            fmt_seconds(level.frame_lightmap),
            fmt_seconds(level.precompute["total"]),
        ]
        for level in levels
    ]
    ladder = html_table(
        [
            "target",
            "patches",
            "shots",
            "converged",
            "relMSE vertex",
            "relMSE light map",
            "frame vertex",
            "frame light map",
            "precompute",
        ],
        rows,
    )
    shot_rows = [[fmt(s.shots), fmt(s.unshot_fraction), fmt(s.relmse)] for s in result.shots]
    shot_table = html_table(["shots", "unshot power fraction", "relMSE (vertex)"], shot_rows)
    jobs = (
        ("patches", "patches (subdivision)"),
        ("direct", "direct first shot (point/spot/directional)"),
        ("form_factors", "form factors (hemicubes)"),
        ("solve", "solve (without the hemicubes)"),
        ("storage", "storage (vertex values, light maps)"),
        ("total", "precomputation in all"),
    )
    total = best.precompute["total"]
    cost_rows = [
        [fmt(label), fmt_seconds(best.precompute[key]), pct(best.precompute[key] / total if total else 0)]
        for key, label in jobs
    ]
    cost_rows.append([fmt("per frame, vertex"), fmt_seconds(best.frame_vertex), fmt("")])
    cost_rows.append([fmt("per frame, light map"), fmt_seconds(best.frame_lightmap), fmt("")])
    cost_rows.append(
        [fmt(f"Mitsuba GI reference, {result.gi_spp} spp"), fmt_seconds(result.gi_seconds), fmt("")]
    )
    costs = html_table(["cost", "seconds", "share of the precomputation"], cost_rows)
    counts = sorted({level.patches for level in result.levels})
    rate = (
        f" No rate fitted: {len(counts)} distinct patch count(s) ({', '.join(str(c) for c in counts)}); a rate "
        "needs at least three (a target below the mesh's triangle count adds no patches). "
        "benchmarks/bench_radiosity.py fits one over more levels."
        if result.rate is None
        else f" relMSE falls as P^{fmt(result.rate, 3)} (least squares on log-log, vertex, over {len(counts)} "
        f"patch counts from {min(counts)} to {max(counts)}; a rate holds over that range only)."
    )
    width, height = result.size
    s = result.settings
    body = (
        f"<h1>Global models: radiosity vs path tracing</h1>"
        f"<p>{fmt(result.scene)} at {fmt(width)}&times;{fmt(height)}: the lecture's optimisation 8 "
        "(&ldquo;even the radiosity can also be precomputed and stored as colours at the vertices or as "
        "light maps&rdquo;) against Mitsuba's path tracer, same scene, same units. Raster: the report's "
        f"judged configuration ({fmt(s['shading'])}, tessellation {fmt(s['tessellation'])}) with radiosity "
        f"from hemicubes of {fmt(s['hemicube_resolution'])}&sup2; cells, {fmt(s['radiosity_solver'])} solver "
        f"to an unshot fraction of {fmt(s['radiosity_tolerance'])}; only diffuse light is transported. "
        f"Truth: the converged GI reference of the scene's own page ({fmt(result.gi_spp)} spp); its noise adds "
        f"relMSE {fmt(result.gi_noise, 2)} to every error on this page. Without "
        f"radiosity the local model's relMSE is {fmt(result.local_relmse)} "
        f"({fmt_seconds(result.local_frame)} per frame).</p>"
        f"<p><b>Radiosity, {fmt(best.patches)} patches: relMSE {fmt(best.relmse_vertex)} (vertex), "
        f"{fmt(best.relmse_lightmap)} (light map); {fmt_seconds(best.frame_vertex)} per frame after "
        f"{fmt_seconds(best.precompute['total'])} of precomputation.</b>{rate}</p>"
        f'<p class="note">{fmt(BUDGET_RULE)} relMSE leaves out {fmt(data["excluded_pixels"])} pixels that '
        "show the light source (and their 1 px border), as every measure of the report does. Times: "
        "this machine, per frame the median of the timed repeats after a warm-up; precomputation as "
        "measured when the solution was computed (cached by content).</p>"
        "<h2>The image pair and the error map</h2>"
        '<div class="strip">'
        f'<figure><img class="thumb" src="{_FOLDER}/radiosity.png" alt="raster with radiosity">'
        f"<figcaption>raster + radiosity (vertex, {fmt(best.patches)} patches)</figcaption></figure>"
        f'<figure><img class="thumb" src="{_FOLDER}/gi.png" alt="Mitsuba GI">'
        f"<figcaption>Mitsuba GI, {fmt(result.gi_spp)} spp</figcaption></figure></div>"
        f'<p class="note">Same tone mapping for both: exposure {fmt(exposure)} stops, {fmt(tonemap)}.</p>'
        + _figure(heat, "relMSE error map")
        + "<h2>Convergence against patch count</h2>"
        + _figure(patches_chart, "relMSE against patches")
        + ladder
        + f"<h2>Convergence against shots ({fmt(result.shot_patches)} patches)</h2>"
        '<p class="note">The progressive solver stopped after k shots (each shot: the patch with the largest '
        "unshot power shoots through its hemicube); the unshot fraction is the solver's own history.</p>"
        + _figure(shots_chart, "relMSE against shots")
        + shot_table
        + "<h2>The cost split</h2>"
        + costs
        + '<p>Data: <a href="global_models.json">global_models.json</a>.</p>'
    )
    path = out / PAGE
    write_text(path, page("Global models: radiosity vs path tracing", body, "style.css"))
    return path


def build_global_models_page(scene: Any, config: ReportConfig, references: Any, out: Path) -> Path:
    """Analyse ``scene`` (resized as the report draws it) from the report's reference cache and
    write the page into ``out``."""
    return write_global_models_page(analyse_global_models(scene, config, references), out, config.tonemap)


def global_models_job(jobs: Sequence[Any]) -> tuple[Any, Any] | None:
    """The job whose scene the page draws and its scene as loaded (not resized): the Cornell box
    when it is among ``jobs``, else the first scene whose study asks for radiosity; None when
    there is none."""
    candidates = []
    for job in jobs:
        try:
            scene = load_scene(job.path)
        except Exception:  # a broken scene is reported on its own page
            continue
        if study_of(scene).radiosity:
            candidates.append((job.name != DEFAULT_SCENE, job, scene))
    if not candidates:
        return None
    _, job, scene = min(candidates, key=lambda c: c[0])
    return job, scene


def report_global_models(
    jobs: Sequence[Any],
    config: ReportConfig,
    out: Path,
    references: Any,
    analysed: GlobalModels | None = None,
) -> Path | None:
    """The report's call: build the page for the scene of :func:`global_models_job` (None when
    there is none). ``analysed``: its analysis computed elsewhere (a distributed run's task),
    used when it is of that scene. A failure is printed and leaves the page out; the scenes'
    pages are written either way."""
    chosen = global_models_job(jobs)
    if chosen is None:
        return None
    scene = chosen[1]
    try:
        if analysed is not None and analysed.scene == scene.name:
            return write_global_models_page(analysed, Path(out), config.tonemap)
        return build_global_models_page(resized_scene(scene, config.size), config, references, Path(out))
    except Exception as error:  # the page is an extra: the report goes on without it
        print(f"localillum report: global models page for {scene.name} failed: {error!r}", file=sys.stderr)
        return None
