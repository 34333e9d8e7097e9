"""Viewers: matplotlib figures (and, later, meshcat scenes). Only this sub-package imports plotting libraries."""
