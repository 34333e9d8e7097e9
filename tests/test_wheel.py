"""The wheel installs and runs on its own: its reference data ship as package data.

The wheel is built from a copy of the source (the checkout keeps no build folder) and installed with
``--no-deps`` into a fresh virtualenv whose dependencies come from this environment's site-packages through a
``.pth`` line (no network). The README's library quick start then runs there with ``python -I`` from an empty
folder, so neither the checkout nor ``PYTHONPATH`` is on the path.
"""

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from setuptools import find_packages
from setuptools.config.pyprojecttoml import read_configuration

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = read_configuration(ROOT / "pyproject.toml")
QUICK_START = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)[0]
SHIPPED = ["paper_models.json", "sim_models.json", "sim_U0.csv", "sim_square_models.json", "sim_star_U2.csv"]


def test_the_package_list_names_every_package():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    assert listed == {*find_packages(str(ROOT), include=["tailkit*"]), "tailkit.data"}


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A fresh virtualenv holding the wheel built from this checkout; the dependencies are this one's."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", ".*")
    for folder in ("tailkit", "data"):
        shutil.copytree(ROOT / folder, src / folder, ignore=ignore)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]
    build = [*pip, "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-w", str(tmp / "dist"), str(src)]
    subprocess.run(build, check=True, capture_output=True, timeout=300)
    (wheel,) = (tmp / "dist").glob("tailkit-*.whl")
    env = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env)], check=True, timeout=120)
    python = env / "bin" / "python"
    site = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], capture_output=True, text=True
    ).stdout.strip()
    # A .pth line adds this environment's site-packages after the venv's own, without running its .pth files
    # (the editable install of the checkout among them).
    Path(site, "_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    # --ignore-installed: the .pth line shows pip this environment's editable tailkit, which it must not take
    # for the wheel already being installed.
    install = [*pip, "--python", str(python), "install", "--no-deps", "--no-index", "--ignore-installed", str(wheel)]
    subprocess.run(install, check=True, capture_output=True, timeout=300)
    return wheel, python, tmp


@pytest.mark.slow
def test_the_wheel_ships_the_reference_data(venv):
    wheel, _, _ = venv
    names = zipfile.ZipFile(wheel).namelist()
    for name in SHIPPED:
        assert f"tailkit/data/{name}" in names
    data = [n for n in names if n.startswith("tailkit/data/")]
    assert len(data) == 17  # the paper's models, and 3 runs files and 1 models file for each of 4 shapes
    assert not any(n.endswith(("experiments.json", ".jsonl", "README.md")) for n in names)


def run_installed(python, cwd, code, **env):
    clean = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TAILKIT_DATA")}
    out = subprocess.run(
        [python, "-I", "-c", code], cwd=cwd, env={**clean, **env}, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.mark.slow
def test_the_readme_quick_start_runs_from_the_installed_wheel(venv):
    _, python, tmp = venv
    cwd = tmp / "elsewhere"
    cwd.mkdir()
    code = QUICK_START.replace("n_nodes=250_000", "n_nodes=2_000, n_particles=16")
    assert "250_000" not in code
    where = "import tailkit, tailkit.datafiles as d; print(tailkit.__file__); print(d.shipped_dir())\n"
    out = run_installed(python, cwd, where + code).splitlines()
    venv_root = str(python.parents[1])
    assert out[0].startswith(venv_root) and out[1].startswith(venv_root), out[:2]
    assert str(ROOT) not in "\n".join(out[:2])
    assert len(out) > 2 and "Command(" in out[-1]


@pytest.mark.slow
def test_the_installed_wheel_reads_the_simulated_models_and_writes_only_to_tailkit_data(venv):
    _, python, tmp = venv
    own = tmp / "own"
    own.mkdir()
    code = (
        "import tailkit.sim as s\n"
        "from tailkit.datafiles import data_dir\n"
        "from tailkit.errors import ModelDataError\n"
        "print(s.load_sim_models(shape='star').shape)\n"
        "try:\n    data_dir()\nexcept ModelDataError as e:\n    print('refused:', e)\n"
    )
    out = run_installed(python, tmp, code)
    assert out.splitlines()[0] == "star"
    assert "refused: tailkit is installed without a data folder" in out
    out = run_installed(python, tmp, "from tailkit.datafiles import data_dir; print(data_dir())", TAILKIT_DATA=str(own))
    assert out.strip() == str(own)
