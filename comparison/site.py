"""The static report site: index page, one page per scene, index.json / index.csv.

Pages are plain HTML5 with one shared ``style.css`` and relative links only (no scripts, no
external resources), built from the JSON-able results dicts, so a page can be regenerated from a
``results.json`` alone. Every file is written atomically.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

from .results import to_jsonable, write_csv, write_json, write_text

__all__ = ["write_scene_page", "write_index", "write_stability_page", "stability_rows", "INDEX_COLUMNS",
           "STABILITY_COLUMNS", "fmt"]

STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1300px; padding: 0 1em;
       color: #222; background: #fff; line-height: 1.4; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; vertical-align: top; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
tr.front td { background: #fff6e0; } tr.pick td { background: #dff3ef; font-weight: bold; }
span.thumbs { white-space: nowrap; display: inline-block; }
.strip { display: flex; flex-wrap: wrap; gap: 10px; }
figure { margin: 0; } figcaption { font-size: 0.75em; max-width: 200px; }
img.px { width: 200px; image-rendering: pixelated; border: 1px solid #ccc; }
img.thumb { width: 72px; image-rendering: pixelated; border: 1px solid #ccc; }
td.thumbs { white-space: nowrap; }
img.chart { max-width: 100%; border: 1px solid #eee; }
.failed { color: #b00020; font-weight: bold; } .ok { color: #1b7f3b; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.8em; }
.note { font-size: 0.85em; color: #444; }
"""

INDEX_COLUMNS = [
    "scene", "status", "skipped", "width", "height", "total_relmse", "fraction_interpolation",
    "fraction_brdf", "fraction_mapping", "fraction_shadows", "fraction_indirect", "best_ambient",
    "ambient_recovered", "budget", "pick", "pick_renderer", "pick_seconds", "crossover_relmse",
    "rasterizer_floor_relmse", "seconds", "error",
]


#: Columns of stability.csv (one row per stability sweep; see :func:`stability_rows`).
STABILITY_COLUMNS = ["sweep", "side", "title", "status", "checks", "failed_checks", "trustworthy_spp",
                     "max_spp", "seconds", "error"]


def fmt(value, digits: int = 4) -> str:
    """A number for a table: 4 significant digits, "inf" for infinity, an en dash for None."""
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, str):
        return html.escape(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if math.isnan(value):
            return "nan"
        if value == 0:
            return "0"
        return f"{value:.{digits}g}"
    return html.escape(str(value))


def fmt_seconds(seconds) -> str:
    """A duration: ms below one second, s above."""
    if not isinstance(seconds, (int, float)) or isinstance(seconds, bool):
        return "&ndash;"
    return f"{seconds * 1e3:.3g} ms" if seconds < 1 else f"{seconds:.3g} s"


def _pct(value) -> str:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return "&ndash;"
    text = f"{100 * value:.1f}%"
    return "0.0%" if text == "-0.0%" else text


def _page(title: str, body: str, css: str) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><link rel=\"stylesheet\" href=\"{css}\"></head>\n"
            f"<body>\n{body}\n</body></html>\n")


def _table(headers: list[str], rows: list[list[str]], classes: list[str] | None = None,
           left: int | tuple[int, ...] = 1) -> str:
    """An HTML table; text columns (the first ``left`` ones, or those indices) align left."""
    text = set(range(left)) if isinstance(left, int) else set(left)
    head = "".join(f"<th class=\"l\">{h}</th>" if i in text else f"<th>{h}</th>" for i, h in enumerate(headers))
    body = []
    for r, row in enumerate(rows):
        css = f" class=\"{classes[r]}\"" if classes and classes[r] else ""
        cells = "".join(f"<td class=\"l\">{c}</td>" if i in text else f"<td>{c}</td>" for i, c in enumerate(row))
        body.append(f"<tr{css}>{cells}</tr>")
    return f"<table><tr>{head}</tr>\n" + "\n".join(body) + "</table>"


def _figure(files: dict | None, alt: str) -> str:
    if not files:
        return ""
    return (f"<p><img class=\"chart\" src=\"{files['png']}\" alt=\"{html.escape(alt)}\"><br>"
            f"<a href=\"{files['svg']}\">SVG</a> &middot; <a href=\"{files['png']}\">PNG</a></p>")


