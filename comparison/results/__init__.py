"""The report's data model, lowest layer of :mod:`comparison`: what a report writes and reads back.

- :mod:`~comparison.results.files`: strict JSON (:func:`to_jsonable`), atomic writes (JSON, text,
  CSV) and the source digest that the inputs hash of resume holds;
- :mod:`~comparison.results.scene`: the typed results of one scene (:class:`SceneResult`, its
  ``results.json``) and the conventions every typed result follows;
- :mod:`~comparison.results.stability`: the Stability page's (:class:`StabilityResult`);
- :mod:`~comparison.results.index`: the index's (:class:`ReportIndex`, ``index.json``);
- :mod:`~comparison.results.layout`: where things live in the report folder (slugs, folders,
  anchors).

The site reads these and the report runs write them, so they sit below both; this package
imports nothing else from :mod:`comparison`.
"""
