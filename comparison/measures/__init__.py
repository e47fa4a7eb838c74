"""Measures of one image against another: the metrics, the variance-aware z-test, the noise
level of a reference, the public image comparison and its inputs, golden regression checks and
the report's regression mode against a previous report.

- :mod:`~comparison.measures.metrics`: relMSE, SSIM, FLIP, CIEDE2000, the z-test, silhouette bands;
- :mod:`~comparison.measures.convergence`: the noise level of a reference and the smallest
  error it can show;
- :mod:`~comparison.measures.image_comparison`: :func:`compare` (``comparison.compare``,
  ``localillum compare``); :mod:`~comparison.measures.image_inputs`: its files, read and checked;
- :mod:`~comparison.measures.regression`: golden-image regression checks on EXR outputs;
- :mod:`~comparison.measures.baseline`: ``localillum report --baseline DIR``.

Imports :mod:`comparison.results` only (of :mod:`comparison`).
"""
