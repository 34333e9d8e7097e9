"""The committed calibration runs are what `python -m tailkit calibrate` records on this code: the first runs
of each primitive, recorded again with seed 0, equal the committed rows digit for digit (run k uses the k-th
child of the seed, so a prefix is reproducible on its own)."""

import pytest

from tailkit.datafiles import data_dir
from tailkit.motion_models import Primitive
from tailkit.sim import calibration_runs as cr

RUNS = 2


def _rows(path):
    return [line for line in path.read_text().splitlines() if line and not line.startswith("#")][1 : 1 + RUNS]


@pytest.mark.slow
def test_the_committed_runs_are_reproduced(tmp_path):
    files = cr.calibrate(tmp_path, n_runs=RUNS, seed=0, progress=False)
    for primitive in Primitive:
        committed = cr.runs_file(data_dir(), primitive)
        assert _rows(files[primitive]) == _rows(committed), f"{committed.name} is not what calibrate records"
