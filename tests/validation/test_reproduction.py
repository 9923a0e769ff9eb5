"""The reproduction tier end to end: its jobs (fast) and the harness run (slow)."""

from __future__ import annotations

import math

import pytest

from slumplab.model import paper
from slumplab.labdata.store import open_store
from slumplab.validation import tolerances as tolmod
from slumplab.validation.cases import parse_resolution
from slumplab.validation.harness import run_harness
from slumplab.validation.tiers.reproduction import reproduction_jobs

FIGURES = ("fig9", "fig10", "fig13", "fig14", "fig15", "fig17")


def test_jobs_cover_every_figure_once_each():
    jobs = reproduction_jobs(parse_resolution("quick"))
    ids = [j for j, _, _ in jobs]
    assert len(ids) == len(set(ids))
    keys = {(s.slope, s.friction, s.gamma, s.releases[0].height) for _, s, _ in jobs}
    assert len(keys) == len(jobs)                       # no scene listed twice
    figs = {f for _, _, info in jobs for f in info["figures"]}
    assert figs == set(FIGURES)
    by_fig = {f: [info for _, _, info in jobs if f in info["figures"]] for f in FIGURES}
    # Fig. 9: M = 1 kg on a horizontal plane; Gamma 1, 1.1, 1.25 and delta 28, 30, 32
    assert {(i["gamma"], i["delta"]) for i in by_fig["fig9"]} == {
        (1.0, 30.0), (1.1, 30.0), (1.25, 30.0), (1.0, 28.0), (1.0, 32.0)}
    assert all(i["theta"] == 0 and i["mass"] == 1.0 for i in by_fig["fig9"])
    # Fig. 10: every delta_s x delta_2 >= delta_s pair at M = 0.5 kg, 15 deg
    pairs = {(i["delta"], i["delta"]) if i["model"] == "coulomb" else (i["delta_s"], i["delta_2"])
             for i in by_fig["fig10"]}
    assert pairs == {(ds, d2) for ds in (22.0, 24.0, 26.0) for d2 in (26.0, 28.0, 30.0, 32.0)
                     if d2 >= ds}
    # Fig. 17: at least three friction angles for the collapse
    assert len({i["delta"] for i in by_fig["fig17"]}) >= 3
    # Fig. 14: five masses per law, every one recording its front
    for _, s, info in jobs:
        assert s.outputs.front == (info["theta"] == math.radians(15.0))
        assert s.releases[0].radius == paper.R0
    assert sorted({i["mass"] for i in by_fig["fig14"]}) == [0.5, 1.0, 1.5, 2.0, 2.5]


@pytest.mark.slow
def test_reproduction_tier_has_every_check_and_no_not_yet(tmp_path):
    res = run_harness(open_store(None), resolution=parse_resolution("quick"), n_jobs=2,
                      tiers=["reproduction"], cache_dir=tmp_path / "cache", quiet=True)
    rows = {r.metric: r for r in res.rows}
    assert set(rows) == set(tolmod.METRICS["reproduction"])
    assert not [r for r in res.rows if r.verdict == "not yet"]
    assert all(math.isfinite(r.predicted) for r in res.rows), [
        r.metric for r in res.rows if not math.isfinite(r.predicted)]
    claims = {c["claim_id"]: c for c in res.claims}
    assert claims["IVA-08"]["verdict"] in ("pass", "fail")
    assert claims["IVB-14"]["verdict"] in ("pass", "fail")
    assert claims["IVB-17"]["model_side_verdict"] in ("pass", "fail")
    assert claims["IVB-17"]["verdict"] == "not measured"
