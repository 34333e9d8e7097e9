"""Test configuration: the notebooks run in tailkit's fast test mode (smaller workloads), and each session
keeps its temporary folders to itself."""

import os
import shutil
import tempfile

import matplotlib
import pytest

# Set before any kernel starts, so nbval's notebook kernels inherit it.
os.environ.setdefault("TAILKIT_FAST", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
matplotlib.use("Agg")


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config: pytest.Config) -> None:
    """Each session's temporary folders in a folder of its own, removed when the session ends.

    With ``tmp_path_retention_policy = "none"`` pytest neither locks its numbered ``pytest-N`` folders nor
    spares them: a session ending beside another (CI next to someone's test run) deletes the other's
    ``tmp_path`` folders while its tests use them.
    """
    if config.option.basetemp is None:
        config.option.basetemp = config._tailkit_basetemp = tempfile.mkdtemp(prefix="tailkit-pytest-")


def pytest_unconfigure(config: pytest.Config) -> None:
    folder = getattr(config, "_tailkit_basetemp", None)
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)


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
