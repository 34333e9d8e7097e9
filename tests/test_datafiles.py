"""Where data files are read and written, and the stamp records carry."""

import datetime as dt
import json
import re
from pathlib import Path

import pytest

from tailkit import datafiles
from tailkit.errors import ModelDataError
from tailkit.motion_models import MotionModels
from tailkit.provenance import stamp

ROOT = Path(__file__).resolve().parents[1]


def test_the_checkout_reads_its_data_folder(monkeypatch):
    monkeypatch.delenv("TAILKIT_DATA", raising=False)
    assert datafiles.shipped_dir() == ROOT / "data"
    assert datafiles.data_file("paper_models.json") == ROOT / "data" / "paper_models.json"
    assert datafiles.data_dir() == ROOT / "data"


def test_a_file_in_tailkit_data_takes_the_shipped_ones_place(tmp_path, monkeypatch):
    monkeypatch.setenv("TAILKIT_DATA", str(tmp_path))
    assert datafiles.data_file("paper_models.json") == ROOT / "data" / "paper_models.json"
    doc = json.loads((ROOT / "data" / "paper_models.json").read_text())
    doc["models"]["U1"]["mean"][0] = 30.0  # cm
    (tmp_path / "paper_models.json").write_text(json.dumps(doc))
    assert datafiles.data_file("paper_models.json") == tmp_path / "paper_models.json"
    assert MotionModels.paper().u1.mean[0] == pytest.approx(0.30)
    assert datafiles.data_dir() == tmp_path


def test_a_missing_tailkit_data_folder_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("TAILKIT_DATA", str(tmp_path / "nowhere"))
    with pytest.raises(ModelDataError, match="nowhere not found"):
        datafiles.data_dir()


def test_a_stamp_names_date_commit_and_machine():
    s = stamp()
    assert set(s) == {"date", "commit", "machine"}
    assert dt.datetime.fromisoformat(s["date"]).tzinfo is not None
    assert re.fullmatch(r"[0-9a-f]{40}(\+changes)?|unknown", s["commit"])
    assert "cores" in s["machine"]
