"""The gap between the empirical image and global illumination, split into its causes.

- :mod:`~comparison.gap.chain`: the telescoping decomposition along the chain I0 -> I5 (its
  docstring defines every step);
- :mod:`~comparison.gap.radiosity`: the radiosity image beside the chain (not a link of it);
- :mod:`~comparison.gap.import_cause`: what the translation of an imported Mitsuba XML costs, as the
  first cause of its chain.

Independent of :mod:`comparison.sweep` (an import-linter contract checks it).
"""