def _json_block(value) -> str:
    return f"<pre>{html.escape(json.dumps(to_jsonable(value), indent=1, sort_keys=True))}</pre>"


# ----------------------------------------------------------------------------------------------
# scene page


CHAIN_ORDER = ("empirical", "fine_phong", "physical", "unshadowed", "direct", "gi")


def _in_chain_order(mapping: dict) -> list:
    """(name, value) pairs in the order of the gap chain (JSON files store keys sorted)."""
    known = [(k, mapping[k]) for k in CHAIN_ORDER if k in mapping]
    return known + [(k, v) for k, v in mapping.items() if k not in CHAIN_ORDER]


def _images_section(result: dict) -> str:
    items = []
    for name, record in _in_chain_order(result.get("images", {})):
        caption = [html.escape(record["label"])]
        if "spp" in record:
            caption.append(f"{record['spp']} spp, {fmt(record.get('seconds'), 3)} s"
                           f"{' (cache)' if record.get('cache_hit') else ''}")
        elif record.get("seconds") is not None:
            caption.append(f"{fmt(record['seconds'] * 1e3, 3)} ms")
        items.append(f"<figure><img class=\"px\" src=\"{record['png']}\" alt=\"{html.escape(name)}\">"
                     f"<figcaption>{'<br>'.join(caption)}</figcaption></figure>")
    ambient = result.get("ambient") or {}
    items.append(f"<figure><img class=\"px\" src=\"img_best_ambient.png\" alt=\"best ambient\">"
                 f"<figcaption>I2 without ambient + best I_a = {fmt(ambient.get('best_ambient'), 3)}"
                 f"</figcaption></figure>")
    return ("<h2>Images</h2><p class=\"note\">Tone mapping: linear radiance &times; 2^exposure, "
            f"exposure {fmt(result.get('exposure'))} stops (the GI reference's 99th luminance "
            f"percentile to 0.9), then {html.escape(str(result.get('tonemap')))} per channel and the "
            "sRGB curve; every image on this page uses the same mapping. Shown enlarged, pixelated.</p>"
            f"<div class=\"strip\">{''.join(items)}</div>")


def _gap_section(result: dict) -> str:
    gap = result["gap"]
    rows = []
    for s in gap["steps"]:
        rows.append([html.escape(s["label"]), f"{s['source']} &rarr; {s['target']}", fmt(s["mean_signed"]),
                     fmt(s["relmse_share"]), _pct(s["fraction"]), fmt(s["standalone_relmse"]),
                     fmt(s["noise_relmse"])])
    rows.append(["<b>total</b> (empirical vs GI)", "I0 &rarr; I5", fmt(gap["total_mean_signed"]),
                 fmt(gap["total_relmse"]), "100%", fmt(gap["total_relmse"]), fmt(gap["noise_bias_relmse"])])
    table = _table(["cause", "images", "mean signed e_k", "relMSE share c_k", "fraction",
                    "stand-alone relMSE", "noise part"], rows, left=2)
    closure = (f"Closure: |&Sigma;c_k &minus; total| = {fmt(gap['closure_relmse'])}, "
               f"|&Sigma;mean e_k &minus; mean e| = {fmt(gap['closure_mean_signed'])}, "
               f"max pixel |&Sigma;e_k &minus; e| = {fmt(gap['closure_pixels'])}; "
               f"adds up within relative tolerance {fmt(gap['tolerance'])}: "
               f"<b>{'yes' if gap['adds_up'] else 'NO'}</b>.")
    explain = ("<p class=\"note\">Chain I0 (chosen empirical) &rarr; I1 (Phong shading, fine "
               "tessellation) &rarr; I2 (physical BRDF) &rarr; I3 (unshadowed Mitsuba reference) "
               "&rarr; I4 (direct with shadows) &rarr; I5 (GI). e_k = I_k &minus; I_(k+1) sums to "
               "e = I0 &minus; I5 exactly; c_k = mean(w e_k e), w = 1/(I5&sup2; + 0.01), sums to "
               "relMSE(I5, I0) exactly (negative: the cause cancels part of another's error). "
               "Each cause is measured with the causes before it removed. Noise part: expected Monte "
               "Carlo part of the stand-alone relMSE; the total's noise bias sits in the last share.</p>")
    ambient_rows = []
    for fit in (result.get("ambient"), result.get("ambient_shadowed")):
        if fit:
            ambient_rows.append([html.escape(fit["base"]), fmt(fit["scene_ambient"]), fmt(fit["best_ambient"]),
                                 ", ".join(fmt(a, 3) for a in fit["best_ambient_rgb"]),
                                 fmt(fit["relmse_without"]), fmt(fit["relmse_scene"]), fmt(fit["relmse_best"]),
                                 fmt(fit["relmse_best_rgb"]), _pct(fit["recovered"]), _pct(fit["recovered_rgb"])])
    ambient = _table(["base image", "scene I_a", "best I_a", "best I_a (RGB)", "relMSE no ambient",
                      "relMSE scene I_a", "relMSE best I_a", "relMSE best RGB", "recovered",
                      "recovered (RGB)"], ambient_rows)
    return ("<h2>The gap, split into its causes</h2>" + _figure(result["figures"].get("gap"), "gap chart")
            + explain + table + f"<p class=\"note\">{closure}</p>"
            + "<h3>The ambient term</h3><p class=\"note\">Best grey ambient I_a &ge; 0 for I_a k_a added "
            "to the base image, least squares in the relMSE weights against the GI reference, and the "
            "error that remains with it.</p>" + ambient)


