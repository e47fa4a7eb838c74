"""The "Lighting optimisations" page: per measured size, one row per optimisation (the lecture's
claim quoted, the speed-up with its interval, the image error, the verdict) and the image pair
(without | with) of each; written by ``./run report`` (comparison.report.studies) and by
``benchmarks/bench_optimisations.py``."""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

from localillum.imageio import write_png_preview

from ..course.optimisations import JND_DELTA_E2000, OptimisationRow, OptimisationStudy
from ..course.speedup import SAME_SPEED
from ..results.files import write_json, write_text
from .markup import fmt, html_table, page, stylesheet

__all__ = ["PAGE", "speed_cell", "write_optimisations_page"]

#: The page's file name under the report folder (the index links it when present).
PAGE = "optimisations.html"


def speed_cell(row: OptimisationRow) -> str:
    """The speed-up of the stages the optimisation acts on, its interval and the stopping reason;
    the frame's speed-up from the same pairs beside it."""
    s = row.speed
    direction = s.direction
    word = {"faster": '<span class="ok">faster</span>', "slower": '<span class="failed">slower</span>'}.get(
        direction, html.escape(direction)
    )
    stage = ""
    if s.stage_without is not None and s.stage_with is not None:
        stage = (
            f"{html.escape(str(s.stage))} {1e3 * s.stage_without:.3g} &rarr; {1e3 * s.stage_with:.3g} ms: "
        )
    frame = ""
    if s.frame_speedup is not None:
        frame = (
            f"<br>frame {s.frame_speedup:.3g}&times; [{s.frame_low:.3g}, {s.frame_high:.3g}] "
            f"({1e3 * s.seconds_without:.3g} &rarr; {1e3 * s.seconds_with:.3g} ms)"
        )
    return (
        f"{word}: {stage}<b>{s.speedup:.3g}&times;</b> [{s.low:.3g}, {s.high:.3g}] "
        f'<span class="note">(&plusmn;{s.k:g} se, {s.pairs} pairs, {html.escape(s.stopped)})</span>{frame}'
    )


def _error_cell(r: OptimisationRow) -> str:
    error = f"relMSE {fmt(r.relmse)}, max |d| {fmt(r.max_abs)}, dE00 {fmt(r.delta_e2000, 3)}, FLIP {fmt(r.flip, 3)}"
    if r.highlight_shift_px is not None:
        error += f", highlight shift {r.highlight_shift_px:.1f} px"
    if r.gi_relmse_without is not None:
        error += f"; vs GI relMSE {fmt(r.gi_relmse_without)} &rarr; {fmt(r.gi_relmse_with)}"
    return error


def write_optimisations_page(
    studies: Sequence[OptimisationStudy], out: Path, css: str = "style.css", claims_link: str | None = None
) -> Path:
    """Write ``out/optimisations.html``, ``optimisations.json`` and the image pairs under
    ``out/optimisations/``; returns the page's path. claims_link: where the lecture's topics are
    (the report's topic pages), or None."""
    out = Path(out)
    images = out / "optimisations"
    images.mkdir(parents=True, exist_ok=True)
    if css == "style.css":
        write_text(out / "style.css", stylesheet())
    write_json(out / "optimisations.json", [s.to_json() for s in studies])
    sections = []
    for study in studies:
        tag = f"{study.width}x{study.height}"
        rows, pairs = [], []
        for r in study.rows:
            without, with_ = study.images[r.key]
            files = []
            for label, image in (("without", without), ("with", with_)):
                name = f"{tag}_{r.key}_{label}.png"
                write_png_preview(images / name, image, tonemap="reinhard")
                files.append(
                    f'<figure><img class="ab" src="optimisations/{name}" alt="{label}">'
                    f"<figcaption>{label}</figcaption></figure>"
                )
            rows.append(
                [
                    f'<a href="#opt-{html.escape(r.key)}">{r.number}</a>',
                    f"&ldquo;{html.escape(r.claim)}&rdquo;",
                    speed_cell(r),
                    _error_cell(r),
                    html.escape(r.verdict),
                ]
            )
            pairs.append(
                f'<h3 id="opt-{html.escape(r.key)}">{r.number}. {html.escape(r.key)}</h3>'
                f'<div class="strip">{"".join(files)}</div>'
            )
        sections.append(
            f"<h2>{html.escape(study.scene)} {tag}, {study.triangles} triangles</h2>"
            + html_table(
                ["#", "the lecture's claim", "speed-up [interval]", "error vs unoptimised frame", "verdict"],
                rows,
                left=2,
            )
            + "<details><summary>The image pairs (without | with)</summary>"
            + "".join(pairs)
            + "</details>"
        )
    topics = (
        f' The lecture\'s topics: <a href="{html.escape(claims_link)}">topic pages</a>.'
        if claims_link
        else ""
    )
    body = (
        "<h1>Lighting optimisations</h1><p>The lecture's &ldquo;Lighting Optimization 1-8&rdquo; "
        "(after Moeller-Haines), each rendered against the same configuration without it, in the same "
        "run. Timing: interleaved pairs (one frame without, one with, the order alternating), added "
        "until the speed-up's interval (&plusmn;3 standard errors of the median log ratio) excludes 1 "
        "or the cap. The verdict is that of the stages the optimisation acts on (the lighting is the "
        "shading stage: its effect is not diluted by the rest of the frame); the frame's speed-up from "
        "the same pairs is shown below it; at the cap the page says &ldquo;no measurable difference&rdquo;. "
        f"A speed-up within {100 * SAME_SPEED:g} % of 1 is &ldquo;no difference of {100 * SAME_SPEED:g} % or "
        "more&rdquo; even where its interval excludes 1: the interval holds one run's noise, and two "
        "consecutive runs on this machine moved a speed-up by up to 4.8 %. Optimisation 8 "
        "per frame over a camera path, its precomputation spread over the frames. A difference counts "
        f"as noticeable above a mean CIEDE2000 of {JND_DELTA_E2000:g} (about one just-noticeable "
        "difference: Sharma, Wu &amp; Dalal 2005). Timings come from a shared machine: compare the "
        f'ratios, not the seconds. Data: <a href="optimisations.json">optimisations.json</a>.{topics}</p>'
        + "".join(sections)
    )
    path = out / PAGE
    write_text(path, page("Lighting optimisations", body, css))
    return path
