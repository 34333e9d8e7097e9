"""Where tailkit's data files live.

tailkit reads its reference data (the paper's models, the simulated robot's calibration runs and fitted
models) from the copy that ships inside the package, through `importlib.resources`; in a source checkout
that copy is the top-level ``data/`` folder, which the wheel maps to ``tailkit/data`` (pyproject.toml's
``package-dir``), so the files exist once. ``$TAILKIT_DATA`` names the folder calibration writes to and
records go to; a file there takes the place of the shipped one of the same name.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from tailkit.errors import ModelDataError

_CHECKOUT = Path(__file__).resolve().parents[1]


def checkout_root() -> Path | None:
    """The source checkout tailkit runs from (the folder of its pyproject.toml), or None for an installed wheel."""
    return _CHECKOUT if (_CHECKOUT / "pyproject.toml").is_file() else None


def _checkout_data() -> Path | None:
    """The source checkout's ``data/`` folder, or None when tailkit runs from an installed wheel."""
    root = checkout_root()
    return root / "data" if root is not None and (root / "data").is_dir() else None


def shipped_dir() -> Path:
    """The folder of the reference data that ships with tailkit (the checkout's ``data/`` in a checkout)."""
    checkout = _checkout_data()
    if checkout is not None:
        return checkout
    shipped = resources.files("tailkit") / "data"
    if not isinstance(shipped, Path) or not shipped.is_dir():
        raise ModelDataError(
            f"tailkit's reference data not found at {shipped}; reinstall tailkit (pip install tailkit) or set "
            "TAILKIT_DATA to a folder holding paper_models.json"
        )
    return shipped


def data_dir() -> Path:
    """The folder tailkit writes calibration runs, models and records to: ``$TAILKIT_DATA`` if set, else the
    checkout's ``data/`` folder; an installed tailkit never writes into its package, so it needs the variable."""
    env = os.environ.get("TAILKIT_DATA")
    path = Path(env) if env else _checkout_data()
    if path is None:
        raise ModelDataError(
            "tailkit is installed without a data folder to write to; set TAILKIT_DATA to a folder (it may be "
            "empty: tailkit reads its reference data from the package)"
        )
    if not path.is_dir():
        raise ModelDataError(
            f"tailkit data folder {path} not found; create it, or set TAILKIT_DATA to an existing folder"
        )
    return path


def data_file(name: str) -> Path:
    """The path to read the data file ``name`` from: ``$TAILKIT_DATA/name`` if that exists, else the shipped
    copy's (which may not exist: the caller says what is missing and how to record it)."""
    env = os.environ.get("TAILKIT_DATA")
    if env and (Path(env) / name).is_file():
        return Path(env) / name
    return shipped_dir() / name