def _sweep_section(result: dict) -> str:
    sweep = result["sweep"]
    points = sweep["points"]
    front = set(sweep["front"])
    order = sorted(range(len(points)), key=lambda i: points[i]["seconds"])
    metric_names = sorted({k for p in points for k in p.get("metrics", {})})
    def table(indices):
        rows, classes = [], []
        for i in indices:
            p = points[i]
            timing = p.get("timing") or {}
            rows.append([html.escape(p["label"]), p["renderer"], fmt(p["seconds"] * 1e3, 4),
                         str(len(timing.get("samples", []))), fmt(p["relmse"]),
                         *[fmt(p["metrics"].get(m)) for m in metric_names],
                         "yes" if p["relmse"] <= sweep["budget"] else "", "yes" if i in front else ""])
            classes.append("pick" if i == sweep["pick"] else ("front" if i in front else ""))
        return _table(["configuration", "renderer", "median ms", "repeats", "relMSE", *metric_names,
                       "in budget", "Pareto"], rows, classes, left=2)

    shown = [i for i in order if i in front or i == sweep["pick"]]
    cross = sweep.get("crossover") or {}
    if sweep["pick"] is None:
        pick = "none meets the budget"
    else:
        chosen = points[sweep["pick"]]
        pick = (f"<b>{html.escape(chosen['label'])}</b> ({chosen['renderer']}, {fmt_seconds(chosen['seconds'])}, "
                f"relMSE {fmt(chosen['relmse'])})")
    floor = cross.get("reference_seconds_for_floor")
    extra = "" if floor is None else (f" The GI reference needs about {fmt_seconds(floor)} to reach the "
                                      f"rasterizer's best relMSE ({fmt(cross.get('rasterizer_floor'))}).")
    return ("<h2>Speed vs accuracy</h2>" + _figure(result["figures"].get("sweep"), "speed vs accuracy")
            + f"<p>Error budget relMSE &le; {fmt(sweep['budget'])}: the cheapest configuration that meets it "
            f"(&ldquo;model no more than the scene needs&rdquo;) is {pick}.</p>"
            + f"<p>{html.escape(cross.get('statement', ''))}{extra}</p>"
            + f"<p class=\"note\">Times: median of the timed repeats after one warm-up call, in the same run, "
            f"from scene to image (rasterizer: tessellation included; reference: Mitsuba scene construction "
            f"included, rendered in 2 batches). Errors against the converged GI reference, whose own noise is "
            f"relMSE {fmt(sweep.get('noise_floor_relmse'))}. Secondary metrics (HDR-FLIP, CIEDE2000) are "
            "computed for the Pareto front, the budget pick and each renderer's most accurate point.</p>"
            + "<h3>Pareto front and budget pick</h3>" + table(shown)
            + f"<details><summary>All {len(points)} configurations</summary>" + table(order) + "</details>")


