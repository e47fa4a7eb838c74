"""The static report site: index page, one page per scene, the Stability page, index.json /
index.csv / stability.csv.

Pages are plain HTML5 with one shared ``style.css`` (this package's data file) and relative links
only (no scripts, no external resources), built from the typed results of
:mod:`comparison.results.scene`, so a page can be regenerated from a ``results.json`` alone
(``SceneResult.from_json``). Every file is written atomically.

- :mod:`~comparison.site.markup`: number formats, tables, figures, the page skeleton, the stylesheet;
- :mod:`~comparison.site.scene_page`, :mod:`~comparison.site.stability_page`,
  :mod:`~comparison.site.index_page`: one module per page.
"""

from __future__ import annotations

from .index_page import INDEX_COLUMNS, index_row, write_index
from .markup import fmt, fmt_seconds
from .scene_page import write_scene_page
from .stability_page import STABILITY_COLUMNS, stability_rows, write_stability_page

__all__ = [
    "INDEX_COLUMNS",
    "STABILITY_COLUMNS",
    "fmt",
    "fmt_seconds",
    "index_row",
    "stability_rows",
    "write_index",
    "write_scene_page",
    "write_stability_page",
]
