"""`slumplab calibrate --friction pouliquen_forterre`: delta_1 and delta_2 fitted with beta and
L fixed, on a Pouliquen-Forterre twin made on the fit's own grid (10 mm, order 1, one grid,
the conditions of tests/validation/test_calibration_i0.py), so the grid's bias cancels and
the known angles must lie inside the 95 % intervals."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import pytest

from slumplab.twins import Twin, ingest_twin

from slumplab.labdata.paramsets import load_saved_set
from slumplab.labdata.store import open_store
from slumplab.reports.cli import main

TWIN = Twin(exp_id="synthetic-twin-pf-25-31", friction="pouliquen_forterre", delta_s=25.0,
            delta_2=31.0, slope=15.0, dx=10e-3, order=1, pin_every=2, seed=3)


@pytest.mark.slow
def test_pouliquen_forterre_angles_recovered_and_saved(tmp_path):
    cache, store = tmp_path / "cache", tmp_path / "store"
    ingest_twin(TWIN, tmp_path / "in", store, cache)
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["calibrate", "--store", str(store), "--experiments", TWIN.exp_id,
                   "--friction", "pf", "--resolution", "quick", "--cache", str(cache),
                   "--json", "--quiet", "--save", "pf-fit", "--single-grid", "--order", "1"])
    assert rc == 0
    res = json.loads(buf.getvalue())["pouliquen_forterre"]
    assert set(res["parameters"]) == {"delta_1", "delta_2"}
    assert res["fixed"]["beta"] == 0.136
    for name, truth in (("delta_1", 25.0), ("delta_2", 31.0)):
        lo, hi = res["ci95"][name]
        assert (lo is None or lo <= truth) and (hi is None or truth <= hi), (name, res["ci95"])
    assert abs(res["parameters"]["delta_1"] - 25.0) < 1.0
    saved = load_saved_set(open_store(store), "pf-fit")
    assert list(saved.frame["friction_model"]) == ["pouliquen_forterre"]
    assert "delta_1" in saved.frame.columns
