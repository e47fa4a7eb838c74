"""HTML building blocks of the report pages: escaping-aware number formats, tables, figures, the
page skeleton and the shared stylesheet (``style.css``, package data of :mod:`comparison.site`).

Every helper returns a string of HTML; text that comes from results is escaped here or by the
caller with :func:`text`; every link and image address goes through :func:`url` (percent-encoded,
then attribute-escaped), so a file or scene name cannot close an attribute.
"""

from __future__ import annotations

import html
import json
import math
import urllib.parse
from importlib import resources
from typing import Any

from ..results.files import to_jsonable

__all__ = [
    "figure",
    "fmt",
    "fmt_seconds",
    "html_table",
    "image",
    "json_block",
    "link",
    "page",
    "pct",
    "stylesheet",
    "text",
    "url",
]


def text(value: Any) -> str:
    """Any value as HTML text (``&``, ``<``, ``>``, both quotes escaped): safe in text and attributes."""
    return html.escape(str(value), quote=True)


def url(path: Any) -> str:
    """A relative link or image address for an ``href``/``src`` attribute: percent-encoded (``/``,
    ``#`` and ``.`` kept), then attribute-escaped; a ``javascript:``-style scheme is impossible as
    ``:`` is encoded."""
    return html.escape(urllib.parse.quote(str(path), safe="/#.-_~"), quote=True)


def link(path: Any, label: Any) -> str:
    """``<a href=path>label</a>`` with both escaped."""
    return f'<a href="{url(path)}">{text(label)}</a>'


def image(path: Any, alt: Any, css: str = "") -> str:
    """``<img src=path alt=alt>`` with both escaped (``css``: a class name of this module's choosing)."""
    klass = f' class="{text(css)}"' if css else ""
    return f'<img{klass} src="{url(path)}" alt="{text(alt)}">'


def stylesheet() -> str:
    """The text of the site's one stylesheet (written to ``<out>/style.css``)."""
    return resources.files("comparison.site").joinpath("style.css").read_text(encoding="utf-8")


def fmt(value: Any, digits: int = 4) -> str:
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


def fmt_seconds(seconds: Any) -> str:
    """A duration: ms below one second, s above."""
    if not isinstance(seconds, (int, float)) or isinstance(seconds, bool):
        return "&ndash;"
    return f"{seconds * 1e3:.3g} ms" if seconds < 1 else f"{seconds:.3g} s"


def pct(value: Any) -> str:
    """A fraction as a percentage with one decimal (never "-0.0%")."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return "&ndash;"
    text = f"{100 * value:.1f}%"
    return "0.0%" if text == "-0.0%" else text


def page(title: str, body: str, css: str) -> str:
    """A whole HTML5 page with one stylesheet link (relative ``css``)."""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<title>{text(title)}</title><link rel="stylesheet" href="{url(css)}"></head>\n'
        f"<body>\n{body}\n</body></html>\n"
    )


def html_table(
    headers: list[str],
    rows: list[list[str]],
    classes: list[str] | None = None,
    left: int | tuple[int, ...] = 1,
) -> str:
    """An HTML table; text columns (the first ``left`` ones, or those indices) align left."""
    text = set(range(left)) if isinstance(left, int) else set(left)
    head = "".join(f'<th class="l">{h}</th>' if i in text else f"<th>{h}</th>" for i, h in enumerate(headers))
    body = []
    for r, row in enumerate(rows):
        css = f' class="{classes[r]}"' if classes and classes[r] else ""
        cells = "".join(
            f'<td class="l">{c}</td>' if i in text else f"<td>{c}</td>" for i, c in enumerate(row)
        )
        body.append(f"<tr{css}>{cells}</tr>")
    return f"<table><tr>{head}</tr>\n" + "\n".join(body) + "</table>"


def figure(files: dict[str, str] | None, alt: str) -> str:
    """A chart (PNG shown, SVG and PNG linked) from its ``{"png", "svg"}`` file names."""
    if not files:
        return ""
    return (
        f"<p>{image(files['png'], alt, 'chart')}<br>"
        f"{link(files['svg'], 'SVG')} &middot; {link(files['png'], 'PNG')}</p>"
    )


def json_block(value: Any) -> str:
    """``value`` as indented, escaped JSON in a <pre>."""
    return f"<pre>{html.escape(json.dumps(to_jsonable(value), indent=1, sort_keys=True))}</pre>"
