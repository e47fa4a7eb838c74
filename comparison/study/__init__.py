"""What the report studies and with which options.

- :mod:`~comparison.study.config`: :class:`ReportConfig`, every option of a report run, with the
  default and ``--quick`` presets;
- :mod:`~comparison.study.table`: a scene file's optional ``[study]`` table, validated
  (:func:`study_of`);
- :mod:`~comparison.study.variants`: modified copies of a scene (resized, physical BRDF, ambient
  removed, ...).

Imports :mod:`comparison.stability` (the sweeps' options of :class:`ReportConfig`) and below.
"""
