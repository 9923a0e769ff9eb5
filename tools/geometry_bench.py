"""Time the geometry of a large legal perimeter: ingest, IoU, Hausdorff, validate, calibrate.

usage: python tools/geometry_bench.py [--vertices N] [--front-rows N] [--skip STEPS]
                                      [--timeout S] [--keep DIR]

A developer's benchmark of large legal inputs, not a test.  It writes one synthetic
experiment into a temporary store: a release like the paper's (0.5 kg of 100 um ballotini,
r0 = 5 cm, on a flat bed), a perimeter of ``--vertices`` vertices (default 100,000) and a
front series of ``--front-rows`` rows (default 1,000,000; 0 for none).  The perimeter is a closed
star-shaped curve, ``r(theta)`` of several harmonics plus seeded noise at strictly
increasing angles, so it is simple however fine; the front rises smoothly at strictly
increasing times.  Then each step runs in a child process of its own:

* ``ingest``: ``slumplab ingest`` of the folder;
* ``geometry``: :func:`validation.agreement.polygon_iou`, :func:`validation.agreement.hausdorff`
  and :func:`validation.agreement.distance_to_outline` (the calibration residuals) of the
  perimeter against a model-like outline (an ellipse of 4,000 vertices), and
  :func:`labdata.geometry.find_self_intersection` of the perimeter alone;
* ``validate``: ``slumplab validate --resolution quick --tiers validation --experiments ID
  --uncertainty none --no-cache --jobs 1``;
* ``calibrate``: ``slumplab calibrate --experiments ID --friction coulomb --resolution
  quick --single-grid --no-cache``.

For each it prints the wall time [s] of the child, the time of the work itself without
the imports [s], the CPU time of the child and its own children (user and system, imports
included) [s], which contention on a shared machine inflates less than the wall times,
and the child's peak resident memory (``resource.getrusage``, the larger
of the process and its own children) [MiB].  A step that runs past ``--timeout`` seconds is
stopped and reported as unfinished; the next steps still run (``validate`` and
``calibrate`` need ``ingest``).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

EXP_ID = "bench-geometry-001"
STEPS = ("ingest", "geometry", "validate", "calibrate")

#: What a child runs: the step's code, then one JSON line with its own timing and memory.
CHILD = textwrap.dedent('''
    import json, resource, sys, time
    t0 = time.perf_counter()
    {body}
    work = time.perf_counter() - t0
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
    print("BENCH " + json.dumps({{"work_s": work, "cpu_s": cpu,
                                 "peak_kib": max(me.ru_maxrss, kids.ru_maxrss),
                                 "extra": extra}}))
''')


def perimeter(n: int, seed: int = 1) -> np.ndarray:
    """A simple closed outline of ``n`` vertices around the release axis [m], (n, 2), open.

    Star-shaped about the origin: a positive radius at strictly increasing angles, so no
    two edges can meet except neighbours at their shared vertex.
    """
    rng = np.random.default_rng(seed)
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    r = 0.12 * (1.0 + 0.12 * np.cos(th) + 0.04 * np.sin(5 * th) + 0.01 * np.sin(97 * th)
                + 0.002 * rng.uniform(-1.0, 1.0, n))
    return np.column_stack([r * np.cos(th) + 0.01, r * np.sin(th)])


def write_experiment(folder: Path, n_vertices: int, n_front: int) -> None:
    """The synthetic experiment folder: experiment.toml, perimeter.csv and front.csv."""
    folder.mkdir(parents=True)
    (folder / "experiment.toml").write_text(textwrap.dedent(f'''\
        [experiment]
        id = "{EXP_ID}"
        description = "synthetic benchmark of a large perimeter and front series"
        [release]
        material = "ballotini-100"
        grain_diameter = "100 um"
        mass = "0.5 kg"
        r0 = "5 cm"
        slope = "0 deg"
        bulk_density = "1.4 g/cm^3"
        [tables]
        perimeter = "perimeter.csv"
        ''') + ('front = "front.csv"\n' if n_front else ""), encoding="utf-8")
    p = perimeter(n_vertices) * 1000.0  # mm
    with open(folder / "perimeter.csv", "w", encoding="utf-8") as f:
        f.write("x,y\nmm,mm\n")
        f.write("".join(f"{x!r},{y!r}\n" for x, y in p.tolist()))
    if not n_front:
        return
    # microseconds as integers: strictly increasing, and short enough that a million rows
    # stay under the store's default limit per file (validate and calibrate read with it)
    t = np.arange(n_front)                                            # us
    x = 50.0 + 70.0 * (1.0 - np.exp(-t / (0.15 * n_front)))           # mm
    with open(folder / "front.csv", "w", encoding="utf-8") as f:
        f.write("t,front_position\nus,mm\n")
        f.write("".join(f"{a},{b:.4f}\n" for a, b in zip(t.tolist(), x.tolist())))


def run_child(body: str, timeout: float) -> dict:
    """Run ``body`` in a fresh interpreter; its timing, memory and extra figures."""
    code = CHILD.format(body=textwrap.dedent(body).strip())
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"wall_s": time.perf_counter() - t0, "unfinished": True}
    wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("BENCH ")]
    if not lines:
        return {"wall_s": wall, "failed": proc.returncode,
                "stderr": proc.stderr[-2000:]}
    out = json.loads(lines[-1][6:])
    out["wall_s"] = wall
    out["stderr"] = proc.stderr[-1500:]
    return out


def cli_body(argv: list[str]) -> str:
    return (f"from slumplab.reports.cli import main\n"
            f"rc = main({argv!r})\n"
            f"extra = {{'exit': rc}}")


def geometry_body(n_vertices: int) -> str:
    return textwrap.dedent(f'''
        import math, time, numpy as np
        sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
        from geometry_bench import perimeter
        from slumplab.labdata.geometry import find_self_intersection
        from slumplab.validation.agreement import distance_to_outline, hausdorff, polygon_iou
        lab = perimeter({n_vertices})
        th = np.linspace(0.0, 2.0 * np.pi, 4000, endpoint=False)
        model = np.column_stack([0.02 + 0.135 * np.cos(th), 0.125 * np.sin(th)])
        model = np.vstack([model, model[:1]])
        closed = np.vstack([lab, lab[:1]])
        extra = {{}}
        for name, f in (("self_intersection", lambda: find_self_intersection(*closed.T)),
                        ("iou", lambda: polygon_iou(model, lab)),
                        ("hausdorff", lambda: hausdorff(model, lab)),
                        ("distance_to_outline", lambda: distance_to_outline(closed, model))):
            s = time.perf_counter()
            v = f()
            extra[name + "_s"] = time.perf_counter() - s
            if isinstance(v, float):
                extra[name] = v
        extra["self_intersection"] = repr(find_self_intersection(*closed.T))
    ''')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=100_000)
    ap.add_argument("--front-rows", type=int, default=1_000_000)
    ap.add_argument("--skip", default="", help="comma-separated steps to skip: " + ", ".join(STEPS))
    ap.add_argument("--timeout", type=float, default=600.0, help="per step [s]")
    ap.add_argument("--keep", help="work in this (new) folder and keep it")
    args = ap.parse_args(argv)
    skip = {s for s in args.skip.split(",") if s}
    if skip - set(STEPS):
        ap.error(f"unknown steps: {sorted(skip - set(STEPS))}")

    with tempfile.TemporaryDirectory(prefix="geometry-bench-") as tmp:
        root = Path(args.keep) if args.keep else Path(tmp)
        src, store = root / "experiment", root / "store"
        t0 = time.perf_counter()
        write_experiment(src, args.vertices, args.front_rows)
        size = sum(p.stat().st_size for p in src.iterdir())
        print(f"wrote {args.vertices} vertices, {args.front_rows} front rows "
              f"({size / 2**20:.1f} MiB) in {time.perf_counter() - t0:.1f} s", flush=True)
        steps = {
            "ingest": cli_body(["ingest", str(src), "--store", str(store)]),
            "geometry": geometry_body(args.vertices),
            "validate": cli_body(["validate", "--store", str(store), "--resolution", "quick",
                                  "--tiers", "validation", "--experiments", EXP_ID,
                                  "--uncertainty", "none", "--no-cache", "--jobs", "1",
                                  "--quiet", "--out", str(root / "validate-out")]),
            "calibrate": cli_body(["calibrate", "--store", str(store), "--experiments", EXP_ID,
                                   "--friction", "coulomb", "--resolution", "quick",
                                   "--single-grid", "--no-cache", "--quiet",
                                   "--out", str(root / "calibrate-out")]),
        }
        for name in STEPS:
            if name in skip:
                continue
            r = run_child(steps[name], args.timeout)
            if r.get("unfinished"):
                print(f"{name:10s} unfinished after {r['wall_s']:.0f} s", flush=True)
                continue
            if "failed" in r:
                print(f"{name:10s} failed (exit {r['failed']}):\n{r['stderr']}", flush=True)
                continue
            extra = {k: (round(v, 3) if isinstance(v, float) and math.isfinite(v) else v)
                     for k, v in r["extra"].items()}
            print(f"{name:10s} wall {r['wall_s']:7.1f} s  work {r['work_s']:7.1f} s  "
                  f"cpu {r['cpu_s']:7.1f} s  "
                  f"peak {r['peak_kib'] / 1024:7.0f} MiB  {extra}", flush=True)
            if extra.get("exit") not in (None, 0, 1):  # 1: a gated comparison failed
                print(textwrap.indent(r["stderr"], "    "), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
