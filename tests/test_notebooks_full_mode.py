"""Every notebook top to bottom in the full mode, as a student's JupyterLab runs it, and in the fast mode.

The rest of the suite runs the notebooks in the fast test mode only (``TAILKIT_FAST=1``, set by
tests/conftest.py). Here each runs under nbval in a fresh pytest process, once with ``TAILKIT_FAST``
unset (the full mode) and once with it set: the full run must pass within `FULL_MODE_BUDGET` on the
2-core reference machine, and the fast run must not take longer than the full one.

Run as a script (``python tests/test_notebooks_full_mode.py``) it times every notebook in both modes the
same way and prints the table the instructor guide (notebooks/exercises/README.md) gives, stamped with the
machine, its load and the date; with ``--write`` it puts the table into the guide, between the markers
`GUIDE_MARKERS`, so the guide's times are never typed by hand.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ROOT / "notebooks" / "exercises" / "README.md"
GUIDE_MARKERS = ("<!-- notebook times: begin -->", "<!-- notebook times: end -->")
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
EXERCISES = sorted((ROOT / "notebooks" / "exercises" / "source").glob("*/*.ipynb"))  # the instructor versions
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


def times_table() -> str:
    """Both modes' wall times of every notebook and exercise (a fresh pytest and kernel each, under nbval), as
    a markdown table stamped with the machine."""
    load = os.getloadavg()
    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if "model name" in line
        ),
        platform.processor(),
    )
    rows = ["| notebook | full mode | fast mode |", "|---|---:|---:|"]
    for notebook in NOTEBOOKS + EXERCISES:
        cells = []
        for fast in (False, True):
            try:
                cells.append(f"{_run(notebook, fast)[0]:.0f} s")
            except AssertionError:
                cells.append("fails")
        rows.append(f"| {notebook.stem} | {cells[0]} | {cells[1]} |")
    stamp = (
        f"Measured by `python tests/test_notebooks_full_mode.py` on {datetime.date.today()}: {os.cpu_count()} cores "
        f"({cpu}), Python {platform.python_version()}, load average {load[0]:.1f} at the start and "
        f"{os.getloadavg()[0]:.1f} at the end."
    )
    return stamp + "\n\n" + "\n".join(rows)


def write_guide(table: str) -> None:
    """Replace the table between `GUIDE_MARKERS` in the instructor guide."""
    text = GUIDE.read_text()
    begin, end = GUIDE_MARKERS
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    GUIDE.write_text(f"{head}{begin}\n{table}\n{end}{tail}")


if __name__ == "__main__":
    table = times_table()
    print(table)
    if "--write" in sys.argv[1:]:
        write_guide(table)
