"""The analyses the pages are built from, above the gap and the sweep.

- :mod:`~comparison.analysis.scene`: one scene's analysis (references, the empirical chain, the
  gap, the sweep, the radiosity beside the chain) as :class:`SceneAnalysis`, plus the display
  exposure and emitter mask the pages and the lab share;
- :mod:`~comparison.analysis.global_models`: the global models page's numbers (radiosity vs path
  tracing), a pure analysis.
"""
