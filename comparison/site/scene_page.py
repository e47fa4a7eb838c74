"""The page of one scene: images, error maps, the gap, speed vs accuracy, metrics, artefact
measures, notes and settings, rendered from its :class:`comparison.results.scene.SceneResult`."""

from __future__ import annotations

import html
import json
from pathlib import Path

from ..results.files import write_text
from ..results.layout import SCENE_MEASURE_SWEEPS, STABILITY_DIR, anchor
from ..results.scene import SceneResult
from .cause_notes import cause_notes, share_cell
from .cost_table import cost_table, engine_paragraph, topic_clause
from .import_notes import import_paragraph
from .markup import figure, fmt, fmt_seconds, html_table, image, json_block, link, page, pct
from .sweep_notes import budget_notes, refinement_notes, timing_notes
from .topic_box import topic_box
from .viewer_block import read_manifest, viewer_section

__all__ = ["CHAIN_ORDER", "in_chain_order", "write_scene_page"]

CHAIN_ORDER = ("empirical", "fine_phong", "physical", "unshadowed", "raster_shadowed", "direct", "gi")


def in_chain_order(mapping: dict) -> list:
    """(name, value) pairs in the order of the gap chain (JSON files store keys sorted)."""
    known = [(k, mapping[k]) for k in CHAIN_ORDER if k in mapping]
    return known + [(k, v) for k, v in mapping.items() if k not in CHAIN_ORDER]


def _image_class(result: dict) -> str:
    """The chain images' class: "px", and "wide" (shown 512 px wide) for a wide image (the
    highlight scenes: at least twice as wide as high)."""
    width, height = (result.get("size") or [1, 1])[:2]
    return "px wide" if width >= 2 * height else "px"


def _images_section(result: dict) -> str:
    items = []
    css = _image_class(result)
    for name, record in in_chain_order(result.get("images", {})):
        caption = [html.escape(record["label"])]
        if name == "raster_shadowed":
            # a constructed image: I3 - (I2 - I2s), no render of its own to time
            negative = record.get("negative_fraction")
            caption.append(
                "constructed, not rendered: no time of its own"
                + (
                    f"; {pct(negative)} of its pixels are negative (not radiance), shown magenta"
                    if negative
                    else ""
                )
            )
        elif "spp" in record:
            caption.append(
                f"{record['spp']} spp, {fmt(record.get('seconds'), 3)} s"
                f"{' (cache)' if record.get('cache_hit') else ''}"
            )
        elif record.get("seconds") is not None:
            caption.append(f"{fmt(record['seconds'] * 1e3, 3)} ms")
        items.append(
            f"<figure>{image(record['png'], name, css)}"
            f"<figcaption>{'<br>'.join(caption)}</figcaption></figure>"
        )
    ambient = result.get("ambient") or {}
    items.append(
        f'<figure><img class="{css}" src="img_best_ambient.png" alt="best ambient">'
        f"<figcaption>I2 without ambient + best I_a = {fmt(ambient.get('best_ambient'), 3)}"
        f"</figcaption></figure>"
    )
    return (
        '<h2>The images of the gap chain, with their render times</h2><p class="note">Tone mapping: linear radiance &times; 2^exposure, '
        f"exposure {fmt(result.get('exposure'))} stops (the GI reference's 99th luminance "
        f"percentile to 0.9), then {html.escape(str(result.get('tonemap')))} per channel and the "
        "sRGB curve; every image on this page uses the same mapping. Shown enlarged, pixelated.</p>"
        f'<div class="strip">{"".join(items)}</div>'
    )


def _radiosity_paragraph(comparison: dict | None) -> str:
    """The radiosity image against GI beside the chain (``comparison.gap.radiosity``), if any."""
    if not comparison:
        return ""
    return (
        "<h3>Beside the chain: the judged configuration with radiosity</h3>"
        f"<p>{fmt(comparison['label'])}: relMSE {fmt(comparison['relmse'])} against GI "
        f"(I0: {fmt(comparison['total_relmse'])}), {pct(comparison['gap_recovered'])} of the gap closed; "
        f"it recovers {pct(comparison['indirect_recovered'])} of the indirect cause (its error along "
        f"e_ind = I4 &minus; I5: {fmt(comparison['indirect_residual'])} against the chain's share "
        f"{fmt(comparison['indirect_share'])}). Precomputation "
        f"{fmt_seconds(comparison['precompute_seconds'])} once, then "
        f"{fmt_seconds(comparison['frame_seconds'])} per frame. Not a link of the chain: the steps "
        "above and their telescoping are unchanged.</p>"
    )


