"""Empirical vs physical comparison: the gap split into its causes, speed vs accuracy, reports.

Modules (one per stage):

- :mod:`comparison.config`: :class:`~comparison.config.ReportConfig`, every option of a report run
  (sizes, spp, sweep grid, error budgets), with the default and ``--quick`` presets;
- :mod:`comparison.scene_variants`: modified copies of a scene (physical BRDF, ambient removed...);
- :mod:`comparison.timing`: timing protocol (warm-up, median of repeats);
- :mod:`comparison.gap`: the telescoping decomposition of the empirical-vs-GI error;
- :mod:`comparison.sweep`: rasterizer and reference sweeps, Pareto front, budget pick, crossover;
- :mod:`comparison.analysis`: the per-scene analysis (references, chain, gap, sweep, figures);
- :mod:`comparison.artefact_measures`: the artefact measures and stability sweeps a scene's
  ``[study] measures`` names (built on :mod:`comparison.artefacts`);
- :mod:`comparison.stability`: stability sweeps where methods fail (rasterizer and reference noise);
- :mod:`comparison.stability_report`: the report's Stability page built from those sweeps;
- :mod:`comparison.charts`: matplotlib figures (PNG + reproducible SVG);
- :mod:`comparison.site`: the static HTML pages;
- :mod:`comparison.results`: JSON encoding, atomic writes, input hashing (resume);
- :mod:`comparison.report`: :func:`~comparison.report.run_report`, the batch driver behind
  ``localillum report``.

Public API (notebooks): ``comparison.compare(image_true, image_test, variance=...)`` returns a
:class:`~comparison.image_comparison.Comparison` (every metric, the z-test, the verdict, ``to_json``);
:class:`~comparison.image_comparison.Tolerances` holds its pass criteria.

Importing this package imports neither Mitsuba nor matplotlib.
"""

from comparison.image_comparison import Comparison, Tolerances, compare

__all__ = ["Comparison", "Tolerances", "compare", "config", "gap", "report", "sweep"]
