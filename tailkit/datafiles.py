"""Where tailkit's data files live: the project's ``data/`` folder, or ``$TAILKIT_DATA``."""

from __future__ import annotations

import os
from pathlib import Path

from tailkit.errors import ModelDataError


def data_dir() -> Path:
    """The project's ``data/`` folder: ``$TAILKIT_DATA`` if set, else the one beside the package."""
    env = os.environ.get("TAILKIT_DATA")
    path = Path(env) if env else Path(__file__).resolve().parents[1] / "data"
    if not path.is_dir():
        raise ModelDataError(
            f"tailkit data folder {path} not found; set TAILKIT_DATA to the folder holding paper_models.json"
        )
    return path
