"""The course pages (issue 21): one measured claim as a block (verdict, number, noise, A/B pair,
"what you should see"), the topic pages that open with the lecture's question and reveal the
measured answers on a click (``topics/<key>.html``, ``topics/index.html``), and the pipeline page.

A claim's measurements come from the scenes' ``results.json`` (``claims``) and from the report's
``course.json`` (the report-level studies, :mod:`comparison.report.studies`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..course.claims import CONTRARY, NO_PREDICTION, NOT_MEASURED, PREDICTED, WITHIN_NOISE, Claim
from ..course.registry import CLAIMS_BY_KEY, claims_of_topic
from ..course.topics import TOPICS
from ..results.files import write_text
from ..results.scene import SceneResult
from .markup import fmt, html_table, image, link, page, text

__all__ = [
    "RAYTRACING_PAGE",
    "TOPICS_DIR",
    "claim_block",
    "scene_claims_box",
    "verdict_badge",
    "write_pipeline_page",
    "write_raytracing_page",
    "write_topic_pages",
]

#: The page "what ray and path tracing add" (report folder).
RAYTRACING_PAGE = "raytracing.html"

#: The topic pages' folder under the report.
TOPICS_DIR = "topics"

_BADGE = {
    PREDICTED: "predicted",
    CONTRARY: "contrary",
    WITHIN_NOISE: "noise",
    NO_PREDICTION: "none",
    NOT_MEASURED: "none",
}


def verdict_badge(verdict: str) -> str:
    return f'<span class="verdict {_BADGE.get(verdict, "none")}">{text(verdict)}</span>'


def _number(value: Any, noise: Any, unit: str) -> str:
    if value is None:
        return "&ndash;"
    spread = "" if noise is None or noise == 0 else f" &plusmn; {fmt(noise, 2)}"
    exact = " (noise: none, deterministic)" if noise == 0 else ""
    return f"<b>{fmt(value)}</b>{spread} {text(unit)}{exact}"


def _ab_class(claim: Claim, picture: Mapping[str, Any]) -> str:
    """ "ab" (shown 320 px wide), "ab wide" (512 px) for the highlights (the Phong model's claims)
    and for images at least twice as wide as high."""
    width, height = (picture.get("size") or (1, 1))[:2]
    return "ab wide" if claim.topic == "phong" or width >= 2 * height else "ab"


def claim_block(claim: Claim, measured: Mapping[str, Any], base: str = "", where: str = "") -> str:
    """One measurement of ``claim``: verdict, value +- noise, the rule, the detail, the A/B pair
    (``base``: prefix of the image paths, e.g. "../cornell_box/"), the caption; ``where``: the
    scene or page it was measured on (linked by the caller)."""
    rule = (
        claim.rule.text(claim.unit)
        if claim.rule is not None
        else "no prediction to test: the lecture names this stage or method, it does not predict a number"
    )
    if measured.get("failed"):
        return (
            f'<div class="claimresult"><p>{where} {verdict_badge(NOT_MEASURED)}: the measure failed: '
            f"{text(measured['failed'])}</p><details><summary>traceback</summary><pre>"
            f"{text(measured.get('traceback', ''))}</pre></details></div>"
        )
    figures = "".join(
        f"<figure>{image(base + i['png'], i['label'], _ab_class(claim, i))}<figcaption>{text(chr(65 + k))}: "
        f"{text(i['label'])}</figcaption></figure>"
        for k, i in enumerate(measured.get("images", []))
    )
    pair = f'<div class="strip">{figures}</div>' if figures else ""
    return (
        f'<div class="claimresult" id="claim-{text(claim.key)}">'
        f"<p>{where} {verdict_badge(str(measured.get('verdict')))}: "
        f"{_number(measured.get('value'), measured.get('noise'), claim.unit)}; {text(rule)}.</p>"
        f'<p class="note">{text(measured.get("detail", ""))} Measured: {text(claim.measure)} Noise: '
        f"{text(claim.noise)}.</p>{pair}"
        f'<p class="see"><b>What you should see:</b> {text(claim.see)}</p></div>'
    )


def _question(claim: Claim) -> str:
    return (
        f'<p class="question"><b>{text(claim.question)}</b> <span class="note">The lecture: '
        f"&ldquo;{text(claim.quote)}&rdquo;</span></p>"
    )


def scene_claims_box(result: Mapping[str, Any]) -> str:
    """The scene page's "predict, then reveal" box: each claim measured here, its question, and
    its answer behind a click ('' when the scene measured none)."""
    measured = [c for c in result.get("claims", []) if c.get("claim") in CLAIMS_BY_KEY]
    if not measured:
        return ""
    parts = []
    for entry in measured:
        claim = CLAIMS_BY_KEY[entry["claim"]]
        topic = f"../{TOPICS_DIR}/{claim.topic}.html#claim-{claim.key}"
        parts.append(
            _question(claim)
            + '<details class="reveal"><summary>Predict, then click for the measured answer</summary>'
            + claim_block(claim, entry)
            + f'<p class="note">{link(topic, "All measurements of this claim (topic page)")}</p></details>'
        )
    return (
        '<section class="claims" id="claims"><h2>The lecture\'s claims on this scene</h2>'
        + "".join(parts)
        + "</section>"
    )


def _measurements(
    results: Sequence[SceneResult], course: Mapping[str, Any]
) -> dict[str, list[tuple[str, str, Mapping[str, Any]]]]:
    """claim key -> [(where (HTML), image base, measurement)] over the scenes and the studies."""
    found: dict[str, list[tuple[str, str, Mapping[str, Any]]]] = {}
    for result in results:
        if result.findings is None:
            continue
        for entry in result.findings.claims:
            where = link(f"../{result.scene}/index.html#claims", result.scene)
            found.setdefault(str(entry.get("claim")), []).append((where, f"../{result.scene}/", entry))
    for key, entries in (course.get("claims") or {}).items():
        for entry in entries:
            page_link = str(entry.get("page", ""))
            where = link(f"../{page_link}", page_link.split("#")[0] or "report")
            found.setdefault(key, []).append((where, "../", entry))
    return found


def _tally(entries: Sequence[tuple[str, str, Mapping[str, Any]]]) -> str:
    counts: dict[str, int] = {}
    for _, _, e in entries:
        counts[str(e.get("verdict"))] = counts.get(str(e.get("verdict")), 0) + 1
    return ", ".join(f"{n} {text(v)}" for v, n in counts.items()) or "not measured in this report"


#: Report pages beside a topic's claims: topic key -> ((page, label), ...).
SEE_ALSO = {
    "models": (
        ("raytracing.html", "what ray and path tracing add"),
        ("global_models.html", "radiosity vs path tracing"),
    ),
    "reflection": (("raytracing.html", "what ray and path tracing add"),),
    "pipeline": (("pipeline.html", "the pipeline stage by stage"),),
    "optimisations": (("optimisations.html", "the optimisations page"),),
    "shading": (("optimisations.html", "the optimisations page (speed)"),),
    "phong": (("optimisations.html", "the optimisations page (speed)"),),
}


def write_topic_pages(out: Path, results: Sequence[SceneResult], course: Mapping[str, Any]) -> Path:
    """Write ``topics/<key>.html`` for every lecture topic and ``topics/index.html`` (the claims,
    one line each, with their verdicts); returns the index's path."""
    folder = Path(out) / TOPICS_DIR
    folder.mkdir(parents=True, exist_ok=True)
    found = _measurements(results, course)
    rows = []
    for topic in TOPICS:
        claims = claims_of_topic(topic.key)
        if not claims:
            continue
        sections = []
        for claim in claims:
            entries = found.get(claim.key, [])
            blocks = "".join(claim_block(claim, e, base, where) for where, base, e in entries)
            sections.append(
                f'<h2 id="claim-{text(claim.key)}">{text(claim.question)}</h2>'
                f'<p class="note">The lecture: &ldquo;{text(claim.quote)}&rdquo; (items '
                f"{', '.join(str(i) for i in claim.items)} of the lecture)</p>"
                '<details class="reveal"><summary>Predict, then click for the measured answer '
                f"({_tally(entries)})</summary>"
                + (blocks or "<p>not measured in this report (its scene was not run)</p>")
                + "</details>"
            )
            rows.append(
                [
                    link(f"{topic.key}.html#claim-{claim.key}", claim.key),
                    text(topic.title),
                    text(claim.question),
                    _tally(entries),
                ]
            )
        see = " &middot; ".join(
            link(f"../{p}", label) for p, label in SEE_ALSO.get(topic.key, ()) if (Path(out) / p).exists()
        )
        body = (
            f'<p><a href="index.html">&larr; all topics</a> &middot; <a href="../index.html">report</a></p>'
            f"<h1>{text(topic.title)}</h1><p>{text(topic.question)}</p>"
            + (f'<p class="note">See also: {see}.</p>' if see else "")
            + ""
            '<p class="note">Each question below is the lecture\'s; make your prediction, then open its '
            "answer: the measured number with its noise, the verdict against the lecture, and the A/B pair "
            "that shows it.</p>" + "".join(sections)
        )
        write_text(
            folder / f"{topic.key}.html", page(f"localillum course: {topic.title}", body, "../style.css")
        )
    index = (
        '<p><a href="../index.html">&larr; report</a></p><h1>The lecture\'s claims, topic by topic</h1>'
        "<p>Every claim of the lecture that a measurement can settle, with the question a student should "
        "answer first. The verdicts: <i>as the lecture predicts</i>, <i>contrary to the lecture</i>, or "
        "<i>within noise</i> (the measurement cannot tell), each with its number and noise on the topic "
        "page.</p>" + html_table(["claim", "topic", "the question", "verdicts"], rows, left=4)
    )
    return write_text(folder / "index.html", page("localillum course: topics", index, "../style.css"))


def write_pipeline_page(
    out: Path,
    study: Any,
    claims: Mapping[str, Sequence[Mapping[str, Any]]],
    pictures: Sequence[tuple[str, str]],
) -> Path:
    """``pipeline.html``: the stage timings of :class:`comparison.course.pipeline_study.PipelineStudy`,
    the stage pictures and the pipeline's claims."""
    rows = [
        [text(words), f"{1e3 * seconds:.3g}", f"{1e3 * spread:.2g}", f"{100 * seconds / study.frame:.1f}%"]
        for _, words, seconds, spread in study.stages
    ]
    figures = "".join(
        f"<figure>{image(f'pipeline/{stem}.png', label, 'ab')}<figcaption>{text(label)}</figcaption></figure>"
        for stem, label in pictures
    )
    counts = html_table(
        ["quantity", "count"], [[text(k.replace("_", " ")), fmt(v)] for k, v in study.counts.items()]
    )
    blocks = "".join(
        _question(CLAIMS_BY_KEY[key])
        + '<details class="reveal"><summary>Predict, then click for the measured answer</summary>'
        + claim_block(CLAIMS_BY_KEY[key], entry, "", "heavy:")
        + "</details>"
        for key in ("pipeline_stages", "backface_half", "clipping_cuts", "zbuffer_resolution")
        for entry in claims.get(key, [])
    )
    width, height = study.size
    body = (
        '<p><a href="index.html">&larr; report</a> &middot; <a href="topics/pipeline.html">topic page</a></p>'
        "<h1>The polygon pipeline, stage by stage</h1>"
        f"<p>The lecture's &ldquo;Rendering Polygonal Scene&rdquo; on <code>heavy</code> at {width} &times; "
        f"{height} px, tessellation {study.tessellation} ({study.counts['triangles']} triangles), seen from a "
        "camera low over the floor's front edge so that the near plane cuts the floor. Per-frame seconds of "
        f"each stage (<code>localillum.Image.timings</code>), median of {study.frames} frames after a warm-up, "
        f"spread 1.4826 MAD; frame {1e3 * study.frame:.3g} ms. The depth test is part of the rasterizer's scan "
        "(the z-buffer is a minimum over 64-bit depth|triangle keys), so it has no time of its own. The "
        "timings come from a shared machine: compare the shares, not the milliseconds.</p>"
        + html_table(["stage (the lecture's step)", "median ms", "spread ms", "of the frame"], rows)
        + f'<div class="strip">{figures}</div>'
        + '<p class="note">The pictures are drawn at tessellation 12 so that the triangles are visible; the '
        "counts and timings are at the study's tessellation. Depth buffer: z = f/(f &minus; n)(1 &minus; n/d), "
        "the value the z-test compares (near &rarr; 0, far &rarr; 1), stretched between its smallest and "
        "largest covered value; its non-linearity crowds the far half of the scene into the last few "
        "thousandths.</p>"
        + "<h2>What the stages settle: the lecture's questions</h2>"
        + blocks
        + "<details><summary>The stages' counts</summary>"
        + counts
        + "</details>"
    )
    return write_text(
        Path(out) / "pipeline.html", page("localillum: the polygon pipeline", body, "style.css")
    )


def write_raytracing_page(out: Path, results: Sequence[SceneResult]) -> Path | None:
    """``raytracing.html``: what ray and path tracing add to the local model, from the claims the
    scenes measured (the mirror by recursion against the cube map, shadows by rays against shadow
    maps, the bounces a first-order model leaves out, radiosity's share of them); None when no
    scene measured any of them."""
    wanted = ("mirror_cube_map", "shadow_rays", "local_first_order", "radiosity_recovers")
    found: dict[str, list[tuple[str, Mapping[str, Any]]]] = {key: [] for key in wanted}
    for result in results:
        for entry in result.findings.claims if result.findings is not None else ():
            if entry.get("claim") in found:
                found[str(entry["claim"])].append((result.scene, entry))
    if not any(found.values()):
        return None
    intro = {
        "mirror_cube_map": "A ray tracer follows the mirror's reflected ray into the scene, recursively (Whitted); "
        "the rasterizer looks the direction up in a cube map rendered from the mirror's centre, exact only for an "
        "environment at infinity.",
        "shadow_rays": "A ray tracer sends one ray from each point to each light; the rasterizer renders a depth "
        "map from the light and compares depths (aliasing, bias, no penumbra from a point light).",
        "local_first_order": "A path tracer follows the light over every bounce; the local model stops at the "
        "first.",
        "radiosity_recovers": "Radiosity transports the diffuse bounces between patches, precomputed once: the "
        "lecture's other global model.",
    }
    parts = []
    for key in wanted:
        claim = CLAIMS_BY_KEY[key]
        for scene, entry in found[key]:
            parts.append(
                f"<h2>{text(claim.question)}</h2><p>{text(intro[key])}</p>"
                + claim_block(claim, entry, f"{scene}/", link(f"{scene}/index.html#claims", scene) + ":")
            )
    body = (
        '<p><a href="index.html">&larr; report</a> &middot; <a href="topics/models.html">topic page</a></p>'
        "<h1>What ray and path tracing add</h1><p>The lecture's global models (&ldquo;Ray-Tracing (photons)&rdquo;, "
        "&ldquo;Radiosity&rdquo;) against what the local pipeline does instead, each with its measured number "
        "(the physical side is Mitsuba 3's path tracer: mirrors by recursion, shadows by rays, every bounce).</p>"
        + "".join(parts)
    )
    return write_text(
        Path(out) / RAYTRACING_PAGE, page("localillum: what ray and path tracing add", body, "style.css")
    )
