"""Repository hygiene that CI checks on every run: lint, clean notebooks, the command line."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tailkit.cli import main

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _tool(name):
    exe = Path(sys.executable).with_name(name)
    return str(exe) if exe.exists() else shutil.which(name)


def test_ruff_clean():
    ruff = _tool("ruff")
    assert ruff, "ruff is part of the test extra"
    out = subprocess.run([ruff, "check", str(ROOT)], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr


def test_notebooks_committed_without_outputs():
    assert NOTEBOOKS, "the notebook series is missing"
    tool = _tool("nbstripout")
    assert tool, "nbstripout is part of the test extra"
    out = subprocess.run([tool, "--verify", *map(str, NOTEBOOKS)], capture_output=True, text=True)
    assert out.returncode == 0, f"notebooks with outputs (run nbstripout on them): {out.stdout}{out.stderr}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_metadata(path):
    nb = json.loads(path.read_text())
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    cells = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert any("assert" in "".join(c["source"]) for c in cells), "a notebook asserts the numbers that matter"
    # Thin notebooks: logic lives in the package, a cell is at most a screenful.
    assert max(len("".join(c["source"]).splitlines()) for c in cells) <= 40


def test_demo_writes_figure(tmp_path, capsys):
    assert main(["demo", "--samples", "50", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "primitives.png").stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "U0" in text and "U2" in text


@pytest.mark.parametrize(
    "argv", [["demo", "--samples", "-3"], ["demo", "--direction", "0"], ["demo", "--phi", "x"], []]
)
def test_cli_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "error" in capsys.readouterr().err
