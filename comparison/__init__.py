"""Empirical vs physical comparison: the gap split into its causes, speed vs accuracy, reports.

Modules (one per stage):

- :mod:`comparison.study.config`: :class:`~comparison.study.config.ReportConfig`, every option of a report run
  (sizes, spp, sweep grid, error budgets), with the default and ``--quick`` presets;
- :mod:`comparison.study.variants`: modified copies of a scene (physical BRDF, ambient removed...);
- :mod:`comparison.sweep.timing`: timing protocol (warm-up, median of repeats);
- :mod:`comparison.gap.chain`: the telescoping decomposition of the empirical-vs-GI error;
- :mod:`comparison.sweep.points`: rasterizer and reference sweeps, Pareto front, budget pick, crossover;
- :mod:`comparison.analysis.scene`: the per-scene analysis (references, chain, gap, sweep, figures);
- :mod:`comparison.artefact_measures`: the artefact measures and stability sweeps a scene's
  ``[study] measures`` names (built on :mod:`comparison.artefacts`);
- :mod:`comparison.stability`: stability sweeps where methods fail (rasterizer and reference noise);
- :mod:`comparison.report.stability`: the report's Stability page built from those sweeps;
- :mod:`comparison.figures.charts`: matplotlib figures (PNG + reproducible SVG);
- :mod:`comparison.site`: the static HTML pages;
- :mod:`comparison.results.files`: JSON encoding, atomic writes, input hashing (resume);
- :mod:`comparison.report.run`: :func:`~comparison.report.run.run_report`, the batch driver behind
  ``localillum report``.

Public API (notebooks): ``comparison.compare(image_true, image_test, variance=...)`` returns a
:class:`~comparison.measures.image_comparison.Comparison` (every metric, the z-test, the verdict, ``to_json``);
:class:`~comparison.measures.image_comparison.Tolerances` holds its pass criteria.

Importing this package imports neither Mitsuba nor matplotlib.
"""

from comparison.measures.image_comparison import Comparison, Tolerances, compare

__all__ = ["Comparison", "Tolerances", "compare", "config", "gap", "report", "sweep"]
