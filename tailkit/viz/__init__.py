"""Viewers: matplotlib figures (`tailkit.viz.plots`) and the meshcat 3-D view (`tailkit.viz.meshcat_view`).

Only this sub-package imports plotting and viewing libraries; it reads results, it never drives them.
"""
