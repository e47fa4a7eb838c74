"""The report's figures and image files: matplotlib charts and the files of the image viewer.

- :mod:`~comparison.figures.charts`: gap waterfall, speed/accuracy chart, error heat maps, series
  (matplotlib, Agg; PNG + reproducible SVG);
- :mod:`~comparison.figures.viewer_files`: the linear EXRs and float32 values behind a scene
  page's image viewer.

Imports :mod:`comparison.results` only (of :mod:`comparison`); matplotlib loads with
:mod:`~comparison.figures.charts`, not with this package.
"""
