"""Speed against accuracy: the sweeps of a scene, their cost and their budget pick.

- :mod:`~comparison.sweep.points`: sweep points, the raster configurations (grids), the Pareto
  front, crossover, the summary of a sweep;
- :mod:`~comparison.sweep.measure`: the timed sweep of one scene (its items, their measurement,
  its cache);
- :mod:`~comparison.sweep.budget`: the budget pick within timing noise;
- :mod:`~comparison.sweep.cost`: what a configuration costs per frame (the NumPy raster, OpenGL,
  the static scene's one-off work);
- :mod:`~comparison.sweep.timing`: the one timing protocol (warm-up, median of repeats);
- :mod:`~comparison.sweep.topic_budget`: budgets that see the artefact a page teaches;
- :mod:`~comparison.sweep.noise_target`: the spp the GI reference needs (its noise target).

Independent of :mod:`comparison.gap` (an import-linter contract checks it).
"""
