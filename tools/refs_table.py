"""Tabulate the deposit metrics of a reference ladder made by ``tools/converged_refs.py``.

usage: python tools/refs_table.py REFS [--json FILE]

A developer's tool.  For every case, order and grid of the ladder it prints x_d, x_up,
y_inf, y_inf/x_inf and h_inf under several edge definitions (one grain, three grains,
1e-2 h0, the 99 % volume contour), each located inside the edge cell from the
reconstructed depth (:func:`slumplab.validation.metrics.field_metrics`), the run's wall
time, and the relative change from the next coarser grid.  ``--json`` writes the same
numbers for the coverage and cost analyses.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import re
import sys

import numpy as np

from slumplab.validation.studies.edges import volume_edge_threshold
from slumplab.validation.metrics import field_metrics

METRICS = ("x_d", "x_up", "y_inf", "aspect_ratio", "h_inf")


def edges(grain: float, h0: float, h) -> dict:
    """Edge definitions: name -> depth [m]."""
    return {"1d": grain, "3d": 3 * grain, "1mm": 1e-3, "1e-2h0": 1e-2 * h0,
            "vol99": volume_edge_threshold(h)}


def load(folder: str) -> list[dict]:
    rows = []
    for path in sorted(glob.glob(os.path.join(folder, "*.npz"))):
        m = re.match(r"(.+)__(.+)__o(\d)__(\d+)um\.npz$", os.path.basename(path))
        if not m:
            continue
        z = np.load(path)
        h, x, y = z["h"], z["x"], z["y"]
        row = {"case": f"{m.group(1)}/{m.group(2)}", "order": int(m.group(3)),
               "dx": float(z["dx"]), "wall_s": float(z["wall"]), "status": str(z["status"])}
        for name, thr in edges(float(z["grain"]), float(z["h0"]), h).items():
            fm = field_metrics(h, x, y, thr)
            for k in METRICS:
                row[f"{k}@{name}"] = float(getattr(fm, k))
        rows.append(row)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("refs")
    ap.add_argument("--json")
    ap.add_argument("--edge", default="1d")
    args = ap.parse_args(argv)
    rows = load(args.refs)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    for case in sorted({r["case"] for r in rows}):
        for order in (1, 2):
            rr = sorted((r for r in rows if r["case"] == case and r["order"] == order),
                        key=lambda r: -r["dx"])
            if not rr:
                continue
            print(f"\n{case}  order {order}  edge {args.edge}")
            print("  dx[mm]  wall[s]  " + "  ".join(f"{k:>12s}" for k in METRICS))
            for r in rr:
                vals = [r[f"{k}@{args.edge}"] * (1e3 if k == "h_inf" else 1e2
                        if k != "aspect_ratio" else 1) for k in METRICS]
                print(f"  {r['dx'] * 1e3:6.3f}  {r['wall_s']:7.2f}  " +
                      "  ".join(f"{v:12.4f}" if math.isfinite(v) else f"{'nan':>12s}"
                                for v in vals))
    return 0


if __name__ == "__main__":
    sys.exit(main())
