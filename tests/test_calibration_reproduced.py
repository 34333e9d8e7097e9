"""The committed calibration runs are what `python -m tailkit calibrate` records on this code, with the
physics' variability on: the first runs of each primitive and shape, recorded again with seed 0, equal the
committed rows digit for digit (run k uses the k-th child of the seed, so a prefix is reproducible on its
own)."""

import pytest

from tailkit.datafiles import data_dir
from tailkit.motion_models import Primitive
from tailkit.shapes import OBJECT_SHAPES
from tailkit.sim import calibration_runs as cr


def _rows(path, runs):
    return [line for line in path.read_text().splitlines() if line and not line.startswith("#")][1 : 1 + runs]


@pytest.mark.slow
@pytest.mark.parametrize("shape", OBJECT_SHAPES)
def test_the_committed_runs_are_reproduced(tmp_path, shape):
    runs = 2 if shape == "cylinder" else 1
    files = cr.calibrate(tmp_path, n_runs=runs, seed=0, progress=False, shape=shape)
    for primitive in Primitive:
        committed = cr.runs_file(data_dir(), primitive, shape)
        assert _rows(files[primitive], runs) == _rows(committed, runs), (
            f"{committed.name} is not what calibrate records"
        )
