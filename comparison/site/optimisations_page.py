"""The "Lighting optimisations" page: one table per measured size (optimisation, the lecture's claim
quoted, measured speed-up, measured error, verdict) with the image pair (without | with) of each."""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

from localillum.imageio import write_png_preview

from ..optimisations import JND_DELTA_E2000, OptimisationStudy
from ..results import write_json, write_text
from .markup import fmt, html_table, page, stylesheet

__all__ = ["PAGE", "write_optimisations_page"]

#: The page's file name under the report folder (the index links it when present).
PAGE = "optimisations.html"


def write_optimisations_page(studies: Sequence[OptimisationStudy], out: Path) -> Path:
    """Write ``out/optimisations.html``, ``optimisations.json`` and the image pairs under
    ``out/optimisations/``; returns the page's path."""
    out = Path(out)
    images = out / "optimisations"
    images.mkdir(parents=True, exist_ok=True)
    write_text(out / "style.css", stylesheet())
    write_json(out / "optimisations.json", [s.to_json() for s in studies])
    sections = []
    for study in studies:
        tag = f"{study.width}x{study.height}"
        rows = []
        for r in study.rows:
            without, with_ = study.images[r.key]
            files = []
            for label, image in (("without", without), ("with", with_)):
                name = f"{tag}_{r.key}_{label}.png"
                write_png_preview(images / name, image)
                files.append(f'<img class="thumb" src="optimisations/{name}" alt="{label}">')
            error = (
                f"relMSE {fmt(r.relmse)}, max |d| {fmt(r.max_abs)}, dE00 {fmt(r.delta_e2000, 3)}, "
                f"FLIP {fmt(r.flip, 3)}"
            )
            if r.highlight_shift_px is not None:
                error += f", highlight shift {r.highlight_shift_px:.1f} px"
            if r.gi_relmse_without is not None:
                error += f"; vs GI relMSE {fmt(r.gi_relmse_without)} &rarr; {fmt(r.gi_relmse_with)}"
            stage = f" ({r.stage} {r.stage_without:.3f} &rarr; {r.stage_with:.3f} s)"
            rows.append(
                [
                    r.number,
                    html.escape(r.key),
                    f"&ldquo;{html.escape(r.claim)}&rdquo;",
                    f"{r.speedup:.2f}&times;{stage}",
                    error,
                    html.escape(r.verdict),
                    " ".join(files),
                ]
            )
        costs = ", ".join(f"{n}: {t:.3f} s" for n, t in study.light_cost)
        sections.append(
            f"<h2>{html.escape(study.scene)} {tag}, {study.triangles} triangles</h2>"
            + html_table(
                [
                    "#",
                    "optimisation",
                    "the lecture's claim",
                    "speed-up (stage)",
                    "error vs unoptimised raster",
                    "verdict",
                    "without | with",
                ],
                rows,
                left=3,
            )
            + f"<p>Seconds per frame by number of lights: {costs}.</p>"
        )
    body = (
        "<h1>Lighting optimisations</h1><p>The lecture's &ldquo;Lighting Optimization 1-8&rdquo; "
        "(after Moeller-Haines), each rendered against the same configuration without it, in the same "
        "run, best of the repeats; optimisation 8 per frame over a camera path, its precomputation "
        f"included. A difference counts as noticeable above a mean CIEDE2000 of {JND_DELTA_E2000:g} "
        "(about one just-noticeable difference: Sharma, Wu &amp; Dalal 2005). Timings come from a "
        "shared, loaded machine: compare the ratios, not the seconds. Data: "
        '<a href="optimisations.json">optimisations.json</a>.</p>' + "".join(sections)
    )
    path = out / PAGE
    write_text(path, page("Lighting optimisations", body, "style.css"))
    return path
