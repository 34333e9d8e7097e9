"""Test configuration: the notebooks run in tailkit's fast test mode (smaller workloads)."""

import os

import matplotlib

# Set before any kernel starts, so nbval's notebook kernels inherit it.
os.environ.setdefault("TAILKIT_FAST", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
matplotlib.use("Agg")
