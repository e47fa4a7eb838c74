"""The report as a course text (issue 21): the lecture's claims as data and the measures that
settle them.

- :mod:`~comparison.course.claims`: :class:`Claim`, :class:`Rule`, :class:`Measured` and the
  verdict (:func:`judge`: "as the lecture predicts" / "contrary to the lecture" / "within noise");
- :mod:`~comparison.course.registry`: every claim of the lecture (quote, question, measure, rule,
  scenes, A/B pair, caption);
- :mod:`~comparison.course.lecture`: the lecture's 35 items; :mod:`~comparison.course.coverage`
  derives from the registry which are covered (``docs/lecture-coverage.md``);
- :mod:`~comparison.course.context`, :mod:`~comparison.course.light_measures`,
  :mod:`~comparison.course.shading_measures`, :mod:`~comparison.course.viewpoint`,
  :mod:`~comparison.course.scene_measures`: the claim measures of a scene (the report's "claims"
  stage);
- :mod:`~comparison.course.topics`: the lecture's topics and the report pages of each;
- :mod:`~comparison.course.optimisations` (timed with :mod:`~comparison.course.speedup`),
  :mod:`~comparison.course.pipeline_study`: the report-level studies (optimisations, pipeline);
  :mod:`~comparison.course.study_claims`: the claims they settle. They are run, cached and written
  by :mod:`comparison.report.studies`.

Above :mod:`comparison.artefact_measures` and below :mod:`comparison.site` (which renders the
claims): nothing here imports the site.
"""
