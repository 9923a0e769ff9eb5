"""Agreement measures of each ladder run against its case's reference run.

usage: python tools/refs_agreement.py REFS [--edge-mm 1]

A developer's tool.  REFS is a folder of ``tools/converged_refs.py``.  For every run at
least twice as coarse as its case's finest order-2 run (the reference), it compares the
run's deposit with the reference's as a lab measurement would be compared: the outline
(the contour at ``--edge-mm``, located inside the edge cell, as the suite does) by area
intersection over union and Hausdorff distance (shapely), and pin depths along the
reference's centre lines (every 1 cm through its deepest cell) by the RMSE of the run's
cell depth there (0 outside its deposit).  Printed per order and cell size: the median and worst over the cases of
1 - IoU, the Hausdorff distance [mm] and the pin RMSE [mm].
"""

from __future__ import annotations

import argparse
import glob
import os
import re
import statistics
import sys
from collections import defaultdict

import numpy as np
import shapely

from slumplab.validation.metrics import model_perimeter


def pins_of(h, x, y, spacing=0.01):
    i, j = np.unravel_index(int(np.argmax(h)), h.shape)
    xs = np.arange(x[0], x[-1], spacing)
    ys = np.arange(y[0], y[-1], spacing)
    pts = [(px, y[j]) for px in xs] + [(x[i], py) for py in ys]
    out = []
    for px, py in pts:
        a = int(np.clip(np.searchsorted(x, px), 0, len(x) - 1))
        b = int(np.clip(np.searchsorted(y, py), 0, len(y) - 1))
        if h[a, b] > 0:
            out.append((px, py, float(h[a, b])))
    return np.array(out)


def depth_at(h, x, y, px, py) -> float:
    """The depth of the cell holding (px, py) [m]; 0 outside the (cropped, dry-ringed) field."""
    dx, dy = x[1] - x[0], y[1] - y[0]
    a = int(np.floor((px - x[0]) / dx + 0.5))
    b = int(np.floor((py - y[0]) / dy + 0.5))
    if 0 <= a < h.shape[0] and 0 <= b < h.shape[1]:
        return float(h[a, b])
    return 0.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("refs")
    ap.add_argument("--edge-mm", type=float, default=1.0)
    args = ap.parse_args(argv)
    thr = args.edge_mm * 1e-3
    runs = defaultdict(dict)
    for path in sorted(glob.glob(os.path.join(args.refs, "*.npz"))):
        m = re.match(r"(.+)__(.+)__o(\d)__(\d+)um\.npz$", os.path.basename(path))
        if m:
            runs[f"{m.group(1)}/{m.group(2)}"][(int(m.group(3)), int(m.group(4)))] = path
    table = defaultdict(list)
    for case, by in sorted(runs.items()):
        ref_key = min((k for k in by if k[0] == 2), key=lambda k: k[1], default=None)
        if ref_key is None:
            continue
        z = np.load(by[ref_key])
        ref_poly = shapely.Polygon(model_perimeter(z["h"], z["x"], z["y"], thr))
        pins = pins_of(z["h"], z["x"], z["y"])
        for (order, um), path in by.items():
            if um < 2 * ref_key[1]:
                continue
            w = np.load(path)
            poly = shapely.Polygon(model_perimeter(w["h"], w["x"], w["y"], thr))
            iou = poly.intersection(ref_poly).area / poly.union(ref_poly).area
            haus = shapely.hausdorff_distance(poly, ref_poly, densify=0.05)
            model = np.array([depth_at(w["h"], w["x"], w["y"], px, py) for px, py, _ in pins])
            rmse = float(np.sqrt(np.mean((model - pins[:, 2]) ** 2)))
            table[(order, um)].append((1 - iou, haus, rmse))
    print(f"outline at {args.edge_mm:g} mm; median (worst) over the cases")
    print("order  dx[mm]  n   1 - IoU            Hausdorff [mm]    pin RMSE [mm]")
    for (order, um), vals in sorted(table.items(), key=lambda kv: (kv[0][0], -kv[0][1])):
        cols = list(zip(*vals))
        txt = [f"{statistics.median(c) * s:7.3f} ({max(c) * s:7.3f})"
               for c, s in zip(cols, (1.0, 1e3, 1e3))]
        print(f"{order:5d}  {um / 1000:6.3g}  {len(vals):2d}  " + "   ".join(txt))
    return 0


if __name__ == "__main__":
    sys.exit(main())