def _metrics_section(result: dict) -> str:
    metrics = result.get("metrics", {})
    names = ["relmse", "mse", "psnr", "ssim", "delta_e2000", "flip_hdr", "flip_ldr"]
    rows = [[html.escape(result["images"].get(image, {}).get("label", image)), *[fmt(row.get(n)) for n in names]]
            for image, row in _in_chain_order(metrics)]
    return ("<h2>Metrics against the GI reference</h2><p class=\"note\">relMSE = mean((t&minus;r)&sup2;/"
            "(r&sup2;+0.01)); PSNR peak 1.0 on linear values (inf for identical images); SSIM, "
            "CIEDE2000 and LDR-FLIP on the display images (Reinhard, exposure 0); HDR-FLIP on linear "
            "values (comparison.metrics).</p>"
            + _table(["image", "relMSE", "MSE", "PSNR dB", "SSIM", "&Delta;E00", "HDR-FLIP", "LDR-FLIP"], rows))


def _maps_section(result: dict) -> str:
    figures = result.get("figures", {})
    return ("<h2>Error maps</h2>" + _figure(figures.get("heatmaps"), "error heat maps")
            + _figure(figures.get("steps"), "signed error per cause"))


def _artefacts_section(result: dict) -> str:
    art = result.get("artefacts")
    if not art:
        return ""
    from .stability_report import SCENE_MEASURE_SWEEPS, STABILITY_DIR, anchor

    parts = ["<h2>Artefact measures and stability</h2>"]
    for measure in art.get("measures", []):
        parts.append(f"<h3>{html.escape(measure.get('title', measure.get('name', '')))}</h3>")
        sweeps = SCENE_MEASURE_SWEEPS.get(measure.get("name"), ())
        if sweeps:
            links = ", ".join(f"<a href=\"../{STABILITY_DIR}/index.html#{anchor(n)}\">{html.escape(n)}</a>"
                              for n in sweeps)
            parts.append(f"<p class=\"note\">The controlled sweep with its checks and bounds: {links} "
                         "on the Stability page.</p>")
        if measure.get("failed"):
            parts.append(f"<p class=\"failed\">measure failed: {html.escape(measure['failed'])}</p>"
                         f"<details><summary>traceback</summary><pre>{html.escape(measure.get('traceback', ''))}"
                         "</pre></details>")
        for note in measure.get("notes", []):
            parts.append(f"<p class=\"note\">{html.escape(note)}</p>")
        if measure.get("method"):
            parts.append(f"<p class=\"note\">{html.escape(measure['method'])}</p>")
        if measure.get("figure"):
            parts.append(_figure(measure["figure"], measure.get("name", "artefact")))
        if measure.get("table"):
            table = measure["table"]
            parts.append(_table([html.escape(str(h)) for h in table["columns"]],
                                [[fmt(c) for c in row] for row in table["rows"]]))
        if measure.get("headline"):
            parts.append(f"<p>{html.escape(measure['headline'])}</p>")
    for note in art.get("notes", []):
        parts.append(f"<p class=\"note\">{html.escape(note)}</p>")
    return "".join(parts)


def _mapping_table(result: dict) -> str:
    """The reference translation record: one row per distinct entry, with the rungs reporting it."""
    rows: dict = {}
    for name, record in _in_chain_order(result.get("images", {})):
        for item, status, note in record.get("mapping", []):
            rows.setdefault((item, status, note), []).append(name)
    if not rows:
        return "<p>nothing reported</p>"
    ordered = sorted(rows.items(), key=lambda kv: (kv[0][1] == "exact", kv[0][0]))
    return _table(["item", "status", "how / why", "rungs"],
                  [[html.escape(item), f"<b>{html.escape(status)}</b>" if status != "exact" else status,
                    html.escape(note), ", ".join(names)] for (item, status, note), names in ordered], left=4)


def _import_table(result: dict) -> str:
    """The import record of a scene imported from a Mitsuba XML (``reference.xmlimport``), if any."""
    entries = result.get("import_mapping")
    if not entries:
        return ""
    return (f"<h3>Imported from {html.escape(str(result.get('import_source')))}: what the local scene "
            "represents exactly, approximates or drops (reference.xmlimport)</h3>"
            + _table(["item", "status", "how / measured size"],
                     [[html.escape(item), f"<b>{html.escape(status)}</b>" if status != "exact" else status,
                       html.escape(note)] for item, status, note in entries], left=3))