def _gap_section(result: dict) -> str:
    gap = result["gap"]
    rows = []
    for s in gap["steps"]:
        rows.append(
            [
                html.escape(s["label"]),
                f"{s['source']} &rarr; {s['target']}",
                fmt(s["mean_signed"]),
                fmt(s["relmse_share"]),
                share_cell(s),
                fmt(s["standalone_relmse"]),
                fmt(s["noise_relmse"]),
            ]
        )
    rows.append(
        [
            "<b>total</b> (empirical vs GI" + (" of the original XML)" if gap.get("import") else ")"),
            "I0 &rarr; I6" if gap.get("import") else "I0 &rarr; I5",
            fmt(gap["total_mean_signed"]),
            fmt(gap["total_relmse"]),
            "100%",
            fmt(gap["total_relmse"]),
            fmt(gap["noise_bias_relmse"]),
        ]
    )
    table = html_table(
        [
            "cause",
            "images",
            "mean signed e_k",
            "relMSE share c_k",
            "fraction",
            "stand-alone relMSE",
            "noise part",
        ],
        rows,
        left=2,
    )
    closure = (
        f"Closure: |&Sigma;c_k &minus; total| = {fmt(gap['closure_relmse'])}, "
        f"|&Sigma;mean e_k &minus; mean e| = {fmt(gap['closure_mean_signed'])}, "
        f"max pixel |&Sigma;e_k &minus; e| = {fmt(gap['closure_pixels'])}; "
        f"adds up within relative tolerance {fmt(gap['tolerance'])}: "
        f"<b>{'yes' if gap['adds_up'] else 'NO'}</b>."
    )
    explain = (
        '<p class="note">Chain I0 (chosen empirical) &rarr; I1 (Phong shading, fine '
        "tessellation) &rarr; I2 (physical BRDF) &rarr; I3 (unshadowed Mitsuba reference) "
        "&rarr; I3' (I3 darkened by what the raster's shadow maps take from I2: I3 &minus; (I2 &minus; "
        "I2s)) &rarr; I4 (direct with shadows) &rarr; I5 (GI); the two shadow steps split "
        "the reference's shadows into what the raster's shadows recover and the residual "
        "(aliasing, bias, penumbra). e_k = I_k &minus; I_(k+1) sums to "
        "e = I0 &minus; I5 exactly; c_k = mean(w e_k e), w = 1/(I5&sup2; + 0.01), sums to "
        "relMSE(I5, I0) exactly (negative: the cause cancels part of another's error). "
        "Each cause is measured with the causes before it removed. Noise part: expected Monte "
        "Carlo part of the stand-alone relMSE; the total's noise bias sits in the last share.</p>"
    )
    ambient_rows = []
    for fit in (result.get("ambient"), result.get("ambient_shadowed")):
        if fit:
            ambient_rows.append(
                [
                    html.escape(fit["base"]),
                    fmt(fit["scene_ambient"]),
                    fmt(fit["best_ambient"]),
                    ", ".join(fmt(a, 3) for a in fit["best_ambient_rgb"]),
                    fmt(fit["relmse_without"]),
                    fmt(fit["relmse_scene"]),
                    fmt(fit["relmse_best"]),
                    fmt(fit["relmse_best_rgb"]),
                    pct(fit["recovered"]),
                    pct(fit["recovered_rgb"]),
                ]
            )
    ambient = html_table(
        [
            "base image",
            "scene I_a",
            "best I_a",
            "best I_a (RGB)",
            "relMSE no ambient",
            "relMSE scene I_a",
            "relMSE best I_a",
            "relMSE best RGB",
            "recovered",
            "recovered (RGB)",
        ],
        ambient_rows,
    )
    return (
        "<h2>The gap, split into its causes</h2>"
        + figure(result["figures"].get("gap"), "gap chart")
        + explain
        + table
        + f'<p class="note">{closure}</p>'
        + cause_notes(gap)
        + _radiosity_paragraph(gap.get("radiosity"))
        + import_paragraph(gap.get("import"))
        + '<h3>The ambient term</h3><p class="note">Best grey ambient I_a &ge; 0 for I_a k_a added '
        "to the base image, least squares in the relMSE weights against the GI reference, and the "
        "error that remains with it. The fit sees the reference itself: it is the best any constant "
        "ambient term could do (an oracle), not a value a renderer could choose without one.</p>" + ambient
    )


