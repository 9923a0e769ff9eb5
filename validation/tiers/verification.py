"""Tier 1 of the harness: verification of the solver against exact solutions.

Ritter's dam break (L1 error and observed order over three grids), the dam break on a
slope with Coulomb friction of Mangeney et al. (2000) (profile, the h = 0.1 h0 contour, the
y-invariance of a 2D run, and the published front positions of the exact solution), the
stopping time of a uniform sliding layer, and a heap below the friction angle that must
stay at rest.  Like every tier it is two steps, so the harness runs the scenes of all tiers
in one pool: :func:`verification_jobs` lists ``(job_id, scene)`` pairs,
:func:`verification_rows` turns the finished runs into comparison rows.
"""

from __future__ import annotations

import math

import numpy as np

from slumplab.model import Box, Cone, Coulomb, Frictionless, Scene
from slumplab.model.initial import initial_state

from slumplab.validation.tiers import analytic
from slumplab.validation.numerics import downward_crossing

_H0 = 0.01            # dam-break reservoir depth [m]
_RITTER_N = (100, 200, 400)
_RITTER_T, _RITTER_X0, _RITTER_L = 0.4, 0.5, 1.0
_MANG = dict(theta=math.radians(30.0), delta=math.radians(20.0), x0=0.8, L=2.0, n=400, t=0.3)
_BLOCK = dict(u0=0.5, theta=math.radians(10.0), delta=math.radians(30.0), dx=2e-3, n=8, h=0.01)
_HEAP = dict(theta=math.radians(10.0), delta=math.radians(30.0), dx=5e-3, n=100, radius=0.15,
             height=0.03, t=0.5)


def verification_jobs() -> list[tuple[str, Scene]]:
    """The scenes of the verification tier: ``(job_id, scene)``."""
    jobs = []
    for n in _RITTER_N:
        dx = _RITTER_L / n
        jobs.append((f"ritter-{n}", Scene(
            dx=dx, nx=n, ny=1, slope=0.0, friction=Frictionless(),
            releases=(Box(0.0, _RITTER_X0, 0.0, dx, _H0),), t_max=_RITTER_T, plane="bounded")))
    m = _MANG
    for ny in (1, 4):
        dx = m["L"] / m["n"]
        jobs.append((f"mangeney-ny{ny}", Scene(
            dx=dx, nx=m["n"], ny=ny, slope=m["theta"], friction=Coulomb(m["delta"]),
            releases=(Box(0.0, m["x0"], 0.0, ny * dx, _H0),), t_max=m["t"], plane="bounded")))
    b = _BLOCK
    L = b["n"] * b["dx"]
    jobs.append(("block-stop", Scene(
        dx=b["dx"], nx=b["n"], ny=b["n"], slope=b["theta"], friction=Coulomb(b["delta"]),
        releases=(Box(0.0, L, 0.0, L, b["h"], u=b["u0"]),), t_max=5.0, stop_on_outflow=False,
        plane="bounded")))
    hp = _HEAP
    c = 0.5 * hp["n"] * hp["dx"]
    jobs.append(("heap-rest", Scene(
        dx=hp["dx"], nx=hp["n"], ny=hp["n"], slope=hp["theta"], friction=Coulomb(hp["delta"]),
        releases=(Cone(c, c, hp["radius"], hp["height"]),), t_max=hp["t"],
        stop_on_arrest=False)))
    return jobs


def _l1(h, he, dx, scale):
    return float(np.abs(h - he).sum() * dx / scale)