def _settings_section(result: dict) -> str:
    notes = list(result.get("notes", []))
    note_html = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
    timings = result.get("timings", {})
    timing_rows = [[html.escape(k), fmt(v, 3)] for k, v in timings.items()]
    return ("<h2>Notes</h2>" + (f"<ul>{note_html}</ul>" if note_html else "<p>none</p>")
            + "<h3>What the physical side represents exactly, approximates or leaves out "
            "(reference.translate)</h3>" + _mapping_table(result)
            + _import_table(result)
            + "<h2>Settings, versions, timings</h2>"
            + f"<p>Image size {fmt(result.get('size', [None])[0])} &times; {fmt((result.get('size') or [None, None])[1])} px; "
            f"triangles {html.escape(json.dumps(result.get('triangles', {})))}; scene hash "
            f"<code>{html.escape(str(result.get('scene_hash')))}</code>; inputs hash "
            f"<code>{html.escape(str(result.get('inputs_hash')))}</code>.</p>"
            + "<h3>Stage timings (s, this run)</h3>" + _table(["stage", "s"], timing_rows)
            + "<h3>Rasterizer settings</h3>" + _json_block(result.get("settings", {}))
            + "<h3>Reference</h3>" + _json_block(result.get("reference", {}))
            + "<h3>Report options</h3>" + _json_block(result.get("config", {}))
            + "<h3>Versions</h3>" + _json_block(result.get("versions", {})))


def write_scene_page(scene_dir: Path, result: dict) -> Path:
    """Write ``scene_dir``/index.html for one scene (ok or failed)."""
    name = result["scene"]
    head = [f"<p><a href=\"../index.html\">&larr; all scenes</a></p><h1>{html.escape(name)}</h1>"]
    if result.get("source"):
        head.append(f"<p class=\"note\">Scene file: <code>{html.escape(result['source'])}</code></p>")
    if result.get("description"):
        head.append(f"<p>{html.escape(result['description'])}</p>")
    head.append("<p>Machine-readable: <a href=\"results.json\">results.json</a></p>")
    if result.get("status") != "ok":
        body = "".join(head) + (f"<p class=\"failed\">FAILED: {html.escape(str(result.get('error')))}</p>"
                                f"<h2>Traceback</h2><pre>{html.escape(str(result.get('traceback', '')))}</pre>"
                                + "<h2>Versions</h2>" + _json_block(result.get("versions", {})))
    else:
        body = "".join(head) + "".join(section(result) for section in (
            _images_section, _maps_section, _gap_section, _sweep_section, _metrics_section,
            _artefacts_section, _settings_section))
    return write_text(Path(scene_dir) / "index.html", _page(f"localillum report: {name}", body, "../style.css"))


# ----------------------------------------------------------------------------------------------
# stability page


def _check_rows(checks: list[dict]) -> tuple[list[list[str]], list[str]]:
    rows, classes = [], []
    for c in checks:
        rows.append([html.escape(c["name"]), fmt(c.get("measured")), fmt(c.get("bound")), html.escape(c["rule"]),
                     "<span class=\"ok\">pass</span>" if c["passed"] else "<span class=\"failed\">FAIL</span>"])
        classes.append("")
    return rows, classes


def _headline_table(headline: dict) -> str:
    return _table(["headline", "value"], [[html.escape(str(k)), fmt(v)] for k, v in headline.items()])


def _trust_section(entry: dict) -> str:
    trust = entry.get("trust") or {}
    rungs = trust.get("rungs", [])
    rows = [[fmt(r["spp"]), fmt(r["mean_variance"]), fmt(r["mean_rse"]), fmt(r["quantile_rse"]),
             fmt(r["firefly_fraction"]), fmt(r["max_ratio"]), fmt(r["lit"]), fmt(r["seconds"], 3),
             "yes" if r["trustworthy"] else ""] for r in rungs]
    spp = entry.get("trustworthy_spp")
    verdict = (f"<b>trustworthy at {spp} spp</b>" if spp is not None else
               f"<b>not trustworthy up to {fmt(entry.get('max_spp'))} spp</b> (the ladder's end)")
    return (f"<p>Trust ladder (N spp against an independent 4N render, N = {fmt(rungs[0]['spp']) if rungs else '?'} "
            f"&times; 4^k): {verdict}. Criteria: {html.escape(str(trust.get('criteria', '')))}.</p>"
            + _table(["spp N", "mean variance", "mean RSE", "RSE quantile", "firefly share", "max L/L_4N",
                      "lit", "s", "trustworthy"], rows, left=0))