def _sweep_section(result: dict) -> str:
    sweep = result["sweep"]
    points = sweep["points"]
    front = set(sweep["front"])
    order = sorted(range(len(points)), key=lambda i: points[i]["seconds"])
    metric_names = sorted({k for p in points for k in p.get("metrics", {})})

    topic = sweep.get("topic_budget")
    in_budget = None if sweep.get("in_budget") is None else set(sweep["in_budget"])

    def table(indices, detail=False):
        return cost_table(
            points, indices, sweep["budget"], front, sweep["pick"], metric_names, detail, in_budget, topic
        )

    shown = [i for i in order if i in front or i == sweep["pick"]]
    cross = sweep.get("crossover") or {}
    if sweep["pick"] is None:
        pick = "none meets the budget"
    else:
        chosen = points[sweep["pick"]]
        engine = (chosen.get("costs") or {}).get("engine") or chosen["renderer"]
        pick = (
            f"<b>{html.escape(chosen['label'])}</b> ({chosen['renderer']}, {fmt_seconds(chosen['seconds'])} "
            f"per frame on {html.escape(str(engine))}, relMSE {fmt(chosen['relmse'])})"
        )
    floor = cross.get("reference_seconds_for_floor")
    extra = (
        ""
        if floor is None
        else (
            f" The GI reference needs about {fmt_seconds(floor)} to reach the "
            f"rasterizer's best relMSE ({fmt(cross.get('rasterizer_floor'))})."
        )
    )
    return (
        "<h2>Speed vs accuracy</h2>"
        + figure(result["figures"].get("sweep"), "speed vs accuracy")
        + f"<p>Error budget relMSE &le; {fmt(sweep['budget'])}{topic_clause(topic)}: the cheapest "
        "configuration that meets it "
        f"(&ldquo;model no more than the scene needs&rdquo;) is {pick}.</p>"
        + f"<p>{html.escape(cross.get('statement', ''))}{extra}</p>"
        + engine_paragraph(sweep)
        + f'<p class="note">Times: median of the timed repeats after a warm-up, in the same run. '
        f"Errors (of the NumPy raster's image, or of Mitsuba's) against the converged GI reference, "
        f"whose own noise is relMSE {fmt(sweep.get('noise_floor_relmse'))}. Secondary metrics "
        "(HDR-FLIP, CIEDE2000) and the ~1080p costs are computed for the Pareto front, the budget "
        "pick and each renderer's most accurate point.</p>"
        + budget_notes(result)
        + refinement_notes(result)
        + timing_notes(result)
        + "<h3>Pareto front and budget pick</h3>"
        + table(shown)
        + f"<details><summary>All {len(points)} configurations (NumPy and GL frames, gate, "
        "precomputation)</summary>" + table(order, detail=True) + "</details>"
    )


def _metrics_section(result: dict) -> str:
    metrics = result.get("metrics", {})
    names = ["relmse", "mse", "psnr", "ssim", "delta_e2000", "flip_hdr", "flip_ldr"]
    rows = [
        [html.escape(result["images"].get(image, {}).get("label", image)), *[fmt(row.get(n)) for n in names]]
        for image, row in in_chain_order(metrics)
    ]
    return (
        '<h2>Metrics against the GI reference</h2><p class="note">relMSE = mean((t&minus;r)&sup2;/'
        "(r&sup2;+0.01)); PSNR peak 1.0 on linear values (inf for identical images); SSIM, "
        "CIEDE2000 and LDR-FLIP on the display images (Reinhard, exposure 0); HDR-FLIP on linear "
        "values (comparison.measures.metrics).</p>"
        + html_table(
            ["image", "relMSE", "MSE", "PSNR dB", "SSIM", "&Delta;E00", "HDR-FLIP", "LDR-FLIP"], rows
        )
    )


def _maps_section(result: dict) -> str:
    figures = result.get("figures", {})
    return (
        "<h2>Error maps</h2>"
        + figure(figures.get("heatmaps"), "error heat maps")
        + figure(figures.get("steps"), "signed error per cause")
    )


