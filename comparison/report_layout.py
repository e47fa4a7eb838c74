"""Where things live in the report site: folder names and the anchors pages link to.

One home for the names the batch drivers (:mod:`comparison.report`,
:mod:`comparison.stability_report`) and the pages (:mod:`comparison.site`) share, so the pages
do not import the drivers.
"""

from __future__ import annotations

__all__ = ["SCENE_MEASURE_SWEEPS", "STABILITY_DIR", "anchor"]

#: Folder of the Stability page under the report's ``--out``.
STABILITY_DIR = "stability"

#: A scene's ``[study] measures`` entry -> the Stability page's sweeps it corresponds to.
SCENE_MEASURE_SWEEPS: dict[str, tuple[str, ...]] = {
    "stability_shininess": ("shininess",),
    "stability_distance": ("distance",),
    "stability_grazing": ("grazing_light", "grazing_view"),
}


def anchor(sweep_name: str) -> str:
    """The id of a sweep's section on the Stability page."""
    return f"sweep-{sweep_name}"