def _stability_entry(entry: dict) -> str:
    from .stability_report import anchor

    name = entry["name"]
    parts = [f"<h2 id=\"{anchor(name)}\">{html.escape(entry.get('title', name))}</h2>"]
    if "error" in entry:
        parts.append(f"<p class=\"failed\">FAILED: {html.escape(entry['error'])}</p>"
                     f"<details><summary>traceback</summary><pre>{html.escape(entry.get('traceback', ''))}"
                     "</pre></details>")
        return "".join(parts)
    failed = [c["name"] for c in entry.get("checks", []) if not c["passed"]]
    verdict = ("<span class=\"ok\">all checks pass</span>" if not failed else
               "<span class=\"failed\">FAILED: " + html.escape(", ".join(failed)) + "</span>")
    parts.append(f"<p>{verdict} ({len(entry.get('checks', []))} checks; computed in "
                 f"{fmt_seconds(entry.get('seconds'))}).</p>")
    parts.append(_figure(entry.get("figure"), name))
    rows, classes = _check_rows(entry.get("checks", []))
    parts.append(_table(["check", "measured", "bound", "rule (how the bound is derived)", "result"], rows, classes,
                        left=(0, 3)))
    parts.append(_headline_table(entry.get("headline", {})))
    if entry.get("side") == "reference":
        parts.append(_trust_section(entry))
    parts.append(f"<p class=\"note\">{html.escape(entry.get('method', ''))}</p>")
    return "".join(parts)


def stability_rows(result: dict | None) -> list[dict]:
    """One row per stability sweep (stability.csv and the index's summary table)."""
    rows = []
    for entry in (result or {}).get("sweeps", []):
        checks = entry.get("checks", [])
        failed = [c["name"] for c in checks if not c["passed"]]
        status = "error" if "error" in entry else ("pass" if not failed else "fail")
        rows.append({"sweep": entry["name"], "side": entry.get("side"), "title": entry.get("title"),
                     "status": status, "checks": len(checks), "failed_checks": "; ".join(failed),
                     "trustworthy_spp": entry.get("trustworthy_spp"), "max_spp": entry.get("max_spp"),
                     "seconds": entry.get("seconds"), "error": entry.get("error")})
    return rows


def _stability_summary(rows: list[dict], prefix: str) -> str:
    from .stability_report import anchor

    cells = []
    for row in rows:
        status = {"pass": "<span class=\"ok\">pass</span>", "fail": "<span class=\"failed\">FAIL</span>",
                  "error": "<span class=\"failed\">ERROR</span>"}[row["status"]]
        trust = ("&ndash;" if row["side"] != "reference" else
                 (fmt(row["trustworthy_spp"]) if row["trustworthy_spp"] is not None
                  else f"not reached (&le; {fmt(row['max_spp'])})"))
        cells.append([f"<a href=\"{prefix}#{anchor(row['sweep'])}\">{html.escape(row['sweep'])}</a>",
                      html.escape(str(row["title"] or "")), row["side"] or "", status,
                      f"{row['checks'] - len([c for c in row['failed_checks'].split('; ') if c])} / {row['checks']}",
                      html.escape(row["failed_checks"] or row["error"] or ""), trust, fmt_seconds(row["seconds"])])
    return _table(["sweep", "title", "side", "result", "checks passed", "failed checks / error",
                   "trustworthy spp", "time"], cells, left=3)


