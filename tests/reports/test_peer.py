"""``slumplab bench --peer pyclaw``: the two codes agree on a tiny grid; a clear error without clawpack.

clawpack is an optional extra (``slumplab[peer]``) that CI does not install: the agreement
test is skipped there, the missing-dependency test always runs.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from slumplab.validation.studies import peer
from slumplab.reports.cli import main

# A tiny version of the peer workload: 80 x 60 cells of 5 mm, the paper's cylinder
# (r0 = 5 cm = 10 cells, h0 = 4.3 cm) at the centre, to 0.05 s (about 20 steps).  The
# front is then about r0 + 2 sqrt(g h0) t = 0.115 m from the centre, inside the
# 0.15 m half-width, so no material leaves and both volumes must agree to round-off.
TINY = dict(nx=80, ny=60, dx=5e-3, x0=0.2, y0=0.15)
T_TINY = 0.05


@pytest.fixture
def pyclaw():
    """Skip unless clawpack imports (through peer.import_pyclaw: no ./pyclaw.log is left)."""
    pytest.importorskip("clawpack")
    try:
        return peer.import_pyclaw()
    except peer.PeerUnavailable as exc:
        pytest.skip(str(exc))


def test_pyclaw_agrees_with_slumplab_on_a_tiny_grid(pyclaw):
    from slumplab.model import compile_kernels

    scene = peer.peer_scene(T_TINY, **TINY)
    compile_kernels(scene)
    ours = peer.run_slumplab(scene)
    theirs = peer.run_pyclaw(scene)
    assert ours["time"] == pytest.approx(T_TINY) and theirs["time"] == pytest.approx(T_TINY)
    assert np.all(np.isfinite(theirs["h"])) and theirs["h"].min() >= 0.0
    diff = peer.depth_difference(ours["h"], theirs["h"], scene.dx)
    # both are conservative and nothing has reached the edges: the volumes are equal
    assert diff["volume_pyclaw_m3"] == pytest.approx(diff["volume_slumplab_m3"], rel=1e-12)
    # Both are first-order Godunov schemes with the same CFL, from the same cell depths;
    # they differ only in the Riemann solver (HLLC vs George's augmented f-wave solver),
    # i.e. in O(dx) numerical diffusion at the front and the rarefaction edge.  On this
    # 10-cells-per-radius grid that places 1.4 % of the material differently (0.5 % on
    # the paper's grid, 20 cells per radius), so 5 % bounds scheme differences with room,
    # far below what a wrong state layout, gravity or final time (tens of per cent)
    # would give.
    assert diff["depth_l1_relative"] < 0.05, diff
    # comparable CFL control: step counts within 25 % of each other
    assert abs(theirs["steps"] - ours["steps"]) <= 0.25 * ours["steps"], (ours, theirs)


def test_compare_reports_both_codes_on_a_tiny_grid(pyclaw):
    out = peer.compare(t_final=T_TINY, threads=2, repeat=1, **TINY)
    for key in ("slumplab_wall_s", "pyclaw_wall_s", "ratio", "depth_l1_difference_m",
                "slumplab_full_grid_cups", "pyclaw_cups", "throughput_ratio"):
        assert np.isfinite(out[key]) and out[key] > 0, key
    full = out["full_grid"]
    assert full["cell_updates"] == 80 * 60 * (full["steps"] + full["steps_redone"])
    assert out["pyclaw"]["cell_updates"] == 80 * 60 * out["pyclaw"]["attempts"]


def test_bench_peer_without_clawpack_fails_clearly(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "clawpack", None)  # 'import clawpack' now fails
    rc = main(["bench", "--peer", "pyclaw", "--json"])
    assert rc != 0
    captured = capsys.readouterr()
    assert "clawpack is not installed: pip install 'slumplab[peer]' (needs gfortran)" in captured.err
    assert captured.out == ""


def test_compare_headlines_the_fastest_pyclaw_set_up_and_keeps_the_matched_one(monkeypatch):
    """Without clawpack: PyClaw's runs are stood in for, to check which set-up each key
    reports and which way round the ratios are (PyClaw's time over slumplab's)."""
    seen = []

    def fake_pyclaw(scene, cfl_desired=0.45, cfl_max=0.5, split=False):
        seen.append((split, cfl_desired, cfl_max))
        ours = peer.run_slumplab(scene)
        h = ours["h"] * (1.0 if split else 1.01)  # the matched stand-in differs by 1 %
        return {"h": h, "wall_s": 2.0 if split else 3.0, "steps": ours["steps"],
                "attempts": ours["steps"], "cell_updates": scene.nx * scene.ny * ours["steps"],
                "time": ours["time"]}

    monkeypatch.setattr(peer, "run_pyclaw", fake_pyclaw)
    monkeypatch.setattr(peer, "pyclaw_version", lambda: "stand-in")
    out = peer.compare(t_final=T_TINY, threads=1, repeat=1, **TINY)
    assert sorted(seen) == [(False, 0.45, 0.5), (True, 0.9, 1.0)]
    win = out["windowed"]["wall_s"]
    assert out["pyclaw_wall_s"] == 2.0 and out["pyclaw_matched_wall_s"] == 3.0
    assert out["ratio"] == pytest.approx(2.0 / win)
    assert out["ratio_matched"] == pytest.approx(3.0 / win)
    assert out["depth_l1_relative"] == 0.0  # the headline stand-in is slumplab's own answer
    assert out["depth_l1_relative_matched"] == pytest.approx(0.01, rel=1e-9)
