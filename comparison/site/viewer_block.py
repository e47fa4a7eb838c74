"""The image viewer's HTML on a scene page (the script is ``viewer.js``, written beside
``style.css``; the values and EXRs come from :mod:`comparison.figures.viewer_files`)."""

from __future__ import annotations

import html
import json
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from ..figures.viewer_files import VIEWER_MANIFEST
from ..results.files import read_json

__all__ = ["canvas_size", "read_manifest", "viewer_script", "viewer_section"]


def viewer_script() -> str:
    """The text of ``viewer.js`` (package data of :mod:`comparison.site`)."""
    return resources.files("comparison.site").joinpath("viewer.js").read_text(encoding="utf-8")


def read_manifest(scene_dir: Path) -> list[Mapping[str, Any]]:
    """The viewer images of a scene folder (empty when it has none)."""
    data = read_json(Path(scene_dir) / VIEWER_MANIFEST)
    return list((data or {}).get("images", []))


def _options(images: Sequence[Mapping[str, Any]]) -> str:
    return "".join(
        f'<option value="{html.escape(i["name"])}">{html.escape(i["label"])}</option>' for i in images
    )


def canvas_size(size: Sequence[int] | None, css_width: int) -> tuple[int, int]:
    """(width, height) of a canvas ``css_width`` wide in the aspect of an image of ``size``
    (width, height) px; square without a size."""
    if not size or len(size) < 2 or not size[0] or not size[1]:
        return css_width, css_width
    return css_width, max(1, round(css_width * int(size[1]) / int(size[0])))


def viewer_section(
    images: Sequence[Mapping[str, Any]],
    exposure: float,
    css_width: int | None = None,
    size: Sequence[int] | None = None,
    difference: bool = True,
) -> str:
    """The viewer block (controls, comparison canvas, one tile per image, the value table, the
    downloads; with ``difference`` also the difference mode, the error histogram and the worst
    pixels) and the script tags of the values; '' without images.

    size: (width, height) of the images [px]: the canvases take their aspect (square without it);
    css_width: the comparison canvas's width (default 512, 768 for an image at least twice as
    wide as high)."""
    if not images:
        return ""
    if css_width is None:
        css_width = 768 if size and len(size) >= 2 and size[0] >= 2 * max(size[1], 1) else 512
    width, height = canvas_size(size, css_width)
    names = json.dumps([i["name"] for i in images])
    labels = json.dumps([i["label"] for i in images])
    # tiles at least 256 px on their long side (512 for a wide image: the highlight scenes)
    tile_w, tile_h = canvas_size(size, 512 if css_width >= 768 else 256)
    tiles = "".join(
        f'<figure><canvas class="tile" width="{tile_w}" height="{tile_h}"></canvas>'
        f"<figcaption>{html.escape(i['label'])}</figcaption></figure>"
        for i in images
    )
    rows = "".join(
        f'<tr class="value" data-name="{html.escape(i["name"])}"><td class="l">{html.escape(i["label"])}</td>'
        '<td class="v">&ndash;</td><td class="v">&ndash;</td><td class="v">&ndash;</td>'
        '<td class="l">'
        + " ".join(
            f'<a href="{html.escape(i[key])}" download>{what}</a>'
            for key, what in (
                ("png", "PNG"),
                ("exr", "EXR"),
                ("error_exr", "error EXR"),
                ("variance_exr", "variance EXR"),
            )
            if i.get(key)
        )
        + "</td></tr>"
        for i in images
    )
    scripts = "".join(f'<script src="{html.escape(i["values"])}"></script>' for i in images)
    modes = (
        '<div class="modes"><label>show <select class="mode"><option value="split">A | B (slider)</option>'
        '<option value="diff">|A &minus; B| in false colour</option>'
        '<option value="relative">relative error (A &minus; B)&sup2; / (B&sup2; + 0.01)</option>'
        '<option value="signed">signed A &minus; B (blue: A darker, red: A brighter)</option></select></label> '
        '<label>colour scale <input class="diff-scale" type="range" min="-8" max="8" step="0.5" value="0"> '
        "2^k &times; the 99th percentile</label></div>"
        if difference
        else ""
    )
    errors = (
        '<div class="strip"><figure><canvas class="histogram" width="320" height="90"></canvas>'
        "<figcaption>histogram of the error (log10 scale), percentiles marked</figcaption></figure>"
        '<figure><table class="worst"><tr><th class="l">worst pixels</th><th>error</th></tr></table>'
        "<figcaption>click a row to zoom there</figcaption></figure></div>"
        '<p class="percentiles note"></p>'
        if difference
        else ""
    )
    return (
        '<h2 id="viewer">Image viewer</h2><p class="note">Compare any two images: the slider splits '
        "A (left) from B (right), <i>flicker</i> alternates them, <i>show</i> switches to their "
        "difference in false colour with its histogram and worst pixels (the tools tev, idiff and FLIP "
        "give). Zoom (buttons or wheel) and pan (drag) act "
        "on every image at once, pixels nearest-neighbour; the exposure applies to all (linear &times; "
        "2^exposure, Reinhard, sRGB, as the PNGs). The table gives each image's linear RGB radiance under "
        "the cursor, read from the same float32 values as its EXR.</p>"
        f'<div class="viewer" data-images="{html.escape(names)}" data-labels="{html.escape(labels)}" '
        f'data-exposure="{exposure:g}">'
        f'<div class="controls">A <select class="va">{_options(images)}</select> '
        f'B <select class="vb">{_options(images)}</select> '
        '<label>split <input class="split" type="range" min="0" max="1000" value="500"></label> '
        '<button type="button" class="flicker">flicker A/B</button> '
        '<button type="button" class="zoom-in">zoom +</button> '
        '<button type="button" class="zoom-out">zoom &minus;</button> '
        '<button type="button" class="zoom-reset">fit</button> '
        '<label>exposure <input class="exposure" type="range" min="-10" max="10" step="0.25"> '
        '<span class="exposure-value"></span> stops</label></div>'
        f"{modes}"
        '<div class="viewrow">'
        f'<canvas class="compare" width="{width}" height="{height}"></canvas>'
        f'<div class="side">{errors}'
        '<p class="cursor">move the cursor over an image</p>'
        '<table class="values"><tr><th class="l">image</th><th>R</th><th>G</th><th>B</th>'
        f'<th class="l">files</th></tr>{rows}</table></div></div>'
        f'<div class="strip tiles">{tiles}</div></div>'
        '<script src="../viewer.js"></script>' + scripts
    )
