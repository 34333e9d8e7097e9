"""Repository hygiene that CI checks on every run: lint, clean notebooks, the command line."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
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


@pytest.mark.slow
def test_demo_writes_figures(tmp_path, capsys):
    assert main(["demo", "--nodes", "6000", "--particles", "16", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "primitives.png").stat().st_size > 10_000
    assert (tmp_path / "fig8_plans.png").stat().st_size > 10_000
    plans = json.loads((tmp_path / "fig8_plans.json").read_text())
    assert [p["alpha"][0] for p in plans] == [0.00001, 0.0001, 0.0002, 0.0003]
    text = capsys.readouterr().out
    assert "U0" in text and "Fig. 8" in text
    # Plan and execute in the simulation: the executed path and a self-contained 3-D replay.
    assert "executed (replanning)" in text and "from the goal" in text
    assert (tmp_path / "execution.png").stat().st_size > 10_000
    assert "<html" in (tmp_path / "replay.html").read_text()[:2000].lower()


@pytest.mark.slow
def test_calibrate_command_records_runs_and_prints_the_table(tmp_path, capsys):
    assert main(["calibrate", "--runs", "10", "--out", str(tmp_path)]) == 0
    for p in ("U0", "U1", "U2"):
        assert len((tmp_path / f"sim_{p}.csv").read_text().splitlines()) == 7 + 10  # header lines + runs
    models = json.loads((tmp_path / "sim_models.json").read_text())
    assert models["models"]["U0"]["gain"] is not None
    text = capsys.readouterr().out
    assert text.count("paper") == 3 and text.count("simulated") == 3


@pytest.mark.parametrize(
    "argv",
    [
        ["demo", "--nodes", "-3"],
        ["demo", "--direction", "0"],
        ["plan", "--start", "0", "0", "x"],
        ["demo", "--planner", "bogus"],
        ["calibrate", "--runs", "0"],
        ["experiments", "--trials", "x"],
        [],
    ],
)
def test_cli_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "error" in err and "unrecognized arguments" not in err  # each row tests the check it names


def test_plan_command_writes_plan(tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["plan", "--nodes", "4000", "--particles", "16", "--alpha", "0.0003", "0.9997", "--out", str(out)]
    assert main(argv) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["commands"] and plan["time_s"] > 0
    assert (out / "plan.png").stat().st_size > 10_000
    assert "predicted state" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["plan", "--start", "9", "9", "0"], "outside the arena"),
        (["plan", "--goal", "0", "0", "0", "--scenario", "obstacle"], "obstacle"),
        (["plan", "--alpha", "0.6", "0.6"], "sum to 1"),
        (["plan", "--alpha", "1.5", "0", "-0.5"], r"lie in \[0, 1\]"),
    ],
)
def test_plan_bad_input_exit_2(argv, message, capsys):
    assert main([*argv, "--nodes", "10"]) == 2
    err = capsys.readouterr().err
    assert "tailkit: error:" in err and re.search(message, err)


def test_plan_unknown_primitive_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--primitives", "U0,U7"])
    assert exc.value.code == 2
    assert "unknown primitive 'U7'" in capsys.readouterr().err


def test_plan_with_fitted_models(tmp_path, capsys):
    """The planner takes the paper's models or fitted ones: the simulated robot's plans move by its fits."""
    out = tmp_path / "o"
    argv = ["plan", "--robot", "simulated", "--nodes", "4000", "--particles", "16", "--alpha", "0.0003", "0.9997"]
    assert main([*argv, "--out", str(out)]) == 0
    plan = json.loads((out / "plan.json").read_text())
    from tailkit.motion_models import frame_to_world
    from tailkit.sim.robot import load_sim_models

    first, states = plan["commands"][0], np.array(plan["states"])
    mean = load_sim_models().model(first["primitive"], first["d_m"]).mean
    step = frame_to_world(mean, first["phi_rad"], first["direction"])
    np.testing.assert_allclose(states[1, :2] - states[0, :2], step[:2], atol=1e-9)
    assert main([*argv, "--models", str(tmp_path / "missing.json"), "--out", str(out)]) == 2
    assert "cannot read motion-model file" in capsys.readouterr().err