def _artefacts_section(result: dict) -> str:
    art = result.get("artefacts")
    if not art:
        return ""
    parts = ["<h2>Artefact measures and stability</h2>"]
    for measure in art.get("measures", []):
        parts.append(f"<h3>{html.escape(measure.get('title', measure.get('name', '')))}</h3>")
        sweeps = SCENE_MEASURE_SWEEPS.get(measure.get("name"), ())
        if sweeps:
            links = ", ".join(link(f"../{STABILITY_DIR}/index.html#{anchor(n)}", n) for n in sweeps)
            parts.append(
                f'<p class="note">The controlled sweep with its checks and bounds: {links} '
                "on the Stability page.</p>"
            )
        if measure.get("failed"):
            parts.append(
                f'<p class="failed">measure failed: {html.escape(measure["failed"])}</p>'
                f"<details><summary>traceback</summary><pre>{html.escape(measure.get('traceback', ''))}"
                "</pre></details>"
            )
        for note in measure.get("notes", []):
            parts.append(f'<p class="note">{html.escape(note)}</p>')
        if measure.get("method"):
            parts.append(f'<p class="note">{html.escape(measure["method"])}</p>')
        if measure.get("figure"):
            parts.append(figure(measure["figure"], measure.get("name", "artefact")))
        if measure.get("images"):
            shots = [(html.escape(i["png"]), html.escape(i["label"])) for i in measure["images"]]
            parts.append(
                '<div class="strip">'
                + "".join(
                    f'<figure><img class="px" src="{png}" alt="{label}"><figcaption>{label}</figcaption>'
                    "</figure>"
                    for png, label in shots
                )
                + "</div>"
            )
        if measure.get("table"):
            table = measure["table"]
            parts.append(
                html_table(
                    [html.escape(str(h)) for h in table["columns"]],
                    [[fmt(c) for c in row] for row in table["rows"]],
                )
            )
        if measure.get("headline"):
            parts.append(f"<p>{html.escape(measure['headline'])}</p>")
    for note in art.get("notes", []):
        parts.append(f'<p class="note">{html.escape(note)}</p>')
    return "".join(parts)


def _mapping_table(result: dict) -> str:
    """The reference translation record: one row per distinct entry, with the rungs reporting it."""
    rows: dict = {}
    for name, record in in_chain_order(result.get("images", {})):
        for item, status, note in record.get("mapping", []):
            rows.setdefault((item, status, note), []).append(name)
    if not rows:
        return "<p>nothing reported</p>"
    ordered = sorted(rows.items(), key=lambda kv: (kv[0][1] == "exact", kv[0][0]))
    return html_table(
        ["item", "status", "how / why", "rungs"],
        [
            [
                html.escape(item),
                f"<b>{html.escape(status)}</b>" if status != "exact" else status,
                html.escape(note),
                ", ".join(names),
            ]
            for (item, status, note), names in ordered
        ],
        left=4,
    )


def _import_table(result: dict) -> str:
    """The import record of a scene imported from a Mitsuba XML (``reference.xmlimport``), if any."""
    entries = result.get("import_mapping")
    if not entries:
        return ""
    return (
        f"<h3>Imported from {html.escape(str(result.get('import_source')))}: what the local scene "
        "represents exactly, approximates or drops (reference.xmlimport)</h3>"
        + html_table(
            ["item", "status", "how / measured size"],
            [
                [
                    html.escape(item),
                    f"<b>{html.escape(status)}</b>" if status != "exact" else status,
                    html.escape(note),
                ]
                for item, status, note in entries
            ],
            left=3,
        )
    )


def _settings_section(result: dict) -> str:
    notes = list(result.get("notes", []))
    note_html = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
    timings = result.get("timings", {})
    timing_rows = [[html.escape(k), fmt(v, 3)] for k, v in timings.items()]
    return (
        "<h2>Notes</h2>"
        + (f"<ul>{note_html}</ul>" if note_html else "<p>none</p>")
        + "<h3>What the physical side represents exactly, approximates or leaves out "
        "(reference.translate)</h3>"
        + _mapping_table(result)
        + _import_table(result)
        + "<h2>Settings, versions, timings</h2>"
        + f"<p>Image size {fmt(result.get('size', [None])[0])} &times; {fmt((result.get('size') or [None, None])[1])} px; "
        f"triangles {html.escape(json.dumps(result.get('triangles', {})))}; scene hash "
        f"<code>{html.escape(str(result.get('scene_hash')))}</code>; inputs hash "
        f"<code>{html.escape(str(result.get('inputs_hash')))}</code>.</p>"
        + "<h3>Stage timings (s, this run)</h3>"
        + html_table(["stage", "s"], timing_rows)
        + "".join(
            f"<details><summary>{title} (raw JSON)</summary>{json_block(result.get(key, {}))}</details>"
            for title, key in (
                ("Rasterizer settings", "settings"),
                ("Reference", "reference"),
                ("Report options", "config"),
                ("Versions", "versions"),
            )
        )
    )


