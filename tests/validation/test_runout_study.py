"""The runout-convergence study: its verdicts, its overestimate share, its command."""

from __future__ import annotations

import json
import math

import pytest

from slumplab.reports.cli import main
from slumplab.validation.studies import runout as R


def _row(case, law, dx, x_d, mass=2.5, slope=15.0, **kw):
    return {"case": case, "law": law, "dx_m": dx, "order": 2, "status": "arrested",
            "mass_kg": mass, "slope_deg": slope, "x_d": x_d, "x_up": 0.1, "y_inf": 0.3,
            "h_inf": 0.02, "x_d_1mm": kw.get("x_d_1mm", x_d)}


def test_a_halving_ladder_with_shrinking_changes_is_converged_at_its_order():
    # changes 0.04, 0.01, 0.0025 m: order 2, last change 0.0025 / 1.0 <= 1 %
    vals = [0.9475, 0.9875, 0.9975, 1.0]
    rows = [_row("c", "mu_i", dx, v) for dx, v in zip((10e-3, 5e-3, 2.5e-3, 1.25e-3), vals)]
    c = R.convergence(rows, "x_d")
    assert c["order"] == pytest.approx(2.0, rel=1e-9)
    assert c["last_change"] == pytest.approx(0.0025, rel=1e-9)
    assert c["converged"] is True


def test_a_runout_that_keeps_moving_is_not_converged():
    # the mu(I) 22/30 one-grain x_d of 2.5 kg at 15 deg: 83.0, 88.3, 93.4 cm
    rows = [_row("c", "mu_i", dx, v) for dx, v in zip((5e-3, 2.5e-3, 1.25e-3),
                                                      (0.830, 0.883, 0.934))]
    c = R.convergence(rows, "x_d")
    assert c["converged"] is False
    assert c["last_change"] == pytest.approx(0.051 / 0.934, rel=1e-9)
    assert c["order"] == pytest.approx(math.log2(0.053 / 0.051), rel=1e-6)


def test_two_grids_give_no_verdict():
    rows = [_row("c", "mu_i", dx, v) for dx, v in zip((5e-3, 2.5e-3), (0.8, 0.81))]
    assert R.convergence(rows, "x_d")["converged"] is None


def test_the_share_of_the_overestimate_removed():
    """A model 30 % long that becomes 20 % long at the same lab runout removed a third of
    its overestimate: x_pf / x_mui = 1.2 / 1.3."""
    rows = [_row("M2.5-th15", "mu_i", 2.5e-3, 1.3), _row("M2.5-th15", "pouliquen_forterre",
                                                           2.5e-3, 1.2)]
    (o,) = R.overestimate(rows)
    assert o["x_d_change"] == pytest.approx(1.2 / 1.3 - 1.0, rel=1e-12)
    lo, hi = o["x_d_share_removed"]
    assert lo == pytest.approx((1 - 1.2 / 1.3) * 1.2 / 0.2, rel=1e-12)
    assert hi == pytest.approx((1 - 1.2 / 1.3) * 1.35 / 0.35, rel=1e-12)
    # o = 0.3 would give exactly one third
    assert (1 - 1.2 / 1.3) * 1.3 / 0.3 == pytest.approx(1 / 3, rel=1e-12)


def test_small_releases_are_not_compared_and_other_grids_ignored():
    rows = [_row("M0.5-th0", "mu_i", 2.5e-3, 1.0, mass=0.5),
            _row("M0.5-th0", "pouliquen_forterre", 2.5e-3, 0.9, mass=0.5),
            _row("M2.5-th0", "mu_i", 5e-3, 1.0), _row("M2.5-th0", "pouliquen_forterre", 5e-3, 0.9)]
    assert R.overestimate(rows) == []


def test_the_laws_take_their_sourced_parameters():
    pf = R.friction_for("pouliquen_forterre", 15.0)
    mui = R.friction_for("mu_i", 15.0)
    assert (pf.delta_1, pf.delta_2, pf.delta_3) == (mui.delta_s, mui.delta_2, mui.delta_s)
    assert pf.L == pytest.approx(2.5 * 0.136 * 100e-6 / 0.3, rel=1e-12)
    assert math.degrees(R.friction_for("mu_i", 10.0).delta_s) == pytest.approx(24.0)
    gb = R.friction_for("pf_glass_beads", 0.0)
    assert gb.L == 0.65e-3 and math.degrees(gb.delta_3) == pytest.approx(22.2)


def test_cli_runout_json_shape(capsys):
    code = main(["study", "runout-convergence", "--cases", "M0.5-th10", "--laws",
                 "mu_i,pf", "--coarsest", "10mm", "--finest", "5mm", "--json", "--quiet"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert {"rows", "convergence", "overestimate", "finding", "info"} <= set(d)
    assert [(r["law"], r["dx_m"]) for r in d["rows"]] == [
        ("mu_i", 10e-3), ("mu_i", 5e-3), ("pouliquen_forterre", 10e-3),
        ("pouliquen_forterre", 5e-3)]
    assert all(r["status"] == "arrested" for r in d["rows"])
    assert d["convergence"]["M0.5-th10"]["mu_i"]["x_d"]["converged"] is None  # two grids
