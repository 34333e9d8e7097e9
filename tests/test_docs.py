"""The documentation site builds offline with warnings as errors, and its pages hold what they promise.

The docs folder is copied to a temporary folder and built there (the build writes its notebook copies,
generated tables and API stubs beside its sources), so the checkout keeps no build product. The eight
notebooks run in the fast mode during the build (about 5 minutes on the shared 2-core machine: slow).
"""

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9]*.ipynb"))


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("docs")
    shutil.copytree(ROOT / "docs", tmp / "docs", ignore=shutil.ignore_patterns("_build", "__pycache__"))
    env = {**os.environ, "TAILKIT_ROOT": str(ROOT), "TAILKIT_FAST": "1", "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", "docs", "html"]
    out = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=1800)
    warnings = [line for line in out.stderr.splitlines() if "WARNING" in line and "IPKernelApp" not in line]
    assert out.returncode == 0 and not warnings, out.stderr[-5000:]
    return tmp / "html"


@pytest.mark.slow
def test_every_notebook_page_holds_executed_outputs(site):
    assert len(NOTEBOOKS) == 8
    for name in NOTEBOOKS:
        page = (site / "notebooks" / f"{name}.html").read_text()
        assert page.count('class="cell_output') >= 2, f"{name}: no executed outputs"
        assert "<img" in page or "output text_plain" in page or "output stream" in page, name


@pytest.mark.slow
def test_the_guide_decisions_results_and_api_are_built(site):
    for page in ("guide/planning", "guide/simulation", "guide/robot", "guide/faults", "decisions", "results"):
        assert (site / f"{page}.html").exists(), page
    api = (site / "api.html").read_text()
    for name in ("tailkit.PrimitiveSet", "tailkit.grow_tree", "tailkit.sim.SimulatedRobot", "tailkit.viz.plots"):
        assert name in api, name
    assert (site / "api" / "tailkit.PrimitiveSet.html").exists()


@pytest.mark.slow
def test_the_results_tables_come_from_the_records_with_their_stamps(site):
    page = (site / "results.html").read_text()
    assert len(re.findall(r"<table", page)) >= 7  # calibration, Figs. 9 and 12, three shape tables, sweep
    stamps = re.findall(r"Recorded \d{4}-\d\d-\d\d|Record not stamped|no record yet", page)
    assert len(stamps) >= 7, stamps


def _generator():
    spec = importlib.util.spec_from_file_location("generate_tables", ROOT / "docs" / "generate_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_each_table_says_its_records_stamp_or_that_it_has_none(tmp_path):
    gen = _generator()
    stamp = {"date": "2026-01-02T03:04:05+00:00", "commit": "abcdef1234567890", "machine": "x86_64, 2 cores"}
    assert gen.stamp_line([stamp]) == "*Recorded 2026-01-02T03:04:05+00:00, commit abcdef123456, on x86_64, 2 cores.*"
    assert "not stamped" in gen.stamp_line([stamp, None])
    data = tmp_path / "data"
    shutil.copytree(ROOT / "data", data)
    record = json.loads((data / "sim_experiments.json").read_text())
    record["fig9"]["recorded"] = stamp
    record["fig12"].pop("recorded", None)
    (data / "sim_experiments.json").write_text(json.dumps(record))
    files = gen.generate(tmp_path / "out", data)
    assert sorted(f.stem for f in files) == ["benchmarks", "calibration", "experiments", "shapes", "sweep"]
    fig9, fig12 = (tmp_path / "out" / "experiments.md").read_text().split("**Fig. 12")
    assert "commit abcdef123456" in fig9 and "not stamped" in fig12
    # Every row of the record is in its table: a re-recorded file changes the page.
    assert fig9.count("\n| ") == 1 + len(record["fig9"]["summaries"])
