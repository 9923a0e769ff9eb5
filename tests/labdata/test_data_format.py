"""The written data format: docs/data-format.md is the generator's output (so it cannot
drift), the example folder ingests, and the messages for one-row ``x [cm]`` headers and
for ``;`` or tab delimiters say what to do."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from slumplab.labdata import dataformat
from slumplab.labdata.csvtable import parse_table
from slumplab.labdata.store import open_store
from slumplab.reports.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "data-format.md"
EXAMPLE = ROOT / "examples" / "lab-minimal"


def test_the_page_is_the_generators_output():
    assert PAGE.read_text(encoding="utf-8") == dataformat.data_format_markdown(), (
        "docs/data-format.md is out of date: python -m slumplab.labdata.dataformat "
        "docs/data-format.md")


def test_the_freshness_check_sees_a_changed_definition(monkeypatch):
    monkeypatch.setitem(dataformat.KEY_TEXT, "operator", "a changed meaning")
    assert PAGE.read_text(encoding="utf-8") != dataformat.data_format_markdown()
    monkeypatch.setattr(dataformat, "RELEASE_OPTIONAL",
                        dataformat.RELEASE_OPTIONAL + ("repose_angle",))
    assert "| `repose_angle` | optional | angle | `degree` |" in dataformat.data_format_markdown()


def test_the_page_names_what_a_lab_must_write():
    page = PAGE.read_text(encoding="utf-8")
    for line in ("| `id` | required | string |",
                 "| `grain_diameter` | required | [length] | `micrometer` |",
                 "| `slope` | required | angle | `degree` |",
                 "| `h0` | optional | [length] | `cm` |",
                 "| `depth` | required | [length] | `cm` |",
                 "| `front_position_uncertainty` | optional | [length] | `cm` |",
                 "| `t` | required | [time] | `s` |",
                 "| perimeter | `x` | `y` |"):
        assert line in page, line
    assert "origin on the release axis" in page and "### [experiment]" in page


def test_the_example_folder_ingests(tmp_path, capsys):
    src = tmp_path / "lab-minimal"
    shutil.copytree(EXAMPLE, src)
    assert main(["ingest", str(src), "--store", str(tmp_path / "store")]) == 0
    store = open_store(tmp_path / "store")
    assert "synthetic-twin-minimal" in store.experiment_ids()
    tables = store.measurements("synthetic-twin-minimal")
    assert set(tables) == {"perimeter", "profile", "front"}
    assert "SYNTHETIC" in (EXAMPLE / "README.md").read_text(encoding="utf-8")


def test_a_header_with_units_in_brackets_is_read():
    got = parse_table("x [cm],y [cm]\n-10,0\n0,-8\n20,0\n0,8\n-10,0\n", "perimeter",
                      filename="p.csv")
    assert got.problems == []
    np.testing.assert_allclose(got.frame["x"].pint.to("m").pint.magnitude,
                               [-0.1, 0.0, 0.2, 0.0, -0.1])
    twice = parse_table("x [cm],y [cm]\ncm,cm\n1,2\n", "perimeter", filename="p.csv")
    assert twice.frame is None
    assert [str(p) for p in twice.problems] == [
        "p.csv, row 2: units given twice: in brackets in the name row and in a unit row; "
        "keep one of them"]


@pytest.mark.parametrize("sep, what", [(";", "';'"), ("\t", "tab")])
def test_a_semicolon_or_tab_file_is_refused_with_how_to_write_it(tmp_path, capsys, sep, what):
    src = tmp_path / "e1"
    shutil.copytree(EXAMPLE, src)
    text = (src / "perimeter.csv").read_text(encoding="utf-8")
    (src / "perimeter.csv").write_text(text.replace(",", sep), encoding="utf-8")
    assert main(["ingest", str(src), "--store", str(tmp_path / "store")]) == 2
    err = capsys.readouterr().err
    assert f"e1/perimeter.csv, row 1: the columns are separated by {what}" in err
    assert "save the file as CSV with ','" in err and "Traceback" not in err
    assert not (tmp_path / "store" / "experiments").exists()
