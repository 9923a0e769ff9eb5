"""Run validation cases on a ladder of grids and orders and keep their deposit fields.

usage: python tools/converged_refs.py OUT [--dx 10mm,5mm,...] [--orders 1,2]
                                          [--cases ID/SET,...] [--threads T]
                                          [--stepping heun|hancock]

A developer's tool, not part of the package or of the tests: it makes the fine-grid
reference solutions that the grid-convergence, edge and coverage studies of the converged
answers are judged against.  Each run is saved as ``OUT/<case>__o<order>__<dx>um.npz``
(the deposit depth cropped to its wet cells plus a dry ring, its cell-centre coordinates
relative to the release axis, the run's wall time [s] and status), so that every edge
definition and metric can be evaluated later without running again.  A file that exists
is skipped, so the ladder can be stopped and resumed; runs go coarse to fine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace

import numpy as np

#: The default cases: the paper's release on its four slopes, 0.5-2.5 kg, both laws.
DEFAULT_CASES = (
    "maeno2013-d100-M0.5-th00/coulomb-d30",
    "maeno2013-d100-M0.5-th10/coulomb-d30",
    "maeno2013-d100-M0.5-th10/mu_i-ds24-d230",
    "maeno2013-d100-M1.5-th05/coulomb-d28",
    "maeno2013-d100-M1.5-th15/mu_i-ds22-d230",
    "maeno2013-d100-M2.5-th00/mu_i-ds24-d230",
    "maeno2013-d100-M2.5-th15/mu_i-ds22-d230",
    "maeno2013-d400-M1.0-th10/coulomb-d32",
)


def parse_dx(text: str) -> list[float]:
    out = []
    for part in text.split(","):
        part = part.strip().lower()
        if part.endswith("mm"):
            out.append(float(part[:-2]) * 1e-3)
        elif part.endswith("um"):
            out.append(float(part[:-2]) * 1e-6)
        else:
            raise SystemExit(f"--dx: give lengths with mm or um, got {part!r}")
    return sorted(out, reverse=True)


def case_lookup(ids):
    from slumplab import open_store
    from slumplab.validation.cases import Resolution, build_cases

    store = open_store()
    exps = sorted({i.split("/")[0] for i in ids})
    cases = build_cases(store, Resolution("ref", 5e-3), selection="full", experiments=exps)
    by_id = {c.case_id: c for c in cases}
    missing = [i for i in ids if i not in by_id]
    if missing:
        raise SystemExit(f"unknown cases: {missing}; sets: "
                         f"{sorted({c.params.set_id for c in cases})}")
    return [by_id[i] for i in ids]


def crop(h, x, y):
    wet = np.argwhere(h > 0)
    if wet.size == 0:
        return h[:1, :1], x[:1], y[:1]
    i0, j0 = np.maximum(wet.min(axis=0) - 2, 0)
    i1, j1 = np.minimum(wet.max(axis=0) + 3, h.shape)
    return h[i0:i1, j0:j1], x[i0:i1], y[j0:j1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--dx", default="10mm,5mm,2.5mm,1.25mm,0.625mm")
    ap.add_argument("--orders", default="1,2")
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--stepping", choices=("heun", "hancock"), default="heun",
                    help="time stepping of the order-2 runs (give its ladder a folder of "
                         "its own: the file names record the order only)")
    args = ap.parse_args(argv)

    from slumplab.model import simulate
    from slumplab.model.threads import set_numba_threads
    from slumplab.validation.cases import Resolution

    set_numba_threads(args.threads)
    os.makedirs(args.out, exist_ok=True)
    cases = case_lookup([c.strip() for c in args.cases.split(",") if c.strip()])
    orders = [int(o) for o in args.orders.split(",")]
    for dx in parse_dx(args.dx):
        for case in cases:
            for order in orders:
                name = f"{case.case_id.replace('/', '__')}__o{order}__{round(dx * 1e6)}um.npz"
                path = os.path.join(args.out, name)
                if os.path.exists(path):
                    continue
                c = replace(case, resolution=Resolution("ref", dx))
                scene = replace(c.scene(), order=order,
                                stepping=args.stepping if order == 2 else "heun")
                t0 = time.perf_counter()
                res = simulate(scene)
                wall = time.perf_counter() - t0
                h, x, y = crop(res.h, res.x, res.y)
                tmp = path + ".tmp.npz"
                np.savez_compressed(tmp, h=h, x=x, y=y, wall=wall, loop=res.wall_time,
                                    status=res.status, dx=dx, order=order,
                                    grain=case.release.grain_diameter, h0=case.release.h0,
                                    r0=case.release.r0)
                os.replace(tmp, path)
                print(json.dumps({"case": case.case_id, "order": order, "dx_mm": dx * 1e3,
                                  "status": res.status, "wall_s": round(wall, 3),
                                  "loop_s": round(res.wall_time, 3)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