def verification_rows(records: dict, scenes: dict, tol, make_row) -> list:
    """Comparison rows of tier 1 from the finished runs."""
    rows = []

    def row(metric, case_id, predicted, reference, reason, params="", friction="", unit=""):
        rows.append(make_row("verification", case_id, "", friction, params, metric, predicted,
                             reference, tol, unit=unit, extra_reason=reason))

    # Ritter: L1 error at the finest grid, observed order over three grids
    errs = []
    for n in _RITTER_N:
        rec = records.get(f"ritter-{n}")
        if rec is None or rec.status == "failed":
            errs.append(math.nan)
            continue
        dx = _RITTER_L / n
        xc = (np.arange(n) + 0.5) * dx
        he, _ = analytic.ritter(xc, rec.time, _H0, _RITTER_X0)
        errs.append(_l1(rec.h[:, 0], he, dx, _H0 * _RITTER_L))
    row("ritter_l1", f"ritter-{_RITTER_N[-1]}", errs[-1], 0.0,
        f"L1(h - h_exact)/(h0 L) at t = {_RITTER_T} s, {_RITTER_N[-1]} cells",
        params=f"h0={_H0} m", friction="none")
    orders = [math.log2(errs[i] / errs[i + 1]) if errs[i + 1] > 0 else math.nan
              for i in range(len(errs) - 1)]
    row("ritter_order", "ritter-" + "/".join(map(str, _RITTER_N)), min(orders), 1.0,
        "observed L1 order, smallest of " + ", ".join(f"{o:.2f}" for o in orders)
        + " (L1 errors " + ", ".join(f"{e:.2e}" for e in errs) + ")", friction="none")

    # Mangeney et al. (2000): profile and the h = 0.1 h0 contour
    m = _MANG
    rec = records.get("mangeney-ny1")
    fr = f"delta={math.degrees(m['delta']):g}; theta={math.degrees(m['theta']):g}"
    if rec is not None and rec.status != "failed":
        dx = m["L"] / m["n"]
        xc = (np.arange(m["n"]) + 0.5) * dx
        he, _ = analytic.mangeney(xc, rec.time, _H0, m["x0"], m["theta"], m["delta"])
        row("mangeney_l1", "mangeney-ny1", _l1(rec.h[:, 0], he, dx, _H0 * m["L"]), 0.0,
            f"L1(h - h_exact)/(h0 L) at t = {rec.time:g} s", params=fr, friction="coulomb")
        level = 0.1 * _H0
        xn = downward_crossing(xc, rec.h[:, 0], level)
        xe = float(analytic.mangeney_depth_contour(level, rec.time, _H0, m["x0"], m["theta"],
                                                   m["delta"]))
        row("mangeney_contour", "mangeney-ny1", xn - m["x0"], xe - m["x0"],
            "travel of the h = 0.1 h0 contour from the dam [m]", params=fr, friction="coulomb",
            unit="m")
        rec2 = records.get("mangeney-ny4")
        if rec2 is not None and rec2.status != "failed":
            dev = float(np.abs(rec2.h - rec.h[:, :1]).max() / _H0)
            row("y_invariance", "mangeney-ny4", dev, 0.0,
                "max |h_2D(x, y) - h_1D(x)| / h0 over every row of a 4-row y-invariant run",
                params=fr, friction="coulomb")
    # the published check of the exact solution (no solver involved)
    pub_t, pub_x = (5.0, 10.0, 15.0), (153.0, 351.3, 595.0)
    ours = analytic.mangeney_front(np.array(pub_t), 20.0, 0.0, math.radians(30), math.radians(20))
    worst = int(np.argmax(np.abs(ours - pub_x) / np.array(pub_x)))
    row("mangeney_published", "mangeney-published", float(ours[worst]), pub_x[worst],
        "front of the exact solution at t = 5, 10, 15 s: " + ", ".join(f"{v:.1f}" for v in ours)
        + " m against the published 153.0, 351.3, 595.0 m (worst shown)",
        params="h0=20 m; theta=30; delta=20", friction="coulomb", unit="m")

    # block stop time
    b = _BLOCK
    rec = records.get("block-stop")
    exact = analytic.block_stop_time(b["u0"], b["theta"], b["delta"])
    pred = rec.arrest_time if rec is not None and rec.arrest_time is not None else math.nan
    row("block_stop_time", "block-stop", pred, exact,
        f"uniform layer u0 = {b['u0']} m/s, arrest time against u0 / (g (tan d cos t - sin t))",
        params=f"delta={math.degrees(b['delta']):g}; theta={math.degrees(b['theta']):g}",
        friction="coulomb", unit="s")

    # heap at rest
    rec = records.get("heap-rest")
    if rec is not None and rec.status != "failed":
        h_init = initial_state(scenes["heap-rest"])[0]
        dev = float(np.abs(rec.h - h_init).max() / _HEAP["height"])
        row("heap_rest", "heap-rest", max(dev, rec.momentum_max), 0.0,
            f"cone (slope {_HEAP['height'] / _HEAP['radius']:.2f}) on 10 deg, 30 deg friction, "
            f"{rec.steps} steps to t = {rec.time:g} s: max |dh|/h and max |hu| must be exactly 0",
            params="delta=30; theta=10", friction="coulomb")
    else:
        row("heap_rest", "heap-rest", math.nan, 0.0, "run failed", friction="coulomb")
    return rows


__all__ = ["verification_jobs", "verification_rows"]