def write_stability_page(directory: Path, result: dict) -> Path:
    """Write ``directory``/index.html: the stability sweeps (ok, partly failed or failed)."""
    cfg = result.get("config", {})
    head = ("<p><a href=\"../index.html\">&larr; all scenes</a></p><h1>Stability where methods fail</h1>"
            "<p>Sweeps of one parameter each, on small scenes built for the purpose "
            "(<code>comparison.stability</code>), asserting finite, bounded and smooth behaviour: no NaN, no "
            "Inf, no jump between neighbouring parameter values larger than a bound derived from the model's "
            "closed form (each sweep's rule says how). Empirical side: the rasterizer at "
            f"{fmt(cfg.get('resolution'))}&times;{fmt(cfg.get('resolution'))} px, tessellation "
            f"{fmt(cfg.get('tessellation'))}. Reference side: Mitsuba's variance and fireflies against spp at "
            f"{fmt(cfg.get('reference_resolution'))}&times;{fmt(cfg.get('reference_resolution'))} px, ladder "
            f"{html.escape(str(cfg.get('spp_ladder')))} against a {fmt(cfg.get('converged_factor'))}&times; "
            f"converged render, and the spp at which each reference becomes trustworthy (trust ladder up to "
            f"{fmt(cfg.get('max_spp'))} spp). A failed check is a measured result, shown as it is.</p>"
            "<p>Machine-readable: <a href=\"results.json\">results.json</a></p>")
    parts = [head]
    if result.get("status") != "ok":
        parts.append(f"<p class=\"failed\">FAILED: {html.escape(str(result.get('error')))}</p>")
        if result.get("traceback"):
            parts.append(f"<pre>{html.escape(result['traceback'])}</pre>")
    rows = stability_rows(result)
    if rows:
        parts.append("<h2>Summary</h2>" + _stability_summary(rows, ""))
    for side, title in (("empirical", "Empirical side (rasterizer)"), ("reference", "Reference side (Mitsuba noise)")):
        entries = [e for e in result.get("sweeps", []) if e.get("side") == side]
        if entries:
            parts.append(f"<h1>{title}</h1>" + "".join(_stability_entry(e) for e in entries))
    from .stability_report import SCENE_MEASURE_SWEEPS, anchor

    # Scene pages link to these sections: keep their anchors when a sweep was not run.
    done = {e["name"] for e in result.get("sweeps", [])}
    missing = sorted({n for names in SCENE_MEASURE_SWEEPS.values() for n in names} - done)
    if missing:
        parts.append("<h1>Not run</h1>" + "".join(
            f"<h2 id=\"{anchor(n)}\">{html.escape(n)}</h2><p>not run in this report "
            "(ReportConfig.stability_sweeps, or the batch failed before it)</p>" for n in missing))
    parts.append("<h2>Options and versions</h2>" + _json_block(cfg) + _json_block(result.get("versions", {})))
    return write_text(Path(directory) / "index.html",
                      _page("localillum report: stability", "".join(parts), "../style.css"))


# ----------------------------------------------------------------------------------------------
# index


def index_row(result: dict) -> dict:
    """The index.json / index.csv row of one scene."""
    headline = result.get("headline") or {}
    fractions = headline.get("fractions") or {}
    size = result.get("size") or [None, None]
    row = {"scene": result["scene"], "status": result.get("status"), "skipped": bool(result.get("skipped")),
           "width": size[0], "height": size[1], "total_relmse": headline.get("total_relmse"),
           "best_ambient": headline.get("best_ambient"), "ambient_recovered": headline.get("ambient_recovered"),
           "budget": headline.get("budget"), "pick": headline.get("pick"),
           "pick_renderer": headline.get("pick_renderer"), "pick_seconds": headline.get("pick_seconds"),
           "crossover_relmse": headline.get("crossover_relmse"),
           "rasterizer_floor_relmse": headline.get("rasterizer_floor_relmse"),
           "seconds": result.get("seconds"), "error": result.get("error"),
           "page": f"{result['scene']}/index.html", "results": f"{result['scene']}/results.json"}
    for key in ("interpolation", "brdf", "mapping", "shadows", "indirect"):
        row[f"fraction_{key}"] = fractions.get(key)
    return row


def _stability_index(stability: dict | None) -> dict | None:
    """The index.json entry of the Stability page: status and one row per sweep with its checks."""
    if stability is None:
        return None
    from .stability_report import STABILITY_DIR

    sweeps = []
    for entry, row in zip(stability.get("sweeps", []), stability_rows(stability)):
        sweeps.append({**row, "checks": entry.get("checks", []), "passed": entry.get("passed"),
                       "headline": entry.get("headline", {})})
    return {"status": stability.get("status"), "skipped": bool(stability.get("skipped")),
            "error": stability.get("error"), "seconds": stability.get("seconds"),
            "inputs_hash": stability.get("inputs_hash"), "page": f"{STABILITY_DIR}/index.html",
            "results": f"{STABILITY_DIR}/results.json", "csv": "stability.csv", "sweeps": sweeps}


