"""TOML files slumplab writes (through tomli-w) read back as they were meant."""

from __future__ import annotations

import tomllib

from slumplab.labdata.ingest import ingest
from slumplab.labdata.safetoml import load_toml
from slumplab.labdata.storefiles import format_uncertainty_file, read_uncertainty_file
from slumplab.labdata.units import Q_

from .conftest import FRONT, PERIMETER, make_experiment


def test_uncertainty_file_round_trips(tmp_path):
    table_u = {"profile": {"depth": Q_(1e-3, "m")},
               "perimeter": {"x": Q_(2.0, "mm"), "y": Q_(0.25, "cm")}}
    path = tmp_path / "uncertainty.toml"
    path.write_bytes(format_uncertainty_file(table_u))
    doc = load_toml(path)
    assert list(doc) == ["perimeter", "profile"]            # sorted kinds
    assert doc["profile"] == {"depth": "0.001 meter"}
    back = read_uncertainty_file(path)
    assert back["perimeter"]["y"].m_as("mm") == 2.5
    assert back["profile"]["depth"].m_as("m") == 1e-3


def test_ingest_log_keeps_awkward_text_and_appends_entries(tmp_path):
    # the log is appended entry by entry: a source with double quotes, a backslash and
    # non-ASCII text must come back as it was, and the second entry must not swallow the first
    source = 'Fig. 14 "digitised" from C:\\scans\\f14.png, µ(I) runs'
    src = make_experiment(tmp_path / "in", tables={"perimeter": ("perimeter.csv", PERIMETER)},
                          extra_toml=f"[tables.front]\nfile = \"front.csv\"\nsource = '{source}'\n")
    (src / "front.csv").write_text(FRONT, encoding="utf-8")
    root = tmp_path / "store"
    ingest(src, root)
    ingest(src, root, force=True)
    exp = root / "experiments" / "synthetic-001"
    log = tomllib.loads((exp / "ingest.toml").read_text(encoding="utf-8"))
    assert [e["force"] for e in log["ingest"]] == [False, True]
    for entry in log["ingest"]:
        assert entry["release"] is True
        assert sorted(entry["tables"]) == ["front", "perimeter"]
        assert entry["front"]["source"] == source
        assert entry["perimeter"]["kind"] == "perimeter"
