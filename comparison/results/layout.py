"""Where things live in the report site: folder names and the anchors pages link to.

One home for the names the batch drivers (:mod:`comparison.report.run`,
:mod:`comparison.report.stability`) and the pages (:mod:`comparison.site`) share, so the pages
do not import the drivers.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["RESERVED_NAMES", "SCENE_MEASURE_SWEEPS", "STABILITY_DIR", "anchor", "scene_slug"]

#: Folder of the Stability page under the report's ``--out``.
STABILITY_DIR = "stability"
#: Names a scene folder may not take (case-insensitively): the site's own folders and files.
RESERVED_NAMES = frozenset({STABILITY_DIR, "index", "style", "con", "nul", "prn", "aux"})
_SLUG_MAX = 64


def scene_slug(name: str, taken: Iterable[str] = ()) -> str:
    """The folder (and link) name of a scene called ``name``: ASCII letters, digits, ``_`` and ``-``
    only (no dot, so ``.`` / ``..`` and hidden names are impossible), at most 64 characters, not a
    reserved name, and unique among ``taken`` case-insensitively (``_2``, ``_3``... appended)."""
    slug = re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_-")[:_SLUG_MAX] or "scene"
    if slug.casefold() in RESERVED_NAMES:
        slug = f"{slug}_scene"
    used = {t.casefold() for t in taken}
    unique, counter = slug, 2
    while unique.casefold() in used:
        unique, counter = f"{slug}_{counter}", counter + 1
    return unique


#: A scene's ``[study] measures`` entry -> the Stability page's sweeps it corresponds to.
SCENE_MEASURE_SWEEPS: dict[str, tuple[str, ...]] = {
    "stability_shininess": ("shininess",),
    "stability_distance": ("distance",),
    "stability_grazing": ("grazing_light", "grazing_view"),
}


def anchor(sweep_name: str) -> str:
    """The id of a sweep's section on the Stability page."""
    return f"sweep-{sweep_name}"
