"""Running a report (``localillum report``): the layer that runs everything below and writes the site.

- :mod:`~comparison.report.run`: :func:`run_report`, the whole run (scenes, the Stability page,
  the global models page, the course pages, the baseline, the index);
- :mod:`~comparison.report.scene`: one scene's run (:func:`report_scene`: load, references,
  analysis, artefacts, claims, figures, page) and its inputs hash; :class:`References`;
- :mod:`~comparison.report.stability`: the Stability page's run (the sweeps of
  :mod:`comparison.stability`, once per report);
- :mod:`~comparison.report.studies`: the report-level course studies (optimisations, pipeline)
  and their pages;
- :mod:`~comparison.report.scene_figures`: the images and charts of a scene's page;
- :mod:`~comparison.report.cache`: the folder cache, checksums and stage checkpoints of resume.

Importing this package loads nothing; Mitsuba loads only when a reference is rendered.
"""
