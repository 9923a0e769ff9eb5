"""``slumplab bench --json``: the keys its readers rely on (timings measured, never asserted)."""

from __future__ import annotations

import json
import math

from slumplab.model import Coulomb, Frictionless, MuI, paper_scene
from slumplab.reports.cli import main
from slumplab.reports.commands import bench

COARSE = dict(dx=0.02, nx=100, ny=60)  # the paper's plane in 2 cm cells: cheap runs


def test_bench_json_keeps_its_keys(monkeypatch, capsys):
    slope = math.radians(10.0)
    monkeypatch.setattr(bench, "bench_cases", lambda: {
        "coulomb_30": paper_scene(0.0455, slope, Coulomb(math.radians(30.0)), **COARSE),
        "mui_24_30": paper_scene(0.0455, slope, MuI(math.radians(24.0), math.radians(30.0)),
                                 **COARSE),
    })
    monkeypatch.setattr(bench, "wet_scene", lambda: paper_scene(
        0.0455, slope, Frictionless(), **COARSE, film_depth=1e-3, plane="bounded",
        max_steps=20, stop_on_outflow=False, stop_on_arrest=False, active_window=False))
    assert main(["bench", "--json", "--threads", "1", "--repeat", "2"]) == 0
    out = json.loads(capsys.readouterr().out)
    # one compile time per kernel variant: the frictionless wet grid runs the Coulomb kernel
    assert sorted(out["compile_s"]) == ["coulomb-hllc-o1", "mui-hllc-o1"]
    row = out["threads"]["1"]
    assert row["wet_kernel_mcups"] > 0 and row["wet_steps"] == 20
    for name in ("coulomb_30", "mui_24_30"):
        case = row["cases"][name]
        assert case["status"] == "arrested" and case["steps"] > 0
        assert 0 < case["solver_loop_s"] <= case["time_to_arrest_s"]
        assert 0 <= case["outside_loop_s"] <= case["time_to_arrest_s"]
        assert case["mcups"] > 0 and case["cells_per_step"] > 0