def _stability_index_section(entry: dict | None, stability: dict | None) -> str:
    if entry is None:
        return ""
    status = ("<span class=\"ok\">ok</span>" if entry["status"] == "ok" else
              f"<span class=\"failed\">FAILED</span> ({html.escape(str(entry['error']))})")
    reused = " (unchanged, reused)" if entry["skipped"] else ""
    return (f"<h2><a href=\"{entry['page']}\">Stability where methods fail</a></h2>"
            f"<p>{status}{reused}; computing took {fmt_seconds(entry['seconds'])}. "
            f"Machine-readable: <a href=\"{entry['results']}\">results.json</a>, "
            f"<a href=\"{entry['csv']}\">stability.csv</a>.</p>"
            + _stability_summary(stability_rows(stability), entry["page"]))


def write_index(out: Path, results: list[dict], config, env: dict, seconds: float,
                stability: dict | None = None) -> Path:
    """index.html, index.json, index.csv, stability.csv and style.css under ``out``.

    stability: the Stability page's results (:func:`comparison.stability_report.report_stability`),
    or None when it was not run.
    """
    out = Path(out)
    write_text(out / "style.css", STYLE.lstrip())
    rows = [index_row(r) for r in results]
    stability_entry = _stability_index(stability)
    write_json(out / "index.json", {"scenes": rows, "stability": stability_entry, "config": config.to_dict(),
                                    "versions": env, "seconds": seconds})
    write_csv(out / "index.csv", rows, INDEX_COLUMNS)
    if stability is not None:
        write_csv(out / "stability.csv", stability_rows(stability), STABILITY_COLUMNS)
    table_rows, classes = [], []
    for result, row in zip(results, rows):
        name = html.escape(row["scene"])
        link = f"<a href=\"{row['page']}\">{name}</a>"
        if row["status"] == "ok":
            status = "<span class=\"ok\">ok</span>" + (" (reused)" if row["skipped"] else "")
            thumbs = (f"<img class=\"thumb\" src=\"{name}/img_empirical.png\" alt=\"empirical\"> "
                      f"<img class=\"thumb\" src=\"{name}/img_gi.png\" alt=\"GI\">")
        else:
            status = (f"<span class=\"failed\">FAILED</span><details><summary>"
                      f"{html.escape(str(row['error']))[:200]}</summary><pre>"
                      f"{html.escape(str(result.get('traceback', '')))}</pre></details>")
            thumbs = ""
        table_rows.append([link, status, f"<span class=\"thumbs\">{thumbs}</span>", fmt(row["total_relmse"]), _pct(row["fraction_interpolation"]),
                           _pct(row["fraction_brdf"]), _pct(row["fraction_mapping"]), _pct(row["fraction_shadows"]),
                           _pct(row["fraction_indirect"]), _pct(row["ambient_recovered"]), fmt(row["budget"]),
                           fmt(row["pick"]), fmt(row["crossover_relmse"]), fmt(row["seconds"], 3)])
        classes.append("")
    table = _table(["scene", "status", "empirical | GI", "relMSE total", "interp.", "BRDF", "mapping",
                    "shadows", "indirect", "ambient recovers", "budget", "cheapest within budget",
                    "crossover relMSE", "s"], table_rows, classes, left=3)
    ok = sum(1 for r in rows if r["status"] == "ok")
    reused = sum(1 for r in rows if r["skipped"])
    computed = sum(r["seconds"] or 0.0 for r in rows)
    body = (f"<h1>localillum report</h1><p>{ok} of {len(rows)} scenes ok"
            f"{' (--quick)' if config.quick else ''}; this run took {seconds:.1f} s ({reused} unchanged "
            f"scenes reused); computing the scenes took {computed:.0f} s in all (column s). Images of "
            f"about {config.size}&times;{config.size} pixels (aspect kept). "
            "Machine-readable: <a href=\"index.json\">index.json</a>, <a href=\"index.csv\">index.csv</a>, "
            "and each scene's results.json.</p>"
            "<p class=\"note\">Columns interp. .. indirect: each cause's share of the empirical image's "
            "relMSE against the GI reference (they add up to 100%; negative where a cause cancels "
            "another). Ambient recovers: share of the local model's no-ambient error that the best "
            "ambient term removes. Crossover: the relMSE level at and below which the Mitsuba "
            "reference is at least as fast as the rasterizer.</p>" + table
            + _stability_index_section(stability_entry, stability)
            + "<h2>Versions</h2>" + _json_block(env))
    return write_text(out / "index.html", _page("localillum report", body, "style.css"))
