"""How often the grid study's k = 2 band covers a fine reference, per design and metric.

usage: python tools/coverage_check.py REFS.json [--edge 1mm] [--base 5mm] [--order 2]

A developer's tool.  REFS.json is what ``tools/refs_table.py --json`` writes from a ladder
of ``tools/converged_refs.py``.  For each case it takes the reference as the finest
order-2 run of the ladder, and for each grid-study design (``coarsen``: dx, 2dx, 4dx
judged at dx; ``refine``: 2dx, dx, dx/2 judged at dx/2; ``refine4``: dx, dx/2, dx/4
judged at dx/4) it runs :func:`slumplab.validation.uncertainty.gci.grid_study` on the three grids and
asks whether ``|phi_judged - phi_ref| <= gci``.  Rows whose u_num is not estimable are
counted apart; a reference that is not at least twice finer than the judged grid is
skipped.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict

from slumplab.validation.uncertainty import gci as gcimod

METRICS = ("x_d", "x_up", "y_inf", "aspect_ratio", "h_inf")
DESIGNS = {"coarsen": (1, 2, 4), "refine": (0.5, 1, 2), "refine4": (0.25, 0.5, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("refs")
    ap.add_argument("--edge", default="1mm")
    ap.add_argument("--base", default="5mm")
    ap.add_argument("--order", type=int, default=2)
    ap.add_argument("--formal", type=float, help="formal order for the GCI (default --order)")
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args(argv)
    base = float(args.base[:-2]) * 1e-3
    rows = json.load(open(args.refs))
    by = defaultdict(dict)
    for r in rows:
        by[(r["case"], r["order"])][round(r["dx"] * 1e6)] = r
    for design, fac in DESIGNS.items():
        tally = defaultdict(lambda: [0, 0, 0, 0])   # covered, missed, not estimable, miss&conv
        for case in sorted({c for c, _ in by}):
            ref_runs = by.get((case, 2), {})
            if not ref_runs:
                continue
            ref_dx = min(ref_runs)
            runs = by.get((case, args.order), {})
            g = [round(base * f * 1e6) for f in fac]
            if not all(k in runs for k in g) or ref_dx * 2 > g[0]:
                continue
            for m in METRICS:
                key = f"{m}@{args.edge}"
                phi = [runs[k][key] for k in g]
                ref = ref_runs[ref_dx][key]
                st = gcimod.grid_study(*phi, *(k * 1e-6 for k in g),
                                       formal_order=args.formal or args.order)
                t = tally[m]
                if st.u_num is None or not math.isfinite(st.u_num):
                    t[2] += 1
                    status = "n/e"
                elif abs(phi[0] - ref) <= st.gci:
                    t[0] += 1
                    status = "ok"
                else:
                    t[1] += 1
                    t[3] += int(st.converged)
                    status = "MISS" + (" (converged)" if st.converged else "")
                if args.verbose:
                    print(f"{design:8s} {case:45s} {m:12s} phi={phi[0]:.5g} ref={ref:.5g} "
                          f"err={phi[0] - ref:+.3g} band={st.gci:.3g} p={st.observed_order:.2f} "
                          f"{st.kind} {status}")
        tot = [sum(t[i] for t in tally.values()) for i in range(4)]
        print(f"{design:8s} base {args.base} order {args.order} edge {args.edge}: covered "
              f"{tot[0]}, missed {tot[1]} ({tot[3]} of them 'converged'), not estimable "
              f"{tot[2]}   " + "  ".join(f"{m}:{t[0]}/{t[0] + t[1]}+{t[2]}"
                                         for m, t in tally.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
