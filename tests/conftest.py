"""Test configuration: the notebooks run in tailkit's fast test mode (smaller workloads)."""

import os

import matplotlib
import pytest

# Set before any kernel starts, so nbval's notebook kernels inherit it.
os.environ.setdefault("TAILKIT_FAST", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
matplotlib.use("Agg")


# The fast lane (pytest -m "not slow") leaves out every test over 5 s, measured on the shared 2-core machine
# (--durations, nice -n 10): the notebooks of the series and the lab exercise whose fast mode has a cell over
# 5 s, the browser tests, and the tests that share a fixture over 5 s (a first user would pay for it alone).
SLOW_NOTEBOOKS = {
    "03_simulation_and_calibration.ipynb",
    "06_preferences.ipynb",
    "07_live_execution.ipynb",
    "08_other_shapes.ipynb",
    "ex5_search_phase.ipynb",
}
SLOW_FIXTURES = {
    "course",
    "executed",
    "process_results",
    "primitive_runs",
    "lab",
    "browser",
    "calibrated",
    "fitted",
    "grown_tree",
}


def pytest_collection_modifyitems(items):
    for item in items:
        slow_fixture = SLOW_FIXTURES & set(getattr(item, "fixturenames", ()))
        if item.path.name in SLOW_NOTEBOOKS or slow_fixture or "browser" in item.path.parts:
            item.add_marker(pytest.mark.slow)