def noise_line(result: dict) -> str:
    """The reference's noise against the page's errors. Red "reference not converged" only when
    its noise does not resolve the page's headline (the judged image's relMSE): a reference that
    resolves the headline but not the page's smallest error (a near-perfect configuration of the
    sweep) says so in a note, with both numbers."""
    noise = result.get("reference_noise") or {}
    if not noise:
        return ""
    statement = html.escape(str(noise.get("statement")))
    if noise.get("converged"):
        return f'<p class="note" id="reference-noise">{statement}</p>'
    level, fraction = noise.get("level"), noise.get("fraction") or 0.1
    headline = (result.get("headline") or {}).get("total_relmse")
    if (
        isinstance(level, (int, float))
        and isinstance(headline, (int, float))
        and level <= fraction * headline
    ):
        return (
            f'<p class="note caveat" id="reference-noise">The GI reference resolves this page\'s headline: its '
            f"noise adds relMSE {fmt(level, 3)}, under {fmt(fraction)} &times; the judged image's "
            f"{fmt(headline)}. It does not resolve the smallest error the page reports "
            f"({fmt(noise.get('smallest'), 3)}): errors below {fmt(level / fraction, 2)} are noise here. "
            f"{statement}</p>"
        )
    return f'<p class="failed" id="reference-noise"><b>Reference not converged.</b> {statement}</p>'


def collapsed(section: str) -> str:
    """A page section behind a click: its first <h2> becomes the <summary> of a closed
    <details> (the first screens of a page hold the images, the claims and the viewer)."""
    if not section:
        return ""
    start = section.find("<h2")
    end = section.find("</h2>")
    if start < 0 or end < 0:
        return f'<details class="section"><summary>more</summary>{section}</details>'
    end += len("</h2>")
    return (
        f'<details class="section"><summary>{section[start:end]}</summary>'
        f"{section[:start]}{section[end:]}</details>"
    )


def write_scene_page(scene_dir: Path, scene_result: SceneResult) -> Path:
    """Write ``scene_dir``/index.html for one scene (ok or failed)."""
    # The sections read the results as stored in results.json (the page shows that file's values).
    result = scene_result.to_json()
    name = result["scene"]
    head = [f'<p><a href="../index.html">&larr; all scenes</a></p><h1>{html.escape(name)}</h1>']
    if result.get("source"):
        head.append(f'<p class="note">Scene file: <code>{html.escape(result["source"])}</code></p>')
    if result.get("description"):
        head.append(f"<p>{html.escape(result['description'])}</p>")
    head.append('<p>Machine-readable: <a href="results.json">results.json</a></p>')
    head.append(topic_box(result))
    head.append(noise_line(result))
    if result.get("status") != "ok":
        body = "".join(head) + (
            f'<p class="failed">FAILED: {html.escape(str(result.get("error")))}</p>'
            f"<h2>Traceback</h2><pre>{html.escape(str(result.get('traceback', '')))}</pre>"
            "<h2>Versions</h2>" + json_block(result.get("versions", {}))
        )
    else:
        viewer = viewer_section(
            read_manifest(scene_dir),
            float(result.get("exposure") or 0.0),
            size=tuple(result.get("size") or (0, 0)),
        )
        body = (
            "".join(head)
            + viewer
            + "".join(
                collapsed(section(result))
                for section in (
                    _images_section,
                    _maps_section,
                    _gap_section,
                    _sweep_section,
                    _metrics_section,
                    _artefacts_section,
                    _settings_section,
                )
            )
        )
    return write_text(
        Path(scene_dir) / "index.html", page(f"localillum report: {name}", body, "../style.css")
    )
