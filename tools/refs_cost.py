"""Error against cost from a reference ladder: per metric, order and cell size.

usage: python tools/refs_cost.py REFS.json [--edge 1mm] [--other OTHER.json]

A developer's tool.  REFS.json is what ``tools/refs_table.py --json`` writes.  Each case's
reference is its finest order-2 run; every coarser run (at least twice as coarse) of
either order is compared with it.  Printed per metric: for each order and cell size, the
median and worst relative error over the cases and the summed wall time of their runs,
then the cheapest (order, dx) whose worst error is within 1, 2 and 5 %.  ``--other``: a
second ladder (``refs_table.py --json`` of another scheme's runs, e.g. the MUSCL-Hancock
stepping) whose order-2 runs are judged against the same references, on the grids both
ladders have, next to REFS' own order-2 runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import defaultdict

METRICS = ("x_d", "x_up", "y_inf", "aspect_ratio", "h_inf")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("refs")
    ap.add_argument("--edge", default="1mm")
    ap.add_argument("--other", default=None)
    args = ap.parse_args(argv)
    rows = json.load(open(args.refs))
    by = defaultdict(dict)
    for r in rows:
        by[(r["case"], r["order"])][round(r["dx"] * 1e6)] = r
    cases = sorted({c for c, _ in by if by.get((c, 2))})
    ref = {c: by[(c, 2)][min(by[(c, 2)])] for c in cases}
    # only the grids every case has, at least twice the coarsest reference
    dxs = sorted({k for (c, o), runs in by.items() for k in runs}, reverse=True)
    limit = 2 * max(round(ref[c]["dx"] * 1e6) for c in cases)
    dxs = [k for k in dxs if k >= limit and all(k in by.get((c, o), {}) for c in cases
                                                for o in (1, 2))]
    print(f"{len(cases)} cases; references: finest order-2 run of each "
          f"({sorted({round(ref[c]['dx'] * 1e6) / 1000 for c in cases})} mm); edge {args.edge}")
    for m in METRICS:
        key = f"{m}@{args.edge}"
        print(f"\n{m}")
        print("  order  dx[mm]  median err  worst err  summed wall [s]")
        pts = []
        for o in (1, 2):
            for k in dxs:
                errs = [abs(by[(c, o)][k][key] - ref[c][key]) / abs(ref[c][key]) for c in cases]
                wall = sum(by[(c, o)][k]["wall_s"] for c in cases)
                pts.append((o, k, max(errs), wall))
                print(f"  {o:5d}  {k / 1000:6.3g}  {statistics.median(errs):10.4f}  "
                      f"{max(errs):9.4f}  {wall:15.2f}")
        for level in (0.01, 0.02, 0.05):
            ok = [p for p in pts if p[2] <= level]
            best = min(ok, key=lambda p: p[3]) if ok else None
            print(f"  cheapest within {level:.0%}: " + (
                f"order {best[0]} at {best[1] / 1000:g} mm ({best[3]:.2f} s)" if best else
                "none on these grids"))
    if args.other:
        compare(by, ref, cases, json.load(open(args.other)), args.edge)
    return 0


def compare(by, ref, cases, other_rows, edge) -> None:
    """Print the errors of ``other_rows``' order-2 runs and of ``by``'s, per metric and grid,
    against the references ``ref`` (a case on the grids at least twice as coarse as its
    reference that both ladders have)."""
    other = defaultdict(dict)
    for r in other_rows:
        if r["order"] == 2:
            other[r["case"]][round(r["dx"] * 1e6)] = r
    print(f"\nother ladder's order-2 runs against the same references (edge {edge}); "
          f"median and worst relative error, cases with the grid in both ladders")
    for m in METRICS:
        key = f"{m}@{edge}"
        print(f"\n{m}\n  dx[mm]  cases  REFS median  REFS worst  other median  other worst")
        for k in sorted({k for c in other for k in other[c]}, reverse=True):
            have = [c for c in cases if k in other.get(c, {}) and k in by[(c, 2)]
                    and k >= 2 * round(ref[c]["dx"] * 1e6)]
            if not have:
                continue
            e_ref = [abs(by[(c, 2)][k][key] - ref[c][key]) / abs(ref[c][key]) for c in have]
            e_oth = [abs(other[c][k][key] - ref[c][key]) / abs(ref[c][key]) for c in have]
            print(f"  {k / 1000:6.3g}  {len(have):5d}  {statistics.median(e_ref):11.4f}  "
                  f"{max(e_ref):10.4f}  {statistics.median(e_oth):12.4f}  {max(e_oth):11.4f}")


if __name__ == "__main__":
    sys.exit(main())
