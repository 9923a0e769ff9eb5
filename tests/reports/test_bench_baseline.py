"""``slumplab bench``: what a reader needs to judge noise (minimum, median, repetitions,
load average), order-2 cases, and ``--baseline``, which alternates two installs and prints
their ratios (timings measured, never asserted)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from slumplab.model import Coulomb, Frictionless, paper_scene
from slumplab.reports.cli import main
from slumplab.reports.commands import bench

COARSE = dict(dx=0.02, nx=100, ny=60)


def _fake_out(scale: float, with_lists: bool = True) -> dict:
    case = {"time_to_arrest_s": 0.2 * scale}
    row = {"wet_kernel_mcups": 10.0 / scale, "cases": {"coulomb_30": case}}
    if with_lists:
        case["time_to_arrest_all_s"] = [0.2 * scale, 0.3 * scale, 0.25 * scale]
        row["wet_kernel_mcups_all"] = [10.0 / scale, 8.0 / scale]
    return {"threads": {"1": row}, "load_average_before": [1.0, 1.0, 1.0],
            "load_average_after": [1.5, 1.0, 1.0]}


def test_bench_reports_minimum_median_repetitions_and_load(monkeypatch, capsys):
    slope = math.radians(10.0)
    monkeypatch.setattr(bench, "bench_cases", lambda: {
        "coulomb_30": paper_scene(0.0455, slope, Coulomb(math.radians(30.0)), **COARSE)})
    monkeypatch.setattr(bench, "wet_scene", lambda: paper_scene(
        0.0455, slope, Frictionless(), **COARSE, film_depth=1e-3, plane="bounded",
        max_steps=5, stop_on_outflow=False, stop_on_arrest=False, active_window=False))
    assert main(["bench", "--json", "--threads", "1", "--repeat", "3", "--orders", "1,2",
                 "--hancock"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["repeat"] == 3
    assert len(out["load_average_before"]) == 3 and len(out["load_average_after"]) == 3
    row = out["threads"]["1"]
    assert len(row["wet_kernel_mcups_all"]) == 3
    assert row["wet_kernel_mcups_max"] == max(row["wet_kernel_mcups_all"])
    for name in ("coulomb_30", "coulomb_30_o2", "coulomb_30_o2h"):  # order 2, same grid
        case = row["cases"][name]
        assert case["status"] == "arrested"
        times = case["time_to_arrest_all_s"]
        assert len(times) == 3 and case["time_to_arrest_min_s"] == min(times)
        assert case["time_to_arrest_min_s"] <= case["time_to_arrest_s"] <= max(times)
        assert case["solver_loop_min_s"] <= case["solver_loop_s"]
    assert sorted(out["compile_s"]) == ["coulomb-hllc-o1", "coulomb-hllc-o2",
                                        "coulomb-hllc-o2-hancock"]


def test_ratio_table_gives_speedups_from_minimum_and_median():
    this = bench.bench_samples(_fake_out(1.0))
    other = bench.bench_samples(_fake_out(2.0, with_lists=False))  # an older bench's output
    table = bench.ratio_table(this, other)
    t = table["1 threads, coulomb_30 s"]
    assert t["speedup_best"] == pytest.approx(0.4 / 0.2)
    assert t["speedup_median"] == pytest.approx(0.4 / 0.25)
    assert t["samples"] == [3, 1]
    r = table["1 threads, wet Mcups"]
    assert r["speedup_best"] == pytest.approx(10.0 / 5.0)
    assert r["speedup_median"] == pytest.approx(9.0 / 5.0)


def test_baseline_alternates_the_installs_and_prints_ratios(monkeypatch, capsys):
    calls = []

    def fake_run(cmd, capture_output, text):
        side = "this" if cmd[0] == sys.executable else "other"
        calls.append(side)
        out = _fake_out(1.0 if side == "this" else 3.0)
        return subprocess.CompletedProcess(cmd, 0, json.dumps(out) + "\n", "")

    other = sys.executable + "-other"
    monkeypatch.setattr(bench, "interpreter", lambda path: other)
    monkeypatch.setattr(bench.subprocess, "run", fake_run)
    assert main(["bench", "--baseline", "elsewhere", "--rounds", "3", "--threads", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # each round runs both, in alternating order
    assert calls == ["this", "other", "other", "this", "this", "other"]
    assert len(out["loads"]) == 6
    assert out["ratios"]["1 threads, coulomb_30 s"]["speedup_best"] == pytest.approx(3.0)
    assert out["ratios"]["1 threads, coulomb_30 s"]["samples"] == [9, 9]
    assert main(["bench", "--baseline", "elsewhere", "--rounds", "1", "--threads", "1"]) == 0
    text = capsys.readouterr().out
    assert "speed-up" in text and "3.00x" in text


def test_baseline_without_an_interpreter_is_a_usage_error(tmp_path, capsys):
    assert main(["bench", "--baseline", str(tmp_path / "nowhere")]) != 0
    assert "no such interpreter" in capsys.readouterr().err
