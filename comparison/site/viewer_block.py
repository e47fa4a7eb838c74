"""The image viewer's HTML on a scene page (the script is ``viewer.js``, written beside
``style.css``; the values and EXRs come from :mod:`comparison.viewer_files`)."""

from __future__ import annotations

import html
import json
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from ..results import read_json
from ..viewer_files import VIEWER_MANIFEST

__all__ = ["read_manifest", "viewer_script", "viewer_section"]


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


def viewer_section(images: Sequence[Mapping[str, Any]], exposure: float, css_width: int = 384) -> str:
    """The viewer block (controls, comparison canvas, one tile per image, the value table, the
    downloads) and the script tags of the values; '' without images."""
    if not images:
        return ""
    names = json.dumps([i["name"] for i in images])
    labels = json.dumps([i["label"] for i in images])
    tile = max(96, css_width // 3)
    tiles = "".join(
        f'<figure><canvas class="tile" width="{tile}" height="{tile}"></canvas>'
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
    return (
        '<h2 id="viewer">Image viewer</h2><p class="note">Compare any two images: the slider splits '
        "A (left) from B (right), <i>flicker</i> alternates them. Zoom (buttons or wheel) and pan (drag) act "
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
        f'<canvas class="compare" width="{css_width}" height="{css_width}"></canvas>'
        f'<div class="strip tiles">{tiles}</div>'
        '<p class="cursor">move the cursor over an image</p>'
        '<table class="values"><tr><th class="l">image</th><th>R</th><th>G</th><th>B</th>'
        f'<th class="l">files</th></tr>{rows}</table></div>'
        '<script src="../viewer.js"></script>' + scripts
    )
