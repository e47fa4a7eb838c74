"""Helpers shared by several test modules (one copy each): ``pinhole`` (camera rays written from the
convention, independent of the renderers) and ``closed_forms`` (BRDF closed forms and quadratures)."""
