"""Every notebook top to bottom in the full mode, as a student's JupyterLab runs it, and in the fast mode.

The rest of the suite runs the notebooks in the fast test mode only (``TAILKIT_FAST=1``, set by
tests/conftest.py). Here each runs under nbval in a fresh pytest process, once with ``TAILKIT_FAST``
unset (the full mode) and once with it set: the full run must pass within `FULL_MODE_BUDGET` on the
2-core reference machine, and the fast run must not take longer than the full one.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
FULL_MODE_BUDGET = 180.0  # s, a notebook in the full mode on 2 cores
# The fast run may take this much longer than the full one before it counts as slower: kernel start-up
# and imports (about 3 s) dominate the short notebooks and vary from run to run.
NOISE = 5.0


def _run(notebook: Path, fast: bool) -> tuple[float, str]:
    env = {k: v for k, v in os.environ.items() if k != "TAILKIT_FAST"}
    if fast:
        env["TAILKIT_FAST"] = "1"
    # The notebook's own folder has no conftest.py, so tests/conftest.py (which sets the fast mode) is not
    # loaded; nbval's cell timeout keeps a stuck cell from hanging the suite.
    args = [sys.executable, "-m", "pytest", "-q", f"--nbval-cell-timeout={FULL_MODE_BUDGET:g}", str(notebook)]
    t0 = time.monotonic()
    proc = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=2 * FULL_MODE_BUDGET)
    elapsed = time.monotonic() - t0
    assert proc.returncode == 0, f"{notebook.name} ({'fast' if fast else 'full'} mode):\n{proc.stdout[-6000:]}"
    return elapsed, proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_in_full_mode_and_the_fast_mode_is_not_slower(notebook: Path):
    full, _ = _run(notebook, fast=False)
    fast, _ = _run(notebook, fast=True)
    print(f"{notebook.name}: full mode {full:.1f} s, fast mode {fast:.1f} s")
    assert full <= FULL_MODE_BUDGET, f"{notebook.name} took {full:.0f} s in the full mode"
    assert fast <= full + NOISE, f"{notebook.name}: the fast mode ({fast:.0f} s) is slower than the full ({full:.0f} s)"
